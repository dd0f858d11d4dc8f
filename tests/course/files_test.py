"""Reading files a submission controls: links refused unread, special files refused, sizes checked first."""

import os

import pytest

from flexlab.course.files import FileRefused, kind_of, read_regular


def test_a_regular_file_is_read_and_a_missing_one_is_none(tmp_path):
    (tmp_path / "a").write_bytes(b"abc")
    assert read_regular(tmp_path / "a", 10) == b"abc"
    assert read_regular(tmp_path / "missing", 10) is None
    assert kind_of(tmp_path / "a") == "file" and kind_of(tmp_path) == "folder" and kind_of(tmp_path / "m") == "missing"


def test_a_link_is_refused_unread(tmp_path):
    secret = tmp_path / "secret"
    secret.write_text("the instructor's")
    (tmp_path / "link").symlink_to(secret)
    with pytest.raises(FileRefused, match="is a symbolic link: it is not followed") as info:
        read_regular(tmp_path / "link", 100, "flexlab-results.json")
    assert info.value.reason == "symbolic link" and kind_of(tmp_path / "link") == "symbolic link"
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    with pytest.raises(FileRefused, match="symbolic link"):
        read_regular(tmp_path / "dangling", 100)


def test_a_fifo_does_not_block_and_is_refused(tmp_path):
    os.mkfifo(tmp_path / "pipe")  # no writer: a blocking open would hang here for ever
    with pytest.raises(FileRefused, match="not a regular file"):
        read_regular(tmp_path / "pipe", 100)
    assert kind_of(tmp_path / "pipe") == "special file"


def test_the_size_is_checked_before_reading(tmp_path):
    big = tmp_path / "big"
    with open(big, "wb") as fh:
        fh.truncate(60_000_000)  # sparse: nothing to read would fit the limit
    with pytest.raises(FileRefused, match="60.0 MB, more than the 20 MB allowed") as info:
        read_regular(big, 20_000_000, "the file")
    assert info.value.reason == "too large"
