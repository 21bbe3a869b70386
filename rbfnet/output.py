"""Where a command writes: names that become file names, and all-or-nothing writes into ``--out``.

Every file a command writes goes through an :class:`Output` folder:

- a name that becomes a file name (a maneuver's, a data file's ``# name =``, ``--name``, a config's
  ``name``) is checked by :func:`file_stem`: no path separators, no ``..``, no hidden or control
  characters, at most :data:`MAX_STEM` characters, so nothing lands outside ``--out``;
- files are written into a staging folder inside ``--out`` and moved into place only when the
  command has produced all of them, so a failure part-way leaves ``--out`` as it was;
- an existing file is never replaced unless the user says so (``overwrite``), a file that the
  command read is never replaced at all, and an output folder that holds the command's input files
  is refused;
- while a command stages and moves its files it holds an exclusive lock on ``--out`` (``flock`` of
  the folder itself: nothing is left behind), so two commands writing one folder at once cannot
  mix their files: the second is refused at once.

Errors are :class:`OutputError` (a ``ValueError``: the CLI answers it in one line, exit code 2).
"""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

__all__ = ["OutputError", "MAX_STEM", "file_stem", "resolved", "Output"]

#: the longest stem accepted (file systems allow 255 bytes a name; suffixes like _loops.png come on top)
MAX_STEM = 120
_STEM = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=,@%-]*")


class OutputError(ValueError):
    """A name or an output folder that a command must not write to."""


def resolved(path: str | os.PathLike) -> Path:
    """``Path(path).resolve()``, with a symbolic-link loop reported as the OS reports it (an
    ``OSError`` ELOOP naming the path, which the CLI answers in one line) instead of pathlib's
    ``RuntimeError``."""
    try:
        return Path(path).resolve()
    except RuntimeError:
        import errno

        raise OSError(errno.ELOOP, os.strerror(errno.ELOOP), os.fspath(path)) from None


def file_stem(name: str, where: str) -> str:
    """``name`` unchanged if it can be a file name inside the output folder, else OutputError.

    Args:
        name: the name a file will be called after (without suffix).
        where: what gave the name, for the message (``"data/x.csv: # name"``, ``"--name"``).
    """
    text = str(name)
    if not text or len(text) > MAX_STEM or not _STEM.fullmatch(text) or ".." in text:
        shown = text if len(text) <= 60 else text[:57] + "..."
        raise OutputError(
            f"{where}: {shown!r} cannot be a file name (letters, digits and . _ + = , @ % - only, starting with a "
            f"letter or digit, no '..', at most {MAX_STEM} characters)"
        )
    return text


class Output:
    """An output folder written all at once.

    Use as a context manager; :meth:`path` gives the staged path of each file, and leaving the
    block without an exception moves every staged file into ``folder`` (created if needed). On an
    exception nothing is moved, the staging folder is removed, and so is ``folder`` if this object
    created it and it is still empty.

    Args:
        folder: the command's ``--out`` folder.
        overwrite: replace files that already exist there (never the inputs).
        inputs: files the command read; none of them is replaced, and ``folder`` must not be the
            folder that holds them (``forbid_input_folder``).
        forbid_input_folder: refuse a ``folder`` that holds an input file (a data folder that a later
            ``evaluate --data`` would read the outputs from).
    """

    def __init__(
        self,
        folder: str | os.PathLike,
        overwrite: bool = False,
        inputs: Iterable[str | os.PathLike] = (),
        forbid_input_folder: bool = True,
    ):
        self.folder = Path(folder)
        self.overwrite = overwrite
        self.inputs = {resolved(p) for p in inputs}
        if self.folder.exists() and not self.folder.is_dir():
            raise OutputError(f"--out {self.folder}: exists and is not a folder")
        if forbid_input_folder and self.folder.is_dir():
            here = resolved(self.folder)
            held = sorted(p for p in self.inputs if p.parent == here)
            if held:
                raise OutputError(
                    f"--out {self.folder}: is the folder of the input {held[0].name}; write the outputs to another folder"
                )
        self._names: dict[str, Path] = {}
        self._stage: Path | None = None
        self._created = False
        self._lock: int | None = None  # the folder's open descriptor while it is locked

    def __enter__(self) -> Output:
        return self

    def check(self, filename: str, where: str = "output") -> None:
        """Refuse ``filename`` now (before the work that produces it) if it cannot be written."""
        stem, dot, _ = filename.rpartition(".")
        file_stem(stem if dot else filename, where)
        if filename in self._names:
            raise OutputError(f"{where}: two outputs are named {filename!r}")
        self._refuse_replacing(self.folder / filename)

    def _refuse_replacing(self, dest: Path) -> None:
        if resolved(dest) in self.inputs:
            raise OutputError(f"{dest}: is one of the inputs; it is never replaced (choose another --out)")
        if dest.exists() and not self.overwrite:
            raise OutputError(f"{dest}: exists; nothing was written (--overwrite replaces it)")

    def path(self, filename: str, where: str = "output") -> Path:
        """The staged path of ``filename`` (a stem checked by :func:`file_stem` plus a suffix)."""
        self.check(filename, where)
        if self._stage is None:
            if not self.folder.exists():
                self.folder.mkdir(parents=True)
                self._created = True
            self._take_lock()
            self._stage = Path(tempfile.mkdtemp(prefix=".rbfnet-staging-", dir=self.folder))
        p = self._stage / filename
        self._names[filename] = p
        return p

    def _take_lock(self) -> None:
        fd = os.open(self.folder, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            if self._created:  # refused before it wrote anything: leave no empty folder either
                try:
                    self.folder.rmdir()
                except OSError:
                    pass
            raise OutputError(
                f"--out {self.folder}: another rbfnet command is writing this folder; nothing was written "
                "(wait for it, or choose another --out)"
            ) from None
        self._lock = fd

    def commit(self) -> list[Path]:
        """Move every staged file into place, after checking again (the folder may have changed while
        the command worked) that none replaces what it must not."""
        for name, staged in self._names.items():
            self._refuse_replacing(self.folder / name)
            if not staged.is_file():
                raise OutputError(f"{name}: the command did not write it")
        # move them in; should a move fail (a folder made read-only meanwhile, a full quota), put
        # back what the earlier moves changed: a replaced file from its hard link in the staging
        # folder, a new one removed, so that --out is as it was
        moved: list[tuple[Path, Path | None]] = []  # (dest, the old file's link or None)
        try:
            for name, staged in self._names.items():
                dest = self.folder / name
                keep = None
                if dest.exists():
                    keep = self._stage / f".old-{name}"
                    try:
                        os.link(dest, keep)
                    except OSError:  # a file system without hard links: a copy
                        shutil.copy2(dest, keep)
                os.replace(staged, dest)
                moved.append((dest, keep))
        except BaseException:
            for dest, keep in reversed(moved):
                try:
                    if keep is not None:
                        os.replace(keep, dest)
                    else:
                        dest.unlink()
                except OSError:
                    pass
            raise
        self._cleanup(keep_folder=True)
        return [dest for dest, _ in moved]

    def _cleanup(self, keep_folder: bool) -> None:
        if self._stage is not None:
            shutil.rmtree(self._stage, ignore_errors=True)
            self._stage = None
        if self._lock is not None:
            os.close(self._lock)  # releases the flock
            self._lock = None
        if not keep_folder and self._created:
            try:
                self.folder.rmdir()  # only if still empty
            except OSError:
                pass

    def __exit__(self, kind, exc, tb) -> None:
        if kind is None:
            try:
                self.written = self.commit()
            except BaseException:
                self._cleanup(keep_folder=False)
                raise
        else:
            self._cleanup(keep_folder=False)
