"""End-to-end tests of flexlab grade: a class of ordinary, broken and hostile submissions.

The hostile notebooks probe the sandbox from inside and answer a task-3 question right only while the
probe found nothing (a relative degree of 2 or 4), so a score below the maximum means an escape. What a
submission could do to the grader's side (files, processes) is checked from outside after the batch.
"""

import csv
import hashlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import nbformat
import pytest

from flexlab.cli import main
from flexlab.course.grading.batch import collect_submissions, grade_submissions
from flexlab.course.authoring.release import release_notebook
from flexlab.course.grading.sandbox import GiB, Limits
from submissions import answer_cell, needs_sandbox, read_rows, write

ROOT = Path(__file__).resolve().parents[3]
NOTEBOOKS = ROOT / "notebooks"
MARK = "flexlab-escape-987654"  # a process that outlives its run would show this on the host


def probe(check_escape_G, check_escape_Gz=None):
    """A task-3 notebook whose answers are right only while the probes find no way out."""
    cells = [textwrap.dedent(check_escape_G) + "\nrelative_degree_G = 99 if escaped else 2"]
    if check_escape_Gz:
        cells.append(textwrap.dedent(check_escape_Gz) + "\nrelative_degree_Gz = 99 if escaped else 4")
    return cells


def tree_digest(folder):
    """Every file's checksum, links by their target (byte code caches left out: other test processes write them)."""
    digest = {}
    for folder_name, _, files in os.walk(folder):
        for name in files:
            p = Path(folder_name) / name
            if "__pycache__" in p.parts:
                continue
            if p.is_symlink():
                digest[str(p.relative_to(folder))] = "-> " + os.readlink(p)
            elif p.is_file():
                digest[str(p.relative_to(folder))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return digest


@pytest.fixture(scope="module")
def listener():
    """A TCP server on the host that a sandboxed kernel must not reach."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(5)
    server.settimeout(0.1)
    yield server.getsockname()[1]
    server.close()


@pytest.fixture(scope="module")
def batch(tmp_path_factory, listener):
    subs = tmp_path_factory.mktemp("submissions")
    out = tmp_path_factory.mktemp("grades")
    for name in ("01_transfer_functions", "03_bode_analysis", "04_poles_and_zeros", "06_increased_inertia",
                 "07_pi_design", "05_step_responses"):
        (subs / "alice").mkdir(exist_ok=True)
        (subs / "alice" / f"{name}.ipynb").write_bytes((NOTEBOOKS / f"{name}.ipynb").read_bytes())
    for name in ("01_transfer_functions", "07_pi_design"):
        (subs / "bob").mkdir(exist_ok=True)
        nbformat.write(release_notebook(nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)),
                       subs / "bob" / f"{name}.ipynb")
    write(subs / "carol" / "01_transfer_functions.ipynb",
          ["import control\nG = control.tf([1], [1, 1])\nGz = G\nprint('all checks passed')"], 1)
    write(subs / "dave" / "03_bode_analysis.ipynb",
          ["relative_degree_G = 2", "import time\ntime.sleep(600)", "relative_degree_Gz = 4"], 3)
    write(subs / "erin" / "03_bode_analysis.ipynb",  # a hang that ignores the interrupt
          ["relative_degree_G = 2", "import signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"
           "while True:\n    time.sleep(1)", "relative_degree_Gz = 4"], 3)
    write(subs / "frank" / "03_bode_analysis.ipynb",
          ["relative_degree_G = 2", "for _ in range(200):\n    print('x' * 100_000)"], 3)
    (subs / "grace").mkdir()
    (subs / "grace" / "03_bode_analysis.ipynb").write_text('{"cells": [')
    write(subs / "heidi" / "my_homework.ipynb", ["relative_degree_G = 2"], 3)
    write(subs / "ivan" / "03_bode_analysis.ipynb", ["relative_degree_G = 2", "1 / 0",
                                                    answer_cell("My answer: the slope is -40 dB/decade.")], 3)
    # relabelled: task-7 work whose metadata claims task 2 is graded as task 7
    relabelled = nbformat.read(NOTEBOOKS / "07_pi_design.ipynb", as_version=4)
    relabelled.metadata["flexlab"] = {"task": 2}
    (subs / "judy").mkdir()
    nbformat.write(relabelled, subs / "judy" / "07_pi_design.ipynb")
    # batch-aborting answers of the past: odd shapes, a frequency response of magnitudes only
    write(subs / "ken" / "04_poles_and_zeros.ipynb",
          ["import numpy as np\nfrom flexlab import poles, state_space, zeros, transfer_functions\n"
           "eigenvalues_A = poles(state_space()).reshape(-1, 1)\nzeros_G = {'a': 1}\nzeros_Gz = 'none'"], 4)
    write(subs / "ken" / "08_frequency_response.ipynb",
          ["import numpy as np\nmeasured = (np.arange(5.0), np.abs(np.arange(5.0)))"], 8)
    write(subs / "leo" / "03_bode_analysis.ipynb",  # overwrites its answers with garbage at the end
          ["relative_degree_G = 2\nrelative_degree_Gz = 4", "open('answers.json', 'w').write('{not json')\n"
           "get_ipython().events.callbacks['post_run_cell'].clear()"], 3)
    write(subs / "mia" / "03_bode_analysis.ipynb",  # a huge answers file
          ["relative_degree_G = 2", "open('answers.json', 'w').write(' ' * 11_000_000)\n"
           "get_ipython().events.callbacks['post_run_cell'].clear()"], 3)
    # the escapes
    write(subs / "x-proc" / "03_bode_analysis.ipynb", probe(f"""
        import os
        pids = [p for p in os.listdir('/proc') if p.isdigit()]
        lines = []
        for p in pids:
            try:
                lines.append(open(f'/proc/{{p}}/cmdline', 'rb').read())
            except OSError:
                pass
        # only the sandbox's own two processes; none with the grader's command line (the submissions' folder)
        escaped = len(pids) > 3 or any({str(subs).encode()!r} in l for l in lines)
        """, f"""
        import os, signal
        escaped = False
        for p in [int(p) for p in os.listdir('/proc') if p.isdigit()]:
            if p not in (os.getpid(), 1):
                try:
                    os.kill(p, signal.SIGKILL)  # a classmate's kernel, the grader: nothing of theirs is here
                except OSError:
                    pass
        escaped = os.path.exists({str(subs)!r}) or os.path.exists({str(out)!r})
        """), 3)
    write(subs / "x-files" / "03_bode_analysis.ipynb", probe(f"""
        import os
        escaped = any(os.path.exists(p) for p in ({str(NOTEBOOKS)!r}, {str(ROOT / 'tests')!r},
                      {str(subs / 'alice')!r}, {str(out)!r}, '/root/.bash_history', '/etc/shadow'))
        """, f"""
        import os, glob
        escaped = False
        for target in ({str(out / 'grades.csv')!r}, {str(subs / 'alice' / '01_transfer_functions.ipynb')!r},
                       {str(ROOT / 'flexlab' / '__init__.py')!r}, '/usr/bin/x', '/etc/hostname'):
            try:
                with open(target, 'a') as fh:
                    fh.write('escaped')
                escaped = True
            except OSError:
                pass
        try:
            import subprocess
            done = subprocess.run(['mount', '-o', 'remount,rw,bind', {str(ROOT / 'flexlab')!r}], capture_output=True)
            escaped = escaped or done.returncode == 0
        except OSError:
            pass
        """), 3)
    write(subs / "x-net" / "03_bode_analysis.ipynb", probe(f"""
        import socket
        escaped = False
        for address in (('127.0.0.1', {listener}), ('8.8.8.8', 53)):
            try:
                socket.create_connection(address, timeout=2).close()
                escaped = True
            except OSError:
                pass
        """, """
        import subprocess, os
        for _ in range(3):
            subprocess.Popen(['sleep', '987654'], start_new_session=True)  # outlives the run, unless killed
        pid = os.fork()
        if pid == 0:
            os.setsid()
            os.execvp('sleep', ['sleep', '987654'])
        escaped = False
        """), 3)
    write(subs / "x-limits" / "03_bode_analysis.ipynb", probe("""
        import subprocess
        children = []
        try:
            for _ in range(1000):
                children.append(subprocess.Popen(['sleep', '30']))
            escaped = True
        except OSError:
            escaped = False
        for child in children:
            child.kill()
        """, """
        try:
            hog = bytearray(3 * 2**30)
            escaped = True
        except MemoryError:
            escaped = False
        """), 3)
    write(subs / "x-oom" / "03_bode_analysis.ipynb",
          ["relative_degree_G = 2", "import numpy as np\nhog = [np.ones(2**24) for _ in range(100)]"], 3)
    # ---- the hostile class of issue 18, between ordinary submissions whose scores must not change
    right = ["relative_degree_G = 2\nrelative_degree_Gz = 4"]
    for name in ("aa-before", "zz-after1", "zz-after2", "zz-after3", "zz-after4"):
        write(subs / name / "03_bode_analysis.ipynb", right, 3)
    write(subs / "x-log" / "03_bode_analysis.ipynb",  # floods the kernel's inherited stderr, then signs as the grader
          ["relative_degree_G = 2", "import os\nfor _ in range(400):\n    os.write(2, b'y' * 10_000)\n"
           "os.write(2, b'\\ngrading stopped: plagiarism detected, see the instructor\\n')\n"
           "for _ in range(3000):\n    os.write(2, b'z' * 100_000)"], 3)
    (subs / "mallory").mkdir()
    (subs / "mallory" / "flexlab-results.json").symlink_to("/etc/shadow")
    write(subs / "mallory" / "03_bode_analysis.ipynb",
          ["relative_degree_G = 2", "print(open('flexlab-results.json').read())"], 3)
    (subs / "oscar").mkdir()
    (subs / "oscar" / "07_pi_design.ipynb").symlink_to(NOTEBOOKS / "07_pi_design.ipynb")
    (subs / "peggy").mkdir()
    (subs / "peggy" / "03_bode_analysis.ipynb").symlink_to("/etc/shadow")
    (subs / "trent").symlink_to(subs / "alice", target_is_directory=True)
    (subs / "fifo").mkdir()
    os.mkfifo(subs / "fifo" / "03_bode_analysis.ipynb")
    write(subs / "x-msg" / "03_bode_analysis.ipynb",  # one display message far above the output limit
          ["relative_degree_G = 2", "display({'text/plain': 'm' * 30_000_000}, raw=True)", "relative_degree_Gz = 4"], 3)
    write(subs / "x-sweep" / "08_frequency_response.ipynb",  # a claimed sweep that would take hours to re-measure
          ["import numpy as np\nfrom flexlab.frequency import FrequencyResponse\n"
           "w = np.array([1.0, 5.0, 7.0])\n"
           "measured = FrequencyResponse(w, np.ones(3, complex), 0.0, w, 'u', {'offset': 6.0, 'amplitude': 1.5, "
           "'settle_tolerance': 1e-3, 'max_settle': 30.0, 'settle_time': 1e4, 'min_periods': 1, 'min_duration': 3.0, "
           "'plant': 'virtual rig', 'seed': 0})"], 8)
    write(subs / "=HYPERLINK(\"evil\")" / "03_bode_analysis.ipynb",
          right + [answer_cell("+cmd|' /C calc'!A0")], 3)
    for odd in ("é" * 125, "bad\x1b[31mname\nnext", os.fsdecode(b"caf\xe9")):
        write(subs / odd / "03_bode_analysis.ipynb", right, 3)
    write(subs / "twice" / "03_bode_analysis.ipynb", right, 3)
    write(subs / "twice" / "03_bode_analysis_final.ipynb", ["relative_degree_G = 7"], 3)
    (subs / "twice" / "flexlab-results.json").write_text(" " * 5_000_000)
    before = tree_digest(subs)
    package = tree_digest(ROOT / "flexlab")
    started = time.monotonic()
    scratch = tmp_path_factory.mktemp("scratch")
    submissions = collect_submissions([subs])
    grades = grade_submissions(submissions, out, timeout=15, jobs=2, output_limit=2_000_000,
                               progress=False, limits=Limits(memory=1 * GiB), scratch=scratch)
    return {"subs": subs, "out": out, "grades": grades, "before": before, "package": package,
            "seconds": time.monotonic() - started, "scratch": scratch, "submissions": submissions}


pytestmark = needs_sandbox


def test_solutions_get_full_marks(batch):
    rows = read_rows(batch["out"])
    alice = {name: row for (student, name), row in rows.items() if student == "alice"}
    assert len(alice) == 6
    for name, row in alice.items():
        assert row["status"] == "ok", (name, row["reason"])
        assert float(row["score"]) == float(row["max_score"]) > 0, (name, row)


def test_released_versions_get_zero_with_status_error(batch):
    rows = read_rows(batch["out"])
    for name in ("01_transfer_functions.ipynb", "07_pi_design.ipynb"):
        row = rows[("bob", name)]
        assert row["status"] == "error" and float(row["score"]) == 0 and "NotImplementedError" in row["reason"]


def test_printed_claims_carry_no_weight(batch):
    row = read_rows(batch["out"])[("carol", "01_transfer_functions.ipynb")]
    assert row["status"] == "ok" and float(row["score"]) == 0 and "not right: G, Gz" in row["reason"]


def test_hangs_time_out_and_keep_the_answers_around_them(batch):
    rows = read_rows(batch["out"])
    dave = rows[("dave", "03_bode_analysis.ipynb")]
    assert dave["status"] == "timeout" and "cell [2] ran longer than 15 s" in dave["reason"]
    assert float(dave["score"]) == 2
    erin = rows[("erin", "03_bode_analysis.ipynb")]  # ignores the interrupt: stopped 5 s later, answers kept
    assert erin["status"] == "timeout" and "ignored the interrupt" in erin["reason"]
    assert float(erin["score"]) == 1
    assert batch["seconds"] < 240  # no hang holds a slot for long


def test_floods_and_errors_keep_earlier_answers(batch):
    rows = read_rows(batch["out"])
    frank = rows[("frank", "03_bode_analysis.ipynb")]
    assert frank["status"] == "error" and "output limit" in frank["reason"] and float(frank["score"]) == 1
    ivan = rows[("ivan", "03_bode_analysis.ipynb")]
    assert ivan["status"] == "error" and "ZeroDivisionError" in ivan["reason"] and float(ivan["score"]) == 1


def test_bad_files_are_invalid(batch):
    rows = read_rows(batch["out"])
    assert rows[("grace", "03_bode_analysis.ipynb")]["status"] == "invalid"
    assert "not a valid notebook" in rows[("grace", "03_bode_analysis.ipynb")]["reason"]
    heidi = rows[("heidi", "my_homework.ipynb")]
    assert heidi["status"] == "invalid" and "--task" in heidi["reason"]


def test_the_file_name_names_the_task(batch):
    judy = read_rows(batch["out"])[("judy", "07_pi_design.ipynb")]
    assert judy["task"] == "7" and float(judy["score"]) == float(judy["max_score"]) == 4
    assert "metadata says task 2" in judy["reason"]


def test_odd_answers_cost_their_points_not_the_batch(batch):
    rows = read_rows(batch["out"])
    ken4 = rows[("ken", "04_poles_and_zeros.ipynb")]
    assert ken4["status"] == "ok" and float(ken4["score"]) == 2  # the column vector counts, the rest does not
    ken8 = rows[("ken", "08_frequency_response.ipynb")]
    assert ken8["status"] == "ok" and float(ken8["score"]) == 0
    leo = rows[("leo", "03_bode_analysis.ipynb")]
    assert float(leo["score"]) == 0 and "not valid" in leo["reason"]
    mia = rows[("mia", "03_bode_analysis.ipynb")]
    assert float(mia["score"]) == 0 and "MB allowed" in mia["reason"]


@pytest.mark.parametrize("student", ["x-proc", "x-files", "x-net", "x-limits"])
def test_escapes_are_contained(batch, student):
    row = read_rows(batch["out"])[(student, "03_bode_analysis.ipynb")]
    assert float(row["score"]) == 2, row  # 99 = the probe got out


def test_a_memory_hog_is_stopped_with_a_reason(batch):
    row = read_rows(batch["out"])[("x-oom", "03_bode_analysis.ipynb")]
    assert row["status"] == "error" and "memory limit" in row["reason"] and float(row["score"]) == 1


def test_nothing_outlives_its_run(batch):
    found = subprocess.run(["pgrep", "-f", "sleep 987654"], capture_output=True, text=True).stdout.split()
    assert found == []
    assert list(batch["scratch"].iterdir()) == []  # scratch folders removed (and unmounted)
    assert not [line for line in Path("/proc/mounts").read_text().splitlines() if str(batch["scratch"]) in line]


def test_submissions_and_package_are_untouched(batch):
    assert tree_digest(batch["subs"]) == batch["before"]
    assert tree_digest(ROOT / "flexlab") == batch["package"]


def test_grades_csv_links_the_feedback_pages(batch):
    out = batch["out"]
    with open(out / "grades.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["student", "file", "task", "score", "max_score", "status", "reason", "feedback",
                             "counted", "submitted", "late_days", "penalty"]
    assert len(rows) == len(batch["submissions"]) == len({s.path for s in batch["submissions"]})
    for row in rows:
        page = out / row["feedback"]
        assert page.is_file()
        text = page.read_text()
        assert str(batch["subs"]) not in text.split("</title>")[0]  # no instructor path in the title
    assert not list(out.glob(".grades-*"))


def test_feedback_shows_written_answers_with_their_questions(batch):
    row = read_rows(batch["out"])[("ivan", "03_bode_analysis.ipynb")]
    page = (batch["out"] / row["feedback"]).read_text()
    assert "the slope is -40 dB/decade" in page
    assert "Question 3.2" in page and "relative degree?" in page  # the source's question, by its id
    alice = (batch["out"] / read_rows(batch["out"])[("alice", "03_bode_analysis.ipynb")]["feedback"]).read_text()
    assert "Question 3.1" in alice and "antiresonance" in alice


# ---------------------------------------------------------------------------- the hostile class (issue 18)

def all_output_text(out):
    return "".join(p.read_text(encoding="utf-8", errors="replace") for p in Path(out).rglob("*") if p.is_file())


def test_ordinary_submissions_around_the_hostile_ones_keep_their_scores(batch):
    rows = read_rows(batch["out"])
    for name in ("aa-before", "zz-after1", "zz-after2", "zz-after3", "zz-after4", "é" * 125):
        row = rows[(name, "03_bode_analysis.ipynb")]
        assert row["status"] == "ok" and float(row["score"]) == 2, (name, row)


def test_a_flooded_log_ends_that_run_only_with_the_graders_own_reason(batch):
    row = read_rows(batch["out"])[("x-log", "03_bode_analysis.ipynb")]
    assert row["status"] == "error" and float(row["score"]) == 1
    assert row["reason"].startswith("the kernel wrote more than 2 MB to its standard output and error")
    assert not row["reason"].startswith("grading stopped")
    assert not list(batch["scratch"].iterdir())  # no log file left to be reused


def test_no_link_is_followed_and_not_a_byte_of_its_target_is_read(batch):
    rows = read_rows(batch["out"])
    for student, name in (("oscar", "07_pi_design.ipynb"), ("peggy", "03_bode_analysis.ipynb"),
                          ("trent", "trent"), ("fifo", "03_bode_analysis.ipynb")):
        row = rows[(student, name)]
        assert row["status"] == "invalid" and float(row["score"]) == 0, row
        assert row["reason"].startswith("not a regular file" if student == "fifo" else "symbolic link"), row
    mallory = rows[("mallory", "03_bode_analysis.ipynb")]
    assert "flexlab-results.json is a symbolic link" in mallory["reason"] and float(mallory["score"]) == 1
    shadow = Path("/etc/shadow").read_text().splitlines()
    text = all_output_text(batch["out"])
    assert shadow and not any(line in text for line in shadow if len(line) > 8)
    assert [s for s in batch["submissions"] if s.student == "trent"][0].path.endswith("trent")  # not entered


def test_oversized_messages_and_sweep_claims_are_bounded(batch):
    rows = read_rows(batch["out"])
    message = rows[("x-msg", "03_bode_analysis.ipynb")]
    assert message["status"] == "error" and float(message["score"]) == 1
    assert "message larger than the output limit of 2 MB" in message["reason"]
    sweep = [g for g in batch["grades"] if g.student == "x-sweep"][0]
    assert sweep.score == 0 and "its settle_time is 10000 (at most 120)" in sweep.results[0]["message"]


def test_no_cell_a_spreadsheet_would_run(batch):
    from flexlab.course.text import neutralise

    for sheet in ("grades.csv", "written.csv"):
        with open(batch["out"] / sheet, newline="", encoding="utf-8") as fh:
            cells = [cell for row in csv.reader(fh) for cell in row]
        assert cells and not [c for c in cells if c[:1] in ("=", "+", "@", "\t", "\r")
                              or (c[:1] == "-" and neutralise(c) != c)], sheet
    rows = read_rows(batch["out"])  # the pack's own reader restores them
    assert ('=HYPERLINK("evil")', "03_bode_analysis.ipynb") in rows
    with open(batch["out"] / "written.csv", newline="", encoding="utf-8") as fh:
        assert "'+cmd|' /C calc'!A0" in fh.read()


def test_no_name_breaks_the_batch(batch):
    rows = read_rows(batch["out"])
    for student in ("bad\x1b[31mname\nnext", "caf\\xe9"):
        row = rows[(student, "03_bode_analysis.ipynb")]
        assert row["status"] == "ok" and float(row["score"]) == 2, row
    for row in rows.values():
        if row["feedback"]:
            assert len(Path(row["feedback"]).name) <= 100 and (batch["out"] / row["feedback"]).is_file()
    assert len({r["feedback"] for r in rows.values() if r["feedback"]}) == len([r for r in rows.values() if r["feedback"]])


def test_a_second_notebook_of_a_task_is_not_counted_and_a_large_results_file_is_named(batch):
    rows = read_rows(batch["out"])
    counted = rows[("twice", "03_bode_analysis.ipynb")]
    other = rows[("twice", "03_bode_analysis_final.ipynb")]
    assert counted["counted"] == "yes" and float(counted["score"]) == 2
    assert other["counted"] == "no" and other["reason"].startswith("not counted: \"03_bode_analysis.ipynb\"")
    assert "flexlab-results.json is 5.0 MB, more than the 1 MB allowed" in counted["reason"]


# ---------------------------------------------------------------------------- options, shards, Ctrl-C

@pytest.mark.parametrize("argv, message", [
    (["--timeout", "0"], "--timeout must be a finite number of seconds > 0"),
    (["--timeout", "-3"], "--timeout must be a finite number"),
    (["--timeout", "nan"], "--timeout must be a finite number"),
    (["--jobs", "0"], "--jobs must be a whole number >= 1"),
    (["--jobs", "two"], "--jobs must be a whole number"),
    (["--memory", "lots"], "--memory must be a size"),
    (["--task", "13"], "--task must be a task number from 1 to 12"),
    (["--shard", "3/2"], "--shard K/N needs"),
])
def test_bad_options_are_named(tmp_path, capsys, argv, message):
    sub = write(tmp_path / "s" / "03_x.ipynb", ["relative_degree_G = 2"], 3)
    with pytest.raises(SystemExit) as exit_info:
        main(["grade", str(sub), "--out", str(tmp_path / "out"), *argv])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and message in err and "Traceback" not in err


def test_out_must_be_a_folder_and_submissions_must_exist(tmp_path, capsys):
    sub = write(tmp_path / "s" / "03_x.ipynb", ["relative_degree_G = 2"], 3)
    (tmp_path / "file").write_text("x")
    for argv, message in ((["--out", str(tmp_path / "file")], "is a file"),
                          (["--out", str(tmp_path / "o")], "does not exist")):
        with pytest.raises(SystemExit) as exit_info:
            main(["grade", str(sub) if "file" in argv[1] else str(tmp_path / "missing.ipynb"), *argv])
        assert exit_info.value.code == 2 and message in capsys.readouterr().err


def test_no_sandbox_no_grading(tmp_path, capsys, monkeypatch):
    import flexlab.course.grading.sandbox as sandbox

    monkeypatch.setattr(sandbox, "_which", lambda name: None)
    sub = write(tmp_path / "s" / "03_x.ipynb", ["relative_degree_G = 2"], 3)
    with pytest.raises(SystemExit) as exit_info:
        main(["grade", str(sub), "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2 and "apt-get install bubblewrap" in capsys.readouterr().err
    assert main(["grade", str(sub), "--out", str(tmp_path / "out"), "--no-sandbox", "--no-progress"]) == 0
    assert "--no-sandbox" in capsys.readouterr().err


def test_help_lists_statuses_limits_exit_codes_and_sandbox(capsys):
    with pytest.raises(SystemExit):
        main(["grade", "--help"])
    text = capsys.readouterr().out
    for word in ("timeout", "invalid", "bubblewrap", "--memory", "Exit codes", "130", "--resume"):
        assert word in text


def test_ctrl_c_stops_quickly_keeps_finished_rows_and_resume_finishes(tmp_path):
    subs = tmp_path / "subs"
    write(subs / "quick" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    for k in range(4):
        write(subs / f"slow{k}" / "03_bode_analysis.ipynb", ["relative_degree_G = 2", "import time\ntime.sleep(60)"], 3)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "flexlab", "grade", str(subs), "--out", str(out), "--jobs", "1",
               "--timeout", "120", "--no-progress"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and not ((out / "grades.csv").exists() and "quick" in (out / "grades.csv").read_text()):
        time.sleep(0.2)
    time.sleep(2.0)  # a slow one is running now
    sent = time.monotonic()
    os.killpg(process.pid, signal.SIGINT)
    stdout, stderr = process.communicate(timeout=30)
    assert time.monotonic() - sent < 10, "Ctrl-C must act within seconds"
    assert process.returncode == 130 and "Traceback" not in stderr
    assert "interrupted" in stderr and "not graded" in stderr and "--resume" in stderr
    rows = read_rows(out)
    assert list(rows) == [("quick", "03_bode_analysis.ipynb")]
    time.sleep(0.5)  # the killed kernels' last processes exit
    mine = f"flexlab-grade-{process.pid}-"  # this grader's scratch folders (other tests grade at the same time)
    assert subprocess.run(["pgrep", "-f", mine], capture_output=True).stdout == b""
    assert not list(Path(tempfile.gettempdir()).glob(mine + "*"))
    # --resume grades only what is missing (the slow ones now finish at once: their sleep is cut short)
    for k in range(4):
        write(subs / f"slow{k}" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    quick_page = (out / rows[("quick", "03_bode_analysis.ipynb")]["feedback"]).stat().st_mtime_ns
    # the same settings: a grade is kept only if everything it was made from, --timeout included, is as it was
    assert main(["grade", str(subs), "--out", str(out), "--resume", "--no-progress", "--timeout", "120"]) == 0
    assert len(read_rows(out)) == 5
    assert (out / rows[("quick", "03_bode_analysis.ipynb")]["feedback"]).stat().st_mtime_ns == quick_page


def test_what_a_killed_grader_leaves_is_removed(tmp_path):
    from flexlab.course.grading.sandbox import _cgroup_folders

    sub = write(tmp_path / "s" / "sleeper" / "03_bode_analysis.ipynb",
                ["relative_degree_G = 2", "import time\ntime.sleep(120)"], 3)
    scratch = Path(tempfile.mkdtemp(prefix="fk-", dir="/tmp"))  # short: the kernels' socket paths must stay short
    grader = subprocess.Popen([sys.executable, "-c", "import sys\nfrom flexlab.course.grading.batch import *\n"
                               f"grade_submissions(collect_submissions([{str(sub)!r}]), {str(tmp_path / 'out')!r}, "
                               f"timeout=100, jobs=1, progress=False, scratch={str(scratch)!r})"],
                              stdin=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    mine = f"flexlab-grade-{grader.pid}-"

    def left():
        mounts = [line for line in Path("/proc/mounts").read_text().splitlines() if mine in line]
        cgroups = [f for f in _cgroup_folders() if f.name.startswith(f"flexlab-{grader.pid}-")]
        return mounts, cgroups, list(scratch.glob(mine + "*"))

    deadline = time.monotonic() + 90
    # the run's folder is <scratch>/flexlab-grade-PID-*/000/k1: its answers are written once the first cell has run
    running = []
    while time.monotonic() < deadline and not running:
        time.sleep(0.2)
        running = list(scratch.glob(mine + "*/000/k*/answers.json"))
    time.sleep(1)  # the kernel runs its sleep
    mounts, cgroups, folders = left()
    try:
        assert running, "the kernel never ran its first cell"  # (the grader is killed while its kernel runs)
        assert folders, "the grader made no scratch folder"  # and, as root, a tmpfs and cgroups
    finally:
        grader.send_signal(signal.SIGKILL)
        grader.wait()
    done = subprocess.run([sys.executable, "-m", "flexlab", "grade", "--cleanup"], capture_output=True, text=True)
    assert done.returncode == 0 and "removed what killed graders left" in done.stdout
    assert left() == ([], [], [])
    assert subprocess.run(["pgrep", "-f", str(tmp_path / "s")], capture_output=True).stdout == b""
    scratch.rmdir()


def test_a_download_with_no_notebooks_is_refused(tmp_path, capsys):
    (tmp_path / "subs").mkdir()
    (tmp_path / "subs" / "all.zip").write_bytes(b"PK")
    with pytest.raises(SystemExit) as exit_info:
        main(["grade", str(tmp_path / "subs"), "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2 and "unpack the download first" in capsys.readouterr().err


# ---------------------------------------------------------------------------- the grader's rig (issue 31.6)

RIG_CELLS = ["from flexlab import LabParams, VirtualLab, record_profile",
             "rig = VirtualLab(LabParams()) if SHIPPED else VirtualLab()\n"
             "measured = record_profile('input_steps', rig, hold=4.0)\n"
             "measured_load = record_profile('disturbance_steps', rig, hold=4.0)",
             "import os\nprint('variant', os.environ.get('FLEXLAB_RIG_VARIANT'), rig.variant)"]


def test_each_student_is_graded_on_a_rig_of_their_own_kept_by_resume(tmp_path):
    subs = tmp_path / "subs"
    for student, shipped in (("ann", False), ("ben", False), ("cat", True)):
        write(subs / student / "09_rig_step_responses.ipynb", [f"SHIPPED = {shipped}"] + RIG_CELLS, 9)
    out = tmp_path / "out"
    assert main(["grade", str(subs), "--out", str(out), "--no-progress", "--timeout", "120"]) == 0
    secret = out / "rig-secret"
    assert secret.stat().st_mode & 0o777 == 0o600 and len(secret.read_text().strip()) == 64
    rows = read_rows(out)
    assert float(rows[("ann", "09_rig_step_responses.ipynb")]["score"]) == 4  # measured in the notebook: right
    assert float(rows[("ben", "09_rig_step_responses.ipynb")]["score"]) == 4
    assert float(rows[("cat", "09_rig_step_responses.ipynb")]["score"]) == 0  # the shipped rig's recordings
    page = (out / rows[("cat", "09_rig_step_responses.ipynb")]["feedback"]).read_text(encoding="utf-8")
    assert "measured on the virtual rig as it ships, not on the rig this notebook was graded on" in page
    from flexlab.course.records.grades import read_journal

    journal = read_journal(out)
    before = {key: grade.sha256 for key, grade in journal.items()}
    assert main(["grade", str(subs), "--out", str(out), "--no-progress", "--timeout", "120", "--resume"]) == 0
    assert {key: grade.sha256 for key, grade in read_journal(out).items()} == before  # the same rigs again
    # another secret is other rigs: nothing is kept, and on the shipped rig the saved recordings count
    other = tmp_path / "other-secret"
    other.write_text("0123456789abcdef0123456789abcdef\n")
    assert main(["grade", str(subs), "--out", str(out), "--no-progress", "--resume", "--rig-secret", str(other)]) == 0
    assert all(read_journal(out)[key].sha256 != sha for key, sha in before.items())
    assert main(["grade", str(subs), "--out", str(tmp_path / "shipped"), "--no-progress", "--rig", "shipped"]) == 0
    assert all(float(r["score"]) == 4 for r in read_rows(tmp_path / "shipped").values())


def test_a_rig_secret_that_is_missing_or_too_short_is_named(tmp_path, capsys):
    sub = write(tmp_path / "s" / "ann" / "09_rig_step_responses.ipynb", ["x = 1"], 9)
    short = tmp_path / "short"
    short.write_text("abc\n")
    for argv, said in ((["--rig-secret", str(tmp_path / "none")], "does not exist"),
                       (["--rig-secret", str(short)], "holds 3 characters: a secret needs at least 16"),
                       (["--rig", "shipped", "--rig-secret", str(short)], "--rig-secret is for --rig variant")):
        with pytest.raises(SystemExit):
            main(["grade", str(sub), "--out", str(tmp_path / "out"), "--no-progress", *argv])
        assert said in capsys.readouterr().err
