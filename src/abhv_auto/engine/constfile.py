"""Reading AUTO-07p constants files: the keyword style (``KEY = value`` pairs,
comments, strings, lists, dicts, multi-line brackets, parameter names), the old
positional style (a line whose first non-blank character is a digit starts it;
Fortran list-directed reads) and a mix of both (keyword lines before an old block),
as AUTO-07p writes them (golden files: tests/data/auto07p).

The values are checked and typed by constants.coerce and kept in a Constants;
every error is a ConstantsError naming the key, the line and the file.
"""
from __future__ import annotations

import os
import re
from typing import Any, Dict, Iterator, List, Optional, Tuple

from .constants import (_INT_RE, _KINDS, MAX_NESTING, MAX_REPEAT, Constants, coerce,
                        decode_text, parse_number, unknown_key)
from .errors import ConstantsError

# --------------------------------------------------------------------------
# keyword-style scanner

class _Tok:
    __slots__ = ("text", "quoted", "line")

    def __init__(self, text: str, quoted: bool, line: int):
        self.text, self.quoted, self.line = text, quoted, line

    @property
    def punct(self) -> bool:
        return not self.quoted and self.text in _PUNCT


_PUNCT = frozenset(",=[]{}:")
_BLANKS = " \t\r\n\f\v"


def _tokenize(line: str, lineno: int, out: List[_Tok], path: Optional[str]) -> None:
    i, n = 0, len(line)
    while i < n:
        ch = line[i]
        if ch in _BLANKS:
            i += 1
        elif ch in "#!":
            return
        elif ch in "'\"":
            j = line.find(ch, i + 1)
            if j < 0:
                raise ConstantsError("unterminated string", line=lineno, path=path)
            out.append(_Tok(line[i + 1:j], True, lineno))
            i = j + 1
        elif ch in _PUNCT:
            out.append(_Tok(ch, False, lineno))
            i += 1
        else:
            j = i
            while j < n and line[j] not in _BLANKS and line[j] not in _PUNCT \
                    and line[j] not in "'\"#!":
                j += 1
            out.append(_Tok(line[i:j], False, lineno))
            i = j


def _scalar(tok: _Tok) -> Any:
    if tok.quoted:
        return tok.text
    if _INT_RE.match(tok.text):
        try:
            return int(tok.text)
        except ValueError:   # more digits than Python converts: as a float (inf: rejected)
            return parse_number(tok.text)
    try:
        return parse_number(tok.text)
    except ValueError:
        return tok.text


class _PairParser:
    """Parses the tokens of one logical line into (key, value, line) triples."""

    def __init__(self, toks: List[_Tok], path: Optional[str]):
        self.toks, self.pos, self.path = toks, 0, path
        self.key: Optional[str] = None

    def error(self, why: str, tok: Optional[_Tok] = None) -> ConstantsError:
        tok = tok or (self.toks[self.pos] if self.pos < len(self.toks) else self.toks[-1])
        what = f"unparsable value for {self.key}: {why}" if self.key else why
        return ConstantsError(what, key=self.key, line=tok.line, path=self.path)

    def next(self) -> _Tok:
        if self.pos >= len(self.toks):
            raise self.error("unexpected end of line")
        tok = self.toks[self.pos]
        self.pos += 1
        return tok

    def pairs(self) -> Iterator[Tuple[str, Any, int]]:
        while self.pos < len(self.toks):
            tok = self.next()
            if tok.punct and tok.text == ",":
                continue
            self.key = None
            if tok.punct or tok.quoted:
                raise self.error(f"expected a constant name, found {tok.text!r}", tok)
            if tok.text not in _KINDS:
                raise unknown_key(tok.text, line=tok.line, path=self.path)
            self.key = tok.text
            eq = self.next() if self.pos < len(self.toks) else None
            if eq is None or not (eq.punct and eq.text == "="):
                raise self.error(f"expected '=' after {tok.text}", eq or tok)
            if self.pos >= len(self.toks):
                raise self.error("missing value", tok)
            yield self.key, self.value(), tok.line

    def value(self, depth: int = 0) -> Any:
        tok = self.next()
        if depth >= MAX_NESTING and tok.punct and tok.text in "[{":
            raise self.error(f"brackets nested more than {MAX_NESTING} deep", tok)
        if tok.punct and tok.text == "[":
            items = []
            while True:
                t = self.toks[self.pos] if self.pos < len(self.toks) else None
                if t is None:
                    raise self.error("unterminated list", tok)
                if t.punct and t.text == "]":
                    self.pos += 1
                    return items
                if t.punct and t.text == ",":
                    self.pos += 1
                    continue
                items.append(self.value(depth + 1))
        if tok.punct and tok.text == "{":
            out: Dict[Any, Any] = {}
            while True:
                t = self.toks[self.pos] if self.pos < len(self.toks) else None
                if t is None:
                    raise self.error("unterminated dict", tok)
                if t.punct and t.text == "}":
                    self.pos += 1
                    return out
                if t.punct and t.text == ",":
                    self.pos += 1
                    continue
                k = self.next()
                if k.punct:
                    raise self.error(f"bad dict key {k.text!r}", k)
                colon = self.next()
                if not (colon.punct and colon.text == ":"):
                    raise self.error("expected ':' in dict", colon)
                out[_scalar(k)] = self.value(depth + 1)
        if tok.punct:
            raise self.error(f"unexpected {tok.text!r}", tok)
        return _scalar(tok)


# --------------------------------------------------------------------------
# old positional style

class _ListDirected:
    """Fortran list-directed READs over lines: a READ takes values from its
    line and the following ones as needed, then discards the rest of its last
    line.  ``r*c`` repeat counts are expanded."""

    def __init__(self, lines: List[str], start: int, path: Optional[str]):
        self.lines, self.idx, self.path = lines, start, path
        self.buf: List[Tuple[str, int]] = []
        self.in_read = False

    def begin(self) -> None:
        self.buf, self.in_read = [], True

    def end(self) -> None:
        self.buf, self.in_read = [], False

    def take(self, n: int, what: str) -> List[Tuple[str, int]]:
        out = []
        while len(out) < n:
            if not self.buf:
                if self.idx >= len(self.lines):
                    raise ConstantsError(f"end of file while reading {what}",
                                         key=what, line=len(self.lines), path=self.path)
                lineno = self.idx + 1
                toks = [t for t in re.split(r"[\s,]+", self.lines[self.idx].strip()) if t]
                self.idx += 1
                for t in toks:
                    m = re.match(r"^(\d+)\*(.+)$", t)
                    if m:
                        r = int(m.group(1))
                        if r > MAX_REPEAT:
                            raise ConstantsError(f"repeat count {r} in {t!r} (at most "
                                                 f"{MAX_REPEAT}) while reading {what}",
                                                 key=what, line=lineno, path=self.path)
                        self.buf.extend([(m.group(2), lineno)] * r)
                    else:
                        self.buf.append((t, lineno))
                continue
            out.append(self.buf.pop(0))
        return out


def _old_value(tok: Tuple[str, int], key: str, kind: str, path: Optional[str]) -> Any:
    text, line = tok
    try:
        if kind == "int":
            if not _INT_RE.match(text) or len(text) > 20:
                raise ValueError
            return int(text)
        return parse_number(text)
    except ValueError:
        raise ConstantsError(f"bad value {text!r} for {key}", key=key, line=line,
                             path=path) from None


_OLD_RECORDS = (
    ("NDIM", "IPS", "IRS", "ILP"),
    ("ICP",),
    ("NTST", "NCOL", "IAD", "ISP", "ISW", "IPLT", "NBC", "NINT"),
    ("NMX", "RL0", "RL1", "A0", "A1"),
    ("NPR", "MXBF", "IID", "ITMX", "ITNW", "NWTN", "JAC"),
    ("EPSL", "EPSU", "EPSS"),
    ("DS", "DSMIN", "DSMAX", "IADS"),
    ("THL",), ("THU",), ("UZR",),
)


def _read_old(lines: List[str], start: int, path: Optional[str],
              values: Dict[str, Any], where: Dict[str, int]) -> int:
    """Read one old-style block starting at line index ``start``; return the next index."""
    rd = _ListDirected(lines, start, path)
    for record in _OLD_RECORDS:
        rd.begin()
        key = record[0]
        if key == "ICP":
            tok = rd.take(1, "NICP")[0]
            nicp = _old_value(tok, "ICP", "int", path)
            icps = rd.take(abs(nicp), "ICP")
            values["ICP"] = [_old_value(t, "ICP", "int", path) for t in icps]
            where["ICP"] = tok[1]
        elif key in ("THL", "THU", "UZR"):
            count_name = {"THL": "NTHL", "THU": "NTHU", "UZR": "NUZR"}[key]
            tok = rd.take(1, count_name)[0]
            n = _old_value(tok, count_name, "int", path)
            rd.end()
            entries: Dict[int, Any] = {}
            for _ in range(n):
                rd.begin()
                i_tok, v_tok = rd.take(2, key)
                i = _old_value(i_tok, key, "int", path)
                v = _old_value(v_tok, key, "float", path)
                if key == "UZR" and i in entries:
                    prev = entries[i]
                    entries[i] = (prev if isinstance(prev, list) else [prev]) + [v]
                else:
                    entries[i] = v
                rd.end()
            values[key] = entries
            where[key] = tok[1]
            continue
        else:
            toks = rd.take(len(record), ",".join(record))
            for k, t in zip(record, toks):
                values[k] = _old_value(t, k, "float" if _KINDS[k] == "float" else "int", path)
                where[k] = t[1]
        rd.end()
    return rd.idx


# --------------------------------------------------------------------------
# parsing entry points

def _read_text(text_or_path: Any, path: Optional[str]) -> Tuple[str, Optional[str]]:
    """A str is a file name unless it holds a newline or '=' (or is empty)."""
    if isinstance(text_or_path, os.PathLike) or (
            isinstance(text_or_path, str) and text_or_path.strip()
            and "\n" not in text_or_path and "=" not in text_or_path):
        name = path or str(text_or_path)
        try:
            with open(text_or_path, "rb") as f:
                data = f.read()
        except FileNotFoundError:
            raise
        except OSError as exc:
            raise ConstantsError(f"cannot read the constants file: {exc.strerror or exc}",
                                 path=name) from None
        return decode_text(data, name, ConstantsError), name
    if hasattr(text_or_path, "read"):
        return text_or_path.read(), path or getattr(text_or_path, "name", None)
    return str(text_or_path), path


def _open_key(toks: List[_Tok]) -> Optional[str]:
    """The key whose bracketed value is still open at the end of ``toks``."""
    key, depth, open_key = None, 0, None
    for a, b in zip(toks, toks[1:]):
        if b.punct and b.text == "=" and not a.punct and depth == 0:
            key = a.text
        if a.punct and a.text in "[{":
            if depth == 0:
                open_key = key
            depth += 1
        elif a.punct and a.text in "]}":
            depth -= 1
    if toks and toks[-1].punct and toks[-1].text in "[{" and depth == 0:
        open_key = key
    return open_key


def parse_constants_runs(text_or_path: Any, *, path: Optional[str] = None) -> List[Constants]:
    """All runs of a constants file (an old-style file may hold several).

    ``text_or_path``: a path (str or PathLike), an open file, or the text
    itself.  ``path`` names the file in error messages.
    """
    text, path = _read_text(text_or_path, path)
    lines = text.split("\n")
    runs: List[Constants] = []
    values: Dict[str, Any] = {}
    where: Dict[str, int] = {}
    i = 0
    while i < len(lines):
        stripped = lines[i].lstrip(_BLANKS)
        if not stripped or stripped[0] in "#!":
            i += 1
            continue
        if stripped[0].isdigit():
            i = _read_old(lines, i, path, values, where)
            runs.append(Constants(values, path=path, lines=where))
            values, where = {}, {}
            continue
        toks: List[_Tok] = []
        first = i
        depth = 0
        while True:
            _tokenize(lines[i], i + 1, toks, path)
            depth = sum((t.text in "[{") - (t.text in "]}") for t in toks if t.punct)
            i += 1
            if depth <= 0 or i >= len(lines):
                break
        if depth > 0:
            raise ConstantsError(f"unparsable value for {_open_key(toks)}: unterminated [ or {{",
                                 key=_open_key(toks), line=first + 1, path=path)
        for key, raw, line in _PairParser(toks, path).pairs():
            values[key] = coerce(key, raw, line=line, path=path)
            where[key] = line
    if values or not runs:
        runs.append(Constants(values, path=path, lines=where))
    return runs


def parse_constants(text_or_path: Any, *, path: Optional[str] = None) -> Constants:
    """Parse a constants file (keyword, old positional or mixed style).

    Reads the first run of a multi-run old-style file (see
    ``parse_constants_runs``).  Raises ConstantsError naming key and line.
    """
    return parse_constants_runs(text_or_path, path=path)[0]
