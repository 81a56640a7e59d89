"""Run one constants file as AUTO would: pick the start, run the kernel,
stream b./s./d. files, return a Result.

    res = abhv_auto.run("constants/c.case1a", outdir="out")
    res2 = abhv_auto.run("constants/c.case3a", restart=res, outdir="out")

The Result object is the primary product; the files are its faithful export.
Every point reaches the files as it is accepted, so a run that fails leaves
readable b./s. files up to its last good point (and the exception carries
the partial Result as `.result`).
"""
from __future__ import annotations

import contextlib
import math
import operator
import os
import sys
import time
from pathlib import Path
from typing import Optional, Union

from .lazynp import np

from . import io as aio
from .constants import Constants, effective, parse_constants
from .errors import ArgumentError, ConstantsError, KernelError, MissingFileError, RestartError
from . import isolation
from .inprocess import InProcess
from .kernel import ABK_MX, ABK_OK, KernelRun, solve, status_text
from .outlock import OutputLock, OutputSet
from .record import Factory, Record
from .results import Point, Solution, ty_code
from .runfiles import (Files as _Files, active_icp, name_real_files as _name_real_files,
                       output_dir as _output_dir, rewrite_files as _rewrite_files,
                       write_errors as _write_errors, write_failed as _write_failed)

PathLike = Union[str, os.PathLike]

#: e='NAME' finds NAME plus one of these, in AUTO's order (Fortran before C)
USER_FILE_EXTENSIONS = (".f90", ".f", ".c")


# ---------------------------------------------------------------- the result
class Result(Record):
    """One run of a constants file: every accepted point, the labelled solutions, the files.

    Attributes:
        name: the run's name (``c.NAME`` gives NAME; the files are b./s./d.NAME).
        constants: the `Constants` the run used (file values plus keyword overrides).
        points: every accepted `Point`, in order (labelled ones have ``lab > 0``).
        notes: the kernel's messages as (level, BR, point number, text); level 1 and 2
            are AUTO's notes ("Retrying step", ...), which the d. file also holds.
        kernel: the `KernelRun` (status, message, ``solve_seconds`` = the solver's own
            time, the "Total Time" AUTO would print).
        files: {'b': path, 's': path, 'd': path} when run with ``outdir``, else {}.
        equations: the loaded `Equations` (reuse it: ``run(..., equations=res.equations)``).
        build_seconds: time spent generating/compiling or loading the model library before
            the run (0.0 when the equations were passed in loaded); not part of the run.

    ``print(res)`` gives a short summary (name, points, labels by type, files);
    ``res.summary()`` the AUTO screen table of the labelled points.
    """
    name: str
    constants: Constants
    points: list
    notes: list
    kernel: Optional[KernelRun]
    files: dict
    equations: object
    build_seconds: float
    # the run's effective constants (extended NDIM, NPAR, ISW of loci): the s. records
    effective: Optional[dict]
    FIELDS = ("name", "constants", "points", "notes", "kernel", "files", "equations",
              "build_seconds", "effective")
    DEFAULTS = {"points": Factory(list), "notes": Factory(list), "kernel": None,
                "files": Factory(dict), "equations": None, "build_seconds": 0.0,
                "effective": None}

    # --- views
    @property
    def labelled(self) -> list:
        """The labelled points (``lab > 0``: EP, LP, HB, UZ, BP, ... and NPR's regular
        labels), in the order they were computed."""
        return [p for p in self.points if p.lab > 0]

    @property
    def solutions(self) -> list:
        """The labelled points as s.-file records (`Solution`, what ``s.NAME`` holds):
        ``sol['t']``, ``sol['x']`` (a ``unames`` name or 'U(1)'), ``sol['PAR(2)']``."""
        return [Solution.from_point(p, self.constants, effective=self.effective)
                for p in self.labelled]

    @property
    def sections(self) -> list:
        """Points grouped by branch section (as the b. file groups them)."""
        from .branches import split_branches
        return split_branches(self.points)

    def special(self, type_name: Optional[str] = None) -> list:
        """Labelled points of one type ('LP', 'HB', 'BP', 'UZ', 'EP', ...), in order;
        all labelled points when `type_name` is None."""
        return [p for p in self.labelled
                if type_name is None or p.type_name == type_name]

    def __getitem__(self, key) -> Point:
        """``res[4]``: the point with label 4; ``res['HB1']`` (or ``res['HB']``): the first
        HB point, ``res['UZ2']`` the second UZ.  RestartError when there is none."""
        if isinstance(key, str) and key.isdigit():
            key = int(key)            # res['4']: label 4, as res[4]
        if isinstance(key, str):
            name = key.rstrip("0123456789")
            n = int(key[len(name):] or 1)
            if n < 1:   # AUTO counts labels and types from 1: 'HB0' is no point
                raise RestartError(f"{key!r}: type counts start at 1 ({name}1 is the first "
                                   f"{name} point of run {self.name!r})")
            pts = self.special(name)
            if len(pts) < n:
                raise RestartError(f"no {key} in run {self.name!r}: it has {len(pts)} {name} point(s)")
            return pts[n - 1]
        try:
            lab = operator.index(key)     # an int or numpy integer; never 1.5 -> 1
        except TypeError:
            raise RestartError(f"res[{key!r}]: a point is picked by its label (an int, e.g. "
                               f"res[4]) or its type ('HB1'), not by {type(key).__name__}") from None
        for p in self.labelled:
            if p.lab == lab:
                return p
        raise RestartError(f"label {key} not found in run {self.name!r}; labels: "
                           f"{[p.lab for p in self.labelled]}")

    def point(self, tol: Optional[float] = None, **values) -> Point:
        """The one labelled point with these values, e.g. ``res.point(de=12.5)`` or
        ``res.point(de=8.79, alpha_deg=(-10, 10), TY='UZ')`` (a number within `tol`
        relative, a (lo, hi) range; names of the constants, 'PAR(i)', 'U(i)'):
        engine/selection.py.  PointNotFound when none or several match."""
        from .selection import DEFAULT_TOL, select_point
        return select_point(self.labelled, values, self.constants, where=f"run {self.name!r}",
                            tol=DEFAULT_TOL if tol is None else tol)

    def column(self, name: str, which: str = "max") -> np.ndarray:
        """One quantity along the branch, one value per point (all of `points`).

        `name`: a name declared in the constants (``parnames``/``unames``, e.g. 'b' or 'x'),
        'PAR(i)', 'U(i)' (1-based, as in AUTO), 'PERIOD' (PAR(11)), 'L2-NORM', or a quantity
        a model registered (the vehicle's 'de', 'alpha', 'gamma', ... with angles in deg).
        On periodic branches a state gives its maximum over the orbit (which='max') or its
        minimum (which='min'), as AUTO's b. file does.  KeyError lists the known names.
        A model's registered names apply only to runs of that model (not of a user file)."""
        from .branches import values
        from_model = getattr(self.equations, "params", None) is not None
        return values(self.points, name, which, constants=self.constants, registered=from_model)

    def summary(self) -> str:
        """AUTO's screen table of the labelled points (BR, PT, TY, LAB and the b. columns),
        as the stock AUTO-07p prints it for the same run."""
        return aio.screen_summary(self.points, self.constants)

    def _label_counts(self) -> str:
        counts: dict = {}
        for p in self.labelled:
            key = p.type_name or "regular"
            counts[key] = counts.get(key, 0) + 1
        return ", ".join(f"{n} {k}" for k, n in counts.items()) or "none"

    def __repr__(self) -> str:
        """One line: name, points, sections, the first labels, status."""
        status = "not run" if self.kernel is None else status_text(self.kernel.status, "")
        labels = " ".join(f"{p.type_name or 'lab'}{p.lab}" for p in self.labelled[:12])
        if len(self.labelled) > 12:
            labels += f" ... (+{len(self.labelled) - 12})"
        return (f"<Result {self.name!r}: {len(self.points)} points in {len(self.sections)} "
                f"branch section(s), labels [{labels}], {status}>")

    def __str__(self) -> str:
        """A few lines (``print(res)``): points, labels by type, status, files."""
        lines = [f"run {self.name!r}: {len(self.points)} points, "
                 f"{len(self.sections)} branch section(s)",
                 f"  labels: {self._label_counts()}"
                 + (f" ({' '.join(f'{p.type_name or chr(45)}{p.lab}' for p in self.labelled[:20])}"
                    f"{' ...' if len(self.labelled) > 20 else ''})" if self.labelled else "")]
        if self.kernel is not None:
            lines.append(f"  status: {status_text(self.kernel.status, self.kernel.message)}; "
                         f"solver {self.kernel.solve_seconds:.3g} s")
        if self.files:
            lines.append("  files: " + ", ".join(str(p) for p in self.files.values()))
        lines.append("  (res.summary(): the table of labelled points; res['HB1'], "
                     "res.column('PAR(1)'): points and columns)")
        return "\n".join(lines)

    # --- pandas / xarray / Jupyter views: engine/frames.py and engine/display.py
    def to_dataframe(self):
        """The diagram as a pandas DataFrame, one row a point (frames.diagram_frame)."""
        from .frames import diagram_frame
        return diagram_frame(self)

    def to_xarray(self):
        """The labelled solutions as an xarray Dataset (frames.solutions_dataset)."""
        from .frames import solutions_dataset
        return solutions_dataset(self)

    def plot(self, x=None, y=None, ax=None, **kw):
        """A quick bifurcation diagram (display.plot_diagram); returns the Axes."""
        from .display import plot_diagram
        return plot_diagram(self, x, y, ax=ax, **kw)

    def _repr_html_(self) -> str:
        from .display import result_html
        return result_html(self)

    def solution_file(self):
        """The labelled solutions as an s.-file object (for restarts)."""
        return aio.SolutionFile(self.solutions)

    def write(self, outdir: PathLike, name: Optional[str] = None) -> dict:
        """Export the run as b./s./d. files (same writers as the streaming run)."""
        outdir = Path(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
        name = name or self.name
        with _Files(outdir, name, self.constants, _effective_for(self.constants, None)) as files:
            for p in self.points:
                files.point(p)
            for lvl, ibr, ntot, text in self.notes:
                if lvl >= 1:
                    files.note(ibr, ntot, text)
        return files.paths


def _effective_for(constants: Constants, restart_npar: Optional[int]) -> dict:
    return effective(constants, restart_npar=restart_npar)


# ---------------------------------------------------------------- start selection
def _load_constants(constants, overrides) -> Constants:
    if isinstance(constants, Constants):
        c = constants.copy()
    elif isinstance(constants, dict):
        c = parse_constants("")
        for k, v in constants.items():
            c[k] = v
    else:
        text = str(constants)
        if "\n" not in text and Path(text).exists():
            c = parse_constants(Path(text))
        elif "\n" not in text and "=" not in text:
            raise MissingFileError(f"constants file {text!r} does not exist")
        else:
            c = parse_constants(text)
    for k, v in overrides.items():
        c[k] = v
    return c


def _run_name(constants, name):
    if name:
        return name
    if not isinstance(constants, (Constants, dict)):
        p = Path(str(constants))
        if "\n" not in str(constants) and p.name.startswith("c."):
            return p.name[2:]
    sv = None
    try:
        sv = constants.get("sv") if isinstance(constants, Constants) else None
    except Exception:  # noqa: BLE001
        sv = None
    return sv or "fort"


def _check_run_args(restart, outdir, name=None, timeout=None, writer=None,
                    progress=None) -> None:
    """One-line errors for run()'s own arguments of the wrong type or value (before: a raw
    TypeError, ValueError or AttributeError from deep inside)."""
    from .errors import OutputError
    if outdir is not None and not isinstance(outdir, (str, os.PathLike)):
        raise OutputError(f"outdir={outdir!r}: expected a directory path (a str or "
                          f"os.PathLike), not {type(outdir).__name__}")
    if name is not None and (not isinstance(name, str) or not name or "\x00" in name
                             or "/" in name or name in (".", "..")):
        raise OutputError(f"name={name!r}: expected the run's name, a non-empty str with no "
                          f"'/' or NUL (the files are b.NAME, s.NAME, d.NAME in outdir)")
    if timeout is not None:
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) \
                or not math.isfinite(timeout) and timeout != math.inf:
            raise ArgumentError(f"timeout={timeout!r}: expected seconds (a number) or None")
    if writer is not None and writer not in ("c", "python"):
        raise ArgumentError(f"writer={writer!r}: expected 'c' (the kernel's writer) or "
                            f"'python' (io.py)")
    if progress is not None and not callable(progress):
        raise ArgumentError(f"progress={progress!r}: expected a function called with each "
                             f"accepted Point, or None")
    if restart is None or isinstance(restart, (Result, str, os.PathLike)):
        return
    if isinstance(restart, (list, tuple)):
        for i, r in enumerate(restart):
            if not all(hasattr(r, k) for k in ("lab", "ibr", "par")):
                raise RestartError(f"restart=: item {i} of the list is {type(r).__name__} "
                                   f"{r!r}, not a solution (take them from a Result's "
                                   f".solutions or abhv_auto.read_s)")
        return
    raise RestartError(f"restart={restart!r}: expected an s. file path, a Result or a list of "
                       f"solutions, not {type(restart).__name__}")


def _check_params(params, equations) -> None:
    """params= is the generated ABHV model's (docs/guide.md): with a user equations file
    it would be silently ignored, so it is refused."""
    if params is None or equations is None:
        return
    own = getattr(equations, "params", None)
    if own is not None and (params is own or params == own):
        return   # a loaded ABHV model built with these very parameters
    src = getattr(equations, "source_path", equations)
    what = (f"the loaded model {Path(src).name}" if own is not None
            else "a user equations file given as C text" if "\n" in str(src)
            else f"the user equations file {src}")
    raise ConstantsError(f"params= sets the built-in ABHV model's parameters, but the run uses "
                         f"{what}: pass parameters through its PAR values (e.g. PAR={{2: 1.5}}) "
                         f"or drop the equations file to run the ABHV model")


def _check_ndim(eq, c: Constants, kernel_eff: dict, start, link) -> None:
    """Before the kernel runs: a user file whose stpnt or func does not fit NDIM (writes
    past it, or leaves F(i) unset) is refused naming NDIM, instead of a heap-corruption
    abort or a "singular Jacobian" later.  In the child: the probe runs user code."""
    ndim = int(kernel_eff["NDIM"])
    if start is None or start.width != ndim or not hasattr(eq, "ndim_mismatch"):
        return   # an extended start record (loci): the kernel checks its width
    with link.marking(1):   # abk_routine FUNC: a crash in the probe is func's
        why = eq.ndim_mismatch(ndim, start.u[0], start.par, active_icp(kernel_eff),
                               jac=int(kernel_eff.get("JAC") or 0),
                               npar=int(kernel_eff.get("NPAR") or 0))
    if why:
        raise ConstantsError(why, key="NDIM", line=c.line_of("NDIM"), path=c.path)


def _restart_records(restart) -> tuple:
    """(list of Solution-like records, description) from a path, Result or list."""
    if restart is None:
        return [], ""
    if isinstance(restart, Result):
        return restart.solutions, f"run {restart.name!r}"
    if isinstance(restart, (list, tuple)):
        return list(restart), "the given solutions"
    path = Path(restart)
    if not path.exists():
        raise RestartError(f"restart file {str(path)!r} does not exist")
    return list(aio.read_s(path, _lists=True)), str(path)


def _select(records, irs, where: str):
    if isinstance(irs, str) and irs.strip().lstrip("-").isdigit():
        irs = int(irs)
    if not records:
        raise RestartError(f"IRS={irs!r} needs a restart solution, but none was given "
                           f"(use -s s.NAME or restart=...)")
    if isinstance(irs, int):
        if irs > 0:
            for r in records:
                if r.lab == irs:
                    return r
            raise RestartError(f"Restart label {irs} not found in {where}; labels there: "
                               f"{[r.lab for r in records]}")
        k = -irs
        if k > len(records):
            raise RestartError(f"IRS={irs}: {where} has only {len(records)} records")
        return records[k - 1]
    name = irs.rstrip("0123456789").upper()
    n = int(irs[len(name):] or 1)
    if n < 1:   # AUTO counts from 1 ('HB0' would have been hits[-1], the last HB)
        raise RestartError(f"IRS={irs!r}: type counts start at 1 ({name}1 is the first)")
    hits = [r for r in records if r.type_name == name]
    if len(hits) < n:
        raise RestartError(f"IRS={irs!r}: {where} has {len(hits)} {name} record(s)")
    return hits[n - 1]


def _pick_restart(records, irs, restart_at, c: Constants, where: str):
    """IRS's record, or with `restart_at` the one record with those values."""
    if restart_at is None:
        return _select(records, irs, where)
    from .selection import select_restart
    return select_restart(records, irs, restart_at, c, where)


class _Start(Record):
    t: np.ndarray
    u: np.ndarray
    par: np.ndarray
    itp: int
    ibr: int
    lab: int
    ntst: int
    ncol: int
    icp: Optional[np.ndarray]
    rldot: Optional[np.ndarray]
    udot: Optional[np.ndarray]
    FIELDS = ('t', 'u', 'par', 'itp', 'ibr', 'lab', 'ntst', 'ncol', 'icp', 'rldot', 'udot')
    DEFAULTS = {'itp': 0, 'ibr': 1, 'lab': 0, 'ntst': 0, 'ncol': 0, 'icp': None, 'rldot': None, 'udot': None}

    @property
    def width(self) -> int:
        """Values per t point of the start record (the user's NDIM, or an extended one)."""
        u = self.u
        return u.shape[1] if hasattr(u, "shape") else len(u[0])


def _rows_of(x, ntpl: int) -> list:
    """x (a numpy array or lists) as a list of ntpl rows of floats: a private copy."""
    if hasattr(x, "tolist"):
        return np.asarray(x, float).reshape(ntpl, -1).tolist()
    if ntpl == 1 and x and not isinstance(x[0], (list, tuple)):
        return [[float(v) for v in x]]
    return [[float(v) for v in row] for row in x]


def _flat_of(x) -> list:
    return np.asarray(x, float).ravel().tolist() if hasattr(x, "tolist") else \
        [float(v) for v in x]


def _start_of(rec) -> _Start:
    """A restart record (s.-file Solution, with numpy or list fields) as a _Start of
    plain lists: the kernel takes them as they are, numpy is not needed for a restart."""
    ntpl = len(rec.t)
    return _Start(t=_flat_of(rec.t), u=_rows_of(rec.u, ntpl), par=_flat_of(rec.par),
                  itp=int(rec.itp), ibr=abs(int(rec.ibr)), lab=int(rec.lab),
                  ntst=int(rec.ntst), ncol=int(rec.ncol),
                  icp=None if rec.icp is None else [int(i) for i in _flat_of(rec.icp)],
                  rldot=None if rec.rldot is None else _flat_of(rec.rldot),
                  udot=None if rec.udot is None else _rows_of(rec.udot, ntpl))


def _apply_overrides(start: _Start, c: Constants):
    parov = c.resolved("PAR") if c.get("PAR") else {}
    uov = c.resolved("U") if c.get("U") else {}
    npar_needed = max([len(start.par)] + [int(i) for i in parov])
    if npar_needed > len(start.par):
        if isinstance(start.par, list):
            start.par = start.par + [0.0] * (npar_needed - len(start.par))
        else:
            start.par = np.concatenate([start.par, np.zeros(npar_needed - len(start.par))])
    for i, v in parov.items():
        start.par[int(i) - 1] = float(v)
    for i, v in uov.items():
        if isinstance(start.u, list):     # rows of lists (a stpnt start)
            for row in start.u:
                row[int(i) - 1] = float(v)
        else:
            start.u[:, int(i) - 1] = float(v)


def _equations_from_e(c: Constants, constants, outdir) -> Optional[Path]:
    """AUTO's `e='NAME'`: the user file NAME.f90, NAME.f or NAME.c, looked for beside the constants
    file, in the current directory and in the output directory.  `e='abhv'`
    (or no e) without such a file means the generated ABHV model."""
    e = c.get("e")
    if not e:
        return None
    places = _places(constants, outdir)
    for d in places:
        for ext in USER_FILE_EXTENSIONS:
            f = d / f"{e}{ext}"
            if f.exists():
                return f
    if e == "abhv":
        return None
    raise MissingFileError(f"equations file for e='{e}' not found: looked for "
                            f"{e}{'/'.join(USER_FILE_EXTENSIONS)} in "
                            f"{', '.join(str(d) for d in places)}; pass it with -e")


def _places(constants, outdir) -> list:
    """Where AUTO-style names (e=, dat=) are looked for: beside the constants file, the
    current directory, the output directory."""
    places = []
    if not isinstance(constants, (Constants, dict)) and "\n" not in str(constants):
        places.append(Path(str(constants)).resolve().parent)
    places.append(Path.cwd())
    if outdir is not None:
        places.append(Path(outdir))
    return places


def _periodic_start(eq, c: Constants, constants, outdir, ndim: int) -> _Start:
    """The IRS = 0 start of a periodic run: the dat= table, else stpnt(t) on the mesh."""
    from . import startdata
    ntst, ncol = int(c.get("NTST")), int(c.get("NCOL"))
    dat = c.get("dat")
    if dat:
        path = startdata.find_dat(str(dat), _places(constants, outdir))
        t, u, par, _ = startdata.dat_start(path, eq, ndim, ntst, ncol)
    else:
        t, u, par = startdata.stpnt_orbit(eq, ndim, ntst, ncol)
    return _Start(t=t, u=u, par=par, ntst=ntst, ncol=ncol)


def _check_periodic_start(start: _Start, ips: int) -> None:
    if ips == 2 and start.itp == 0 and len(start.t) > 1 \
            and not (len(start.par) > 10 and start.par[10] > 0):
        raise RestartError("the periodic start needs the period PAR(11) > 0: set it in "
                           "stpnt, in PAR={11: ...} or give dat='NAME' (a table of t, U)")


def _default_model(c: Constants, constants, params, ndim: int):
    """The default model provider's equations (the generated ABHV model) for a run that
    names no equations file; a constants file it cannot serve (e.g. NDIM 2) was most
    likely meant for a user file: say so instead of the provider's bare complaint."""
    from .build import load_equations
    try:
        return load_equations(params=params, ndim=ndim)
    except ValueError as exc:
        raise ConstantsError(
            f"NDIM = {ndim} and no equations file given, so the built-in model was tried: "
            f"{exc}. Pass your problem's C file with -e FILE.c (Python: equations='FILE.c') "
            f"or name it in the constants with e='NAME' (NAME.c beside the file)",
            key="NDIM", line=c.line_of("NDIM"), path=c.path) from None


# ---------------------------------------------------------------- run
def run(constants, equations=None, *, restart=None, outdir: Optional[PathLike] = None,
        name: Optional[str] = None, params=None, quiet: bool = True, progress=None,
        writer: Optional[str] = None, isolate: bool = True, timeout: Optional[float] = None,
        restart_at: Optional[dict] = None, **overrides) -> Result:
    """Run one AUTO constants file with the bundled kernel and return its `Result`.

    constants: a path to a c. file, its text, a `Constants` or a dict of keys.
    equations: a path to an AUTO-style user file (C, or Fortran .f90/.f/.f77; a C
        file may also be given as its source text), or an already loaded
        `Equations` (``res.equations``: no rebuild).  None: the file named by
        ``e='NAME'`` in the constants (NAME.f90, NAME.f or NAME.c beside the
        constants file, in the current directory or in `outdir`), else the default
        model (the generated ABHV model, NDIM 4 or 5, built with `params`).
    restart: where IRS != 0 finds its start: an s. file, a previous Result, or a
        list of solutions; IRS picks the record (a label, 'HB1', or -n).
    restart_at: pick the restart record by its values instead of its position, e.g.
        ``{'de': 12.5, 'alpha_deg': (-10, 10)}`` (engine/selection.py; among IRS's type
        when IRS names one); exactly one labelled record must match, else PointNotFound.
    outdir: write b.NAME, s.NAME, d.NAME there as the points come (NAME: the c.NAME
        file's suffix, or `name`); None writes no files.
    params: the ABHV model's `Parameters` (or a dict of changes) for the default model.
    quiet: False prints AUTO's notes to stderr and the summary table to stdout.
    progress: called with every accepted `Point` as it is computed.
    writer: who writes the files: "c" (the kernel's writer, csrc/output.c; the
        default when the library has it) or "python" (io.py); byte-identical.
    overrides: constants set on top of the file's, e.g. ``DS=-0.01, NMX=50``.

    Raises ConstantsError (names key, line, file), RestartError, BuildError, or
    KernelError when the kernel fails (``.result`` holds the points computed
    before, and the files written so far are kept).  An MX end is not an error:
    see ``res.kernel.status``.

    `isolate` (default True): the kernel and the user's routines run in a
    forked child process (engine/isolation.py), so a segfault, abort() or
    exit() in a user file raises `UserCodeCrash` here instead of killing the
    interpreter, and Ctrl-C stops even a run stuck in user code.  The cost is
    one fork per run (see `make bench`); `isolate=False` runs in-process for
    speed-critical callers that trust their user code (Ctrl-C is then honoured
    at the next accepted point).  `timeout` (seconds): stop a run that takes
    longer and raise `RunTimeout`; in-process at the next accepted point, and a
    run stuck in user code (no point within a second of the timeout, of SIGTERM
    or of a second Ctrl-C) ends the process, since C code cannot be interrupted
    there: the files are saved first, the exit status is 1 (timeout), 143
    (SIGTERM) or 130 (SIGINT).  (Only from the main thread: a run in another
    thread stops at its next point, its process stays.)

    Ctrl-C (or SIGTERM, when the caller has no handler of its own) stops the
    run within a second and raises `RunInterrupted` (a KeyboardInterrupt)
    whose `.result` holds every accepted point; the files are complete up to
    the last of them.  Another live run writing the same files raises
    `OutputBusy`."""
    from .build import load_equations
    from . import limits

    _check_run_args(restart, outdir, name, timeout, writer, progress)
    c = _load_constants(constants, overrides)
    run_name = _run_name(constants, name)
    ndim = int(c.get("NDIM"))
    if equations is None:
        equations = _equations_from_e(c, constants, outdir)
    _check_params(params, equations)
    t_build = time.perf_counter()   # generating/compiling is not the run: timed apart
    if equations is None:
        eq = _default_model(c, constants, params, ndim)
    elif hasattr(equations, "lib") and hasattr(equations, "user"):
        eq = equations
    else:
        eq = load_equations(equations)
    build_seconds = time.perf_counter() - t_build

    irs = c.get("IRS")
    ips = int(c.get("IPS"))
    isw = int(c.get("ISW"))
    records, where = _restart_records(restart)
    fresh_start = False
    if irs not in (0, "0", None) or restart_at is not None:
        rec = _pick_restart(records, irs, restart_at, c, where or "the restart file")
        start = _start_of(rec)
        ty_override = c.get("TY")
        if ty_override:
            start.itp = ty_code(str(ty_override))
        max_br = max(abs(int(r.ibr)) for r in records)
        max_lab = max(int(r.lab) for r in records)
        # AUTO's NEWLAB rules for the branch number
        if isw < 0:
            ibr = max_br + 1
        elif (abs(isw) == 2 or isw == 3) and ips == 2:
            # loci of cycles (ISW = 3: of BPs of cycles): a new branch from a periodic orbit,
            # the same branch from a point of the curve (AUTO-07p's numbering)
            ibr = max_br + 1 if start.width == ndim else start.ibr
        elif abs(isw) == 2 or (ips == 2 and start.itp % 10 == 3):
            ibr = start.lab
        else:
            ibr = start.ibr
        start_labelled = False
        restart_npar = len(start.par)
        restart_npari = int(getattr(rec, "npari", 0) or 0)
        _apply_overrides(start, c)
    else:
        if ips != 2 and c.get("dat"):
            raise RestartError(f"dat='{c.get('dat')}' (starting data) applies to periodic "
                               f"orbits (IPS = 2); IPS = {ips} "
                               + ("boundary-value problems are not supported by the bundled "
                                  "kernel" if ips == 4 else "starts from stpnt"))
        start = None   # from stpnt (or dat=, through it): user code, so built in compute()
        fresh_start = True
        max_br, max_lab, ibr = 0, 0, 1
        start_labelled = True
        restart_npar = None
        restart_npari = 0
    if start is not None:
        _check_periodic_start(start, ips)
    if int(c.get("IBR") or 0) > 0:
        ibr = int(c.get("IBR"))
    lab0 = max_lab
    if int(c.get("LAB") or 0) > 0:
        lab0 = int(c.get("LAB")) - 1
    eff = _effective_for(c, restart_npar)
    kernel_eff = eff
    if (abs(isw) == 2 or isw == 3) and start is not None and ips in (0, 1):
        # fold / Hopf / BP curves: the files show AUTO's extended NDIM (2n+1, 2n+2),
        # the kernel is told the user's NDIM and extends the system itself
        eff = effective(c, restart_npar=restart_npar, restart_itp=start.itp)
        kernel_eff = dict(eff, NDIM=ndim)
    elif (abs(isw) == 2 or isw == 3) and start is not None and ips == 2:
        # LPC / PD / TR curves of cycles: the files show the extended system, the kernel is
        # told the user's NDIM and ISW = 2 (it generates the starting data itself)
        eff = effective(c, restart_npar=restart_npar, restart_itp=start.itp,
                        restart_ndim=start.width, restart_npari=restart_npari)
        kernel_eff = dict(eff, NDIM=ndim, ISW=(3 if isw == 3 else 2) if eff.get("LOCUS_ICP") else isw)
    limits.check_run(c, eff, lab0=lab0, start=start, files=outdir is not None, ibr=ibr)
    slow = limits.slow_run_text(c, eff)
    if slow:
        from . import buildlog
        if buildlog.progress is not None:   # the CLI: one line on stderr
            buildlog.progress(f"warning: {slow}")
        else:
            import warnings
            warnings.warn(slow, limits.LargeRunWarning, stacklevel=2)

    result = Result(name=run_name, constants=c, equations=eq, build_seconds=build_seconds,
                    effective=eff)
    # Who writes the files: the kernel itself (csrc/output.c) or io.py; byte-identical either way.
    from . import cwriter
    if writer is None:
        writer = "c" if cwriter.available(eq.lib) else "python"
    if writer not in ("c", "python"):
        raise ValueError(f"writer={writer!r}: use 'c' or 'python'")
    out = None
    c_output = None
    swap = None
    if outdir is not None:
        out = _output_dir(outdir)
        result.files = {k: out / f"{k}.{run_name}" for k in ("b", "s", "d")}
        # the new files are written under hidden names until the first accepted point:
        # a run refused at its start leaves the previous files as they were (outlock.py)
        swap = OutputSet(result.files)
        if writer == "c":
            c_output = cwriter.COutput(swap.write_paths, c, eff, active_icp(eff))

    def compute(link):
        """Everything that runs user code; in the child when isolated."""
        start_ = start
        if fresh_start:
            with link.marking(isolation.ROUTINE_STPNT):
                if ips == 2:
                    start_ = _periodic_start(eq, c, constants, outdir, ndim)
                else:
                    # plain lists: the kernel takes them without numpy
                    u0, par0 = eq.stpnt_values(0.0, ndim=ndim)
                    start_ = _Start(t=[0.0], par=list(par0), u=[list(u0[:ndim])])
            _apply_overrides(start_, c)
            _check_periodic_start(start_, ips)
        _check_ndim(eq, c, kernel_eff, start_, link)
        files = None
        if out is not None and writer == "python":
            try:
                files = _Files(None, "", c, eff, paths=swap.write_paths)
            except OSError as exc:   # as the kernel's writer reports it (ABK_ERR_IO)
                raise KernelError(-8, f"cannot open {exc.filename or out} for writing: "
                                      f"{exc.strerror or exc}") from None

        def on_point(p: Point):
            if files is not None:
                with _write_errors():
                    files.point(p)
            link.point(p)

        def on_message(level, ibr_, ntot, text):
            # the d. file gets notes only (level >= 1), tagged "NOTE:" by its writer, as the
            # kernel's own writer does; level-0 progress messages stay in result.notes
            if files is not None and level >= 1:
                with _write_errors():
                    files.note(ibr_, ntot, text)
            link.message(level, ibr_, ntot, text)

        # isolated, with no Python writer: the child only ships each point's record (the
        # parent builds the Point), written to the pipe by the kernel itself, which keeps
        # Python off the kernel's clock per point
        pipe = link.point_pipe if files is None else None
        sink = link.point_sink if files is None and pipe is None else None
        try:
            return solve(eq, kernel_eff, start=start_, ibr=ibr, ibr_next=max(max_br, ibr) + 1,
                         lab0=lab0, start_type=start_.itp if start_ is not None else 0,
                         start_labelled=start_labelled, on_point=on_point,
                         on_message=on_message, output=c_output,
                         user_routine=link.routine_ptr, point_sink=sink, point_pipe=pipe)
        finally:
            if files is not None:
                with _write_errors():
                    files.__exit__(None, None, None)

    events: list = []   # points and notes in order, to rebuild the files after a crash

    def on_event(ev):
        events.append(ev)
        if ev[0] == "P":
            if swap is not None and not result.points:
                swap.promote()
            result.points.append(ev[1])
            if progress is not None:
                progress(ev[1])
        else:
            level, ibr_, ntot, text = ev[1]
            result.notes.append(ev[1])
            if not quiet and level >= 1:
                print(f"{ibr_:4d}{ntot:6d} NOTE:{text}", file=sys.stderr)

    what = f"{c.path}, " if getattr(c, "path", None) else ""
    lock = OutputLock(out, run_name, what) if out is not None else contextlib.nullcontext()

    def on_stuck(reason: str):
        """In-process, in the watchdog thread: the run is stuck in user code after a
        timeout or SIGTERM (or a second Ctrl-C), and C code cannot be interrupted in this
        process.  Save the files from the accepted points, say so, end the process."""
        pts = list(events)
        try:
            if swap is not None:
                failed = False
                if swap.promoted:
                    try:
                        _rewrite_files(swap.targets, c, eff, pts)
                    except OSError:   # a full disk: the previous files come back
                        failed = True
                swap.finish(write_failed=failed)
            if out is not None:
                os.unlink(lock.path)
        except Exception:  # noqa: BLE001 - ending anyway; the old files are the fallback
            pass
        n = sum(1 for tag, _ in pts if tag == "P")
        where = (f"{n} accepted points are in {', '.join(str(p) for p in result.files.values())}"
                 if result.files and n else f"{n} points were accepted")
        if reason == "timeout":
            head, code = (f"abhv-auto: error: run {run_name!r} did not finish in {timeout:g} s "
                          f"and is stuck in user code, which an in-process run cannot leave: "
                          f"the process ends"), 1
        else:
            head = (f"abhv-auto: {'terminated' if reason == 'SIGTERM' else 'interrupted'} "
                    f"({reason}) while run {run_name!r} is stuck in user code")
            code = 143 if reason == "SIGTERM" else 130
        try:
            sys.stdout.flush()
        except Exception:  # noqa: BLE001
            pass
        try:
            os.write(2, f"{head}; {where}\n".encode())
        except OSError:
            pass
        os._exit(code)
    outcome = None
    rewrite_failed = False
    with lock, isolation.StopSignals() as stop:
        try:
            if isolate:
                # nothing looks at the points before run() returns unless there is a progress
                # callback or live notes: then they are built once the child has ended
                outcome = isolation.run_isolated(
                    compute, on_event, timeout=timeout, stop=stop,
                    defer=progress is None and quiet,
                    on_first_point=swap.promote if swap is not None else None)
            else:
                outcome = InProcess(on_event, stop, timeout=timeout,
                                    on_stuck=on_stuck).run(compute)
            if outcome.kind in ("crash", "timeout", "interrupted", "callback_error") \
                    and not outcome.files_closed and swap is not None and swap.promoted:
                try:
                    _rewrite_files(swap.targets, c, eff, events)
                except OSError:   # a full disk: the previous files come back
                    rewrite_failed = True
        finally:
            # after the run: freeing the old files' blocks (ext4 with discard) must not
            # contend with the kernel's own writes in the same directory
            if swap is not None:
                swap.finish(write_failed=rewrite_failed or _write_failed(outcome))
        if swap is not None and swap.error is not None:
            from .errors import OutputError
            raise OutputError(f"cannot put the new b./s./d. files in place in {out}: "
                              f"{swap.error.strerror or swap.error}")
    if swap is not None:   # messages name the files, not their hidden names of the run
        _name_real_files(outcome, swap)
    return _finish(result, outcome, run_name, quiet, stop,
                   restored=swap is not None and swap.restored)


def _last_point_text(p) -> str:
    if p is None:
        return "no point was accepted before"
    pars = ", ".join(f"PAR({i}) = {p.par[i - 1]:.10g}" for i in sorted(set(int(i) for i in p.icp))
                     if 0 < i <= len(p.par)) if p.icp is not None and len(p.icp) else \
        f"PAR(1) = {p.par[0]:.10g}"
    return f"the last good point is BR {p.ibr} PT {p.ntot}: {pars}"


def _files_text(result, kept: str = "") -> str:
    if kept:   # the run's files were dropped: the previous ones are where they were
        return f"{len(result.points)} points were accepted{kept}"
    if not result.files:
        return f"{len(result.points)} points are in the partial result"
    return (f"{len(result.points)} points are in {', '.join(str(p) for p in result.files.values())}")


def _finish(result: Result, outcome, run_name: str, quiet: bool, stop,
            restored: bool = False) -> Result:
    from .errors import RunInterrupted, RunTimeout, UserCodeCrash
    last = result.points[-1] if result.points else None
    kept = (f"; the previous b./s./d. files in {result.files['b'].parent} were kept"
            if restored and result.files else "")
    if outcome.kind in ("error", "callback_error"):
        err = outcome.error
        if isinstance(err, BaseException):
            try:
                err.result = result
            except AttributeError:
                pass
            if kept and isinstance(err, KernelError):
                err.args = (str(err) + kept,)
        raise err
    if outcome.kind == "crash":
        src = getattr(result.equations, "source_path", None)
        where = f" of {src.name}" if src is not None else ""
        routine = outcome.routine
        in_what = (f" in {routine}{where}" if routine and routine != "the kernel"
                   else " in the kernel or a library it calls" if routine else "")
        if outcome.signal is not None:
            how = f"was killed by {outcome.signal_name}"
        else:
            how = f"called exit({outcome.exitcode})"
        raise UserCodeCrash(
            f"run {run_name!r}: the user code {how}{in_what}; {_last_point_text(last)}; "
            f"{_files_text(result, kept)}",
            signal=outcome.signal, signal_name=outcome.signal_name, exitcode=outcome.exitcode,
            routine=routine, last_point=last, files=result.files, result=result)
    if outcome.kind == "timeout":
        raise RunTimeout(f"run {run_name!r} did not finish in the time allowed (stopped"
                         f"{' in ' + outcome.routine if outcome.routine else ''}); "
                         f"{_last_point_text(last)}; {_files_text(result, kept)}",
                         files=result.files, result=result, routine=outcome.routine)
    if outcome.kind == "interrupted":
        if isinstance(outcome.value, KernelRun):
            result.kernel = outcome.value
        sig = stop.signal_name or "SIGINT"
        raise RunInterrupted(f"run {run_name!r} stopped by {sig}; {_files_text(result, kept)}",
                             result=result, signal_name=sig)
    kr = outcome.value
    result.kernel = kr
    if not quiet:
        print(result.summary())
    if kr.status not in (ABK_OK, ABK_MX):
        err = KernelError(kr.status, f"run {run_name!r} failed: {status_text(kr.status, kr.message)}"
                          f" ({len(result.points)} points computed before the failure"
                          + (kept if kept else f", kept in {result.files['b'].parent}"
                             if result.files and result.points else "") + ")")
        err.result = result
        raise err
    return result
