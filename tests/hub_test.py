"""The course on a JupyterHub: the nbgitpuller link, a student's session and a new release, in a real hub and browser.

A hub as a course runs it, started here on loopback: JupyterHub with its local process spawner (each student a
system user of their own, homes 0700) and a test authenticator, its proxy (configurable-http-proxy, from npm),
the single-user environment made from the edition's own pins plus ``hub/requirements.txt`` (the recipe the
README gives instructors), and the edition published as a git repository (``git daemon`` on loopback stands
in for the course's host). Headless Chromium then walks the students' path: log in, open the link exactly as
the README writes it, answer notebook 01 and see ✔, type a written answer, move the J slider in 02, save;
a second student sees none of it; the instructor publishes a new release and the link merges it as the
README says; what the students hand in from their homes grades as from a laptop; and the memory a server
takes running notebook 08 and the tuner is measured for the README's ops notes (build/e2e/hub.json).

Needs root (to make the students' users), Chromium, git and configurable-http-proxy (``npm install -g
configurable-http-proxy``; .ci/run installs it); skipped with the reason otherwise. A few minutes.
"""

import csv
import hashlib
import json
import os
import pwd
import re
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parent.parent
ARTEFACTS = ROOT / "build" / "e2e"
CHROMIUM = os.environ.get("FLEXLAB_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
PROXY = shutil.which("configurable-http-proxy")
STUDENTS = ("flexlab-ann", "flexlab-ben")
PASSWORD = "course-password"
REPO = "flexlab-lab"  # the published edition's repository, and so the folder nbgitpuller clones it into
WEEK_2 = "12_model_identification.ipynb"  # published in the second release

pytestmark = pytest.mark.e2e

_missing = [what for what, ok in (
    (f"Chromium ({CHROMIUM})", Path(CHROMIUM).exists()), ("root (to make the students' users)", os.geteuid() == 0),
    ("configurable-http-proxy (npm install -g configurable-http-proxy)", PROXY is not None),
    ("git", shutil.which("git") is not None), ("useradd", shutil.which("useradd") is not None)) if not ok]
if _missing:
    pytest.skip(f"the hub test needs {', '.join(_missing)}; skipped", allow_module_level=True)

sync_api = pytest.importorskip("playwright.sync_api")
# imported only where the hub test runs: e2e_test needs playwright, and skipping costs nothing then
from e2e_test import KERNEL_IDLE, move_slider_to_its_maximum  # noqa: E402

from flexlab.course.authoring.edition import build_edition  # noqa: E402
from flexlab.course.authoring.notebooks import NOTEBOOKS_DIR, find_notebooks  # noqa: E402
from flexlab.course.authoring.release import STUB  # noqa: E402


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def everyone_can_reach(path):
    """True if every folder above ``path`` lets other users through (the students' servers run as them)."""
    for folder in [Path(path), *Path(path).parents]:
        try:
            if not os.stat(folder).st_mode & stat.S_IXOTH:
                return False
        except OSError:
            return False
    return True


def shared_python():
    """A Python 3.11+ that every user may run: the hub image's interpreter (a venv below /root is not one)."""
    for candidate in (os.path.realpath(sys.executable), "/usr/bin/python3"):
        if Path(candidate).is_file() and everyone_can_reach(Path(candidate).parent) and subprocess.run(
                [candidate, "-c", "import sys, venv, ensurepip; sys.exit(sys.version_info < (3, 11))"]).returncode == 0:
            return candidate
    return None


def readme_link(hub_url, repo_url):
    """The nbgitpuller link exactly as the README writes it, with this hub and repository filled in."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    form = re.search(r"`(https://HUB/hub/user-redirect/git-pull\?[^`]+)`", text).group(1)
    return (form.replace("https://HUB", hub_url).replace("URL-ENCODED-REPO", urllib.parse.quote(repo_url, safe=""))
            .replace("REPO-NAME", REPO))


def git(*args, cwd):
    subprocess.run(["git", "-c", "user.name=Instructor", "-c", "user.email=instructor@uni.example", *args], cwd=cwd,
                   check=True, capture_output=True)


def hub_image(python, edition, place):
    """The single-user environment: the edition's pins, hub/requirements.txt and the edition's package.

    Kept in build/ between runs (keyed by the pins and the interpreter); the edition's package is put in afresh
    each time.
    """
    key = hashlib.sha256((ROOT / "constraints.txt").read_bytes() + (ROOT / "hub" / "requirements.txt").read_bytes()
                         + python.encode()).hexdigest()[:12]
    venv = (ROOT / "build" / f"hub-image-{key}") if everyone_can_reach(ROOT) else place / "hub-image"
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
           "-c", str(ROOT / "constraints.txt")]
    old = os.umask(0o022)
    try:
        if not (venv / ".complete").is_file():
            shutil.rmtree(venv, ignore_errors=True)
            subprocess.run([python, "-m", "venv", str(venv)], check=True)
            done = subprocess.run(pip + ["-r", str(ROOT / "hub" / "requirements.txt"), f"{edition}[lab]"],
                                  capture_output=True, text=True, timeout=1800)
            assert done.returncode == 0, done.stderr[-3000:]
            (venv / ".complete").write_text("the hub image of tests/hub_test.py\n")
        else:
            done = subprocess.run(pip + ["--no-deps", "--force-reinstall", str(edition)], capture_output=True,
                                  text=True, timeout=600)
            assert done.returncode == 0, done.stderr[-3000:]
    finally:
        os.umask(old)
    return venv


def wait_for(url, process, log, seconds=120):
    deadline = time.monotonic() + seconds
    while True:
        try:
            urllib.request.urlopen(url, timeout=2)
            return
        except OSError:
            if process.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"{url} did not answer:\n{Path(log).read_text()[-4000:]}")
            time.sleep(0.5)


def remove_user(name):
    subprocess.run(["pkill", "-KILL", "-u", name], capture_output=True)
    subprocess.run(["userdel", name], capture_output=True)


@pytest.fixture(scope="module")
def hub():
    python = shared_python()
    if python is None:
        pytest.skip("no Python 3.11+ that every user may run (the hub image's interpreter)")
    place = Path(tempfile.mkdtemp(prefix="flexlab-hub-"))
    place.chmod(0o755)
    processes = []
    try:
        # the edition as an instructor publishes it: week 1 without the extension, in a git repository
        week1 = [p for p in find_notebooks() if p.name != WEEK_2]
        published = build_edition(place / "publish" / REPO, notebooks=week1, make_zip=False)
        git("init", "-q", "-b", "main", cwd=published)
        git("add", "-A", cwd=published)
        git("commit", "-qm", "week 1", cwd=published)
        (place / "host").mkdir()
        git("clone", "-q", "--bare", str(published), str(place / "host" / REPO), cwd=place)
        subprocess.run(["chmod", "-R", "a+rX", str(place / "host")], check=True)
        daemon_port = free_port()
        processes.append(subprocess.Popen(["git", "daemon", "--export-all", f"--base-path={place / 'host'}",
                                           f"--port={daemon_port}", "--listen=127.0.0.1", "--reuseaddr",
                                           str(place / "host")], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        repo_url = f"git://127.0.0.1:{daemon_port}/{REPO}"
        venv = hub_image(python, published, place)
        # the students: system users with homes of their own, closed to each other
        (place / "homes").mkdir(mode=0o755)
        for name in STUDENTS:
            remove_user(name)
            subprocess.run(["useradd", "--home-dir", str(place / "homes" / name), "--create-home", "--shell",
                            "/bin/sh", name], check=True)
            home = place / "homes" / name
            home.chmod(0o700)
            settings = home / ".jupyter" / "lab" / "user-settings" / "@jupyterlab" / "notebook-extension"
            settings.mkdir(parents=True)
            (settings / "tracker.jupyterlab-settings").write_text('{"windowingMode": "none"}')
            subprocess.run(["chown", "-R", f"{name}:{name}", str(home / ".jupyter")], check=True)
        port = free_port()
        config = place / "jupyterhub_config.py"
        config.write_text(HUB_CONFIG.format(port=port, hub_port=free_port(), password=PASSWORD, users=set(STUDENTS),
                                            singleuser=venv / "bin" / "jupyterhub-singleuser", state=place,
                                            path=f"{venv / 'bin'}:/usr/bin:/bin"))
        log = place / "hub.log"
        env = {**os.environ, "PATH": f"{venv / 'bin'}:{Path(PROXY).parent}:{os.environ.get('PATH', '')}"}
        with open(log, "w") as written:
            processes.append(subprocess.Popen([str(venv / "bin" / "jupyterhub"), "-f", str(config)], cwd=place,
                                              env=env, stdout=written, stderr=subprocess.STDOUT))
        url = f"http://127.0.0.1:{port}"
        wait_for(f"{url}/hub/login", processes[-1], log)
        yield {"url": url, "place": place, "repo_url": repo_url, "published": published, "venv": venv, "log": log,
               "link": readme_link(url, repo_url)}
    finally:
        for process in reversed(processes):
            process.terminate()
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
        for name in STUDENTS:
            remove_user(name)
        shutil.rmtree(place, ignore_errors=True)


HUB_CONFIG = """\
# A hub as a course runs it (tests/hub_test.py): local process spawner, a test authenticator, loopback only.
c = get_config()  # noqa: F821
c.JupyterHub.ip = "127.0.0.1"
c.JupyterHub.port = {port}
c.JupyterHub.hub_port = {hub_port}
c.JupyterHub.authenticator_class = "dummy"
c.DummyAuthenticator.password = "{password}"
c.Authenticator.allowed_users = {users!r}
c.JupyterHub.spawner_class = "localprocess"
c.Spawner.cmd = ["{singleuser}"]
c.Spawner.default_url = "/lab"
c.Spawner.args = ["--LabApp.expose_app_in_browser=True"]
c.Spawner.environment = {{"PATH": "{path}"}}
c.Spawner.start_timeout = 120
c.JupyterHub.db_url = "sqlite:///{state}/jupyterhub.sqlite"
c.JupyterHub.cookie_secret_file = "{state}/jupyterhub_cookie_secret"
c.ConfigurableHTTPProxy.pid_file = "{state}/proxy.pid"
"""


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield chromium
        chromium.close()


def log_in(browser, hub, name):
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = context.new_page()
    page.goto(f"{hub['url']}/hub/login")
    page.fill("input[name=username]", name)
    page.fill("input[name=password]", PASSWORD)
    page.click("input[type=submit], button[type=submit]")
    page.wait_for_url(f"**/user/{name}/**", timeout=180_000)
    # The URL arrives before JupyterLab has started in the page: wait for the app itself.
    page.wait_for_function("() => !!window.jupyterapp", timeout=120_000)
    return page


def follow_the_link(page, hub, name):
    """Open the README's nbgitpuller link; land in JupyterLab on the course's notebooks."""
    page.goto(hub["link"], timeout=180_000)
    page.wait_for_url(f"**/user/{name}/lab/tree/{REPO}/notebooks**", timeout=180_000)
    page.wait_for_function("() => !!window.jupyterapp", timeout=120_000)


def home(hub, name):
    return hub["place"] / "homes" / name


def notebook_path(hub, name, notebook):
    return home(hub, name) / REPO / "notebooks" / notebook


def open_notebook(page, hub, name, notebook):
    page.goto(f"{hub['url']}/user/{name}/lab/workspaces/{Path(notebook).stem}/tree/{REPO}/notebooks/{notebook}?reset")
    page.wait_for_function(KERNEL_IDLE, timeout=120_000)


def run_all_and_save(page, last_output):
    page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
    page.locator(".jp-OutputArea-output", has_text=last_output).first.wait_for(timeout=300_000)
    page.wait_for_function(KERNEL_IDLE, timeout=120_000)
    page.evaluate("window.jupyterapp.commands.execute('docmanager:save')")
    page.wait_for_function("() => !window.jupyterapp.shell.currentWidget.context.model.dirty", timeout=30_000)


def answer_the_code(page, hub, name, notebook):
    """Put the solutions into the open notebook's answer cells, as a student who has worked them out would."""
    released = nbformat.read(notebook_path(hub, name, notebook), as_version=4)
    source = nbformat.read(NOTEBOOKS_DIR / notebook, as_version=4)
    fills = {i: s.source for i, (r, s) in enumerate(zip(released.cells, source.cells))
             if r.cell_type == "code" and STUB in r.source}
    page.evaluate("""(fills) => { const cells = window.jupyterapp.shell.currentWidget.content.widgets;
        for (const [i, text] of Object.entries(fills)) cells[Number(i)].model.sharedModel.setSource(text); }""", fills)
    return released


def outputs(page):
    return "\n".join(page.locator(".jp-OutputArea-output").all_text_contents())


ANN_WRITES = "At s = 0 the gain is the steady state: R, Kt and the friction set it, the inertia does not."


def test_a_student_opens_the_link_answers_and_sees_the_check(hub, browser):
    page = log_in(browser, hub, STUDENTS[0])
    try:
        follow_the_link(page, hub, STUDENTS[0])
        assert sorted(p.name for p in notebook_path(hub, STUDENTS[0], "x").parent.glob("*.ipynb")) == sorted(
            p.name for p in find_notebooks() if p.name != WEEK_2)
        name = "01_transfer_functions.ipynb"
        open_notebook(page, hub, STUDENTS[0], name)
        released = answer_the_code(page, hub, STUDENTS[0], name)
        answer = next(i for i, c in enumerate(released.cells) if c.metadata.get("flexlab", {}).get("question"))
        page.evaluate(f"() => {{ const nb = window.jupyterapp.shell.currentWidget.content; "
                      f"nb.activeCellIndex = {answer}; nb.mode = 'edit'; }}")
        page.keyboard.press("Control+a")
        page.keyboard.type(ANN_WRITES)  # typed, as a student types a written answer
        page.keyboard.press("Shift+Enter")
        run_all_and_save(page, "saved: G, Gz")
        shown = outputs(page)
        assert "✔" in shown and "✘" not in shown and "Error" not in shown, shown[-2000:]
        ARTEFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTEFACTS / "hub-01.png"))
        saved = nbformat.read(notebook_path(hub, STUDENTS[0], name), as_version=4)
        cell = saved.cells[answer]
        assert cell.source == ANN_WRITES and cell.metadata["flexlab"]["question"] == "1.3"  # its pairing kept
        # the J slider of notebook 02 redraws the figure
        open_notebook(page, hub, STUDENTS[0], "02_bode_diagram.ipynb")
        answer_the_code(page, hub, STUDENTS[0], "02_bode_diagram.ipynb")
        run_all_and_save(page, "saved: the antiresonance and resonance")
        figure = page.locator("img.widget-image").first
        figure.wait_for(state="attached", timeout=60_000)
        before = figure.get_attribute("src")
        move_slider_to_its_maximum(page, "J [10⁻⁶ kg m²]", "1600")
        page.locator(".widget-html-content", has_text="J = 1600·10⁻⁶ kg m²").wait_for(state="attached", timeout=60_000)
        page.wait_for_function("([el, old]) => el.getAttribute('src') !== old", arg=[figure.element_handle(), before],
                               timeout=60_000)
        page.evaluate("window.jupyterapp.commands.execute('docmanager:save')")
        page.screenshot(path=str(ARTEFACTS / "hub-02.png"))
    finally:
        page.context.close()


def test_a_second_student_sees_none_of_the_firsts_files(hub, browser):
    page = log_in(browser, hub, STUDENTS[1])
    try:
        follow_the_link(page, hub, STUDENTS[1])
        listed = page.evaluate("async () => (await window.jupyterapp.serviceManager.contents.get('')).content"
                               ".map(f => f.name)")
        assert [n for n in listed if not n.startswith(".")] == [REPO]
        theirs = notebook_path(hub, STUDENTS[0], "01_transfer_functions.ipynb")
        open_notebook(page, hub, STUDENTS[1], "01_transfer_functions.ipynb")
        probe = (f"try:\n    open({str(theirs)!r}).read()\n    print('READ ' + 'IT')\n"
                 "except PermissionError:\n    print('DENIED ' + 'HERE')")
        page.evaluate("""(probe) => { const nb = window.jupyterapp.shell.currentWidget.content;
            nb.widgets[1].model.sharedModel.setSource(probe); nb.activeCellIndex = 1; }""", probe)
        page.evaluate("window.jupyterapp.commands.execute('notebook:run-cell')")
        page.locator(".jp-OutputArea-output", has_text="DENIED HERE").first.wait_for(timeout=60_000)
        assert "READ IT" not in outputs(page)
        answer = page.evaluate(f"async () => {{ const r = await fetch('/user/{STUDENTS[0]}/api/contents/', "
                               "{redirect: 'manual'}); return r.type === 'opaqueredirect' ? 'redirect' : r.status; }")
        assert answer in ("redirect", 403, 404), answer  # the first student's server is not theirs to use
    finally:
        page.context.close()


def test_a_new_release_merges_as_the_readme_says(hub, browser):
    name = STUDENTS[0]
    mine = notebook_path(hub, name, "01_transfer_functions.ipynb")
    kept = nbformat.read(mine, as_version=4)
    gone = notebook_path(hub, name, "05_step_responses.ipynb")
    gone.unlink()  # a student deletes a notebook
    own = notebook_path(hub, name, WEEK_2)
    own.write_text("{}")  # and has a file of the name the next release adds
    subprocess.run(["chown", f"{name}:{name}", str(own)], check=True)
    untouched_before = notebook_path(hub, name, "03_bode_analysis.ipynb").read_text()
    # the instructor's second release: an erratum in 01's opening (a cell the student did not touch), another in
    # 01's answer placeholder (the cell she wrote in), a change in 03, and the extension, notebook 12
    sources = hub["place"] / "sources"
    shutil.copytree(NOTEBOOKS_DIR, sources)
    nb = nbformat.read(sources / "01_transfer_functions.ipynb", as_version=4)
    nb.cells[0].source += "\n\n*Erratum (week 2): the manual's G has a minus sign lost in the transcript.*"
    nbformat.write(nb, sources / "01_transfer_functions.ipynb")
    nb = nbformat.read(sources / "03_bode_analysis.ipynb", as_version=4)
    nb.cells[3].source += "\n\n*New in week 2: read the slopes in dB per decade.*"
    nbformat.write(nb, sources / "03_bode_analysis.ipynb")
    build_edition(hub["published"], notebooks=find_notebooks(sources), make_zip=False)
    placeholder = nbformat.read(hub["published"] / "notebooks" / "01_transfer_functions.ipynb", as_version=4)
    at = next(i for i, c in enumerate(placeholder.cells) if c.metadata.get("flexlab", {}).get("question"))
    placeholder.cells[at].source = placeholder.cells[at].source.replace("write it here", "write your answer here")
    nbformat.write(placeholder, hub["published"] / "notebooks" / "01_transfer_functions.ipynb")
    git("add", "-A", cwd=hub["published"])
    git("commit", "-qm", "week 2", cwd=hub["published"])
    git("push", "-q", str(hub["place"] / "host" / REPO), "main", cwd=hub["published"])
    page = log_in(browser, hub, name)
    try:
        follow_the_link(page, hub, name)  # the student clicks the same link again
    finally:
        page.context.close()
    merged = nbformat.read(mine, as_version=4)
    assert "Erratum (week 2)" in merged.cells[0].source  # the instructor's change where she did not write: merged
    assert merged.cells[at].source == ANN_WRITES  # where both wrote, hers wins
    assert [c.source for c in merged.cells[1:] if c.cell_type == "code"] == [
        c.source for c in kept.cells[1:] if c.cell_type == "code"]  # her code as it was
    assert "New in week 2" in notebook_path(hub, name, "03_bode_analysis.ipynb").read_text()  # untouched: updated
    assert notebook_path(hub, name, "03_bode_analysis.ipynb").read_text() != untouched_before
    assert gone.is_file()  # a deleted file comes back
    assert nbformat.read(own, as_version=4).cells  # the release's notebook 12 is there ...
    aside = [p for p in own.parent.iterdir() if p.name.startswith(Path(WEEK_2).stem) and p != own]
    assert len(aside) == 1 and aside[0].read_text() == "{}", sorted(p.name for p in own.parent.iterdir())
    hub["aside"] = aside[0].name  # ... and hers kept beside it, as the README says


def test_what_students_hand_in_from_the_hub_grades_as_from_a_laptop(hub, tmp_path):
    handed = tmp_path / "download"
    for name in STUDENTS:  # what a student downloads from their hub home and uploads to the LMS
        folder = handed / name
        folder.mkdir(parents=True)
        for file in ("01_transfer_functions.ipynb", "flexlab-results.json"):
            if notebook_path(hub, name, file).is_file():
                shutil.copy(notebook_path(hub, name, file), folder / file)
    out = tmp_path / "grades"  # in a process of its own: the browser's driver holds this one's event loop
    done = subprocess.run([sys.executable, "-m", "flexlab", "grade", str(handed), "--out", str(out), "--no-progress",
                           "--timeout", "120"], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    with open(out / "grades.csv", newline="", encoding="utf-8") as fh:
        grades = {r["student"]: r for r in csv.DictReader(fh)}
    assert (grades[STUDENTS[0]]["score"], grades[STUDENTS[0]]["max_score"]) == ("8", "8"), grades[STUDENTS[0]]
    with open(out / "written.csv", newline="", encoding="utf-8") as fh:
        sheet = {(r["student"], r["question"]): r for r in csv.DictReader(fh)}
    assert sheet[(STUDENTS[0], "1.3")]["answer"] == ANN_WRITES


def user_cpu_seconds(uid):
    """The CPU time (user and system) of every live process of ``uid``, seconds."""
    ticks, total = os.sysconf("SC_CLK_TCK"), 0
    for entry in os.listdir("/proc"):
        try:
            if entry.isdigit() and os.stat(f"/proc/{entry}").st_uid == uid:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
                total += int(fields[11]) + int(fields[12])
        except (OSError, IndexError, ValueError):
            continue
    return total / ticks


def user_memory(uid):
    """The resident memory of every process of ``uid``, bytes (from /proc)."""
    total = 0
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            if os.stat(f"/proc/{entry}").st_uid != uid:
                continue
            with open(f"/proc/{entry}/status") as fh:
                total += next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmRSS:"))
        except (OSError, StopIteration):
            continue
    return total


def test_the_memory_a_students_server_takes(hub, browser):
    """The figures behind the README's ops notes: a single-user server running notebook 08, then the tuner."""
    import threading

    name = STUDENTS[0]
    uid = pwd.getpwnam(name).pw_uid
    stop = threading.Event()

    def sample():
        while not stop.is_set():
            peak.append(user_memory(uid))
            time.sleep(0.2)

    page = log_in(browser, hub, name)
    page.evaluate("async () => await window.jupyterapp.serviceManager.sessions.shutdownAll()")
    time.sleep(3)  # the earlier notebooks' kernels gone: the server alone
    idle, cpu_before = user_memory(uid), user_cpu_seconds(uid)
    peak = [idle]
    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    started = time.monotonic()
    try:
        for notebook, last in (("08_frequency_response.ipynb", "saved: the measured frequency response"),
                               ("07_pi_design.ipynb", "saved: Kp")):
            open_notebook(page, hub, name, notebook)
            answer_the_code(page, hub, name, notebook)
            run_all_and_save(page, last)
        move_slider_to_its_maximum(page, "Kp [V s/rad]", "2.000")
    finally:
        stop.set()
        sampler.join()
        page.context.close()
    seconds, cpu = time.monotonic() - started, user_cpu_seconds(uid) - cpu_before
    figures = {"server alone, MB": round(idle / 1e6),
               "peak, running notebook 08 then 07 and its tuner (two kernels), MB": round(max(peak) / 1e6),
               "wall seconds": round(seconds, 1), "CPU seconds of the student's processes": round(cpu, 1),
               "cores": os.cpu_count()}
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    (ARTEFACTS / "hub.json").write_text(json.dumps(figures, indent=1) + "\n")
    print(f"\nhub: {figures}")
    assert 0 < idle < max(peak) < 4e9 and cpu > 0
