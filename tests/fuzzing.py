"""The fuzz harness behind tests/test_fuzz.py and `make fuzz`.

An input is a byte-level mutation of a shipped file (constants, a restart s.
file, an equations C or Fortran file, an AUTO script, a study file), a
generated input (sizes at the files' fixed-width limits, a user file with
functions named like the kernel's internals) or a hostile call, on one
*surface* (the API, the CLI, `abhv-auto script`, sweeps, Fortran, reruns over
existing output, header widths, symbol clashes).  Its outcome is one of

  ok          the run finished
  error       one project exception (AbhvAutoError), or a CLI exit 1/2 with one line
  traceback   any other exception, 'Traceback' or 'internal error' on stderr, an
              exit status the CLI does not document (a signal, 3, ...)
  hang        the input outlived its timeout (a RunTimeout of a run that was not
              meant to loop counts here too: a fuzz run that times out is no pass)
  unreadable  a b./s./d. file the run left behind does not read back (engine/io.py)
  lost        a rerun that failed before its first accepted point changed the
              complete set of files an earlier run had left under the same name
  wrong       finished, but not as it must: results that differ from the clean
              run's (symbol clashes), exit 0 for a configuration error, a silent
              exit 1

Every bug is filed under a class "surface:kind" (or "surface:what:kind") with a
short reproducer.  The classes in PENDING are fixed on another branch, those in
KNOWN on none yet: both are counted and shown, but do not fail the suite.
After merging those branches, delete their entries and re-run `make fuzz`:
every other class fails it.
"""
from __future__ import annotations

import hashlib
import shutil
import tempfile
import time
import traceback
import warnings
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional

from hypothesis import strategies as st

from abhv_auto.engine import io as aio
from abhv_auto.engine.errors import AbhvAutoError, FormatWarning, RunTimeout

#: Classes of failure fixed on another branch (issue 20, December 2026).  The lead deletes
#: each entry once its branch is merged; `make fuzz` then shows whether the class is gone.
PENDING: Dict[str, str] = {
}

#: Classes this fuzz found that no branch of issue 20 fixes (yet): reported to the lead with
#: their reproducers; counted and shown like PENDING.  Each entry is a defect to fix, then
#: delete here.
KNOWN: Dict[str, str] = {
}

#: the kinds that are a bug, in the order the tally prints them
BAD = ("traceback", "hang", "unreadable", "lost", "wrong")
KINDS = ("ok", "error") + BAD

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
def mutations(draw, max_ops: int = 4, tokens=None):
    """A list of (op, position in [0, 1), token, raw bytes, second position) tuples."""
    n = draw(st.integers(1, max_ops))
    toks = st.sampled_from(tokens or TOKENS)
    return [(draw(st.sampled_from(OPS)), draw(st.floats(0, 1, exclude_max=True)),
             draw(toks), draw(st.sampled_from(RAW)),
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


def short(data, n: int = 300) -> str:
    """A reproducer's input, cut to n characters (the mutation list says the rest)."""
    text = repr(data)
    return text if len(text) <= n else text[:n] + f"... ({len(text)} chars)"


@dataclass
class Tally:
    counts: Counter = field(default_factory=Counter)
    surfaces: Counter = field(default_factory=Counter)
    bugs: Dict[str, List[str]] = field(default_factory=lambda: defaultdict(list))
    inputs: int = 0
    last_class: str = ""     # the class the last bad input was filed under

    def add(self, surface: str, kind: str, repro: str = "", cls: Optional[str] = None) -> str:
        """Count one input of `surface` with outcome `kind`; a bad kind files `repro`
        under its class (default "surface:kind")."""
        assert kind in KINDS, kind
        self.counts[kind] += 1
        self.surfaces[surface] += 1
        self.inputs += 1
        if kind in BAD:
            self.last_class = cls or f"{surface}:{kind}"
            self.bugs[self.last_class].append(repro or "(no reproducer)")
        return kind

    def open_bugs(self) -> Dict[str, List[str]]:
        """The bug classes no other branch is fixing: each one fails the suite."""
        return {c: b for c, b in self.bugs.items() if b and c not in PENDING and c not in KNOWN}

    def summary(self) -> str:
        lines = [f"{self.inputs} generated inputs over {len(self.surfaces)} surfaces: "
                 + ", ".join(f"{self.counts[k]} {k}" for k in KINDS)
                 + "; 0 parent crashes (this process ran them all)",
                 "per surface: " + ", ".join(f"{s} {n}" for s, n in sorted(self.surfaces.items()))]
        for cls, bugs in sorted(self.bugs.items()):
            tag = (f"PENDING ({PENDING[cls]})" if cls in PENDING else
                   f"KNOWN, no fix on any branch ({KNOWN[cls]})" if cls in KNOWN else "OPEN")
            lines.append(f"{tag} {cls}: {len(bugs)} inputs; e.g. {_one_line(bugs[0])}")
        for cls in sorted((set(PENDING) | set(KNOWN)) - set(self.bugs)):
            lines.append(f"listed class {cls} found nothing at this scale (fixed here? then "
                         "delete it from PENDING/KNOWN)")
        return "\n".join(lines)


def _one_line(bug: str) -> str:
    """A reproducer with a traceback: its first line and the exception's line."""
    lines = [ln.strip() for ln in bug.splitlines() if ln.strip()]
    return lines[0] if len(lines) < 2 else f"{lines[0]} ... {lines[-1]}"


TALLY = Tally()


def unreadable_files(outdir: Path) -> List[str]:
    """Every b./s./d. file under outdir (one level of subfolders too) read back by our reader."""
    bad = []
    if not outdir.is_dir():
        return bad
    readers = {"b.": aio.read_b, "s.": aio.read_s, "d.": aio.read_d}
    for f in sorted(list(outdir.iterdir()) + list(outdir.glob("*/*"))):
        reader = readers.get(f.name[:2])
        if reader is None or not f.is_file():
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", FormatWarning)
                reader(f)
        except Exception as exc:  # noqa: BLE001
            bad.append(f"{f.name}: {exc}")
    return bad


def file_set(outdir: Path, name: str) -> Dict[str, Optional[str]]:
    """SHA-256 of b./s./d.NAME in outdir (None: missing)."""
    out = {}
    for k in "bsd":
        f = outdir / f"{k}.{name}"
        out[k] = hashlib.sha256(f.read_bytes()).hexdigest() if f.is_file() else None
    return out


def new_points(outdir: Path, name: str) -> int:
    """Rows of b.NAME (0 if missing or unreadable): did the new run get past its start?"""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FormatWarning)
            return sum(len(br.data) for br in aio.read_b(outdir / f"b.{name}"))
    except Exception:  # noqa: BLE001 - an unreadable file is counted by unreadable_files
        return 0


def lost_previous(outdir: Path, name: str, before: Dict[str, Optional[str]]) -> Optional[str]:
    """After a failed rerun: the earlier complete set must be byte-identical, unless
    the new run got as far as an accepted point (then replacing it is right)."""
    after = file_set(outdir, name)
    if after == before or new_points(outdir, name) > 0:
        return None
    return ", ".join(f"{k}.{name} {'gone' if after[k] is None else 'changed'}"
                     for k in "bsd" if after[k] != before[k])


def outcome(call: Callable[[Path], object], *, timeout: float, what: str,
            surface: str = "api", may_time_out: bool = False, tally: Tally = TALLY,
            cls: Optional[str] = None,
            outdir: Optional[Path] = None,
            check: Optional[Callable[[Path, str], str]] = None) -> str:
    """Run call(outdir) (a fresh directory unless given) and classify the result.
    may_time_out: the input is meant to loop (our RunTimeout is then the right end);
    check(outdir, kind): a further oracle, returning a bad kind ("lost", "wrong") or ""."""
    own = outdir is None
    outdir = Path(tempfile.mkdtemp(prefix="abhv-fuzz-")) if own else outdir
    t0 = time.monotonic()
    note = ""
    try:
        try:
            call(outdir)
            kind = "ok"
        except RunTimeout as exc:
            kind = "error" if may_time_out else "hang"
            note = f"RunTimeout: {exc}"
        except AbhvAutoError:
            kind = "error"
        except FileNotFoundError as exc:   # a builtin error naming the file: its own class
            kind, cls = "traceback", "api:file-not-found"
            note = f"FileNotFoundError: {exc}"
        except Exception as exc:  # noqa: BLE001 - exactly what the fuzzing looks for
            kind = "traceback"
            note = "".join(traceback.format_exception(exc))[-1200:]
        took = time.monotonic() - t0
        if took > timeout + 30:
            kind, note = "hang", f"took {took:.0f} s (timeout {timeout} s)"
        bad = unreadable_files(outdir)
        if bad and kind not in ("traceback", "hang"):
            kind, note = "unreadable", f"{bad}"
        if check is not None and kind not in BAD:
            verdict = check(outdir, kind)
            if verdict:
                kind, note = verdict.split(":", 1)[0], verdict
    finally:
        if own:
            shutil.rmtree(outdir, ignore_errors=True)
    return tally.add(surface, kind, f"{what}: {note}",
                     cls=None if cls is None else f"{cls}:{kind}")
