"""Readers and writers of AUTO-07p's files: b. (bifurcation diagram), s.
(solutions), d. (diagnostics) and the screen summary.

Layouts are AUTO-07p's (golden files: tests/data/auto07p), reproducing AUTO's
files byte for byte: Fortran ``ES19.10E3`` numbers, the ``(I4,I6,I4,I5)``
row prefix, the fixed-width b. header lines and column titles, the
``FORMAT(6I6,I8,I6,I8,7I5)`` s. header with an exact NROWPR.

The writers stream: ``BWriter``/``SWriter``/``DWriter`` take one ``Point``
at a time, so a run keeps every point written before a failure.
"""
from __future__ import annotations

import math
import os
import re
import warnings
from typing import Any, Dict, Iterable, List, Optional, Sequence, TextIO, Tuple, Union

from .lazynp import np

from .constants import decode_text
from .constants import (AE_IPS, PERIODIC_IPS, Constants, effective as _effective,
                        fortran_mod, parse_constants, parse_number, ty_name)
from .errors import FormatError, FormatWarning, OutputError
from .results import (Bifurcation, Branch, Point, Solution, SolutionFile, point_number,
                      record_rows)

read_constants = parse_constants

PathOrFile = Union[str, os.PathLike, TextIO]

D_SEPARATOR = "=" * 47


# --------------------------------------------------------------------------
# Fortran number formats

def fortran_es(x: float, width: int, digits: int, exp_digits: Optional[int] = None) -> str:
    """Fortran ``ESw.d[Ee]``: '  1.3089964372E-001' for (19, 10, 3).

    Without ``exp_digits`` an exponent beyond +-99 loses its 'E', as
    gfortran prints it ('-1.7976+308').  NaN/Inf print as 'NaN'/'Infinity'.
    """
    x = float(x)
    if math.isnan(x):
        s = "NaN"
    elif math.isinf(x):
        s = ("-" if x < 0 else "") + ("Infinity" if width >= 9 else "Inf")
    else:
        mant, _, ex = ("%.*E" % (digits, x)).partition("E")
        e = int(ex)
        if exp_digits is None:
            tail = "E%+03d" % e if abs(e) <= 99 else "%+04d" % e
        else:
            tail = "E" + ("-" if e < 0 else "+") + str(abs(e)).zfill(exp_digits)
        s = mant + tail
    return "*" * width if len(s) > width else s.rjust(width)


def fortran_e(x: float, width: int, digits: int) -> str:
    """Fortran ``Ew.d`` (0.ddd mantissa): '   0.255E-02' for (12, 3)."""
    x = float(x)
    if x == 0:
        s = "0." + "0" * digits + "E+00"
    else:
        mant, _, ex = ("%.*E" % (digits - 1, x)).partition("E")
        e = int(ex) + 1
        tail = "E%+03d" % e if abs(e) <= 99 else "%+04d" % e
        s = ("-" if x < 0 else "") + "0." + mant.lstrip("-").replace(".", "") + tail
    return "*" * width if len(s) > width else s.rjust(width)


def _es19(x: float) -> str:
    return fortran_es(x, 19, 10, 3)


def _real_lines(values: Sequence[float]) -> List[str]:
    """AUTO's ``(4X,7ES19.10E3)`` lines."""
    vals = list(values)
    return ["    " + "".join(_es19(v) for v in vals[i:i + 7]) for i in range(0, len(vals), 7)]


# --------------------------------------------------------------------------
# file helpers

def _read_text(path_or_file: PathOrFile) -> Tuple[str, Optional[str]]:
    if hasattr(path_or_file, "read"):
        return path_or_file.read(), getattr(path_or_file, "name", None)
    try:
        with open(path_or_file, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", path=str(path_or_file)) from None
    return decode_text(data, str(path_or_file), _format_error), str(path_or_file)


def _format_error(reason, *, line=None, path=None):
    return FormatError(reason, path=path, line=line)


def _cut_last_line(text: str, path: Optional[str]) -> str:
    """A file that does not end in a newline was cut while being written
    (a killed run, a full disk): its last line is dropped with a warning
    when it is shorter than the line before, as AUTO's parser reads on."""
    if not text or text.endswith("\n"):
        return text
    head, _, last = text.rpartition("\n")
    prev = head.rpartition("\n")[2]
    if head and len(last) == len(prev):
        return text + "\n"   # complete, only the final newline is missing
    warnings.warn(f"{path or 'file'}: the last line is cut (an interrupted write); "
                  f"ignored: {last[:40]!r}", FormatWarning, stacklevel=3)
    return head + "\n" if head else ""


def _lines_of(text: str) -> List[str]:
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [ln[:-1] if ln.endswith("\r") else ln for ln in lines]


def _open_out(path_or_file: PathOrFile) -> Tuple[TextIO, bool]:
    if hasattr(path_or_file, "write"):
        return path_or_file, False
    return open(path_or_file, "w", newline="\n"), True


def _floats(tokens: Sequence[str], path: Optional[str], lineno: int) -> List[float]:
    try:
        return [float(t) for t in tokens]
    except ValueError:
        pass
    out = []
    for t in tokens:
        try:
            out.append(parse_number(t))
        except ValueError:
            raise FormatError(f"non-numeric field {t!r}", path=path, line=lineno) from None
    return out


def _ints(tokens: Sequence[str], path: Optional[str], lineno: int, what: str) -> List[int]:
    try:
        return [int(t) for t in tokens]
    except ValueError:
        raise FormatError(f"expected integers in the {what}, found {' '.join(tokens)!r}",
                          path=path, line=lineno) from None


# --------------------------------------------------------------------------
# b. files

_ROW_PREFIX_WIDTH = 19   # (I4,I6,I4,I5)
_TITLE_PREFIX = "   0    PT  TY  LAB "


#: AUTO's fixed-width integer fields: the b. row's BR, PT, TY, LAB (I4, I6, I4, I5), the
#: d. block's BR, PT, the s. header's 16 (6I6, I8, I6, I8, 7I5)
B_ROW_FIELDS = (("BR", 4), ("PT", 6), ("TY", 4), ("LAB", 5))
S_HEADER_FIELDS = (("IBR", 6), ("NTOT", 6), ("ITP", 6), ("LAB", 6), ("NFPR", 6), ("ISW", 6),
                   ("NTPL", 8), ("NAR", 6), ("NROWPR", 8), ("NTST", 5), ("NCOL", 5),
                   ("NPAR", 5), ("NPARI", 5), ("NDIM", 5), ("IPS", 5), ("IPRIV", 5))


def field_fits(value: int, width: int, first: bool = False) -> bool:
    """Does `value` fit its I`width` field so that the line still reads back?  Readers
    (ours, AUTO's list-directed ones) split on blanks: every field but a line's first
    needs one, so it holds at most width - 1 characters."""
    return len(str(int(value))) <= (width if first else width - 1)


def check_fields(values: Sequence[int], fields: Sequence[Tuple[str, int]], what: str) -> None:
    """OutputError naming the first field of a record that would not fit its width
    (written, it would run into its neighbour: a file no reader reads back)."""
    for k, (v, (name, width)) in enumerate(zip(values, fields)):
        if not field_fits(v, width, first=k == 0):
            most = 10 ** (width if k == 0 else width - 1) - 1
            raise OutputError(f"{what}: {name} = {int(v)} does not fit its {width}-column field "
                              f"(at most {most}); the record is not written, the file holds "
                              f"everything before it")


def _b_row(br: int, pt: int, ty: int, lab: int, values: Iterable[float]) -> str:
    check_fields((br, pt, ty, lab), B_ROW_FIELDS, "b. row")
    return "%4d%6d%4d%5d" % (br, pt, ty, lab) + "".join(_es19(v) for v in values)


def _header_dict(lines: List[str], key: str) -> Optional[Dict[int, str]]:
    for line in lines:
        m = re.match(r"^\s*0\s+" + key + r"\s*=\s*(\{.*\})\s*$", line)
        if m:
            try:
                return parse_constants(f"{key} = {m.group(1)}").get(key)
            except Exception:  # a foreign header line: names are only a convenience
                return None
    return None


def _header_icp(lines: List[str], parnames: Dict[int, str]) -> Optional[List[int]]:
    for line in lines:
        m = re.match(r"^\s*0\s+Active continuation parameters?:(.*)$", line)
        if m:
            out = []
            for tok in re.findall(r"'[^']*'|\S+", m.group(1)):
                if tok.startswith("'"):
                    idx = [i for i, nm in parnames.items() if nm == tok.strip("'")]
                    if not idx:
                        return None
                    out.append(idx[0])
                elif re.match(r"^-?\d+$", tok):
                    out.append(int(tok))
            return out
    return None


def _titles(line: str, ncols: int, width: int) -> Optional[List[str]]:
    """Column titles cut by fixed width after the 20-character prefix."""
    body = line[20:]
    titles = [body[i * width:(i + 1) * width].strip() for i in range(ncols)]
    if all(titles) and not body[ncols * width:].strip():
        return titles
    words = [w for w in re.split(r"\s{2,}", body.strip()) if w]
    return words if len(words) == ncols else None


class _Row:
    __slots__ = ("br", "pt", "ty", "lab", "values", "lineno", "length")

    def __init__(self, br, pt, ty, lab, values, lineno, length):
        self.br, self.pt, self.ty, self.lab = br, pt, ty, lab
        self.values, self.lineno, self.length = values, lineno, length


def read_b(path_or_file: PathOrFile, *, constants: Optional[Constants] = None) -> Bifurcation:
    """Read a b. file into a Bifurcation (a list with one Branch per section).

        bif = read_b("out/b.brusselator.1")
        br = bif[0]
        br["b"], br["PAR(2)"], br["MAX x"], br["L2-NORM"]   # columns, by title or name
        br.stable, br.labels()                              # PT < 0; (row, type, label)

    A section starts at header lines (first field 0), at a row with PT=+-1
    (unless the previous PT was 9999, a wrap-around) or where BR changes.
    ``constants`` supplies parnames/unames when the header has none.
    Raises FormatError naming file and line for a malformed row.
    """
    text, path = _read_text(path_or_file)
    text = _cut_last_line(text, path)
    branches: List[Branch] = []
    header: List[str] = []
    rows: List[_Row] = []
    prev: Dict[str, Any] = {"columns": None, "parnames": {}, "unames": {}, "icp": None}
    if constants is not None:
        prev["parnames"] = constants.get("parnames")
        prev["unames"] = constants.get("unames")

    def flush() -> None:
        nonlocal header, rows
        ncols = len(rows[0].values) if rows else None
        titles = None
        title_lines = [ln for ln in header if " PT " in ln]
        if title_lines:
            if ncols is None:
                ncols = len(re.split(r"\s{2,}", title_lines[-1][20:].strip()))
            width = (rows[0].length - _ROW_PREFIX_WIDTH) // ncols if rows and ncols else 19
            titles = _titles(title_lines[-1], ncols, width)
        if titles is None:
            old = prev["columns"]
            titles = old if old is not None and len(old) == (ncols or 0) else \
                [f"COL({i + 1})" for i in range(ncols or 0)]
        parnames = _header_dict(header, "parnames") or prev["parnames"]
        unames = _header_dict(header, "unames") or prev["unames"]
        icp = _header_icp(header, parnames) or prev["icp"]
        data = np.array([r.values for r in rows], float).reshape(len(rows), len(titles))
        branches.append(Branch(rows[0].br if rows else 0, header, titles, data,
                               [r.pt for r in rows], [r.ty for r in rows],
                               [r.lab for r in rows],
                               parnames=parnames, unames=unames, icp=icp))
        prev.update(columns=titles, parnames=parnames, unames=unames, icp=icp)
        header, rows = [], []

    for lineno, line in enumerate(_lines_of(text), 1):
        toks = line.split()
        if not toks:
            raise FormatError("blank line", path=path, line=lineno)
        try:
            first = int(toks[0])
        except ValueError:
            raise FormatError(f"expected the integer BR field, found {toks[0]!r}",
                              path=path, line=lineno) from None
        if first == 0:
            if rows:
                flush()
            header.append(line)
            continue
        if len(toks) < 5:
            raise FormatError("a data row needs BR, PT, TY, LAB and values",
                              path=path, line=lineno)
        br, pt, ty, lab = _ints(toks[:4], path, lineno, "BR/PT/TY/LAB fields")
        values = _floats(toks[4:], path, lineno)
        if rows:
            last = rows[-1]
            if br != last.br or (abs(pt) == 1 and abs(last.pt) != 9999):
                flush()
            elif len(values) != len(last.values):
                raise FormatError(f"row has {len(values)} values, the section has "
                                  f"{len(last.values)}", path=path, line=lineno)
        rows.append(_Row(br, pt, ty, lab, values, lineno, len(line)))
    if rows or header:
        flush()
    return Bifurcation(branches, path=path)


def format_branch(branch: Branch) -> str:
    """A Branch as b. text: its header lines verbatim, then the rows."""
    lines = list(branch.header)
    for i in range(len(branch)):
        lines.append(_b_row(branch.br, branch.pt[i], branch.ty[i], branch.lab[i],
                            branch.data[i]))
    return "".join(ln + "\n" for ln in lines)


def _write_all(path_or_file: PathOrFile, items: Iterable, fmt) -> None:
    """Write fmt(item) for every item to a path or an open file."""
    f, own = _open_out(path_or_file)
    try:
        for it in items:
            f.write(fmt(it))
    finally:
        if own:
            f.close()


def write_bifurcation(path_or_file: PathOrFile, branches: Iterable[Branch]) -> None:
    """Write Branch objects (e.g. from ``read_b``) back as a b. file."""
    _write_all(path_or_file, branches, format_branch)


# --------------------------------------------------------------------------
# s. files

def read_s(path_or_file: PathOrFile, *, constants: Optional[Constants] = None,
           _lists: bool = False) -> SolutionFile:
    """Read an s. file into a SolutionFile (a list of Solution records).

        sols = read_s("out/s.brusselator.2", constants=parse_constants("c.brusselator.2"))
        orbit = sols.by_spec("UZ1")          # or by_label(7), by_spec(-1): the last record
        orbit["t"], orbit["x"], orbit["U(2)"], orbit["b"], orbit.period

    ``constants`` supplies unames/parnames for lookups by name (the file has none).
    Headers of 16 or 12 integers; NROWPR must be exact.  Raises FormatError naming
    file and line for a wrong NROWPR, a truncated record or a non-numeric field.
    Lines after the last record that are no record at all (no header of integers:
    text or bytes appended to the file) are ignored with a FormatWarning naming
    their first line, so the intact records stay usable.
    """
    undecodable = None   # (FormatError, line) of bytes that are not UTF-8
    try:
        text, path = _read_text(path_or_file)
    except FormatError as exc:
        if exc.line is None or not exc.reason.startswith("not UTF-8"):
            raise
        with open(path_or_file, "rb") as f:   # a path: a stream decodes itself
            text = f.read().decode("utf-8-sig", errors="replace")
        path, undecodable = str(path_or_file), (exc, exc.line)
    cut = bool(text) and not text.endswith("\n")
    if cut:   # the last line is incomplete: so is the record holding it
        text = text.rpartition("\n")[0] + "\n" if "\n" in text else ""
    lines = _lines_of(text)
    unames = constants.get("unames") if constants is not None else {}
    parnames = constants.get("parnames") if constants is not None else {}
    records: List[Solution] = []
    i = 0
    while i < len(lines):
        if not lines[i].strip():
            i += 1
            continue
        hline = i + 1
        try:
            head = _ints(lines[i].split(), path, hline, "solution header")
            if len(head) == 12:
                head = head + [0, head[7] - 1, 0, 0]
            if len(head) != 16:
                raise FormatError(f"a solution header has 16 (or 12) integers, found "
                                  f"{len(head)}", path=path, line=hline)
            (ibr, ntot, itp, lab, nfpr, isw, ntpl, nar, nrowpr, ntst, ncol, npar, npari,
             ndimu, ips, ipriv) = head
            if ntpl < 1 or nar < 1 or npar < 0 or nfpr < 0 or nrowpr < 1:
                raise FormatError("impossible NTPL/NAR/NPAR/NFPR/NROWPR in the header",
                                  path=path, line=hline)
        except FormatError as exc:
            if not records:
                raise (undecodable[0] if undecodable and undecodable[1] <= hline else exc) \
                    from None
            # no record starts here: junk after the last one (a record with a header is
            # checked in full below and refused when damaged)
            where = (f"line {hline} is" if hline == len(lines)
                     else f"lines {hline}-{len(lines)} are")
            warnings.warn(f"{path or 's. file'}: {where} not an s. record ({exc.reason}); "
                          f"ignored, the {len(records)} records before read",
                          FormatWarning, stacklevel=2)
            undecodable = None
            cut = False
            break
        ndim = nar - 1
        plain = record_rows(ndim, ntpl, npar, nfpr, False)
        direction = ntst > 0 and nrowpr > plain
        expected = record_rows(ndim, ntpl, npar, nfpr, direction)
        if nrowpr != expected:
            raise FormatError(f"NROWPR={nrowpr} does not match the record layout "
                              f"({expected} lines for NTPL={ntpl}, NAR={nar}, NPAR={npar}, "
                              f"NFPR={nfpr})", path=path, line=hline)
        if i + 1 + nrowpr > len(lines) and cut:
            warnings.warn(f"{path or 's. file'}: the last record (label {lab}) is cut (an "
                          f"interrupted write); ignored", FormatWarning, stacklevel=2)
            cut = False
            break
        if i + 1 + nrowpr > len(lines):
            raise FormatError(f"truncated record: NROWPR={nrowpr} but only "
                              f"{len(lines) - i - 1} lines follow", path=path, line=hline)
        pos = i + 1

        def take(nvalues: int, nlines: int, what: str) -> List[float]:
            nonlocal pos
            vals: List[float] = []
            for k in range(nlines):
                if undecodable is not None and pos + k + 1 == undecodable[1]:
                    raise undecodable[0]   # bytes inside a record: damage, not junk after it
                vals += _floats(lines[pos + k].split(), path, pos + k + 1)
            if len(vals) != nvalues:
                raise FormatError(f"expected {nvalues} numbers in the {what}, found "
                                  f"{len(vals)}", path=path, line=pos + 1)
            pos += nlines
            return vals

        # _lists (the run's restart, engine/runner.py): plain lists, no numpy needed
        arr = list if _lists else np.array
        per_point = ndim // 7 + 1
        block = [take(nar, per_point, "solution block") for _ in range(ntpl)]
        icp = rldot = udot = None
        if direction:
            icp = []
            for k in range((nfpr + 19) // 20):
                icp += _ints(lines[pos + k].split(), path, pos + k + 1, "ICP line")
            if len(icp) != nfpr:
                raise FormatError(f"expected {nfpr} ICP indices, found {len(icp)}",
                                  path=path, line=pos + 1)
            pos += (nfpr + 19) // 20
            rldot = arr(take(nfpr, (nfpr + 6) // 7, "RLDOT line"))
            udot = [take(ndim, (ndim + 6) // 7, "UDOT block") for _ in range(ntpl)]
            udot = udot if _lists else np.array(udot).reshape(ntpl, ndim)
        par = arr(take(npar, (npar + 6) // 7, "PAR block"))
        if _lists:
            t, u = [row[0] for row in block], [row[1:] for row in block]
        else:
            block = np.array(block)
            t, u = block[:, 0].copy(), block[:, 1:].copy()
        records.append(Solution(
            ibr=ibr, ntot=ntot, itp=itp, lab=lab, nfpr=nfpr, isw=isw, ntpl=ntpl, nar=nar,
            nrowpr=nrowpr, ntst=ntst, ncol=ncol, npar=npar, npari=npari, ndimu=ndimu,
            ips=ips, ipriv=ipriv, t=t, u=u,
            icp=icp, rldot=rldot, udot=udot, par=par, unames=unames, parnames=parnames))
        i = pos
    if cut and records:   # a partial line after complete records: no record of its own
        warnings.warn(f"{path or 's. file'}: line {len(lines) + 1} is incomplete and not "
                      f"part of a record (an interrupted write, or junk); ignored, "
                      f"{len(records)} records read", FormatWarning, stacklevel=2)
    if undecodable is not None and undecodable[1] <= len(lines):
        raise undecodable[0]
    return SolutionFile(records, path=path)


def format_solution(sol: Solution) -> str:
    """One s. record as AUTO writes it (header + exactly NROWPR lines)."""
    ndim = sol.nar - 1
    direction = sol.udot is not None
    nfpr = len(sol.icp) if direction else sol.nfpr
    nrowpr = record_rows(ndim, sol.ntpl, sol.npar, nfpr, direction)
    head = (sol.ibr, sol.ntot, sol.itp, sol.lab, nfpr, sol.isw, sol.ntpl, sol.nar, nrowpr,
            sol.ntst, sol.ncol, sol.npar, sol.npari, sol.ndimu, sol.ips, sol.ipriv)
    check_fields(head, S_HEADER_FIELDS, f"s. record (label {sol.lab})")
    lines = ["%6d%6d%6d%6d%6d%6d%8d%6d%8d%5d%5d%5d%5d%5d%5d%5d" % head]
    u = np.asarray(sol.u, float).reshape(sol.ntpl, ndim)
    t = np.asarray(sol.t, float).reshape(sol.ntpl)
    for j in range(sol.ntpl):
        lines += _real_lines([t[j]] + list(u[j]))
    if direction:
        icp = list(sol.icp)
        lines += ["".join("%5d" % k for k in icp[i:i + 20]) for i in range(0, len(icp), 20)]
        lines += _real_lines(np.asarray(sol.rldot, float).ravel())
        udot = np.asarray(sol.udot, float).reshape(sol.ntpl, ndim)
        for j in range(sol.ntpl):
            lines += _real_lines(udot[j])
    lines += _real_lines(np.asarray(sol.par, float).ravel()[:sol.npar])
    return "".join(ln + "\n" for ln in lines)


def write_solutions(path_or_file: PathOrFile, solutions: Iterable[Solution]) -> None:
    """Write Solution records (e.g. from ``read_s``) as an s. file."""
    _write_all(path_or_file, solutions, format_solution)


# --------------------------------------------------------------------------
# d. files

def read_d(path_or_file: PathOrFile) -> List[str]:
    """The blocks of a d. file as text, one per point, split on AUTO's lines of 47 '='
    (dashed lines if none): each holds the point's row, its eigenvalues or Floquet
    multipliers, test functions, Newton iterations and any "NOTE:" lines."""
    text, _ = _read_text(path_or_file)
    lines = _lines_of(text)
    if any(ln.strip() == D_SEPARATOR for ln in lines):
        is_sep = [ln.strip() == D_SEPARATOR for ln in lines]
    else:
        is_sep = [len(ln.strip()) >= 10 and set(ln.strip()) == {"-"} for ln in lines]
    blocks: List[str] = []
    cur: List[str] = []
    for ln, sep in zip(lines, is_sep):
        if sep:
            blocks.append("\n".join(cur))
            cur = []
        else:
            cur.append(ln)
    if any(ln.strip() for ln in cur):
        blocks.append("\n".join(cur))
    return blocks


# --------------------------------------------------------------------------
# column titles (b., screen, d.)

def _par_title(k: int, parnames: Dict[int, str], ips: int) -> str:
    if k in parnames:
        return parnames[k]
    if k == 11 and ips in PERIODIC_IPS:
        return "PERIOD"
    return f"PAR({k})"


def _u_title(i: int, unames: Dict[int, str], prefix: str) -> str:
    return prefix + unames.get(i, f"U({i})")


def _measure_title(iplt: int, ndim: int, ae: bool, unames: Dict[int, str]) -> str:
    if 1 <= iplt <= ndim:
        return _u_title(iplt, unames, "" if ae else "MAX ")
    if -ndim <= iplt <= -1:
        return _u_title(-iplt, unames, "" if ae else "MIN ")
    if ndim < iplt <= 2 * ndim:
        return _u_title(iplt - ndim, unames, "INTEGRAL ")
    if 2 * ndim < iplt <= 3 * ndim:
        return _u_title(iplt - 2 * ndim, unames, "L2-NORM ")
    return "L2-NORM"


def _title_field(name: str, width: int) -> str:
    """A column title placed as AUTO does: PAR(i) at offset 3, others centred."""
    off = 3 if re.match(r"^PAR\(\d+\)$", name) else max(6 - (len(name) - 1) // 2, 1)
    return (" " * off + name).ljust(width)[:width]


class _Columns:
    """The b./screen columns of a run: PAR(ICP(1)), measure, U(1..N2), other ICP."""

    def __init__(self, c: Constants, eff: Dict[str, Any], ndim: int):
        ips = int(eff["IPS"])
        ae = ips in AE_IPS
        icp = c.resolved("ICP")
        nicp = len(icp)
        n2 = ndim if nicp + ndim <= 7 else max(7 - nicp, 0)
        parnames, unames = c.get("parnames"), c.get("unames")
        self.specs: List[Tuple[str, int]] = (
            [("par", icp[0]), ("measure", 0)] + [("u", i) for i in range(1, n2 + 1)]
            + [("par", k) for k in icp[1:]])
        self.titles: List[str] = []
        for kind, k in self.specs:
            if kind == "par":
                self.titles.append(_par_title(k, parnames, ips))
            elif kind == "u":
                self.titles.append(_u_title(k, unames, "" if ae else "MAX "))
            else:
                self.titles.append(_measure_title(int(eff["IPLT"]), ndim, ae, unames))

    def values(self, p: Point) -> List[float]:
        lite = getattr(p, "lite", None)
        if lite is not None:    # a kernel record: its numbers without building arrays
            par, umax = lite("par"), lite("umax")
        else:
            par = np.asarray(p.par, float)
            umax = np.asarray(p.umax, float).ravel()
        out = []
        for kind, k in self.specs:
            if kind == "par":
                out.append(par[k - 1] if k - 1 < len(par) else math.nan)
            elif kind == "u":
                out.append(umax[k - 1])
            else:
                out.append(p.measure)
        return out

    def b_title(self) -> str:
        return _TITLE_PREFIX + "".join(_title_field(t, 19) for t in self.titles)

    def screen_title(self) -> str:
        return "  BR    PT  TY  LAB " + "".join(_title_field(t, 14) for t in self.titles)


def _screen_row(br: int, pt: int, itp: int, lab: int, values: Iterable[float]) -> str:
    """(I4,I6,1X,A3,I5,nES14.5); RG and unlabelled points have a blank type."""
    name = "" if itp == 0 or fortran_mod(itp, 10) == 4 else ty_name(itp)
    return ("%4d%6d " % (br, pt) + name.rjust(3) + "%5d" % lab
            + "".join(fortran_es(v, 14, 5) for v in values))


def _shows_stability(ips: int, isw: int) -> bool:
    """PT carries a stability sign only for these problem types and |ISW| <= 1."""
    return ips in (1, -1, 2, 7, 11, 12) and abs(isw) <= 1


# --------------------------------------------------------------------------
# b. header

def _header_value(v: Any) -> str:
    """Dict/list/str values as the b. header prints them (integral floats as ints)."""
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_header_value(k)}: {_header_value(x)}"
                               for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_header_value(x) for x in v) + "]"
    if isinstance(v, str):
        return "'" + v + "'"
    if isinstance(v, float):
        if v.is_integer() and abs(v) < 1e15:
            return str(int(v))
        return _es19(v).strip()
    return str(v)


def _i4(label: str, v: Any) -> str:
    return label + str(v).rjust(4)


def _es11(v: float) -> str:
    return fortran_es(v, 11, 4)


def _param_items(items: Sequence[Union[int, str]]) -> str:
    """ICP lists of the header: '   1   11', names quoted: " 'r' 'PERIOD'"."""
    return "".join("   %d" % it if isinstance(it, int) else " '%s'" % it for it in items)


def b_header_lines(c: Constants, eff: Dict[str, Any], active_icp: Sequence[int],
                   columns_title: str, *, itpst: Optional[int] = None) -> List[str]:
    """The full header of the first b. section of a run (AUTO_FORMATS 5(b))."""
    E = eff
    L = ["   0 " + "".join(fortran_es(E[k], 12, 4) for k in ("RL0", "RL1", "A0", "A1")),
         "   0" + "   EPSL=" + _es11(E["EPSL"]) + "  EPSU =" + _es11(E["EPSU"])
         + "  EPSS =" + _es11(E["EPSS"]),
         "   0" + "   DS  =" + _es11(E["DS"]) + "  DSMIN=" + _es11(E["DSMIN"])
         + "  DSMAX=" + _es11(E["DSMAX"])]
    for group in ((("   NDIM=", "NDIM"), ("   IPS =", "IPS"), ("   IRS =", "IRS"),
                   ("   ILP =", "ILP")),
                  (("   NTST=", "NTST"), ("   NCOL=", "NCOL"), ("   IAD =", "IAD"),
                   ("   ISP =", "ISP")),
                  (("   ISW =", "ISW"), ("   IPLT=", "IPLT"), ("   NBC =", "NBC"),
                   ("   NINT=", "NINT"))):
        L.append("   0" + "".join(_i4(lab, E[k]) for lab, k in group))
    L.append("   0" + "   NMX=%5d" % E["NMX"] + "   NPR=%5d" % E["NPR"]
             + _i4("   MXBF=", E["MXBF"]) + _i4("   IID =", E["IID"])
             + _i4("   IADS=", E["IADS"]))
    L.append("   0" + "".join(_i4(lab, E[k]) for lab, k in (
        ("   ITMX=", "ITMX"), ("   ITNW=", "ITNW"), ("   NWTN=", "NWTN"),
        ("   JAC =", "JAC"), ("   NUZR=", "NUZR"))))
    extra = ""
    if E["IIS"] < 3:
        extra += _i4("   IIS =", E["IIS"])
    if E["IBR"]:
        extra += _i4("   IBR =", E["IBR"])
    if E["LAB"]:
        extra += _i4("   LAB =", E["LAB"])
    if E["TY"]:
        extra += "   TY = '" + E["TY"] + "'"
    if extra:
        L.append("   0" + extra)
    thl = c.get("THL") if "THL" in c else E["THL"]
    L.append("   0   NPAR=%4d" % E["NPAR"] + "   THL = " + _header_value(thl)
             + "    THU = " + _header_value(c.get("THU")))
    for key in ("UZR", "UZSTOP"):
        if c.get(key):
            L.append(f"   0   {key} = " + _header_value(c.get(key)))
    if E["IPS"] == 9:
        L.append("   0" + "".join(_i4(lab, E[k]) for lab, k in (
            ("   NUNSTAB=", "NUNSTAB"), ("   NSTAB=", "NSTAB"), ("   IEQUIB=", "IEQUIB"),
            ("   ITWIST=", "ITWIST"), ("   ISTART=", "ISTART"))))
        for key in ("IREV", "IFIXED", "IPSI"):
            if c.get(key):
                L.append(f"   0   {key} = " + _header_value(c.get(key)))
    files = " ".join(f"{k} = '{c.get(k)}'" for k in ("e", "s", "dat", "sv") if c.get(k))
    if files:
        L.append("   0   " + files)
    for key, label in (("parnames", "parnames = "), ("unames", "unames   = "),
                       ("PAR", "PAR     = "), ("U", "U       = ")):
        if c.get(key):
            L.append("   0   " + label + _header_value(c.get(key)))
    for key in ("SP", "STOP"):
        if c.get(key):
            L.append(f"   0   {key}=" + _header_value(c.get(key)))

    user_lines = []
    diff = [lab + _es11(c.get(k)) for lab, k in (("   DS  =", "DS"), ("  DSMIN=", "DSMIN"),
                                                 ("  DSMAX=", "DSMAX"))
            if _es11(c.get(k)) != _es11(E[k])]
    if diff:
        user_lines.append("   0" + "".join(diff))
    for group in ((("   NDIM=", "NDIM"), ("   IRS =", "IRS"), ("   ILP =", "ILP"),
                   ("   NPAR=", "NPAR")),
                  (("   NMX=", "NMX"), ("   ISP =", "ISP"), ("   ISW =", "ISW"),
                   ("   NBC =", "NBC"), ("   NINT=", "NINT"))):
        diff = []
        for lab, k in group:
            uv = c.get(k)
            if isinstance(uv, int) and uv != E[k]:
                diff.append(lab + str(uv).rjust(12 - len(lab)))
        if diff:
            user_lines.append("   0" + "".join(diff))
    if user_lines:
        L.append("   0   User-specified constants, where different from above:")
        L += user_lines

    user_icp = c.get("ICP")
    label = "User-specified parameter:" if len(user_icp) == 1 else "User-specified parameters:"
    L.append("   0   " + label.ljust(32) + _param_items(user_icp))
    parnames = c.get("parnames")
    active = [parnames.get(int(i), int(i)) for i in active_icp]
    label = ("Active continuation parameter:" if len(active) == 1
             else "Active continuation parameters:")
    L.append("   0   " + label.ljust(32) + _param_items(active))
    itpst = E.get("ITPST", 0) if itpst is None else itpst
    if itpst:
        L.append("   0   Branch type:%3d    TY = '%s'" % (itpst, ty_name(itpst).ljust(3)))
    L += ["   0", columns_title]
    return L


# --------------------------------------------------------------------------
# streaming writers

class _Writer:
    def __init__(self, path_or_file: PathOrFile):
        self._f, self._own = _open_out(path_or_file)

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        if self._own and not self._f.closed:
            self._f.close()
        else:
            self._f.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class BWriter(_Writer):
    """Streams a b. file from Points.

    ``effective`` defaults to ``effective(constants)``, ``active_icp`` to its
    ICP, ``ndim`` (the user's NDIM, for the U columns) to constants' NDIM.
    ``write_point`` opens a section by itself for the first point and for a
    point with ``new_branch`` set, unless ``start_section`` was just called.
    """

    def __init__(self, path_or_file: PathOrFile, constants: Constants,
                 effective: Optional[Dict[str, Any]] = None,
                 active_icp: Optional[Sequence[int]] = None, ndim: Optional[int] = None,
                 *, itpst: Optional[int] = None):
        super().__init__(path_or_file)
        self.constants = constants
        self.effective = effective if effective is not None else _effective(constants)
        self.active_icp = list(active_icp) if active_icp is not None \
            else list(self.effective["ICP"])
        self.ndim = int(ndim if ndim is not None else constants.get("NDIM"))
        self.itpst = itpst
        self.columns = _Columns(constants, self.effective, self.ndim)
        self.sections = 0
        self._rows_in_section = 0

    def header_lines(self) -> List[str]:
        """The full header of the run's first section."""
        return b_header_lines(self.constants, self.effective, self.active_icp,
                              self.columns.b_title(), itpst=self.itpst)

    def start_section(self, point: Optional[Point] = None, *,
                      first: Optional[bool] = None) -> None:
        """Begin a section: the full header if ``first`` (default: no section
        yet), else the two-line column-title repeat.

        ``point`` (the section's first point) is optional; the layout does
        not depend on it, and it is not written (call ``write_point``)."""
        del point
        first = self.sections == 0 if first is None else first
        lines = self.header_lines() if first else ["   0", self.columns.b_title()]
        self._f.write("".join(ln + "\n" for ln in lines))
        self.sections += 1
        self._rows_in_section = 0

    def row(self, p: Point) -> str:
        """The b. row of a point (no newline)."""
        br = -abs(p.ibr) if p.ips in (2, 12) else abs(p.ibr)
        isw = int(self.effective["ISW"])
        pt = p.pt_signed if _shows_stability(p.ips, isw) else point_number(p.ntot)
        return _b_row(br, pt, p.itp, p.lab, self.columns.values(p))

    def write_point(self, p: Point) -> None:
        if self.sections == 0 or (p.new_branch and self._rows_in_section):
            self.start_section()
        self._f.write(self.row(p) + "\n")
        self._rows_in_section += 1


class SWriter(_Writer):
    """Streams an s. file: one record per (labelled) point."""

    def __init__(self, path_or_file: PathOrFile, constants: Constants,
                 effective: Optional[Dict[str, Any]] = None):
        super().__init__(path_or_file)
        self.constants = constants
        self.effective = effective if effective is not None else _effective(constants)

    def write_point(self, p: Point) -> Solution:
        sol = Solution.from_point(p, self.constants, effective=self.effective)
        self._f.write(format_solution(sol))
        return sol


_AE_FN = (("LP", "Fold Function:"), ("BP", "BP   Function:"), ("HB", "Hopf Function:"))
_BVP_FN = (("LP", "Fold Function "), ("BP", "BP   Function "), ("PD", "PD   Function "),
           ("TR", "TR   Function "))


# codimension-2 test functions of fold (2) / Hopf (3) curves, AUTO's d. labels
_LOCUS_FN = {2: (("BT", "BT   Function:"), ("CP", "Cusp Function:"), ("ZH", "ZH   Function:")),
             3: (("BT", "BT   Function:"), ("L1", "GH   Function:"), ("ZH", "ZH   Function:"),
                 ("HH", "HH   Function:"))}


def _critical(v: float) -> str:
    return " (supercritical)" if v < 0 else " (subcritical)"


def _codim2_lines(p: Point, pre: str) -> List[str]:
    """d. lines of the codimension-2 test functions (loci) and of l1 at a Hopf point."""
    out = []
    locus = getattr(p, "locus", 0)
    for key, label in _LOCUS_FN.get(locus, ()):
        v = p.fn.get(key, math.nan)
        if not math.isnan(v):
            out.append(pre + label + fortran_es(v, 14, 5) + (_critical(v) if key == "L1" else ""))
    l1 = p.fn.get("L1", math.nan)
    if locus == 0 and not math.isnan(l1):
        out.append(pre + "Lyapunov l1  :" + fortran_es(l1, 14, 5) + _critical(l1))
    return out


class DWriter(_Writer):
    """Writes a readable d. file: per point the test functions, eigenvalues
    or multipliers with the 'Stable:' count, the screen-format row and the
    'Iterations'/'Next Step' lines; kernel notes via ``note``; blocks
    separated by 47 '='."""

    def __init__(self, path_or_file: PathOrFile, constants: Constants,
                 effective: Optional[Dict[str, Any]] = None, ndim: Optional[int] = None):
        super().__init__(path_or_file)
        self.constants = constants
        self.effective = effective if effective is not None else _effective(constants)
        self.columns = _Columns(constants, self.effective,
                                int(ndim if ndim is not None else constants.get("NDIM")))
        self._blocks = 0

    def _out(self, lines: List[str]) -> None:
        self._f.write("".join(ln + "\n" for ln in lines))

    def note(self, ibr: int, ntot: int, text: str) -> None:
        """'   4   138 NOTE:Retrying step'."""
        self._out(["%4d%6d NOTE:%s" % (abs(ibr), point_number(ntot), text)])

    def line(self, text: str) -> None:
        """Any other diagnostic line, verbatim."""
        self._out([text])

    def write_point(self, p: Point) -> None:
        ae = p.ips in AE_IPS
        br, pt = abs(p.ibr), point_number(p.ntot)
        check_fields((br, pt), B_ROW_FIELDS[:2], "d. block")
        pre = "%4d%6d         " % (br, pt)
        out = [""] if self._blocks else []
        for key, label in (_AE_FN if ae else _BVP_FN):
            v = p.fn.get(key, math.nan)
            if not math.isnan(v):
                out.append(pre + label + fortran_es(v, 14, 5))
        out += _codim2_lines(p, pre)
        ev = np.asarray(p.ev, complex).ravel()
        if len(ev):
            if ae:
                out += ["", pre + "Eigenvalues  :   Stable:%4d" % p.nins]
                out += [pre + "Eigenvalue%3d:" % (k + 1) + fortran_es(z.real, 14, 5)
                        + fortran_es(z.imag, 14, 5) for k, z in enumerate(ev)]
            else:
                if p.ev_logabs is not None:
                    with np.errstate(over="ignore"):
                        mods = np.exp(np.asarray(p.ev_logabs, float).ravel())
                else:
                    mods = np.abs(ev)
                logs = None if p.ev_logabs is None else np.asarray(p.ev_logabs, float).ravel()
                out.append(pre + "Multipliers:     Stable:%4d" % p.nins)
                for k, (z, m) in enumerate(zip(ev, mods)):
                    if np.isfinite(m) and np.isfinite(z.real) and np.isfinite(z.imag):
                        out.append(pre + "Multiplier%3d " % (k + 1) + fortran_es(z.real, 14, 5)
                                   + fortran_es(z.imag, 14, 5) + "  Abs. Val." + fortran_es(m, 14, 5))
                    else:   # beyond double range: the Floquet exponent's size is what is known
                        arg = math.atan2(z.imag, z.real) if logs is not None else 0.0
                        out.append(pre + "Multiplier%3d  overflows:  log|mu| =" % (k + 1)
                                   + fortran_es(logs[k] if logs is not None else math.inf, 14, 5)
                                   + "  arg =" + fortran_es(arg, 12, 4))
        sbr = -br if p.ips in (2, 12) else br
        spt = p.pt_signed if _shows_stability(p.ips, int(self.effective["ISW"])) else pt
        out += ["", self.columns.screen_title(),
                _screen_row(sbr, spt, p.itp, p.lab, self.columns.values(p))]
        if p.niter > 0:
            it_pt = point_number(p.ntot - 1) if ae and p.ntot > 1 else pt
            ipre = "%4d%6d         " % (br, it_pt)
            out += ["", ipre + "Iterations   :%4d" % p.niter]
            if not math.isnan(p.ds_next):
                out.append(ipre + "Next Step    :" + fortran_es(p.ds_next, 14, 5))
        out.append(D_SEPARATOR)
        self._out(out)
        self._blocks += 1

    def close(self, total_time: Optional[float] = None) -> None:
        """Finish with ' Total Time ...' when ``total_time`` (seconds) is given."""
        if total_time is not None and not self._f.closed:
            self._out(["", " Total Time " + fortran_e(total_time, 12, 3)])
        super().close()


# --------------------------------------------------------------------------
# screen summary and conveniences

def screen_summary(points: Iterable[Point], constants: Constants, *,
                   effective: Optional[Dict[str, Any]] = None, ndim: Optional[int] = None,
                   total_time: Optional[float] = None) -> str:
    """AUTO's screen table: per branch section a blank line, the title line
    and the labelled points; then a blank line and, with ``total_time``,
    ' Total Time ...'."""
    eff = effective if effective is not None else _effective(constants)
    cols = _Columns(constants, eff, int(ndim if ndim is not None else constants.get("NDIM")))
    out: List[str] = []
    started = False
    for p in points:
        if not started or p.new_branch:
            out += ["", cols.screen_title()]
            started = True
        if p.lab:
            out.append(_screen_row(abs(p.ibr), point_number(p.ntot), p.itp, p.lab,
                                   cols.values(p)))
    out.append("")
    if total_time is not None:
        out.append(" Total Time " + fortran_e(total_time, 12, 3))
    return "".join(ln + "\n" for ln in out)


def write_b(path_or_file: PathOrFile, sections_of_points: Iterable[Iterable[Point]],
            constants: Constants, *, effective: Optional[Dict[str, Any]] = None,
            active_icp: Optional[Sequence[int]] = None, ndim: Optional[int] = None,
            itpst: Optional[int] = None) -> None:
    """A whole b. file from lists of points, one list per branch section."""
    with BWriter(path_or_file, constants, effective, active_icp, ndim, itpst=itpst) as w:
        for k, section in enumerate(sections_of_points):
            w.start_section(first=(k == 0))
            for p in section:
                w.write_point(p)


def write_s(path_or_file: PathOrFile, points: Iterable[Point], constants: Constants, *,
            effective: Optional[Dict[str, Any]] = None) -> None:
    """A whole s. file from labelled points."""
    with SWriter(path_or_file, constants, effective) as w:
        for p in points:
            w.write_point(p)
