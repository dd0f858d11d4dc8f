"""Tests of flexlab.course.grading.locks: one grader per output folder, and graders side by side share no uid."""

import subprocess
import sys
import time

import pytest

from flexlab.cli import main
from submissions import needs_sandbox, read_rows, write

pytestmark = needs_sandbox  # grading needs the sandbox: without it both would stop before any lock


def test_one_grader_per_output_folder(tmp_path, capsys):
    from flexlab.course.grading.locks import OutputLock

    sub = write(tmp_path / "s" / "ann" / "03_bode_analysis.ipynb", ["relative_degree_G = 2"], 3)
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\nfrom flexlab.course.grading.locks import OutputLock\n"
                               f"with OutputLock({str(tmp_path / 'out')!r}):\n    print('held', flush=True)\n"
                               "    time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        for argv in (["grade", str(sub), "--out", str(tmp_path / "out"), "--no-progress"],
                     ["gradebook", str(tmp_path / "out"), "--out", str(tmp_path / "out")]):
            with pytest.raises(SystemExit) as exit_info:
                main(argv)
            err = capsys.readouterr().err
            assert exit_info.value.code == 2 and f"another grader (PID {holder.pid}) is writing into" in err
    finally:
        holder.kill()
        holder.communicate()  # waits, and closes its pipe
    with OutputLock(tmp_path / "out"):  # free again once its holder is gone
        pass


def test_two_shards_graded_at_once_on_one_machine_share_no_uid(tmp_path):
    subs = tmp_path / "subs"
    write(subs / "a-threads" / "03_bode_analysis.ipynb",  # holds 230 threads (of its 256) while the other shard starts kernels
          ["relative_degree_G = 2", "import threading, time\nstop = threading.Event()\n"
           "threads = [threading.Thread(target=stop.wait) for _ in range(230)]\n"
           "[t.start() for t in threads]\ntime.sleep(25)\nstop.set()"], 3)
    for k in range(5):
        write(subs / f"b{k}" / "03_bode_analysis.ipynb", ["relative_degree_G = 2\nrelative_degree_Gz = 4"], 3)
    # sorted keys: a-threads, b0..b4; shard 1/2 = a-threads, b1, b3; shard 2/2 = b0, b2, b4
    commands = [[sys.executable, "-m", "flexlab", "grade", str(subs), "--out", str(tmp_path / f"shard{k}"),
                 "--shard", f"{k}/2", "--jobs", "1", "--timeout", "60", "--no-progress"] for k in (1, 2)]
    first = subprocess.Popen(commands[0], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(6)  # the threads are up
    second = subprocess.run(commands[1], capture_output=True, text=True, timeout=240)
    first.communicate(timeout=240)
    assert first.returncode == 0 and second.returncode == 0, second.stderr[-2000:]
    rows = {**read_rows(tmp_path / "shard1"), **read_rows(tmp_path / "shard2")}
    for k in range(5):
        row = rows[(f"b{k}", "03_bode_analysis.ipynb")]
        assert row["status"] == "ok" and float(row["score"]) == 2, row
    assert rows[("a-threads", "03_bode_analysis.ipynb")]["status"] == "ok"
