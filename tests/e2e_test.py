"""End to end in a real browser: JupyterLab serving the notebooks, headless Chromium driving the sliders.

These tests start JupyterLab on 127.0.0.1 (a free port, a random token, a temporary copy of the
notebooks), open a notebook in Debian's Chromium through Playwright, run all cells, check that the widgets
render, move a slider with the keyboard and check that the readout follows. Screenshots are kept in
build/e2e/. Without Chromium (``apt-get install chromium``) they are skipped, with the reason;
``FLEXLAB_CHROMIUM`` names another Chromium binary.
"""

import os
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ARTEFACTS = ROOT / "build" / "e2e"
CHROMIUM = os.environ.get("FLEXLAB_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]

pytestmark = pytest.mark.e2e

if not Path(CHROMIUM).exists():
    pytest.skip(f"browser tests need Chromium ({CHROMIUM} not found: apt-get install chromium); skipped",
                allow_module_level=True)

sync_api = pytest.importorskip("playwright.sync_api")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A JupyterLab server on a copy of the notebooks; stopped at the end."""
    root = tmp_path_factory.mktemp("lab")
    for name in ("02_bode_diagram.ipynb", "07_pi_design.ipynb"):
        shutil.copy(ROOT / "notebooks" / name, root / name)
    # render every cell (no windowing), so that widgets far down the notebook are in the page
    settings = root / ".settings" / "@jupyterlab" / "notebook-extension"
    settings.mkdir(parents=True)
    (settings / "tracker.jupyterlab-settings").write_text('{"windowingMode": "none"}')
    port, token = free_port(), secrets.token_hex(16)
    log = open(root / "jupyterlab.log", "w")
    env = {**os.environ, "JUPYTER_RUNTIME_DIR": str(root / ".runtime"), "JUPYTER_CONFIG_DIR": str(root / ".config")}
    server = subprocess.Popen(
        [sys.executable, "-m", "jupyterlab", "--no-browser", "--allow-root", "--ServerApp.ip=127.0.0.1",
         f"--ServerApp.port={port}", "--ServerApp.port_retries=0", f"--IdentityProvider.token={token}",
         f"--ServerApp.root_dir={root}", "--LabApp.expose_app_in_browser=True",
         f"--LabApp.workspaces_dir={root / '.workspaces'}", f"--LabApp.user_settings_dir={root / '.settings'}"],
        stdout=log, stderr=subprocess.STDOUT, env=env, cwd=root)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while True:
        try:
            urllib.request.urlopen(f"{url}/api/status?token={token}", timeout=2)
            break
        except OSError:
            if server.poll() is not None or time.monotonic() > deadline:
                server.kill()
                log.close()
                pytest.fail(f"JupyterLab did not start:\n{(root / 'jupyterlab.log').read_text()[-3000:]}")
            time.sleep(0.5)
    yield {"url": url, "token": token, "root": root}
    server.terminate()
    try:
        server.wait(timeout=20)
    except subprocess.TimeoutExpired:
        server.kill()
        server.wait()
    log.close()


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield chromium
        chromium.close()


KERNEL_IDLE = """() => {
    const panel = window.jupyterapp && window.jupyterapp.shell.currentWidget;
    const kernel = panel && panel.sessionContext && panel.sessionContext.session && panel.sessionContext.session.kernel;
    return !!kernel && kernel.status === 'idle';
}"""


def run_notebook(browser, lab, name, last_output):
    """Open ``name`` in JupyterLab, run all cells, wait for the last cell's output; return the page."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    # a workspace of its own, reset: no tab of an earlier test is restored next to this notebook
    page.goto(f"{lab['url']}/lab/workspaces/{Path(name).stem}/tree/{name}?reset&token={lab['token']}")
    page.wait_for_function(KERNEL_IDLE, timeout=120_000)
    page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
    page.get_by_text(last_output).first.wait_for(timeout=240_000)
    page.wait_for_function(KERNEL_IDLE, timeout=120_000)
    return page


def assert_widgets_rendered(page):
    assert page.get_by_text("model not found").count() == 0
    assert page.get_by_text("Error displaying widget").count() == 0
    assert page.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']").count() == 0


def move_slider_to_its_maximum(page, description, maximum):
    """Focus the slider's handle and press End (the keyboard's way to the maximum); check the slider moved.

    Returns the time.monotonic() of the key press that moved it (the slider's release).
    """
    slider = page.locator(".widget-slider", has_text=description)
    handle = slider.locator(".noUi-handle")
    assert handle.count() == 1, f"one slider labelled {description!r}"
    readout = slider.locator(".widget-readout")
    for _ in range(3):  # a freshly rendered slider may not take the first key yet
        handle.focus()
        pressed = time.monotonic()
        page.keyboard.press("End")
        try:
            page.wait_for_function("([el, text]) => el.textContent.trim() === text",
                                   arg=[readout.element_handle(), maximum], timeout=5_000)
            return pressed
        except sync_api.TimeoutError:
            continue
    raise AssertionError(f"the {description!r} slider did not move to {maximum} (readout {readout.text_content()!r})")


def screenshot(page, name):
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTEFACTS / name))


def report_latency(name, seconds):
    """Print and keep (build/e2e/latency.json) the time from a slider's release to the new readout: a figure, not a test."""
    import json

    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTEFACTS / "latency.json"
    figures = json.loads(path.read_text()) if path.exists() else {}
    figures[name] = round(seconds, 3)
    path.write_text(json.dumps(figures, indent=1) + "\n")
    print(f"\n{name}: slider release to new readout in Chromium {seconds * 1e3:.0f} ms")


def test_tuner_in_jupyterlab(browser, lab):
    page = run_notebook(browser, lab, "07_pi_design.ipynb", "saved: Kp = 0.2563")
    try:
        assert_widgets_rendered(page)
        readout = page.locator(".widget-html-content", has_text="gain crossovers")
        readout.wait_for(state="attached", timeout=60_000)
        assert readout.count() == 1
        before = readout.text_content()
        assert "Kp = 0.256" in before and "PASSED" in before and "3.000 rad/s (PM 60.0°)" in before
        screenshot(page, "tuner-before.png")
        released = move_slider_to_its_maximum(page, "Kp [V s/rad]", "2.000")
        page.locator(".widget-html-content", has_text="Kp = 2.000").wait_for(state="attached", timeout=60_000)
        report_latency("tuner (Kp)", time.monotonic() - released)
        after = readout.text_content()
        assert "FAILED" in after and "3.000 rad/s (PM 60.0°)" not in after
        assert "4.743 rad/s" in after  # the first crossover moved up with the gain
        screenshot(page, "tuner-after.png")
    finally:
        page.close()


def test_inertia_slider_in_jupyterlab(browser, lab):
    page = run_notebook(browser, lab, "02_bode_diagram.ipynb", "saved: the antiresonance and resonance")
    try:
        assert_widgets_rendered(page)
        readout = page.locator(".widget-html-content", has_text="antiresonance")
        readout.wait_for(state="attached", timeout=60_000)
        assert readout.count() == 1
        assert "J = 402·10⁻⁶ kg m²" in readout.text_content() and "antiresonance ≈ 5.0 rad/s" in readout.text_content()
        screenshot(page, "inertia-before.png")
        released = move_slider_to_its_maximum(page, "J [10⁻⁶ kg m²]", "1600")
        page.locator(".widget-html-content", has_text="J = 1600·10⁻⁶ kg m²").wait_for(state="attached", timeout=60_000)
        report_latency("inertia explorer (J)", time.monotonic() - released)
        assert "antiresonance ≈ 2.5 rad/s" in readout.text_content()  # sqrt(f/J) falls by 2 for 4 times J
        screenshot(page, "inertia-after.png")
    finally:
        page.close()
