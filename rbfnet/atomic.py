"""Atomic file replacement: readers see the old file or the whole new one, never half of it.

Everything rbfnet writes that a reader may look at while it is written (checkpoints, configs,
time histories, reports) goes through :func:`replace`: write a temp file in the same folder,
flush, fsync, rename over the target, fsync the folder. An interrupted write leaves no temp file.
A Ctrl-C (SIGINT) that arrives while a file is written is held until the write is whole, then
raised: inside a C++ writer such as ``torch.save`` it would otherwise surface as a RuntimeError
half-way through, and the caller's Ctrl-C handling (save ``last.pt``, print the resume command)
would never run.
"""

from __future__ import annotations

import contextlib
import os
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

__all__ = ["replace", "write_text", "write_bytes", "write_section"]


def replace(path: str | os.PathLike, write: Callable[[IO], None], binary: bool = False) -> Path:
    """Write ``path`` atomically with ``write(handle)``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with _sigint_held():  # a Ctrl-C during the write lands after the rename, on a whole file
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            mode = {} if binary else {"encoding": "utf-8", "newline": ""}
            with os.fdopen(fd, "wb" if binary else "w", **mode) as fh:
                write(fh)
                fh.flush()
                os.fsync(fh.fileno())
            # mkstemp creates the file 0600; give it the mode a plain open() would (0666 less the umask)
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
            raise
        try:  # make the rename itself durable
            dfd = os.open(path.parent, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
        except OSError:  # some file systems cannot fsync a folder
            pass
    return path


@contextlib.contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold SIGINT for the duration of the block, then deliver it as the old handler would."""
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread receives signals (and may set handlers)
        return
    caught: list = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if caught:
            if callable(old):
                old(signal.SIGINT, caught[0])  # default_int_handler raises KeyboardInterrupt here
            elif old == signal.SIG_DFL:
                os.kill(os.getpid(), signal.SIGINT)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path: str | os.PathLike, text: str) -> Path:
    return replace(path, lambda fh: fh.write(text))


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    return replace(path, lambda fh: fh.write(data), binary=True)


def write_section(path: str | os.PathLike, section: str, begin: str, end: str) -> Path:
    """Replace the text from ``begin`` to ``end`` (markers included, ``section`` must hold both) in
    the file at ``path``, or append ``section`` if the file has no such pair; atomically.

    For a report of which one script writes one section and another script the rest: each keeps
    what the other wrote."""
    if not (section.startswith(begin) and section.endswith(end)):
        raise ValueError(f"write_section: the section must start with {begin!r} and end with {end!r}")
    p = Path(path)
    text = p.read_text() if p.is_file() else ""
    if begin in text and end in text:
        text = text[: text.index(begin)] + section + text[text.index(end) + len(end) :]
    else:
        text = (text.rstrip("\n") + "\n\n" if text.strip() else "") + section + "\n"
    return write_text(p, text)
