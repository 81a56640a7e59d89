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
                os.ftruncate(fd, 0)
                os.write(fd, (f"run {self.name!r} (pid {os.getpid()}, {self.what}started "
                              f"{time.strftime('%Y-%m-%d %H:%M:%S')})\n").encode())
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
