"""Case 4: level and climbing flight by Extended Bifurcation Analysis (EBA).

Step 1 appends a constraint and the input it frees to the trim equations (constraints.py)
and continues the augmented system: for gamma = gamma_c with phi freed (MODEL.md's NDIM = 5
problem, constants/c.case4a, c.case4b) the continuation in delta_e gives the schedule
phi = p1(delta_e) of trims that meet the constraint, with Mach and alpha along it.

Step 2 continues the ORIGINAL 4-state system in delta_e with phi = p1(delta_e) compiled
into the C model as a cubic spline through step-1 points (constants/c.case4s2a,
c.case4s2b): the labelled ones and as many more as make the spline reproduce all of them.  Its eigenvalues are the flight-dynamic stability of the trims (the
eigenvalues of the augmented 5x5 Jacobian of step 1 have no dynamic meaning, which is why
step 1 runs with ISP = 0); at the spline's nodes step 2 must give step 1's trims back.

Every continuation runs on the bundled kernel through `runner.run`.  A target gamma_c other
than 0 is reached first by continuing in PAR(3) = gamma_c at the nominal delta_e; a
constraint that cannot be met there (a climb steeper than the thrust available, phi above
its limit; a descent that needs less than zero fuel) raises ConstraintError naming it.
Along step 1 the same limits end the branch (UZSTOP on phi), with a message saying where
the constraint stops being achievable.

    res = level_flight(gamma_c=0.0, outdir="out")        # steps 1 and 2 + checks
    print(res.summary()); res.figures                     # after make_figures(res, "out")
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..engine.constants import Constants, parse_constants
from ..vehicle.constraints import (FREED_LIMITS, Constraint, ConstraintError, FlightPathAngle,
                          as_constraints, augmented_names, freed_value, is_ndim5_contract)
from ..engine.errors import KernelError
from ..vehicle.model import NOMINAL_TRIM, Parameters, PhiSchedule
# the optimal combination lives in eba_optimum.py (re-exported here for older callers)
from .eba_optimum import OPTIMAL_SCALE, OptimalPoint, best_inside_envelope, optimal_combination

__all__ = ["EBAResult", "ConstrainedRun", "RetraceCheck", "OptimalPoint", "level_flight",
           "constrained_branches", "constraint_equations", "schedule_from", "step2",
           "check_retrace", "optimal_combination", "best_inside_envelope", "make_figures", "run_case4", "eba_cli",
           "step2_equations_c"]

DEG = 180.0 / math.pi
#: PAR indices (1-based) of the outputs that hold the inputs at every point.
_OUTPUT_PAR = {"phi": 7, "de": 10}
#: Default continuation ranges (RL0, RL1) when a constraint target is the parameter.
TARGET_RANGES = {"gamma_c": (-90.0, 90.0), "Ma_c": (1.0, 30.0), "alpha_c": (-30.0, 30.0)}
_LIMIT_HINT = {("phi", "hi"): "more thrust than phi = {v:g} gives (the thrust available)",
               ("phi", "lo"): "phi < {v:g}: less than zero fuel (steeper than the engine-idle "
                              "glide)",
               ("de", "hi"): "an elevator deflection beyond {v:g} deg",
               ("de", "lo"): "an elevator deflection below {v:g} deg"}


_INPUT_TEXT = {"de": "delta_e", "phi": "phi"}


def constants_dir() -> Path:
    """The shipped constants files (constants/ beside src/)."""
    return Path(__file__).resolve().parents[3] / "constants"


# ---------------------------------------------------------------------------
# the augmented problem as runs

def constraint_equations(constraints: Sequence[Constraint], params: Optional[Parameters] = None):
    """The loaded library of the augmented problem.

    gamma = gamma_c freeing phi is the contract's NDIM 5 problem: the default generated
    file (the one every constants file with NDIM = 5 runs).  Any other set of constraints
    gets its own generated file (cached by content).
    """
    from ..vehicle.equations import load_equations
    from ..vehicle.codegen import generate_c
    cs = as_constraints(constraints)
    if is_ndim5_contract(cs):
        return load_equations(params=params, ndim=5)
    eq = load_equations(generate_c(params, constraints=cs), ndim=4 + len(cs))
    eq.params = params if params is not None else Parameters.default()
    return eq


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _limits_for(constraints: Sequence[Constraint], limits: Optional[Dict[str, Tuple[float, float]]]
                ) -> Dict[str, Tuple[float, float]]:
    out = {}
    for c in constraints:
        lo, hi = (limits or {}).get(c.frees, FREED_LIMITS[c.frees])
        if not lo < hi:
            raise ConstraintError(f"{c}: the limits of {c.frees} must satisfy lo < hi, got "
                                  f"({lo}, {hi})", c)
        out[c.frees] = (float(lo), float(hi))
    return out


def _uzstop(limits: Dict[str, Tuple[float, float]]) -> Dict[str, List[float]]:
    return {_parname(name): [lo, hi] for name, (lo, hi) in limits.items()}


def _merge_uzstop(c: Constants, limits: Dict[str, Tuple[float, float]]) -> dict:
    """c's UZSTOP with the limits of the freed inputs put in (replacing c's own)."""
    mine = {_OUTPUT_PAR[n] for n in limits}
    out = {k: v for k, v in dict(c.get("UZSTOP")).items() if c.par_index(k) not in mine}
    out.update(_uzstop(limits))
    return out


def _parname(freed: str) -> str:
    return {"phi": "phi_out", "de": "de_out"}[freed]


def _generic_constants(constraints: Sequence[Constraint], icp: Sequence[str]) -> Constants:
    """Constants text for an augmented problem without a shipped file (the numerics of
    constants/c.case4a; the caller sets ICP direction, ranges, UZR and UZSTOP)."""
    cs = as_constraints(constraints)
    unames, parnames = augmented_names(cs)
    text = (f"e = 'abhv'\nparnames = {parnames!r}\nunames = {unames!r}\n"
            f"NDIM = {4 + len(cs)}, IPS = 1, IRS = 0, ILP = 1, ISP = 0, ISW = 1, MXBF = 10\n"
            f"ICP = {list(icp)!r}\n"
            "NMX = 1000, NPR = 0, RL0 = -10.0, RL1 = 40.0, A0 = 0.0, A1 = 1000.0\n"
            "DS = 0.01, DSMIN = 1e-05, DSMAX = 0.2, IADS = 1\n"
            "EPSL = 1e-08, EPSU = 1e-08, EPSS = 1e-07\n"
            "ITMX = 8, ITNW = 7, NWTN = 3, JAC = 1, NPAR = 12\n")
    return parse_constants(text)


def _run(constants, equations, name: str, outdir, restart=None, **overrides):
    """runner.run with the run's name in any kernel failure."""
    from ..engine.runner import run
    try:
        return run(constants, equations, restart=restart, outdir=outdir, name=name, **overrides)
    except KernelError as exc:
        raise KernelError(exc.status, f"EBA run {name!r}: {exc.message}") from exc


def _limit_hit(p, constraints, limits) -> Optional[Tuple[str, str, float]]:
    """(input, 'lo'|'hi', limit) when point p sits on a limit of a freed input."""
    for name, (lo, hi) in limits.items():
        v = freed_value(constraints, name, p.u[0], p.par)
        for side, lim in (("lo", lo), ("hi", hi)):
            if abs(v - lim) <= 1e-7 * max(1.0, abs(lim)):
                return name, side, lim
    return None


def _describe_end(res, constraints, limits, parameter: str) -> str:
    """Why a constrained branch ended, in words."""
    p = res.points[-1]
    where = _at(constraints, [parameter] + [n for n in limits if n != parameter], p)
    hit = _limit_hit(p, constraints, limits) if p.type_name == "UZ" else None
    text = " and ".join(str(c) if c.target_name != parameter else
                        f"{type(c).__name__}({c.quantity} = {parameter}, frees {c.frees})"
                        for c in constraints)
    if hit is not None:
        name, side, lim = hit
        return (f"{res.name}: branch ends at {where}: beyond it {text} cannot be met, it would "
                f"need {_LIMIT_HINT[(name, side)].format(v=lim)}")
    if p.type_name == "MX":
        return f"{res.name}: branch ends at {where}: no convergence (MX)"
    c = res.constants
    x = _input_or_par(constraints, parameter, p)
    stops = c.resolved("UZSTOP").get(c.par_index(parameter), [])
    if p.type_name == "UZ" and any(abs(x - v) < 1e-6 * max(1.0, abs(v))
                                   for v in np.atleast_1d(stops)):
        return (f"{res.name}: branch ends at {where}: the end of the requested "
                f"{_INPUT_TEXT.get(parameter, parameter)} range")
    rl0, rl1 = float(c.get("RL0")), float(c.get("RL1"))
    if x <= rl0 + 1e-6 * max(1.0, abs(rl0)) or x >= rl1 - 1e-6 * max(1.0, abs(rl1)):
        return (f"{res.name}: branch ends at {where}: the end of the "
                f"{_INPUT_TEXT.get(parameter, parameter)} range (RL0/RL1)")
    if len(res.points) >= int(c.get("NMX")):
        return f"{res.name}: branch ends at {where}: NMX = {c.get('NMX')} points computed"
    return f"{res.name}: branch ends at {where} ({p.type_name or 'regular point'})"


def _at(constraints, names: Sequence[str], p) -> str:
    """'delta_e = 7.92 deg, phi = 1.5' for the inputs/targets `names` at point p."""
    units = {"de": " deg", "gamma_c": " deg", "alpha_c": " deg"}
    return ", ".join(f"{_INPUT_TEXT.get(n, n)} = {_fmt(_input_or_par(constraints, n, p))}"
                     f"{units.get(n, '')}" for n in names)


def _input_or_par(constraints, name: str, p) -> float:
    """An input ('de', 'phi') or a parnames name ('gamma_c', ...) at point p."""
    if name in ("de", "phi"):
        return freed_value(constraints, name, p.u[0], p.par)
    from ..vehicle.constraints import TARGET_PARNAMES
    index = {v: k for k, v in TARGET_PARNAMES.items()}[name]
    return float(p.par[index - 1])


@dataclass
class ConstrainedRun:
    """Step 1 of EBA: the constrained branches from one start, both directions.

    results: {'a': Result (decreasing parameter), 'b': Result (increasing)};
    approach: the Result of the continuation in the constraint targets that reached the
    start (None when the nominal trim already meets every constraint);
    ends: one sentence per branch saying why it ended.
    """

    constraints: Tuple[Constraint, ...]
    parameter: str
    limits: Dict[str, Tuple[float, float]]
    results: Dict[str, object]
    approach: Optional[object] = None
    ends: List[str] = field(default_factory=list)
    equations: object = None

    def values(self, name: str, direction: Optional[str] = None) -> np.ndarray:
        """'de', 'phi' (inputs), 'Ma', 'alpha', 'theta' [deg], 'gamma' [deg] along the
        branch; both directions joined in increasing parameter order by default."""
        return _values(self.constraints, self._points(direction), name)

    def _points(self, direction: Optional[str]) -> list:
        if direction is not None:
            return list(self.results[direction].points)
        return list(reversed(self.results["a"].points)) + list(self.results["b"].points[1:])


def _values(constraints, points, name: str) -> np.ndarray:
    if name in ("de", "phi"):
        return np.array([freed_value(constraints, name, p.u[0], p.par) for p in points])
    col = {"Ma": (0, 1.0), "alpha": (1, DEG), "theta": (2, DEG), "Q": (3, DEG)}
    if name in col:
        i, s = col[name]
        return np.array([p.u[0, i] * s for p in points])
    if name == "gamma":
        return np.array([(p.u[0, 2] - p.u[0, 1]) * DEG for p in points])
    return np.array([_input_or_par(constraints, name, p) for p in points])


def _approach(constraints, equations, limits, name: str, outdir, base: Constants):
    """Continue in the constraint targets, one after the other, from the nominal trim
    (where stpnt puts every target at its nominal value) to the requested targets.
    Returns (Result, label of the start) or (None, 0) when nothing has to move."""
    res, label = None, 0
    for c in constraints:
        start = c.nominal_target() if res is None else float(res[label].par[c.target_index - 1])
        if abs(c.target - start) <= 1e-12 * max(1.0, abs(c.target)):
            continue
        lo, hi = sorted((start, c.target))
        span = hi - lo
        uzstop = _uzstop(limits)
        uzstop[c.target_name] = [c.target]
        icp = [c.target_name] + [_parname(n) for n in limits] + ["gamma"]
        ov = dict(IRS=label if res is not None else 0, ICP=icp, ISP=0, ILP=1, STOP=["LP1"],
                  RL0=lo - 0.1 * span - 1.0, RL1=hi + 0.1 * span + 1.0,
                  DS=math.copysign(0.01, c.target - start), DSMAX=max(0.2, span / 20.0),
                  NMX=2000, UZR={}, UZSTOP=uzstop)
        res = _run(base, equations, f"{name}h{c.target_index}", outdir, restart=res, **ov)
        last = res.points[-1]
        reached = float(last.par[c.target_index - 1])
        if last.type_name == "UZ" and abs(reached - c.target) <= 1e-7 * max(1.0, abs(c.target)):
            label = last.lab
            continue
        text = f"{c} cannot be met"
        fixed = _at(constraints, [n for n in ("de", "phi") if n not in limits], last) or \
            "the nominal trim's inputs"
        hit = _limit_hit(last, constraints, limits) if last.type_name == "UZ" else None
        unit = "" if c.unit == "-" else f" {c.unit}"
        if hit is not None:
            name_, side, lim = hit
            raise ConstraintError(
                f"{text} at {fixed}: it needs {_LIMIT_HINT[(name_, side)].format(v=lim)}; the "
                f"nearest achievable there is {c.target_name} = {reached:.6g}{unit}, with "
                f"{name_} = {lim:g}", c)
        if any(p.type_name == "LP" for p in res.labelled):
            lp = next(p for p in res.labelled if p.type_name == "LP")
            raise ConstraintError(
                f"{text} at {fixed}: the trims turn back at {c.target_name} = "
                f"{float(lp.par[c.target_index - 1]):.6g}{unit} (a fold), there is none beyond", c)
        raise ConstraintError(f"{text} at {fixed}: the continuation in {c.target_name} stopped "
                              f"at {reached:.6g}{unit} ({last.type_name or 'no convergence'})", c)
    return res, label


def constrained_branches(constraints: Sequence[Constraint], *, parameter: Optional[str] = None,
                         params: Optional[Parameters] = None,
                         limits: Optional[Dict[str, Tuple[float, float]]] = None,
                         uzr: Optional[Dict[str, Sequence[float]]] = None,
                         outdir=None, name: str = "constrained",
                         base: Optional[Dict[str, Constants]] = None,
                         rl: Optional[Tuple[float, float]] = None) -> ConstrainedRun:
    """EBA step 1 for any constraints: reach their targets, then continue the augmented
    system in `parameter` both ways.

    parameter: the input that stays a parameter ('de' or 'phi'; default: the one no
    constraint frees) or a target name ('gamma_c', 'Ma_c', 'alpha_c').
    limits: {freed input: (lo, hi)} (default FREED_LIMITS): the branch ends there.
    uzr: {'a': [...], 'b': [...]}: UZR values of `parameter` per direction.
    base: {'a': Constants, 'b': Constants} to run (default: generated numerics); the
    shipped c.case4a/b for level flight.  Runs are named name+'a', name+'b'.
    rl: (RL0, RL1) of the generated constants (default: the parameter's limits for an
    input, TARGET_RANGES for a target).
    """
    cs = as_constraints(constraints)
    freed = {c.frees for c in cs}
    if parameter is None:
        free = [n for n in ("de", "phi") if n not in freed]
        if not free:
            raise ConstraintError("both inputs are freed by " + " and ".join(map(str, cs))
                                  + ": give parameter= (a target such as 'gamma_c')")
        parameter = free[0]
    if parameter in freed:
        raise ConstraintError(f"{parameter} is freed by a constraint; it cannot also be the "
                              "continuation parameter")
    lim = _limits_for(cs, limits)
    if rl is None:
        rl = (limits or {}).get(parameter, FREED_LIMITS.get(parameter, TARGET_RANGES.get(parameter)))
        if rl is None:
            raise ConstraintError(f"unknown continuation parameter {parameter!r}: use 'de', 'phi' "
                                  f"or one of {sorted(TARGET_RANGES)}")
    eq = constraint_equations(cs, params)
    icp = [parameter] + [_parname(n) for n in sorted(freed)] + ["gamma"]
    generated = base is None
    if generated:
        generic = _generic_constants(cs, icp)
        base = {"a": generic, "b": generic}
    nominal = {"de": NOMINAL_TRIM.de_deg, "phi": NOMINAL_TRIM.phi}
    for n, (lo, hi) in lim.items():
        if not lo <= nominal[n] <= hi:
            raise ConstraintError(f"the start (the nominal trim, {n} = {nominal[n]:g}) lies "
                                  f"outside the limits {n} in [{lo:g}, {hi:g}]")
    approach, label = _approach(cs, eq, lim, name, outdir, base["a"])
    out = ConstrainedRun(cs, parameter, lim, {}, approach=approach, equations=eq)
    for d, sign in (("a", -1.0), ("b", 1.0)):
        c = base[d]
        ov = dict(ICP=icp, UZSTOP=_merge_uzstop(c, lim),
                  DS=math.copysign(abs(float(c.get("DS"))), sign))
        if generated:
            # an input's limits are stopped ON (UZSTOP), RL0/RL1 alone would be overshot
            ov.update(RL0=rl[0] - 1.0, RL1=rl[1] + 1.0)
            ov["UZSTOP"][parameter] = [float(rl[0]), float(rl[1])]
        if uzr is not None:
            ov["UZR"] = {parameter: list(uzr[d])}
        if approach is not None:
            ov["IRS"] = label
        res = _run(c, eq, f"{name}{d}", outdir, restart=approach, **ov)
        out.results[d] = res
        out.ends.append(_describe_end(res, cs, lim, parameter))
    return out


# ---------------------------------------------------------------------------
# step 1 -> schedule -> step 2

def _sorted_unique(run: ConstrainedRun, points) -> list:
    """Points ordered by delta_e, repeats (the shared start point) removed."""
    cs = run.constraints
    pts = sorted(points, key=lambda p: freed_value(cs, "de", p.u[0], p.par))
    out = []
    for p in pts:
        if out and abs(freed_value(cs, "de", p.u[0], p.par)
                       - freed_value(cs, "de", out[-1].u[0], out[-1].par)) < 1e-9:
            if p.lab and not out[-1].lab:
                out[-1] = p
            continue
        out.append(p)
    return out


#: Largest number of spline nodes on each side of the start: step 2 puts a UZR at
#: every node, and the kernel takes at most 64 UZR values per run.
MAX_NODES_PER_SIDE = 60


def schedule_from(run: ConstrainedRun, tol: float = 1e-7) -> Tuple[PhiSchedule, list]:
    """phi = p1(delta_e): a not-a-knot cubic spline through step 1's points; the nodes.

    The nodes are the start, every labelled point (UZR values, the ends) and as many
    further step-1 points as it takes for the spline to reproduce every step-1 point's
    phi to `tol` (the worst point is added until then, at most MAX_NODES_PER_SIDE
    nodes on each side).  phi must be a function of delta_e: a branch that folds in
    delta_e has no schedule.
    """
    cs = run.constraints
    if [c.frees for c in cs] != ["phi"] or run.parameter != "de":
        raise ConstraintError("a phi(delta_e) schedule needs one constraint that frees phi, "
                              f"continued in delta_e; got {[str(c) for c in cs]} "
                              f"in {run.parameter}")
    for d, sign in (("a", -1.0), ("b", 1.0)):
        de_d = np.array([freed_value(cs, "de", p.u[0], p.par) for p in run.results[d].points])
        back = np.nonzero(sign * np.diff(de_d) <= 0)[0]
        if back.size:
            raise ConstraintError(f"step 1 ({run.results[d].name}) turns back in delta_e at "
                                  f"{de_d[back[0]]:.6g} deg: phi is not a function of delta_e "
                                  "there, so there is no schedule phi(delta_e)")
    cand = _sorted_unique(run, [p for d in ("a", "b") for p in run.results[d].points])
    de = np.array([freed_value(cs, "de", p.u[0], p.par) for p in cand])
    phi = np.array([freed_value(cs, "phi", p.u[0], p.par) for p in cand])
    first = run.results["a"].points[0]
    de0 = freed_value(cs, "de", first.u[0], first.par)
    chosen = {k for k, p in enumerate(cand) if p.lab or abs(de[k] - de0) < 1e-9}
    chosen |= {0, len(cand) - 1}
    from scipy.interpolate import CubicSpline
    while True:
        idx = np.array(sorted(chosen))
        err = np.abs(CubicSpline(de[idx], phi[idx])(de) - phi)
        err[idx] = 0.0
        full = {side: sum(1 for k in idx if (de[k] < de0) == (side == "a") and de[k] != de0)
                >= MAX_NODES_PER_SIDE for side in ("a", "b")}
        for k in np.argsort(err)[::-1]:
            if err[k] <= tol:
                k = None
                break
            if not full["a" if de[k] < de0 else "b"]:
                break
        else:
            k = None
        if k is None:
            break
        chosen.add(int(k))
    nodes = [cand[k] for k in sorted(chosen)]
    return PhiSchedule(tuple(de[sorted(chosen)]), tuple(phi[sorted(chosen)])), nodes


def step2(schedule: PhiSchedule, *, params: Optional[Parameters] = None,
          outdir=None, name: str = "case4s2", start=None,
          base: Optional[Dict[str, Constants]] = None) -> Dict[str, object]:
    """EBA step 2: the 4-state system with phi = schedule(delta_e), from the start node
    toward both ends of the schedule, with a UZ at every node's delta_e.

    start: the step-1 point to start from (None: stpnt, the nominal trim -- right for
    level flight, whose schedule passes through it).  base: {'a', 'b'} Constants
    (default constants/c.case4s2a, c.case4s2b).  Returns {'a': Result, 'b': Result}.
    """
    from ..vehicle.equations import load_equations
    from ..engine.results import Solution
    eq = load_equations(params=params, ndim=4, schedule=schedule)
    base = base or {d: parse_constants(constants_dir() / f"c.case4s2{d}") for d in ("a", "b")}
    de_nodes = np.array(schedule.de_nodes_deg)
    de0 = NOMINAL_TRIM.de_deg if start is None else float(start.par[0])
    out = {}
    for d in ("a", "b"):
        inner = de_nodes[(de_nodes < de0 - 1e-9) & (de_nodes > de_nodes[0])] if d == "a" else \
            de_nodes[(de_nodes > de0 + 1e-9) & (de_nodes < de_nodes[-1])]
        end = float(de_nodes[0] if d == "a" else de_nodes[-1])
        c = base[d]
        # stop ON the end node (a UZ is located there; RL0/RL1 would be overshot)
        ov = dict(RL0=float(de_nodes[0]) - 1.0, RL1=float(de_nodes[-1]) + 1.0,
                  UZR={"de": [float(x) for x in inner]}, UZSTOP={"de": [end]})
        restart = None
        if start is not None:
            p4 = start.replace(u=start.u[:, :4].copy(), ndim=4, udot=None,
                               rldot=None, umax=start.umax[:4], umin=start.umin[:4],
                               icp=np.array([1]), itp=-4, lab=1, ibr=1)
            restart = [Solution.from_point(p4, c)]
            ov["IRS"] = 1
        res = _run(c, eq, f"{name}{d}", outdir, restart=restart, **ov)
        out[d] = res
    return out


@dataclass
class RetraceCheck:
    """How well step 2 reproduces step 1.

    At the nodes (where the spline is exact): the largest relative differences of Ma and
    alpha (relative to max(|x|, 1 deg) for alpha, which crosses zero), over `n_nodes`
    nodes, and the nodes step 2 never reached.  Between nodes: the spline's largest
    error in phi against step 1's unlabelled points, and the largest |gamma - gamma_c|
    along step 2 (the constraint is met there only to the interpolation error).
    """

    n_nodes: int
    ma_rel: float
    alpha_rel: float
    missing: List[float]
    phi_interp: float
    gamma_dev_deg: float

    def ok(self, tol: float = 1e-6) -> bool:
        return not self.missing and self.ma_rel <= tol and self.alpha_rel <= tol


def check_retrace(run: ConstrainedRun, schedule: PhiSchedule, nodes: list,
                  s2: Dict[str, object]) -> RetraceCheck:
    """Compare step 2 with step 1 at the schedule's nodes (step 2 has a UZ at each), and
    measure the interpolation error between the nodes."""
    cs = run.constraints
    pts2 = [p for d in ("a", "b") for p in s2[d].points]
    de2 = np.array([p.par[0] for p in pts2])
    ma_rel = alpha_rel = 0.0
    missing = []
    for p in nodes:
        de = freed_value(cs, "de", p.u[0], p.par)
        k = int(np.argmin(np.abs(de2 - de)))
        if abs(de2[k] - de) > 1e-6:
            missing.append(de)
            continue
        q = pts2[k]
        ma_rel = max(ma_rel, abs(q.u[0, 0] - p.u[0, 0]) / abs(p.u[0, 0]))
        alpha_rel = max(alpha_rel, abs(q.u[0, 1] - p.u[0, 1]) / max(abs(p.u[0, 1]), 1.0 / DEG))
    spline = schedule.spline()
    between = [p for d in ("a", "b") for p in run.results[d].points if p.lab == 0]
    phi_err = max((abs(float(spline(freed_value(cs, "de", p.u[0], p.par)))
                       - freed_value(cs, "phi", p.u[0], p.par)) for p in between), default=0.0)
    gamma_c = float(run.constraints[0].target)
    gdev = max(abs((p.u[0, 2] - p.u[0, 1]) * DEG - gamma_c) for p in pts2)
    return RetraceCheck(len(nodes), ma_rel, alpha_rel, missing, phi_err, gdev)


# ---------------------------------------------------------------------------
# the whole EBA

@dataclass
class EBAResult:
    """Steps 1 and 2 for one gamma_c, with the checks."""

    gamma_c: float
    prefix: str
    step1: ConstrainedRun
    schedule: PhiSchedule
    nodes: list
    step2: Dict[str, object]
    retrace: RetraceCheck
    optimal: OptimalPoint
    figures: List[Path] = field(default_factory=list)
    #: the best combination inside the validity envelope (eba_optimum.py; None: no trim of
    #: the schedule is inside)
    optimal_inside: Optional[OptimalPoint] = None

    @property
    def step2_points(self) -> list:
        return list(reversed(self.step2["a"].points)) + list(self.step2["b"].points[1:])

    def all_unstable(self) -> bool:
        """True when every step-2 trim with computed stability is unstable."""
        st = [p.stable for p in self.step2_points if p.stable is not None]
        return bool(st) and not any(st)

    def results(self) -> Dict[str, object]:
        """{run name: Result} of every run (approach, steps 1 and 2)."""
        out = {}
        if self.step1.approach is not None:
            out[self.step1.approach.name] = self.step1.approach
        for r in list(self.step1.results.values()) + list(self.step2.values()):
            out[r.name] = r
        return out

    def summary(self) -> str:
        r, o = self.retrace, self.optimal
        pts = self.step2_points
        n_st = sum(1 for p in pts if p.stable)
        de = [p.par[0] for p in pts]
        phi = self.schedule.phi_nodes
        special = [f"{p.type_name}{p.lab} at de = {p.par[0]:.6g}" for d in ("a", "b")
                   for p in self.step2[d].labelled if p.type_name in ("LP", "HB", "BP")]
        lines = [f"EBA, flight-path constraint gamma = {self.gamma_c:g} deg (phi freed)",
                 f"  step 1: schedule phi(delta_e) over delta_e = {min(de):.6g} .. {max(de):.6g} deg,"
                 f" phi = {min(phi):.6g} .. {max(phi):.6g}: {len(self.step1._points(None))} trims"
                 f" (the start once), spline through {len(self.nodes)} of them"]
        lines += [f"    {e}" for e in self.step1.ends]
        growth = [max(ev.real) for ev in (np.asarray(p.ev) for p in pts) if ev.size]
        lines += [f"  step 2: {len(pts)} trims on the spline schedule (the 4-state system's own "
                  f"continuation), {n_st} stable, "
                  f"{len(pts) - n_st} unstable" + ("; all unstable" if self.all_unstable() else ""),
                  f"    largest real part of the eigenvalues: {min(growth):.4g} .. "
                  f"{max(growth):.4g} 1/s" if growth else "    (no eigenvalues reported)",
                  f"    special points: {', '.join(special) if special else 'none'}",
                  f"    retrace at {r.n_nodes} nodes: max rel. diff Ma {r.ma_rel:.2e}, alpha "
                  f"{r.alpha_rel:.2e}" + (f"; nodes not reached: {r.missing}" if r.missing else ""),
                  f"    between nodes: spline error in phi <= {r.phi_interp:.2e}, "
                  f"|gamma - gamma_c| <= {r.gamma_dev_deg:.2e} deg",
                  f"  optimal combination (least distance from the origin, axes scaled by "
                  f"{o.scale[0]:g} deg and {o.scale[1]:g}): delta_e = {o.de_deg:.4f} deg, "
                  f"phi = {o.phi:.4f} (Ma = {o.Ma:.3f}, alpha = {o.alpha_deg:.3f} deg), "
                  f"{o.where()}"]
        oi = self.optimal_inside
        if oi is None:
            lines.append("  best combination inside the validity envelope: none (no trim of the "
                         "schedule is inside it)")
        elif oi is not o and not o.inside:
            lines.append(f"  best combination inside the validity envelope (the same distance, "
                         f"least over the trims of the schedule inside it): delta_e = "
                         f"{oi.de_deg:.4f} deg, phi = {oi.phi:.4f} (Ma = {oi.Ma:.3f}, alpha = "
                         f"{oi.alpha_deg:.3f} deg), {oi.where()}")
        if self.figures:
            lines.append("  figures: " + ", ".join(Path(f).name for f in self.figures))
        return "\n".join(lines) + "\n"


def _prefix(gamma_c: float) -> str:
    return "case4" if gamma_c == 0.0 else f"eba_gamma{gamma_c:+g}"


def level_flight(gamma_c: float = 0.0, *, params: Optional[Parameters] = None, outdir=None,
                 phi_limits: Optional[Tuple[float, float]] = None, prefix: Optional[str] = None,
                 figures: bool = False) -> EBAResult:
    """EBA steps 1 and 2 for trims with flight-path angle gamma_c [deg] (0: level flight;
    > 0 climb, < 0 descent), phi freed, continued in delta_e.

    The runs use constants/c.case4a, c.case4b (step 1) and c.case4s2a, c.case4s2b (step 2),
    named prefix + 'a', 'b', 's2a', 's2b' (prefix 'case4' for level flight); with
    `outdir` their b./s./d. files are written there (and the figures, with figures=True).
    phi_limits: admissible (lo, hi) of phi (default FREED_LIMITS['phi']): step 1 ends
    where the schedule leaves it; a gamma_c that needs phi outside it at the nominal
    delta_e raises ConstraintError.
    """
    prefix = prefix or _prefix(gamma_c)
    con = FlightPathAngle(gamma_c)
    files = {d: parse_constants(constants_dir() / f"c.case4{d}") for d in ("a", "b")}
    limits = {"phi": tuple(phi_limits)} if phi_limits is not None else None
    s1 = constrained_branches([con], parameter="de", params=params, limits=limits,
                              outdir=outdir, name=prefix, base=files)
    schedule, nodes = schedule_from(s1)
    start = None if s1.approach is None else s1.results["a"].points[0]
    s2 = step2(schedule, params=params, outdir=outdir, name=prefix + "s2", start=start)
    from ..vehicle.envelope import envelope
    env = envelope(params)
    res = EBAResult(gamma_c, prefix, s1, schedule, nodes, s2, check_retrace(s1, schedule, nodes, s2),
                    optimal_combination(s1, schedule, env=env),
                    optimal_inside=best_inside_envelope(s1, schedule, env=env))
    if figures and outdir is not None:
        res.figures = make_figures(res, outdir)
    return res


# ---------------------------------------------------------------------------
# figures

def make_figures(res: EBAResult, outdir) -> List[Path]:
    """The four Case 4 figures for one EBA result (drawn in eba_figures.py, in the current
    figure format); returns their paths."""
    from .eba_figures import make_figures as draw
    return draw(res, outdir)


# ---------------------------------------------------------------------------
# entry points for the lead's cases.py and cli.py

def _write_report(res: EBAResult, outdir: Path) -> Path:
    """The summary and the schedule (nodes) as text, and the step-2 C file, beside the runs."""
    from ..vehicle.codegen import generate_c
    outdir = Path(outdir)
    path = outdir / f"{res.prefix}_eba.txt"
    rows = "\n".join(f"{a:20.12f} {b:20.12f}" for a, b in zip(res.schedule.de_nodes_deg,
                                                              res.schedule.phi_nodes))
    path.write_text(res.summary() + "\nschedule nodes (delta_e [deg], phi):\n" + rows + "\n")
    params = res.step2["a"].equations.params
    (outdir / f"abhv_{res.prefix}s2.c").write_text(generate_c(params, schedule=res.schedule))
    return path


def step2_equations_c(outdir, params: Optional[Parameters] = None) -> Path:
    """The step-2 C model (phi = p1(delta_e) from level-flight step 1, c.case4a/b, run on
    the bundled kernel) written to outdir/abhv_case4s2.c: what c.case4s2a/b need, e.g. for
    `abhv-auto run constants/c.case4s2a -e <it>` or the comparison with the stock AUTO-07p."""
    from ..vehicle.codegen import write_model_c
    files = {d: parse_constants(constants_dir() / f"c.case4{d}") for d in ("a", "b")}
    s1 = constrained_branches([FlightPathAngle(0.0)], parameter="de", params=params,
                              name="case4", base=files)
    schedule, _ = schedule_from(s1)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    return write_model_c(outdir / "abhv_case4s2.c", params, schedule=schedule)


def run_case4(outdir, results: dict) -> list:
    """Case 4 (level flight) for cases.py: runs case4a, case4b (step 1), case4s2a, case4s2b
    (step 2) into `outdir`, puts their Results into `results`, writes the figures, the
    report case4_eba.txt and the step-2 C file abhv_case4s2.c; returns the figure paths."""
    outdir = Path(outdir)
    res = level_flight(0.0, outdir=outdir, prefix="case4")
    results.update(res.results())
    res.figures = make_figures(res, outdir)
    _write_report(res, outdir)
    print(res.summary(), end="", flush=True)
    return list(res.figures)


def eba_cli(args) -> int:
    """`abhv-auto eba --gamma G --out DIR`: steps 1 and 2 for gamma_c = G, figures and
    files in DIR, a summary on stdout."""
    from .figures import output_format
    outdir = Path(args.out)
    res = level_flight(float(args.gamma), outdir=outdir)
    with output_format(getattr(args, "format", None)):
        res.figures = make_figures(res, outdir)
    report = _write_report(res, outdir)
    sys.stdout.write(res.summary())
    sys.stdout.write(f"  files: b./s./d. of {', '.join(res.results())} and {report.name} in "
                     f"{outdir}/\n")
    return 0
