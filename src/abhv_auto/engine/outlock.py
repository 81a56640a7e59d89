"""One writer per b./s./d. file set: an output-directory lock per run name.

Two runs with the same name into one directory would otherwise both open
b.NAME for writing and splice their rows into one file that looks valid.
The lock is `.NAME.abhv-lock` beside the files, held with flock(2) for the
whole run (the kernel's files included); the kernel releases it when the
process dies, so a killed run never leaves a stale lock.  The file says who
holds it, for the second run's message.
"""
from __future__ import annotations

import fcntl
import os
import time
from pathlib import Path
from typing import Optional

from .errors import OutputBusy


def _describe(path: Path) -> str:
    try:
        return path.read_text(errors="replace").strip() or "another run"
    except OSError:
        return "another run"


class OutputLock:
    def __init__(self, outdir: Path, name: str, what: str = ""):
        self.path = Path(outdir) / f".{name}.abhv-lock"
        self.name, self.what = name, what
        self.fd: Optional[int] = None

    def __enter__(self) -> "OutputLock":
        for _ in range(20):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise OutputBusy(
                    f"b.{self.name}, s.{self.name}, d.{self.name} in {self.path.parent} are being "
                    f"written by {_describe(self.path)}; wait for it to finish or choose another "
                    f"output directory or run name") from None
            # the holder may have removed the file between our open and flock: retry
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                try:   # who holds it, for the message of a second run; the flock is the lock
                    os.ftruncate(fd, 0)
                    os.write(fd, (f"run {self.name!r} (pid {os.getpid()}, {self.what}started "
                                  f"{time.strftime('%Y-%m-%d %H:%M:%S')})\n").encode())
                except OSError:   # a full disk: the run's own files will say so
                    pass
                self.fd = fd
                return self
            os.close(fd)
        raise OutputBusy(f"cannot lock {self.path}: it keeps changing")

    def __exit__(self, *exc) -> bool:
        if self.fd is not None:
            try:
                os.unlink(self.path)
            except OSError:
                pass
            os.close(self.fd)
            self.fd = None
        return False


class OutputSet:
    """How a run replaces the previous b./s./d. files of its name without losing them.

    The new run writes each file under a hidden name beside it (``.b.NAME.new``); the
    previous files stay where they are, byte for byte, until the run's first accepted
    point (`promote`).  Then each previous file moves to ``.b.NAME.old`` and the new one
    takes its name, so a watcher sees the new files grow from the first point on.  At
    the end (`finish`) the old ones are deleted -- or put back, when writing the new
    files failed (a full disk: ENOSPC, EFBIG, EIO), so a failed write never costs the
    previous results.  A run that accepts no point (the kernel refuses its start, user
    code crashes at the first call, a signal) leaves the previous files untouched.

    A symlinked file is replaced at its target (the link stays a link); a file that is
    not a regular one (/dev/null, a FIFO), or a link's target in a directory this
    process cannot create files in, is written in place, as before.  The hidden
    names are fixed: the run's `OutputLock` keeps other runs of the name out, and a
    leftover of a killed run is replaced by the next run."""

    def __init__(self, paths: dict):
        import stat
        self.paths = dict(paths)     # what the caller names (the Result's files)
        self.targets = {}            # where each file's new content ends up
        self.write_paths = {}        # where the writers write during the run
        self._swapped = []           # keys written under a hidden name
        self._old = {}               # key -> hidden name of the previous file, once promoted
        self.promoted = False
        self.restored = False   # finish() kept (or put back) the previous files
        for k, p in self.paths.items():
            p = Path(p)
            target = Path(os.path.realpath(p)) if p.is_symlink() else p
            try:
                mode = os.stat(target).st_mode
                regular = stat.S_ISREG(mode)
            except FileNotFoundError:
                regular = True        # a new file (or a dangling link's target)
            except OSError:
                regular = False
            self.targets[k] = target
            # a link into a directory we may not create files in: written through, as before
            if regular and os.access(target.parent, os.W_OK | os.X_OK):
                self.write_paths[k] = target.with_name(f".{target.name}.new")
                self._swapped.append(k)
            else:
                self.write_paths[k] = p
        self.error: Optional[OSError] = None

    def promote(self) -> None:
        """The first point is accepted: the new files take the names (idempotent)."""
        if self.promoted:
            return
        self.promoted = True
        for k in self._swapped:
            target, new = self.targets[k], self.write_paths[k]
            try:
                if os.path.lexists(target):
                    old = target.with_name(f".{target.name}.old")
                    os.replace(target, old)
                    self._old[k] = old
                os.replace(new, target)
            except OSError as exc:
                self.error = self.error or exc

    def finish(self, write_failed: bool) -> None:
        """After the run: keep the new files, or the old ones when nothing was accepted
        or writing failed; no hidden file stays behind."""
        if not self.promoted:
            self.restored = any(os.path.lexists(self.targets[k]) for k in self._swapped)
            for k in self._swapped:
                target, new = self.targets[k], self.write_paths[k]
                try:
                    if os.path.lexists(target):
                        os.unlink(new)          # the previous file stays as it was
                    elif os.path.lexists(new):
                        os.replace(new, target)  # nothing to keep: the (empty) new file
                except OSError:
                    pass
            return
        for k in self._swapped:
            old = self._old.get(k)
            try:
                if write_failed and old is not None:
                    os.replace(old, self.targets[k])   # the previous file, as it was
                elif write_failed and self._old:
                    os.unlink(self.targets[k])          # no new file beside old ones
                elif old is not None:
                    os.unlink(old)
            except OSError:
                pass
        self.restored = write_failed and bool(self._old)
