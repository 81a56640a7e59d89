"""Who is told about a compile: one line ("building kernel + ab.c ...") before each.

Kept apart from build.py so that the CLI can switch it on without importing the
build layer (cffi, numpy) on every start.
"""
from __future__ import annotations

from typing import Callable, Optional

#: The callback, or None (the default: the library stays silent).
progress: Optional[Callable[[str], None]] = None


def set_build_progress(callback: Optional[Callable[[str], None]]) -> Optional[Callable[[str], None]]:
    """Install `callback(line)`, called once before each compile (never on a cache hit);
    None silences it.  Returns the previous callback.

        build.set_build_progress(lambda line: print(line, file=sys.stderr))
    """
    global progress
    previous, progress = progress, callback
    return previous
