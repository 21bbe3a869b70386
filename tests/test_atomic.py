"""Atomic writes: a Ctrl-C in the middle of a write lands after it, on a whole file."""

from __future__ import annotations

import os
import signal

import pytest

from rbfnet import atomic


@pytest.fixture(autouse=True)
def _sigint_default():
    """Python's own Ctrl-C handler, whatever the suite inherited (a backgrounded run ignores SIGINT)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def _interrupting(text: str):
    def write(fh):
        os.kill(os.getpid(), signal.SIGINT)  # delivered synchronously to this (main) thread
        fh.write(text)

    return write


def test_ctrl_c_during_a_write_is_raised_after_the_file_is_whole(tmp_path):
    target = tmp_path / "last.pt"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        atomic.replace(target, _interrupting("new, whole"))
    assert target.read_text() == "new, whole"
    assert [p.name for p in tmp_path.iterdir()] == ["last.pt"]  # no temp file left
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_ctrl_c_reaches_a_custom_handler_once_after_the_write(tmp_path):
    seen = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: seen.append(signum))
    try:
        atomic.replace(tmp_path / "f.txt", _interrupting("x"))
        assert seen == [signal.SIGINT]
        assert (tmp_path / "f.txt").read_text() == "x"
    finally:
        signal.signal(signal.SIGINT, old)


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temp_file(tmp_path):
    target = tmp_path / "a.csv"
    target.write_text("old")

    def broken(fh):
        fh.write("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic.replace(target, broken)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]


def test_a_section_between_markers_is_replaced_and_the_rest_kept(tmp_path):
    report, b, e = tmp_path / "r.md", "<!-- s:begin -->", "<!-- s:end -->"
    atomic.write_section(report, f"{b}\nfirst\n{e}", b, e)  # no file yet: the section alone
    assert report.read_text() == f"{b}\nfirst\n{e}\n"
    report.write_text(f"# head\n\n{b}\nold\n{e}\n\n## after\n")
    atomic.write_section(report, f"{b}\nnew\n{e}", b, e)
    assert report.read_text() == f"# head\n\n{b}\nnew\n{e}\n\n## after\n"
    report.write_text("# no markers\n\n")
    atomic.write_section(report, f"{b}\nx\n{e}", b, e)
    assert report.read_text() == f"# no markers\n\n{b}\nx\n{e}\n"
    with pytest.raises(ValueError, match="must start with"):
        atomic.write_section(report, "x", b, e)
    assert report.read_text() == f"# no markers\n\n{b}\nx\n{e}\n"
