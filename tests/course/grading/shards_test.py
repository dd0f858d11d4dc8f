"""Tests of flexlab.course.grading.shards: deterministic, disjoint shares; merged, they equal one grader."""

import pytest

from flexlab.cli import main
from flexlab.course.grading.shards import parse_shard, select_shard
from submissions import needs_sandbox, write


@needs_sandbox
def test_shards_merged_equal_one_run_and_incomplete_sets_are_refused(tmp_path, capsys):
    subs = tmp_path / "subs"
    for k in range(5):
        write(subs / f"s{k}" / "03_bode_analysis.ipynb",
              [f"relative_degree_G = {2 if k % 2 else 3}\nrelative_degree_Gz = 4"], 3)
    whole = tmp_path / "whole"
    assert main(["grade", str(subs), "--out", str(whole), "--jobs", "2", "--no-progress"]) == 0
    for k in (1, 2):
        assert main(["grade", str(subs), "--out", str(tmp_path / f"shard{k}"), "--shard", f"{k}/2",
                     "--no-progress"]) == 0
    with pytest.raises(SystemExit) as exit_info:  # one shard of two
        main(["grade", "--merge", str(tmp_path / "shard1"), "--out", str(tmp_path / "merged")])
    assert exit_info.value.code == 2 and "missing 2/2" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["grade", "--merge", str(tmp_path / "shard1"), str(tmp_path / "nowhere"), "--out", str(tmp_path / "m")])
    assert "nowhere is not a folder of grades" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["grade", "--merge", str(tmp_path / "shard1"), str(tmp_path / "shard1"), "--out", str(tmp_path / "m")])
    assert "graded in both" in capsys.readouterr().err
    assert main(["grade", "--merge", str(tmp_path / "shard1"), str(tmp_path / "shard2"), "--out",
                 str(tmp_path / "merged")]) == 0
    assert (whole / "grades.csv").read_text() == (tmp_path / "merged" / "grades.csv").read_text()
    assert sorted(p.name for p in (whole / "feedback").iterdir()) == sorted(
        p.name for p in (tmp_path / "merged" / "feedback").iterdir())
    # a reused --out keeps no page of an earlier run
    (whole / "feedback" / "stale-00000000.html").write_text("old")
    assert main(["grade", str(subs / "s0"), "--out", str(whole), "--no-progress"]) == 0
    assert len(list((whole / "feedback").iterdir())) == 1


def test_shards_are_deterministic_and_disjoint():
    names = [f"s{k}.ipynb" for k in range(10)]
    shards = [select_shard(names[::-1], k, 3) for k in (1, 2, 3)]
    assert sorted(sum(shards, [])) == sorted(names)
    assert shards == [select_shard(names, k, 3) for k in (1, 2, 3)]
    for bad in ("0/2", "3/2", "a/b", "2"):
        with pytest.raises(ValueError, match="--shard"):
            parse_shard(bad)
