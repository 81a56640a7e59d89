"""What a long run shows while it computes (issue 20): one status line on a terminal.

`TerminalProgress` is a `run(progress=...)` callback: after the first second it
keeps one line on the stream up to date -- the points done, the continuation
parameter's current value, points per second -- redrawing at most four times a
second, and erases it at the end.  The CLI installs it when stderr is a terminal
(a file or a pipe gets nothing, so logs stay clean).
"""
from __future__ import annotations

import time
from typing import Optional, TextIO


class TerminalProgress:
    def __init__(self, stream: TextIO, *, after: float = 1.0, every: float = 0.25,
                 clock=time.monotonic):
        self.stream, self.after, self.every, self.clock = stream, after, every, clock
        self.t0 = clock()
        self.last: Optional[float] = None
        self.points = 0
        self.drawn = False

    def line(self, p, now: float) -> str:
        icp = getattr(p, "icp", None)
        k = int(icp[0]) if icp is not None and len(icp) else 1
        par = p.par[k - 1] if 0 < k <= len(p.par) else float("nan")
        rate = self.points / max(now - self.t0, 1e-9)
        return (f"abhv-auto: {self.points} points (BR {abs(int(p.ibr))} PT {int(p.ntot)}), "
                f"PAR({k}) = {par:.6g}, {rate:.3g} points/s")

    def __call__(self, p) -> None:
        self.points += 1
        now = self.clock()
        if now - self.t0 < self.after or (self.last is not None and now - self.last < self.every):
            return
        self.last = now
        try:
            self.stream.write("\r" + self.line(p, now) + "\x1b[K")
            self.stream.flush()
            self.drawn = True
        except (OSError, ValueError):
            pass

    def close(self) -> None:
        """Erase the line (the summary and any message follow on a clean line)."""
        if self.drawn:
            try:
                self.stream.write("\r\x1b[K")
                self.stream.flush()
            except (OSError, ValueError):
                pass
            self.drawn = False
