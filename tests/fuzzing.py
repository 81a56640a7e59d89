"""The fuzz harness behind tests/test_fuzz.py and `make fuzz`.

An input is a byte-level mutation of a shipped file (constants, a restart s.
file, an equations C file) or a hostile Python call; its outcome is one of

  ok          the run finished
  error       one project exception (AbhvAutoError) or KeyboardInterrupt-free stop
  slow        our own `timeout` stopped a long run (RunTimeout): clean, counted apart
  traceback   any other exception (a bug: the message is kept)
  hang        the call took far longer than its timeout allows
  unreadable  a b./s. file the run left behind does not read back

and a crash of the parent would end the fuzzing process itself.  The tally
is printed; the tests assert zero tracebacks, hangs and unreadable files.
"""
from __future__ import annotations

import shutil
import tempfile
import time
import traceback
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, List

from hypothesis import strategies as st

from abhv_auto.engine import io as aio
from abhv_auto.engine.errors import AbhvAutoError, FormatWarning, RunTimeout

#: hostile tokens: numbers at and past every limit, broken syntax, bad text
TOKENS = [
    "0", "-1", "1", "2", "7", "11", "36", "37", "9999", "10000", "2147483647", "2147483648",
    "-2147483649", "99999999999999999999999", "1e308", "-1e308", "1e999", "nan", "inf", "-inf",
    "1e-320", "0.0", "-0.0", "1.0D+00", "1.0-100", "3*0", "1000000000*15", "'HB0'", "'HB1'",
    "'LP'", "'UZ3'", "'XX'", "''", "'abhv'", "[", "]", "{", "}", ",", ":", "=", "[[[[", "]]]]",
    "{1: nan}", "{3: 1}", "{0: 1}", "{-1: 0.5}", "[1, 11]", "['nosuch']", "NDIM", "NMX", "ICP",
    "UZR", "IRS", "NPAR", "#", "!", "\t", "\r", "\\", "\"", "é", "\ufeff", "\x00",
    "NMX = 0", "NDIM = 0", "NDIM = 100000", "IPS = 2", "IPS = 3", "ISW = -1", "ISW = 2",
    "NTST = 100000000", "NPR = 1", "LAB = 9998", "STOP = ['HB2147483648']", "ICP = [10000]",
]
RAW = [b"\xff", b"\xfe\xff", b"\xef\xbb\xbf", b"\xc3", b"\x80\x80", b"\n", b"\r\n", b"\x00"]

OPS = ("delete_line", "duplicate_line", "swap_lines", "replace_token", "insert_token",
       "insert_raw", "truncate", "append_line")


@st.composite
def mutations(draw, max_ops: int = 4):
    """A list of (op, position in [0, 1), token) triples."""
    n = draw(st.integers(1, max_ops))
    return [(draw(st.sampled_from(OPS)), draw(st.floats(0, 1, exclude_max=True)),
             draw(st.sampled_from(TOKENS)), draw(st.sampled_from(RAW)),
             draw(st.floats(0, 1, exclude_max=True))) for _ in range(n)]


def mutate(data: bytes, ops) -> bytes:
    for op, pos, tok, raw, pos2 in ops:
        lines = data.split(b"\n")
        i = int(pos * len(lines))
        j = int(pos2 * len(lines))
        t = tok.encode("utf-8")
        if op == "delete_line" and lines:
            del lines[i]
        elif op == "duplicate_line" and lines:
            lines.insert(i, lines[i])
        elif op == "swap_lines" and lines:
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "replace_token":
            words = data.split(b" ")
            k = int(pos * len(words))
            words[k] = t
            data = b" ".join(words)
            continue
        elif op == "insert_token":
            k = int(pos * (len(data) + 1))
            data = data[:k] + t + data[k:]
            continue
        elif op == "insert_raw":
            k = int(pos * (len(data) + 1))
            data = data[:k] + raw + data[k:]
            continue
        elif op == "truncate":
            data = data[:int(pos * len(data))]
            continue
        elif op == "append_line":
            lines.append(t)
        data = b"\n".join(lines)
    return data


@dataclass
class Tally:
    counts: Counter = field(default_factory=Counter)
    bugs: List[str] = field(default_factory=list)
    inputs: int = 0

    def summary(self) -> str:
        keys = ("ok", "error", "slow", "traceback", "hang", "unreadable")
        return (f"{self.inputs} generated inputs: " + ", ".join(f"{self.counts[k]} {k}"
                                                                 for k in keys)
                + "; 0 parent crashes (this process ran them all)")


TALLY = Tally()


def unreadable_files(outdir: Path) -> List[str]:
    bad = []
    for f in sorted(outdir.iterdir()) if outdir.is_dir() else []:
        if f.name.startswith(("b.", "s.")) and f.is_file():
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", FormatWarning)
                    (aio.read_b if f.name.startswith("b.") else aio.read_s)(f)
            except Exception as exc:  # noqa: BLE001
                bad.append(f"{f.name}: {exc}")
    return bad


def record(kind: str, bug: str = "", tally: Tally = TALLY) -> None:
    """Count an outcome classified by the caller."""
    tally.counts[kind] += 1
    tally.inputs += 1
    if bug:
        tally.bugs.append(bug)


def outcome(call: Callable[[Path], object], *, timeout: float, what: str,
            tally: Tally = TALLY) -> str:
    """Run call(outdir) in a fresh output directory and classify the result."""
    outdir = Path(tempfile.mkdtemp(prefix="abhv-fuzz-"))
    t0 = time.monotonic()
    try:
        try:
            call(outdir)
            kind = "ok"
        except RunTimeout:
            kind = "slow"
        except AbhvAutoError:
            kind = "error"
        except Exception as exc:  # noqa: BLE001 - exactly what the fuzzing looks for
            kind = "traceback"
            tally.bugs.append(f"{what}: {''.join(traceback.format_exception(exc))[-1500:]}")
        if time.monotonic() - t0 > timeout + 30:
            kind = "hang"
            tally.bugs.append(f"{what}: took {time.monotonic() - t0:.0f} s")
        bad = unreadable_files(outdir)
        if bad:
            kind = "unreadable"
            tally.bugs.append(f"{what}: {bad}")
    finally:
        shutil.rmtree(outdir, ignore_errors=True)
    tally.counts[kind] += 1
    tally.inputs += 1
    return kind
