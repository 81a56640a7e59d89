"""Labelled points chosen by the values they mean, not by their position.

AUTO's IRS = 'UZ1' picks the first UZ point of the restart file, whatever it is.
When the branch runs differently (a perturbed model whose start lies on the
other side of a UZR value), the first UZ is another point and a restart from it
silently computes something else.  A selection by value names what is meant:

    res.point(de=12.5, alpha_deg=(-10, 10))     # the one labelled point there
    run("c.case2a", restart=res, restart_at={"de": 12.5, "alpha_deg": (-10, 10)})

Criteria: a parameter name (``parnames``, 'PAR(i)', 'PERIOD') or a state name
(``unames``, 'U(i)'; equilibria: its value, periodic: not allowed) mapped to a
number (matched within ``tol`` relative to max(1, |value|)) or to a (lo, hi)
range (inclusive); 'TY' to the type letters ('UZ', 'HB', ...).  Exactly one
labelled point must match: none or several is a `PointNotFound` naming what
was asked and what the run has.
"""
from __future__ import annotations

import math
from typing import Any, Dict, Iterable, Sequence

from .errors import RestartError

__all__ = ["PointNotFound", "select_point", "select_restart", "check_criteria",
           "describe_criteria", "DEFAULT_TOL"]

#: a number criterion matches within DEFAULT_TOL * max(1, |value|): UZ points are located
#: to the kernel's EPSS-scaled precision, far below this; s. files keep 10+ digits
DEFAULT_TOL = 1e-6


class PointNotFound(RestartError):
    """No labelled point, or more than one, matches a selection by value."""


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _criterion(name: str, want: Any, where: str):
    """('ty', letters) | ('eq', value) | ('in', lo, hi), checked."""
    if name == "TY":
        if not isinstance(want, str) or not want.strip():
            raise RestartError(f"{where}: TY must be type letters such as 'UZ', not {want!r}")
        return ("ty", want.strip().upper())
    if _number(want):
        return ("eq", float(want))
    if (isinstance(want, (list, tuple)) and len(want) == 2 and all(_number(v) for v in want)
            and want[0] <= want[1]):
        return ("in", float(want[0]), float(want[1]))
    raise RestartError(f"{where}: the value of {name!r} must be a finite number or a "
                       f"(lo, hi) range with lo <= hi, not {want!r}")


def describe_criteria(criteria: Dict[str, Any]) -> str:
    """'de = 12.5, alpha_deg in [-10, 10]'."""
    out = []
    for name, want in criteria.items():
        if isinstance(want, (list, tuple)):
            out.append(f"{name} in [{want[0]:g}, {want[1]:g}]")
        elif isinstance(want, str):
            out.append(f"{name} = {want}")
        else:
            out.append(f"{name} = {want:g}")
    return ", ".join(out)


def _getter(name: str, constants, where: str):
    """A function record -> value for a parameter or state name."""
    from .errors import ConstantsError
    try:
        i = constants.par_index(name)
        return lambda r: float(r.par[i - 1]) if i <= len(r.par) else math.nan
    except ConstantsError:
        pass
    try:
        j = constants.u_index(name)
    except ConstantsError:
        pars = dict(constants.get("parnames") or {})
        us = dict(constants.get("unames") or {})
        raise RestartError(f"{where}: {name!r} is neither a parameter (PAR(i)"
                           + (f", {', '.join(pars.values())}" if pars else "")
                           + ") nor a state (U(i)" + (f", {', '.join(us.values())}" if us else "")
                           + ")") from None

    def state(r):
        rows = r.u if getattr(r.u, "ndim", 2) == 2 else [r.u]
        if len(rows) != 1:
            raise RestartError(f"{where}: the state {name!r} selects among equilibria only "
                               f"(label {r.lab} is a periodic solution): use a parameter")
        row = rows[0]
        return float(row[j - 1]) if j <= len(row) else math.nan
    return state


def check_criteria(criteria: Dict[str, Any], constants, where: str) -> list:
    """[(name, kind, getter)] for `criteria`; RestartError naming a bad name or value
    (so a study can check its selections before anything runs)."""
    if not isinstance(criteria, dict) or not criteria:
        raise RestartError(f"{where}: a selection by value needs criteria such as "
                           "{'de': 12.5}, not " + repr(criteria))
    checks = []
    for name, want in criteria.items():
        if not isinstance(name, str):
            raise RestartError(f"{where}: criterion names are strings, not {name!r}")
        kind = _criterion(name, want, where)
        get = None if kind[0] == "ty" else _getter(name, constants, where)
        checks.append((name, kind, get))
    return checks


def _label(r) -> str:
    return f"{r.type_name}{r.lab}"


def select_point(records: Sequence[Any], criteria: Dict[str, Any], constants, *,
                 where: str = "the run", tol: float = DEFAULT_TOL):
    """The one labelled record (Point or s.-file Solution) of `records` that meets
    `criteria` (see the module docstring); PointNotFound otherwise."""
    if not (_number(tol) and tol >= 0):
        raise RestartError(f"{where}: tol must be a number >= 0, not {tol!r}")
    checks = check_criteria(criteria, constants, where)
    shown = [(name, get) for name, _kind, get in checks if get is not None]
    labelled = [r for r in records if int(r.lab) > 0]

    def ok(r) -> bool:
        for _name, kind, get in checks:
            if kind[0] == "ty":
                if r.type_name != kind[1]:
                    return False
                continue
            v = get(r)
            if kind[0] == "eq":
                if not abs(v - kind[1]) <= tol * max(1.0, abs(kind[1])):
                    return False
            elif not kind[1] <= v <= kind[2]:
                return False
        return True

    hits = [r for r in labelled if ok(r)]
    if len(hits) == 1:
        return hits[0]
    want = describe_criteria(criteria)

    def listing(rs: Iterable[Any], limit: int = 10) -> str:
        rs = list(rs)
        text = "; ".join(_label(r) + (" (" + ", ".join(f"{n} {g(r):.6g}" for n, g in shown) + ")"
                                      if shown else "") for r in rs[:limit])
        return text + (f"; ... {len(rs) - limit} more" if len(rs) > limit else "")

    if not hits:
        raise PointNotFound(f"no labelled point of {where} has {want}"
                            + (f"; its labelled points: {listing(labelled)}" if labelled
                               else ": it has no labelled points"))
    raise PointNotFound(f"{len(hits)} labelled points of {where} have {want}: "
                        f"{listing(hits)}; add a criterion (e.g. a range of another "
                        "parameter) that tells them apart")


def select_restart(records: Sequence[Any], irs: Any, criteria: Dict[str, Any], constants,
                   where: str, tol: float = DEFAULT_TOL):
    """The restart record for ``run(..., restart_at=criteria)``: chosen by value among the
    restart's records, of IRS's type when IRS names one ('UZ1' -> among the UZ points:
    the value replaces the position)."""
    if not records:
        raise RestartError(f"restart_at={criteria!r} needs a restart solution, but none was "
                           "given (restart=a Result, an s. file or solutions)")
    crit = dict(criteria) if isinstance(criteria, dict) else criteria
    if (isinstance(crit, dict) and isinstance(irs, str) and irs.strip()
            and not irs.strip().lstrip("-").isdigit() and "TY" not in crit):
        crit = {"TY": irs.strip().rstrip("0123456789").upper(), **crit}
    return select_point(records, crit, constants, where=where, tol=tol)
