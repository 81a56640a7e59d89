"""Result records: kernel points, s. records, b. branches and their collections.

* ``Point``: one accepted point as the kernel reports it (COMMON.md).
* ``Solution``: one record of an s. file; ``SolutionFile`` a list of them
  with AUTO's restart lookups (label, 'HB2', -n).
* ``Branch``: one section of a b. file; ``Bifurcation`` a list of them.
"""
from __future__ import annotations

import math
import re
from typing import Any, Dict, List, Optional, Tuple, Union

from .lazynp import np

from .record import Factory, Record
from .constants import (AE_IPS, Constants, effective as _effective, fortran_mod,
                        parse_spec, ty_code, ty_name)

__all__ = ["Point", "Solution", "SolutionFile", "Branch", "Bifurcation", "point_number",
           "record_rows", "wants_direction", "ty_code", "ty_name"]
from .errors import RestartError


def point_number(ntot: int) -> int:
    """AUTO's printed point number: mod(NTOT-1, 9999)+1."""
    return (int(ntot) - 1) % 9999 + 1


def _nan_fn() -> Dict[str, float]:
    return {k: math.nan for k in ("LP", "BP", "HB", "PD", "TR")}


class Point(Record):
    """One accepted continuation point, as handed over by the kernel.

    Fields (indices into arrays are 0-based: ``par[1]`` is AUTO's PAR(2)):

    * ``par``: PAR(1..NPAR) after the user's pvls; ``par[10]`` is PAR(11), the period
      of a periodic orbit (see ``period``).
    * ``u``: the solution, shape (ntpl, ndim): one row for an equilibrium, the orbit
      at its ntpl = NTST*NCOL+1 mesh times ``t`` (in [0, 1]; times ``period`` for
      seconds) for a periodic solution.  ``udot``: the branch direction, same shape
      (None when not stored); ``rldot``: its parameter part, ``icp`` the free
      parameters (1-based).
    * ``umax``/``umin``: U(i) for equilibria; max/min of U(i) over the orbit for
      periodic solutions (the b. file's MAX U(i)).
    * ``ev``: the stability data, complex: the **eigenvalues** of the Jacobian dF/dU on
      equilibrium branches (IPS = 1), the **Floquet multipliers** on periodic branches
      (IPS = 2; one of them is the trivial multiplier 1).  Empty when not computed.
      ``ev_logabs``: log|multiplier|, finite even when a multiplier overflows.
    * ``stable``: True/False from ``ev`` (the b. file's PT < 0), None when not computed
      (IPS = 0, the first point of an orbit branch started at a Hopf point, ISP = 0).
    * ``itp``/``type_name``: AUTO's type code and its letters ('HB', 'LP', 'UZ', 'EP',
      ...; '' for an unlabelled point, 'RG' for a regular NPR label); ``lab``: the label
      (0 when not labelled).
    * ``ibr``: branch number; ``ntot``: point number on the branch (1-based);
      ``new_branch``: the first point of a new b.-file section; ``ips``, ``ndim``,
      ``ntst``, ``ncol``: the problem's type and sizes.
    * ``measure``: the b. file's second column (L2 norm, or what IPLT chose).
    * d.-file diagnostics: ``nins`` (AUTO's "Stable:" count), ``niter`` (Newton
      iterations), ``ds_next`` (next step size), ``fn`` (test-function values of
      LP, BP, HB, PD, TR and, at Hopf points, 'L1'; NaN when not evaluated).
    * ``locus``: 0 on a one-parameter branch, 2 on a fold curve, 3 on a Hopf curve
      (ISW = 2; ``u`` then holds the extended system's values); ``l1`` and
      ``criticality``: the first Lyapunov coefficient at Hopf points.
    """
    ibr: int
    ntot: int
    stable: Optional[bool]
    itp: int
    lab: int
    new_branch: bool
    ips: int
    ndim: int
    ntst: int
    ncol: int
    t: np.ndarray
    u: np.ndarray
    par: np.ndarray
    icp: np.ndarray
    rldot: Optional[np.ndarray]
    udot: Optional[np.ndarray]
    measure: float
    umax: np.ndarray
    umin: np.ndarray
    ev: np.ndarray
    ev_logabs: Optional[np.ndarray]
    nins: int
    niter: int
    ds_next: float
    fn: Dict[str, float]
    locus: int   # 0 one-parameter branch, 1 BP curve, 2 fold curve, 3 Hopf curve (ISW = 2)
    FIELDS = ('ibr', 'ntot', 'stable', 'itp', 'lab', 'new_branch', 'ips', 'ndim', 'ntst', 'ncol', 't', 'u', 'par', 'icp', 'rldot', 'udot', 'measure', 'umax', 'umin', 'ev', 'ev_logabs', 'nins', 'niter', 'ds_next', 'fn', 'locus')
    DEFAULTS = {"ev": Factory(lambda: np.zeros(0, complex)), "ev_logabs": None, "nins": 0,
                "niter": 0, "ds_next": math.nan, "fn": Factory(_nan_fn), "locus": 0}

    @property
    def l1(self) -> float:
        """First Lyapunov coefficient (Kuznetsov's normalisation) at a Hopf point or
        along a Hopf curve; NaN elsewhere.  Negative: supercritical."""
        return float(self.fn.get("L1", math.nan))

    @property
    def criticality(self) -> str:
        """'supercritical' (l1 < 0), 'subcritical' (l1 > 0) or '' (no l1)."""
        v = self.l1
        return "" if math.isnan(v) else ("supercritical" if v < 0 else "subcritical")

    @property
    def type_name(self) -> str:
        """'BP', 'LP', 'HB', 'UZ', 'EP', 'MX', 'RG', 'PD', 'TR', 'BT', ... or ''."""
        return ty_name(self.itp)

    @property
    def pt_signed(self) -> int:
        """The b. file PT: the point number, negative when stable."""
        n = point_number(self.ntot)
        return -n if self.stable else n

    @property
    def period(self) -> float:
        """PAR(11) (the period for periodic solutions)."""
        return float(self.par[10]) if len(self.par) > 10 else math.nan


def record_rows(ndim: int, ntpl: int, npar: int, nfpr: int, direction: bool) -> int:
    """NROWPR of an s. record (AUTO_FORMATS 5(c))."""
    rows = (ndim // 7 + 1) * ntpl + (npar + 6) // 7
    if direction:
        rows += (nfpr + 19) // 20 + (nfpr + 6) // 7 + ((ndim + 6) // 7) * ntpl
    return rows


def wants_direction(itp: int, iis: int) -> bool:
    """AUTO's IIS rule for writing the direction vector of a labelled point."""
    base = fortran_mod(int(itp), 10)
    if iis <= 0:
        return False
    if iis == 1:
        return base in (1, 5, 6, 7, 8)
    if iis == 2:
        return base not in (0, 4)
    return True


class Solution(Record):
    """One record of an s. file.

    ``u`` and ``udot`` are (ntpl, nar-1); ``icp``/``rldot``/``udot`` are None
    when the record has no direction vector.  ``unames``/``parnames`` are
    only used for name lookups.
    """
    ibr: int
    ntot: int
    itp: int
    lab: int
    nfpr: int
    isw: int
    ntpl: int
    nar: int
    nrowpr: int
    ntst: int
    ncol: int
    npar: int
    npari: int
    ndimu: int
    ips: int
    ipriv: int
    t: np.ndarray
    u: np.ndarray
    icp: Optional[List[int]]
    rldot: Optional[np.ndarray]
    udot: Optional[np.ndarray]
    par: np.ndarray
    unames: Dict[int, str]
    parnames: Dict[int, str]
    FIELDS = ('ibr', 'ntot', 'itp', 'lab', 'nfpr', 'isw', 'ntpl', 'nar', 'nrowpr', 'ntst', 'ncol', 'npar', 'npari', 'ndimu', 'ips', 'ipriv', 't', 'u', 'icp', 'rldot', 'udot', 'par', 'unames', 'parnames')
    DEFAULTS = {"unames": Factory(dict), "parnames": Factory(dict)}

    @property
    def type_name(self) -> str:
        """'HB', 'LP', 'UZ', 'EP', ... (AUTO's letters for ``itp``)."""
        return ty_name(self.itp)

    @property
    def period(self) -> float:
        """PAR(11), the period of a periodic solution (NaN when NPAR < 11)."""
        return float(self.par[10]) if len(self.par) > 10 else math.nan

    @property
    def ndim(self) -> int:
        """Values per t point (the possibly extended dimension)."""
        return self.nar - 1

    @property
    def has_direction(self) -> bool:
        """True when the record stores the branch direction (AUTO's IIS rule)."""
        return self.udot is not None

    def __getitem__(self, key: Union[int, str]) -> Any:
        """'t', a state as 1-based int, 'U(i)' or a unames name -> array over t;
        'PAR(i)' or a parnames name -> the parameter value."""
        if isinstance(key, str):
            s = key.strip()
            if s == "t":
                return self.t
            m = re.match(r"^U\((\d+)\)$", s)
            if m:
                return self._state(int(m.group(1)), key)
            m = re.match(r"^PAR\((\d+)\)$", s)
            if m:
                return float(self.par[int(m.group(1)) - 1])
            for i, nm in self.unames.items():
                if nm == s:
                    return self._state(i, key)
            for i, nm in self.parnames.items():
                if nm == s:
                    return float(self.par[i - 1])
            raise KeyError(f"no state or parameter {key!r} in solution label {self.lab}")
        return self._state(int(key), key)

    def _state(self, i: int, key: Any) -> np.ndarray:
        if not 1 <= i <= self.ndim:
            raise KeyError(f"state {key!r} out of range 1..{self.ndim}")
        return self.u[:, i - 1]

    @classmethod
    def from_point(cls, point: Point, constants: Constants, *,
                   effective: Optional[Dict[str, Any]] = None) -> "Solution":
        """The s. record AUTO writes for a labelled point.

        NPAR is the effective NPAR (``effective`` or ``effective(constants)``); the
        direction vector is stored per the IIS rule when the point has one.
        """
        eff = effective if effective is not None else _effective(constants)
        u = np.atleast_2d(np.asarray(point.u, float))
        ntpl, ndim = u.shape
        ae = point.ips in AE_IPS
        t = np.zeros(1) if ae else np.asarray(point.t, float).reshape(ntpl)
        npar = int(eff["NPAR"])
        par = np.zeros(npar)
        src = np.asarray(point.par, float)[:npar]
        par[:len(src)] = src
        icp = [int(i) for i in np.asarray(point.icp).ravel()]
        direction = (wants_direction(point.itp, int(eff["IIS"]))
                     and point.rldot is not None and point.udot is not None)
        if ae:
            ntst, ncol = (1 if direction else 0), 0
        else:
            ntst, ncol = int(point.ntst), int(point.ncol)
            if ntst == 0:
                direction = False  # readers only look for a direction when NTST > 0
        return cls(
            ibr=abs(int(point.ibr)), ntot=point_number(point.ntot), itp=int(point.itp),
            lab=int(point.lab), nfpr=len(icp), isw=int(eff["ISW"]), ntpl=ntpl,
            nar=ndim + 1, nrowpr=record_rows(ndim, ntpl, npar, len(icp), direction),
            ntst=ntst, ncol=ncol, npar=npar, npari=int(eff.get("NPARI", 0)), ndimu=int(constants.get("NDIM")),
            ips=int(point.ips), ipriv=0, t=t, u=u,
            icp=icp if direction else None,
            rldot=np.asarray(point.rldot, float).ravel() if direction else None,
            udot=np.atleast_2d(np.asarray(point.udot, float)).reshape(ntpl, ndim)
            if direction else None,
            par=par, unames=constants.get("unames"), parnames=constants.get("parnames"))


class SolutionFile(list):
    """The records of an s. file, with AUTO's restart lookups."""

    def __init__(self, records=(), path: Optional[str] = None):
        super().__init__(records)
        self.path = path

    @property
    def _name(self) -> str:
        return str(self.path) if self.path else "the solution file"

    def labels(self) -> List[int]:
        """The records' labels, in file order."""
        return [s.lab for s in self]

    def by_label(self, lab: int) -> Solution:
        """The record with label ``lab``; RestartError if there is none."""
        for s in self:
            if s.lab == lab:
                return s
        raise RestartError(f"Restart label {lab} not found in {self._name}")

    def by_spec(self, spec: Union[int, str]) -> Solution:
        """AUTO's IRS: a label (> 0), -n (the n-th record) or 'HB2' (the 2nd HB)."""
        if isinstance(spec, str):
            s = spec.strip()
            if re.match(r"^[+-]?\d+$", s):
                return self.by_spec(int(s))
            code, count = parse_spec(s)
            if count == 0:   # AUTO counts from 1: 'HB0' names no record
                raise RestartError(f"Restart label {s}: type counts start at 1 "
                                   f"({s.rstrip('0')}1 is the first)")
            count = max(count, 1)
            name = ty_name(code)
            found = [r for r in self if r.type_name == name]
            if len(found) >= count:
                return found[count - 1]
            raise RestartError(f"Restart label {s} not found in {self._name}")
        spec = int(spec)
        if spec > 0:
            return self.by_label(spec)
        if spec < 0:
            if -spec <= len(self):
                return self[-spec - 1]
            raise RestartError(f"Restart record {spec} not found in {self._name} "
                               f"({len(self)} records)")
        raise RestartError("IRS=0 starts from STPNT, not from a solution file")


# --------------------------------------------------------------------------
# b. branches

_PAR_TITLE = re.compile(r"^PAR\((\d+)\)$")
_U_TITLE = re.compile(r"^(MAX |MIN )?U\((\d+)\)$")


class Branch:
    """One section of a b. file.

    ``br``: the BR of its rows (signed as in the file); ``header``: the raw
    header lines (without newline); ``columns``: the titles after LAB;
    ``data``: (n, ncols) floats; ``pt``/``ty``/``lab``: int arrays (PT
    signed); ``parnames``/``unames``/``icp``: read from the header (or
    inherited from the previous section) for name lookups.
    """

    def __init__(self, br: int, header: List[str], columns: List[str], data: np.ndarray,
                 pt: np.ndarray, ty: np.ndarray, lab: np.ndarray, *,
                 parnames: Optional[Dict[int, str]] = None,
                 unames: Optional[Dict[int, str]] = None,
                 icp: Optional[List[int]] = None):
        self.br = int(br)
        self.header = list(header)
        self.columns = list(columns)
        self.data = np.asarray(data, float).reshape(len(pt), len(columns))
        self.pt = np.asarray(pt, int)
        self.ty = np.asarray(ty, int)
        self.lab = np.asarray(lab, int)
        self.parnames = dict(parnames or {})
        self.unames = dict(unames or {})
        self.icp = list(icp) if icp else None

    def __len__(self) -> int:
        """Number of rows (points) in the section."""
        return len(self.pt)

    def __repr__(self) -> str:
        return f"Branch(br={self.br}, points={len(self)}, columns={self.columns})"

    def _column(self, name: Union[int, str]) -> int:
        if isinstance(name, int):
            name = f"PAR({name})"
        s = name.strip()
        if s in self.columns:
            return self.columns.index(s)
        aliases: List[str] = []
        m = _PAR_TITLE.match(s)
        par_idx = int(m.group(1)) if m else None
        if par_idx is None:
            for i, nm in self.parnames.items():
                if nm == s:
                    par_idx = i
        if par_idx is not None:
            aliases += [f"PAR({par_idx})"]
            if par_idx in self.parnames:
                aliases.append(self.parnames[par_idx])
            if par_idx == 11:
                aliases.append("PERIOD")
        m = _U_TITLE.match(s)
        prefix, u_idx = (m.group(1) or "", int(m.group(2))) if m else ("", None)
        if u_idx is None:
            for i, nm in self.unames.items():
                for pre in ("", "MAX ", "MIN "):
                    if pre + nm == s:
                        prefix, u_idx = pre, i
        if u_idx is not None:
            names = [f"U({u_idx})"] + ([self.unames[u_idx]] if u_idx in self.unames else [])
            pres = [prefix] if prefix else ["", "MAX ", "MIN "]
            aliases += [p + n for p in pres for n in names]
        for a in aliases:
            if a in self.columns:
                return self.columns.index(a)
        raise KeyError(f"no column {name!r} in branch {self.br} (columns: {self.columns})")

    def __getitem__(self, name: Union[int, str]) -> np.ndarray:
        """A column by title ('PAR(1)', 'L2-NORM', 'MAX U(1)', 'PERIOD', user
        names), by 'PAR(i)'/'U(i)' or a parnames/unames name; also 'BR',
        'PT', 'TY', 'LAB'."""
        if isinstance(name, str) and name.strip() in ("PT", "TY", "LAB", "BR"):
            s = name.strip()
            if s == "BR":
                return np.full(len(self), self.br)
            return {"PT": self.pt, "TY": self.ty, "LAB": self.lab}[s]
        return self.data[:, self._column(name)]

    @property
    def stable(self) -> np.ndarray:
        """True where PT < 0 (AUTO's stability sign)."""
        return self.pt < 0

    def stability(self) -> List[int]:
        """Signed 1-based end indices of the runs of equal stability
        (negative = stable), like AUTO's parseB: ab run 1 -> [-33, 90, -92]."""
        out: List[int] = []
        stab = self.stable
        for i in range(len(stab)):
            if i == len(stab) - 1 or stab[i + 1] != stab[i]:
                out.append(-(i + 1) if stab[i] else i + 1)
        return out

    def labels(self) -> List[Tuple[int, str, int]]:
        """(row index, type name, label) of the labelled rows."""
        return [(int(i), ty_name(self.ty[i]), int(self.lab[i]))
                for i in np.nonzero(self.lab)[0]]


class Bifurcation(list):
    """The branches (sections) of a b. file."""

    def __init__(self, branches=(), path: Optional[str] = None):
        super().__init__(branches)
        self.path = path

    def labels(self) -> List[Tuple[int, int, str, int]]:
        """(branch index, row index, type name, label) over all branches."""
        return [(b, i, name, lab) for b, br in enumerate(self) for i, name, lab in br.labels()]

    def by_label(self, lab: int) -> Tuple[Branch, int]:
        """(branch, row index) of label ``lab``."""
        for br in self:
            rows = np.nonzero(br.lab == lab)[0]
            if len(rows):
                return br, int(rows[0])
        raise KeyError(f"label {lab} not found in {self.path or 'the bifurcation diagram'}")

    def by_type(self, name: str) -> List[Tuple[Branch, int]]:
        """All (branch, row index) whose type is ``name`` ('HB', 'LP', ...)."""
        return [(br, i) for br in self for i, nm, _ in br.labels() if nm == name]
