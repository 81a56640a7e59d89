"""AUTO-07p-style scripting on the bundled kernel: ``from abhv_auto.clui import *``.

The names and rules are those of AUTO-07p's Python driver (its behaviour, learnt from
its documentation and by running it; this is our own code):

    ab = run(e='ab', c='ab.1')           # ab.f90/ab.f/ab.c with c.ab.1; fort.7/8/9 written
    ab = ab + run(ab('HB1'), c='ab.2')   # restart at the first Hopf point with c.ab.2
    po = run(ab('HB1'), IPS=2, ICP=[1, 11], NMX=200, sv='po')   # any constant as keyword
    ab = rl(ab)                          # labels 1, 2, ... in order
    save(ab, 'ab')                       # b.ab, s.ab, d.ab
    s = sl('ab'); lp = s('LP1')          # solutions of s.ab
    cl()                                 # delete fort.*, *.o, *.exe, *.*~

Rules kept from AUTO:

* ``c='x'`` reads c.x and replaces the constants (e, unames, parnames survive unless the
  file sets them); keywords then override single constants (``DS='-'`` flips DS).
* ``run(sol, ...)`` restarts at that solution with the constants of the run it came
  from (minus the per-run keys IRS, PAR, U, sv, s, dat, TY, LAB, IBR); IRS becomes its
  label.  ``run(result)`` restarts at IRS if given, else at the result's last solution.
  Labels and branch numbers continue from the largest of the diagram the solution came
  from.  ``run('x')`` uses c.x, s.x and e='x'.
* Without ``sv`` a run writes fort.7, fort.8, fort.9 in the current directory; with
  ``sv='x'`` it writes b.x, s.x, d.x instead.  ``e=``, ``c=``, ``s=``, ``dat=`` name files
  in the current directory.
* ``run()``/``load()`` without a solution use the settings of the last ``load``/``run``.

Results are engine Result objects (`DiagramResult`, a Result subclass): `points`,
`labelled`, `summary()`, ... plus AUTO's label access ``r(4)``, ``r('HB1')``,
``r(['LP1', 'HB1'])``, ``r + r2`` (all branches of both), ``relabel()``, ``merge()`` and
its b./s./d. data, written by `save`.
"""
from __future__ import annotations

import copy as _copy
import glob
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

import numpy as np

from .engine import io as aio
from .engine.constants import KEYS, Constants, parse_constants
from .engine.errors import AbhvAutoError, ConstantsError, RestartError
from .engine.results import Bifurcation, Branch, Solution, SolutionFile
from .engine.runner import USER_FILE_EXTENSIONS, Result
from .engine.runner import run as _engine_run

__all__ = ["run", "load", "save", "merge", "relabel", "rl", "sl", "cl", "clean", "loadbd",
           "bd", "ld", "sv", "mb", "rn", "DiagramResult", "Sol", "SolutionList"]

# constants that belong to one run only (AUTO drops them from a diagram's solutions)
NONE_KEYS = ("IRS", "PAR", "U", "sv", "s", "dat", "TY", "LAB", "IBR")
# keys a c. file does not reset when it does not set them
_SPECIAL = ("e", "unames", "parnames")


class ScriptError(AbhvAutoError):
    """A scripting call that AUTO would refuse too (names the call and the cause)."""


# ============================================================================ files

def _with_prefix(prefix: str, name) -> Path:
    """AUTO's file templates: c='ab.1' is c.ab.1 (a path with a folder is kept as named)."""
    p = Path(str(name))
    if p.name.startswith(prefix + ".") and p.exists():
        return p
    return p.with_name(f"{prefix}.{p.name}")


def _equations_file(e: str) -> Path:
    for ext in USER_FILE_EXTENSIONS:
        f = Path(f"{e}{ext}")
        if f.exists():
            return f.resolve()
    if Path(e).exists():
        return Path(e).resolve()
    raise ScriptError(f"No equations file found for: '{e}' (looked for "
                      f"{', '.join(e + x for x in USER_FILE_EXTENSIONS)} in {Path.cwd()})")


def _read_constants(name) -> Constants:
    path = _with_prefix("c", name)
    if not path.is_file():
        raise ScriptError(f"constants file {path} not found (c='{name}')")
    return parse_constants(path)


def _replace_constants(base: Constants, new: Constants) -> Constants:
    """AUTO's update with a whole c. file: every key the file sets, the others back to
    the default, except e/unames/parnames which survive unless the file sets them."""
    out = Constants()
    for key in _SPECIAL:
        if key in base and key not in new:
            out[key] = base[key]
    for key in new:
        out[key] = new[key]
    return out


def _set_keywords(c: Constants, kw: Dict[str, Any]) -> Constants:
    c = c.copy()
    for key, value in kw.items():
        if key not in KEYS:
            from .engine.constants import did_you_mean
            raise ScriptError(f"Unknown option: {key}{did_you_mean(key, KEYS)}")
        if key == "DS" and value in ("-", "+"):
            value = (-1 if value == "-" else 1) * abs(float(c["DS"]))
        if value is None:
            if key in c:
                del c[key]
            continue
        c[key] = value
    return c


def _with_names(c: Constants, names: Dict[str, Dict[int, str]]) -> Constants:
    """c with the parnames/unames it does not set taken from `names`."""
    if all(c.get(k) or not v for k, v in names.items()):
        return c
    c = c.copy()
    for key, value in names.items():
        if value and not c.get(key):
            c[key] = dict(value)
    return c


def _drop_run_keys(c: Constants) -> Constants:
    c = c.copy()
    for key in NONE_KEYS:
        if key in c:
            del c[key]
    return c


# ============================================================================ solutions

class Sol:
    """One solution with the constants it runs with (AUTO's AUTOSolution).

    ``record``: the s.-file record (None: a start from stpnt, IRS = 0); ``c``: its
    constants; ``diagram``: the records of the diagram it came from (its largest label
    and branch number are where a restart continues)."""

    def __init__(self, record: Optional[Solution], c: Constants,
                 diagram: Sequence[Solution] = ()):
        self.record = record
        self.c = c
        self.diagram = list(diagram)

    def __getattr__(self, name):
        record = self.__dict__.get("record")
        if record is None:
            raise AttributeError(name)
        return getattr(record, name)

    def __repr__(self) -> str:
        if self.record is None:
            return "Sol(start from stpnt)"
        return f"Sol(LAB {self.record.lab}, {self.record.type_name or 'regular'}, BR {self.record.ibr})"

    def __getitem__(self, key):
        r = self.record
        if r is None:
            raise KeyError(key)
        special = {"LAB": r.lab, "Label": r.lab, "TY": r.type_name, "TY name": r.type_name,
                   "Type name": r.type_name, "TY number": r.itp, "BR": r.ibr, "PT": r.ntot}
        if key in special:
            return special[key]
        if isinstance(key, str):
            try:
                return float(r.par[self.c.par_index(key) - 1])
            except (ConstantsError, IndexError):
                pass
        return r[key]

    def load(self, **kw) -> "Sol":
        """A copy with constants changed as ``run(self, **kw)`` would change them."""
        c = self.c
        if "c" in kw or "constants" in kw:
            c = _replace_constants(c, _read_constants(kw.pop("c", None) or kw.pop("constants")))
        c = _set_keywords(c, kw)
        if self.record is not None and not (c.get("IRS") == 0 and "IRS" in kw):
            c["IRS"] = int(self.record.lab)
        record = None if (self.record is None or ("IRS" in kw and kw["IRS"] == 0)) \
            else self.record
        return Sol(record, c, self.diagram)

    def run(self, **kw) -> "DiagramResult":
        return run(self, **kw)


class SolutionList(list):
    """Solutions of an s. file or a diagram, with AUTO's label access."""

    def __call__(self, label=None):
        return select(self, label)

    def load(self, **kw) -> Sol:
        irs = kw.get("IRS")
        if irs is not None and irs != 0:
            return select(self, irs).load(**kw)
        if irs == 0 or not self:
            return Sol(None, self[-1].c if self else Constants()).load(**kw)
        return self[-1].load(**kw)


def select(sols: Sequence[Sol], label):
    """AUTO's getLabel: None -> all; 4 -> label 4; 'HB2' -> the 2nd HB; a list -> those;
    a one-argument function -> the solutions it accepts."""
    if label is None:
        return SolutionList(sols)
    if isinstance(label, (int, np.integer)):
        for s in sols:
            if s.record.lab == int(label):
                return s
        raise KeyError(f"Label {label} not found")
    if isinstance(label, str):
        name = label.rstrip("0123456789")
        if name != label and name:
            n = int(label[len(name):])
            hits = [s for s in sols if s.record.type_name == name]
            if len(hits) >= n >= 1:
                return hits[n - 1]
            raise KeyError(f"Label {label} not found")
        return SolutionList(s for s in sols if s.record.type_name == label)
    if callable(label):
        return SolutionList(s for s in sols if label(s))
    return SolutionList(select(sols, x) for x in label)


# ============================================================================ diagrams

class DiagramResult(Result):
    """A Result that also holds its b./s./d. data (one or several runs) for AUTO's
    label access, +, relabel, merge and save."""

    def __init__(self, result: Optional[Result] = None, *, bif: Bifurcation = None,
                 sols: Sequence[Solution] = (), d_text: str = "",
                 constants: Optional[Constants] = None, record_constants=None):
        base = result or Result(name="diagram", constants=constants or Constants())
        super().__init__(name=base.name, constants=base.constants, points=list(base.points),
                         notes=list(base.notes), kernel=base.kernel, files=dict(base.files),
                         equations=base.equations)
        self.bif = bif if bif is not None else Bifurcation()
        self.sols = SolutionFile(list(sols))
        self.d_text = d_text
        self.record_constants = list(record_constants) if record_constants is not None \
            else [_drop_run_keys(self.constants)] * len(self.sols)

    @classmethod
    def from_files(cls, b: Optional[Path], s: Optional[Path], d: Optional[Path],
                   result: Optional[Result] = None, constants: Optional[Constants] = None):
        bif = aio.read_b(b) if b is not None and Path(b).is_file() else Bifurcation()
        sols = aio.read_s(s) if s is not None and Path(s).is_file() else []
        d_text = Path(d).read_text() if d is not None and Path(d).is_file() else ""
        return cls(result, bif=bif, sols=sols, d_text=d_text, constants=constants)

    # --- AUTO's access
    def solution_list(self) -> SolutionList:
        return SolutionList(Sol(r, c, self.sols) for r, c in zip(self.sols, self.record_constants))

    def __call__(self, label=None):
        return select(self.solution_list(), label)

    def __getitem__(self, key):
        """AUTO's bifDiag indexing: ``x[0]`` is the first branch, ``x['b']`` a column of
        the first branch (by title, 'PAR(i)'/'U(i)' or a parnames/unames name); other
        strings ('HB1', 'UZ2') are the labelled points, as for every Result."""
        if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
            return self.bif[int(key)]
        if isinstance(key, str) and len(self.bif):
            try:
                return self.bif[0][key]
            except KeyError:
                pass
        return super().__getitem__(key)

    def with_names(self) -> "DiagramResult":
        """The parnames/unames of the b. file's header (AUTO writes them there) given to
        the constants and the s. records that lack them, so ``x('UZ1')['b']`` works as
        with AUTO's loadbd; names the constants set win."""
        names = {}
        for key in ("parnames", "unames"):
            names[key] = self.constants.get(key) or next(
                (getattr(br, key) for br in self.bif if getattr(br, key)), {})
        if not any(names.values()):
            return self
        c = self.constants.copy()
        for key, value in names.items():
            if value and not c.get(key):
                c[key] = dict(value)
        self.constants = c
        self.sols = SolutionFile([r.replace(parnames=dict(names["parnames"]),
                                            unames=dict(names["unames"])) for r in self.sols],
                                 path=getattr(self.sols, "path", None))
        self.record_constants = [_with_names(rc, names) for rc in self.record_constants]
        return self

    def load(self, **kw) -> Sol:
        return self.solution_list().load(**kw)

    def __add__(self, other: "DiagramResult") -> "DiagramResult":
        if not isinstance(other, DiagramResult):
            return NotImplemented
        out = DiagramResult(self, bif=Bifurcation(list(self.bif) + list(other.bif)),
                            sols=list(self.sols) + list(other.sols),
                            d_text=self.d_text + other.d_text,
                            record_constants=self.record_constants + other.record_constants)
        first = other.points[:1]
        out.points = self.points + [p.replace(new_branch=True) for p in first] \
            + other.points[1:]
        out.notes = self.notes + other.notes
        out.constants = other.constants
        return out

    def relabel(self) -> "DiagramResult":
        """Labels 1, 2, ... in file order (b. rows, s. records and points alike)."""
        out = _copy.copy(self)
        n = 0
        branches = []
        for br in self.bif:
            lab = br.lab.copy()
            for i in np.nonzero(lab > 0)[0]:
                n += 1
                lab[i] = n
            branches.append(Branch(br.br, br.header, br.columns, br.data, br.pt, br.ty, lab,
                                   parnames=br.parnames, unames=br.unames, icp=br.icp))
        out.bif = Bifurcation(branches)
        out.sols = SolutionFile([r.replace(lab=k + 1) for k, r in enumerate(self.sols)])
        k = 0
        points = []
        for p in self.points:
            if p.lab > 0:
                k += 1
                p = p.replace(lab=k)
            points.append(p)
        out.points = points
        return out

    def merge(self) -> "DiagramResult":
        """Join the two halves of a branch run in both directions from one start (same
        BR, same columns, same first row): the first half reversed, then the second."""
        out = _copy.copy(self)
        merged: List[Branch] = []
        for br in self.bif:
            prev = merged[-1] if merged else None
            if (prev is not None and abs(prev.br) == abs(br.br) and prev.columns == br.columns
                    and len(prev) and len(br) and np.allclose(prev.data[0], br.data[0])):
                data = np.vstack([prev.data[::-1], br.data[1:]])
                pt_sign = np.sign(np.concatenate([prev.pt[::-1], br.pt[1:]]))
                pt = pt_sign * (np.arange(len(data)) + 1)
                merged[-1] = Branch(prev.br, prev.header, prev.columns, data, pt,
                                    np.concatenate([prev.ty[::-1], br.ty[1:]]),
                                    np.concatenate([prev.lab[::-1], br.lab[1:]]),
                                    parnames=prev.parnames, unames=prev.unames, icp=prev.icp)
            else:
                merged.append(br)
        out.bif = Bifurcation(merged)
        return out

    def write(self, outdir, name: Optional[str] = None) -> dict:
        outdir = Path(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
        name = name or self.name
        paths = {k: outdir / f"{k}.{name}" for k in "bsd"}
        aio.write_bifurcation(paths["b"], self.bif)
        aio.write_solutions(paths["s"], self.sols)
        paths["d"].write_text(self.d_text)
        return paths

    def __repr__(self) -> str:
        return (f"DiagramResult({self.name!r}: {len(self.bif)} branch(es), "
                f"labels {[r.lab for r in self.sols]})")


# ============================================================================ the runner

class _Runner:
    """AUTO's global runner: the settings of the last load/run."""

    def __init__(self):
        self.constants = Constants()
        self.solution: Optional[Sol] = None

    def configure(self, data=None, **kw) -> Sol:
        kw = dict(kw)
        e = kw.pop("equation", None) or kw.pop("e", None)
        cfile = kw.pop("constants", None) or kw.pop("c", None)
        sfile = kw.pop("solution", None) or kw.pop("s", None)
        if isinstance(data, str):      # load('x'): c.x, s.x, e='x'
            cfile = cfile or (data if _with_prefix("c", data).is_file() else None)
            sfile = sfile or (data if _with_prefix("s", data).is_file() else None)
            e = e or data
            data = None
        if data is not None:
            if cfile is not None:
                kw["c"] = cfile
            if isinstance(data, Result) and not isinstance(data, DiagramResult):
                # a Result of abhv_auto.run(): its files are its b./s./d. data
                if not data.files:
                    raise ScriptError(f"result {data.name!r} was run without outdir: it has "
                                      "no solution records to restart from")
                data = DiagramResult.from_files(data.files.get("b"), data.files.get("s"),
                                                data.files.get("d"), data)
            if isinstance(data, (DiagramResult, SolutionList)):
                sol = data.load(**kw)
            elif isinstance(data, Sol):
                sol = data.load(**kw)
            else:
                raise ScriptError(f"cannot run from {type(data).__name__}: give a solution "
                                  "(r('HB1')), a result, a solution list or a name")
            if e is not None:
                sol.c["e"] = e
            # AUTO's runner keeps what it last ran with
            self.constants, self.solution = sol.c.copy(), Sol(None, Constants(), sol.diagram)
            return sol
        c = self.constants
        if cfile is not None:
            c = _replace_constants(c, _read_constants(cfile))
        if e is not None:
            _equations_file(e)
            c = c.copy(e=e)
        if sfile is not None:
            path = _with_prefix("s", sfile)
            if not path.is_file():
                raise ScriptError(f"solution file {path} not found (s='{sfile}')")
            self.solution = Sol(None, Constants(), aio.read_s(path))
        c = _set_keywords(c, kw)
        self.constants = c
        records = self.solution.diagram if self.solution is not None else []
        irs = c.get("IRS")
        if irs not in (0, "0", None) and records:
            rec = SolutionFile(records).by_spec(irs)
            return Sol(rec, c.copy(), records)
        return Sol(None, c.copy(), records)

    def run(self, sol: Sol, sv: Optional[str] = None) -> DiagramResult:
        c = sol.c.copy()
        e = c.get("e")
        if not e:
            raise ScriptError("The equation file argument is missing (give e='NAME')")
        equations = _equations_file(e)
        records = list(sol.diagram)
        if sol.record is not None:
            records = [sol.record] + [r for r in records if r is not sol.record]
            c["IRS"] = int(sol.record.lab)
        elif c.get("IRS") not in (0, "0", None) and not records:
            raise RestartError(f"Restart label IRS={c.get('IRS')} not found: no solution "
                               "to restart from (give a solution or s='NAME')")
        out_name = sv or c.get("sv") or None
        if "sv" in c:
            del c["sv"]
        with tempfile.TemporaryDirectory(prefix="abhv-clui-") as tmp:
            res = _engine_run(c, equations, restart=records or None, outdir=tmp,
                              name="run", quiet=True)
            print(res.summary(), end="")
            targets = ({k: Path(f"{k}.{out_name}") for k in "bsd"} if out_name else
                       {"b": Path("fort.7"), "s": Path("fort.8"), "d": Path("fort.9")})
            for k, target in targets.items():
                src = Path(tmp) / f"{k}.run"
                if src.is_file():
                    shutil.copyfile(src, target)
                elif target.exists():
                    target.unlink()
            res.name = out_name or "fort"
            res.files = {k: v.resolve() for k, v in targets.items()}
            return DiagramResult.from_files(targets["b"], targets["s"], targets["d"], res)


_RUNNER = _Runner()


# ============================================================================ commands

def load(data=None, **kw) -> Sol:
    """The solution a run would start from (AUTO's load): load(e='ab', c='ab.1'),
    load('ab') (c.ab, s.ab, e='ab'), load(sol, DS=-0.01), load(result, IRS=3)."""
    return _RUNNER.configure(data, **kw)


def run(data=None, sv: Optional[str] = None, ap: Optional[str] = None, **kw) -> DiagramResult:
    """Run the bundled kernel as AUTO's run() runs AUTO; returns the result."""
    sol = _RUNNER.configure(data, **kw)
    res = _RUNNER.run(sol, sv=sv)
    if ap:
        _append(res, ap)
    return res


def _append(res: DiagramResult, name: str) -> None:
    for k, data in (("b", res.bif), ("s", res.sols)):
        path = Path(f"{k}.{name}")
        old = path.read_text() if path.exists() else ""
        tmp = Path(f"{k}.{name}.new~")
        (aio.write_bifurcation if k == "b" else aio.write_solutions)(tmp, data)
        path.write_text(old + tmp.read_text())
        tmp.unlink()
    d = Path(f"d.{name}")
    d.write_text((d.read_text() if d.exists() else "") + res.d_text)


def save(data, name: Optional[str] = None) -> None:
    """save(result, 'x'): b.x, s.x, d.x; save(solution or list, 'x'): s.x only;
    save('x'): fort.7, fort.8, fort.9 copied to b.x, s.x, d.x."""
    if name is None:
        name = str(data)
        for unit, k in ((7, "b"), (8, "s"), (9, "d")):
            if Path(f"fort.{unit}").exists():
                shutil.copyfile(f"fort.{unit}", f"{k}.{name}")
        return
    if isinstance(data, DiagramResult):
        data.write(Path(name).parent, Path(name).name)
        return
    sols = [data] if isinstance(data, Sol) else list(data)
    aio.write_solutions(_with_prefix("s", name), [s.record for s in sols])


def loadbd(name=None, **kw) -> DiagramResult:
    """The diagram of b.x, s.x, d.x (fort.7/8/9 without a name) as a result."""
    if name is None:
        b, s, d = Path("fort.7"), Path("fort.8"), Path("fort.9")
    else:
        b, s, d = (_with_prefix(k, name) for k in "bsd")
    if not b.is_file() and not s.is_file():
        raise ScriptError(f"neither {b} nor {s} exists")
    c = _read_constants(name) if name and _with_prefix("c", name).is_file() else Constants()
    res = DiagramResult.from_files(b, s, d, constants=c).with_names()
    res.name = str(name or "fort")
    return res


def sl(name=None) -> SolutionList:
    """The solutions of s.x (fort.8 without a name); parnames/unames from c.x, else from
    the header of b.x beside it (fort.7), as ``loadbd('x')()`` has them."""
    path = Path("fort.8") if name is None else _with_prefix("s", name)
    if not path.is_file():
        raise ScriptError(f"solution file {path} not found")
    c = _read_constants(name) if name and _with_prefix("c", name).is_file() else Constants()
    b = Path("fort.7") if name is None else _with_prefix("b", name)
    res = DiagramResult.from_files(None, path, None, constants=c)
    try:   # the names only: a damaged or missing b. file does not stop sl()
        res.bif = aio.read_b(b) if b.is_file() else res.bif
    except (AbhvAutoError, OSError, ValueError):
        pass
    recs = list(res.with_names().sols)
    return SolutionList(Sol(r, rc, recs) for r, rc in zip(recs, res.record_constants))


def _file_op(op: Callable[[DiagramResult], DiagramResult], name1, name2) -> None:
    res = op(loadbd(name1))
    if name2 is None:   # in place, the originals kept as backups (AUTO: b.x~)
        for k in "bsd":
            f = _with_prefix(k, name1)
            if f.exists():
                shutil.copyfile(f, str(f) + "~")
        res.write(Path(str(name1)).parent, Path(str(name1)).name)
    else:
        res.write(Path(str(name2)).parent, Path(str(name2)).name)


def relabel(data=None, name2=None):
    """relabel(result) -> a relabelled copy; relabel('x') relabels b.x/s.x in place;
    relabel('x', 'y') writes the relabelled files as b.y/s.y/d.y."""
    if isinstance(data, (DiagramResult,)):
        return data.relabel()
    if isinstance(data, SolutionList):
        return SolutionList(Sol(s.record.replace(lab=k + 1), s.c, s.diagram)
                            for k, s in enumerate(data))
    _file_op(DiagramResult.relabel, data, name2)
    return None


def merge(data=None, name2=None):
    """merge(result) -> a copy with each two-direction branch joined; merge('x')
    merges b.x in place; merge('x', 'y') writes b.y/s.y/d.y."""
    if isinstance(data, DiagramResult):
        return data.merge()
    _file_op(DiagramResult.merge, data, name2)
    return None


def clean() -> None:
    """Delete fort.*, *.o, *.exe and *.*~ in the current directory (AUTO's cl)."""
    for f in sorted(set(glob.glob("fort.*") + glob.glob("*.o") + glob.glob("*.exe")
                        + glob.glob("*.*~"))):
        os.remove(f)


# AUTO's short names
rl, cl, ld, sv, mb, rn, bd = relabel, clean, load, save, merge, run, loadbd


# ============================================================================ scripts

def namespace() -> Dict[str, Any]:
    """The names a script sees (those of ``from abhv_auto.clui import *``)."""
    module = sys.modules[__name__]
    ns = {"__name__": "__main__", "__builtins__": __builtins__}
    ns.update({k: getattr(module, k) for k in __all__})
    return ns


def run_script(path: Union[str, os.PathLike]) -> Dict[str, Any]:
    """Run an AUTO-style script (Python 3 syntax) in a fresh runner state, in the
    current directory; returns its namespace."""
    global _RUNNER
    path = Path(path)
    try:
        source = path.read_text()
    except OSError as exc:
        raise ScriptError(f"cannot read script {path}: {exc}") from None
    try:
        code = compile(source, str(path), "exec")
    except SyntaxError as exc:
        raise ScriptError(f"{path} line {exc.lineno}: syntax error: {exc.msg} (scripts are "
                          "Python 3: print(...) needs parentheses)") from None
    _RUNNER = _Runner()
    ns = namespace()
    ns["__file__"] = str(path)
    try:
        exec(code, ns)
    except (AbhvAutoError, KeyboardInterrupt, SystemExit, BrokenPipeError):
        raise   # already say what and where (a run's file, key, line); stdout's reader left
    except Exception as exc:  # noqa: BLE001 - the user's own code failed: say where
        raise ScriptError(script_error_text(path, exc)) from exc
    return ns


def script_error_text(path: Path, exc: BaseException) -> str:
    """'ab.auto line 3: ZeroDivisionError: division by zero': the error of a user's
    script at the innermost line of the script in its traceback (a function the script
    defines counts as the script), and the module that raised it when that is ours."""
    name = str(path)
    line, raised_in = None, None
    tb = exc.__traceback__
    while tb is not None:
        frame = tb.tb_frame
        if frame.f_code.co_filename == name:
            line, raised_in = tb.tb_lineno, None
        else:
            raised_in = frame.f_globals.get("__name__")
        tb = tb.tb_next
    where = f"{path} line {line}" if line is not None else f"{path}"
    inside = f" (raised in {raised_in})" if raised_in else ""
    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    return f"{where}: {type(exc).__name__}: {text}{inside}"
