"""One variant of a study, as a worker runs it: build the variant's model, run
the base sequence, return a compact record (labelled points, status), never
whole branches.

Everything here must pickle (it crosses to Dask workers): the study and the
variant go in, plain dicts and lists come back.
"""
from __future__ import annotations

import dataclasses
import math
import os
import time
import traceback
from pathlib import Path
from typing import Any, Dict, List, Optional

from .spec import BASES, RunSpec, Study, Variant

__all__ = ["run_variant", "point_row", "sequence", "VariantFailure", "POINT_COLUMNS"]

DEG = 180.0 / math.pi

#: Columns of a labelled-point row (after 'variant' and the varied names).
POINT_COLUMNS = ["run", "BR", "PT", "TY", "LAB", "PAR(1)", "PAR(2)", "PAR(3)", "PAR(11)",
                 "U(1)", "U(2)", "U(3)", "U(4)", "stable", "l1"]
#: The vehicle's readable columns, added for the ABHV bases.
VEHICLE_COLUMNS = ["de_deg", "phi", "gamma_c_deg", "Ma", "alpha_deg", "theta_deg", "inside_envelope"]


def _constants_dir() -> Path:
    from ..cases import constants_dir
    return constants_dir()


def point_row(run: str, p, vehicle: bool) -> Dict[str, Any]:
    """The compact record of one labelled point."""
    u = p.umax if p.ips == 2 else p.u[0]
    row = {"run": run, "BR": int(p.ibr), "PT": int(p.ntot), "TY": p.type_name, "LAB": int(p.lab),
           "PAR(1)": float(p.par[0]), "PAR(2)": float(p.par[1]), "PAR(3)": float(p.par[2]),
           "PAR(11)": float(p.par[10]) if len(p.par) > 10 else math.nan,
           "stable": None if p.stable is None else bool(p.stable),
           "l1": float(getattr(p, "l1", math.nan) if getattr(p, "l1", None) is not None else math.nan)}
    for i in range(4):
        row[f"U({i + 1})"] = float(u[i]) if i < len(u) else math.nan
    if vehicle:
        from ...vehicle.envelope import envelope
        phi = float(p.par[6]) if len(p.par) > 6 else float(p.par[1])
        alpha_deg = float(u[1]) * DEG
        # the whole envelope, Mach (qbar) included: a point at alpha ~ 0 but Ma 10 is outside
        outside = envelope().violations(de_deg=float(p.par[0]), phi=phi, alpha_deg=alpha_deg,
                                        Ma=float(u[0]))
        row.update(de_deg=float(p.par[0]), phi=phi, gamma_c_deg=float(p.par[2]), Ma=float(u[0]),
                   alpha_deg=alpha_deg, theta_deg=float(u[2]) * DEG,
                   inside_envelope=not outside)
    return row


def _split(study: Study, variant: Variant):
    """(Parameters changes, PAR overrides {i: v}, gamma_c or None)."""
    params, pars, gamma_c = {}, {}, None
    for name, value in variant.values:
        kind, key = study.target(name)
        if kind == "param":
            params[name] = value
        elif kind == "par":
            pars[key] = value
        else:
            gamma_c = value
    return params, pars, gamma_c


class VariantFailure(Exception):
    """A variant that cannot be computed as the study means it; ``reason`` is the short
    category the statistics count ('no level trim', 'no restart point', 'timeout')."""

    def __init__(self, message: str, reason: str):
        super().__init__(message)
        self.reason = reason


def sequence(study: Study) -> List[RunSpec]:
    """The study's runs, constants as paths (a built-in base's from constants/)."""
    if isinstance(study.base, str):
        return [dataclasses.replace(r, constants=str(_constants_dir() / f"c.{r.constants}"))
                for r in BASES[study.base]]
    return list(study.base)


def _remaining(deadline: Optional[float], what: str) -> Optional[float]:
    if deadline is None:
        return None
    left = deadline - time.monotonic()
    if left <= 0:
        raise VariantFailure(f"timeout: the variant ran out of its time before {what}",
                             "timeout")
    return left


def _start_trim(params, start_pars: Dict[int, float]):
    """The variant's own level trim (at its phi, or its delta_e); a vehicle without level
    flight at that phi is a VariantFailure saying so (checked along its level-trim branch,
    level_flight.py), never a bare Newton message."""
    from ...vehicle.model import NOMINAL_TRIM, Parameters
    from ...vehicle.trim import TrimError, trim
    from .level_flight import no_level_trim_reason
    p = Parameters.from_dict(params) if params else None
    if 1 in start_pars and 2 not in start_pars:
        return trim(de=start_pars[1], gamma=0.0, params=p, check_validity=False)
    phi = start_pars.get(2, NOMINAL_TRIM.phi)
    try:
        return trim(phi=phi, gamma=0.0, params=p, check_validity=False)
    except TrimError as exc:
        why, retry = no_level_trim_reason(p, phi)
        if retry is not None:       # it exists: Newton from the nominal guess missed it
            return trim(phi=phi, gamma=0.0, params=p, guess=retry, check_validity=False)
        stalled = " (so the trim's Newton iteration stalled)" if "stalled" in str(exc) else ""
        raise VariantFailure(why + stalled if why else str(exc), "no level trim") from None


def _restart_source(spec: RunSpec, results: Dict[str, Any]):
    """(the earlier run to restart from, the restart_at criteria or None) for `spec`;
    a point the study means but no earlier run has is a VariantFailure."""
    sources = [n for n in spec.sources if n in results]
    if spec.restart_at is None:
        return (results[sources[0]] if sources else None), None
    from ...engine.constants import parse_constants
    from ...engine.selection import PointNotFound, describe_criteria, select_restart
    crit = {k: (list(v) if isinstance(v, tuple) else v) for k, v in spec.restart_at}
    c = parse_constants(spec.constants)
    found, why = [], []
    for n in sources:
        try:
            select_restart(results[n].labelled, c.get("IRS"), crit, c, f"run {n!r}")
            found.append(n)
        except PointNotFound as exc:
            why.append(str(exc))
    if len(found) != 1:
        text = (f"{spec.name}: the restart point it means ({describe_criteria(crit)}) "
                + ("does not exist: " + "; ".join(why) if not found
                   else f"is in {len(found)} runs ({', '.join(found)})"))
        raise VariantFailure(text, "no restart point")
    return results[found[0]], crit


def _run_sequence(study: Study, params, pars: Dict[int, float], outdir: Optional[Path],
                  deadline: Optional[float] = None):
    """Run the base sequence; yields (run name, Result)."""
    from ...engine.runner import run
    results: Dict[str, Any] = {}
    start_overrides: Dict[str, Any] = {}
    start_pars = {i: v for i, v in pars.items() if i in (1, 2)} if study.is_vehicle else {}
    later_pars = {i: v for i, v in pars.items() if i not in start_pars}
    if study.is_vehicle and (params or start_pars):
        # the generated stpnt is the nominal trim of the default vehicle: a changed vehicle,
        # or another throttle/elevator, starts from its own level trim there
        tr = _start_trim(params, start_pars)
        start_overrides = {"U": {i + 1: float(v) for i, v in enumerate(tr.state)},
                           "PAR": {1: tr.de_deg, 2: tr.phi}}
    for spec in sequence(study):
        name = spec.name
        over: Dict[str, Any] = {k: v for k, v in spec.overrides}
        if spec.restart is None and start_overrides:
            over.update(U=dict(start_overrides["U"]), PAR=dict(start_overrides["PAR"]))
        # PAR(1)/PAR(2) of the vehicle set the start trim; a restart continues from its
        # record, so only the other PAR overrides apply to every run
        if later_pars:
            over.setdefault("PAR", {}).update(later_pars)
        restart, at = _restart_source(spec, results)
        res = run(spec.constants, spec.equations, restart=restart, restart_at=at,
                  outdir=outdir, params=params or None,
                  timeout=_remaining(deadline, f"run {name}"), **over)
        results[name] = res
        yield name, res


#: what a failed variant's `reason` says when its exception is not a VariantFailure
_REASONS = {"RunTimeout": "timeout", "UserCodeCrash": "crash", "TrimError": "no level trim",
            "PointNotFound": "no restart point"}


def run_variant(study: Study, variant: Variant, outdir: Optional[str] = None,
                timeout: Optional[float] = None) -> Dict[str, Any]:
    """Run one variant; never raises for a failing problem (status 'failed' with the
    message and a short `reason`), so one bad variant is a row, not the end of the study.
    timeout: seconds for the whole variant (default the study's `timeout`); every kernel
    run gets what is left, and is killed when it is used up."""
    t0 = time.perf_counter()
    out: Dict[str, Any] = {"variant": variant.id, "values": variant.as_dict(), "status": "ok",
                           "reason": "", "message": "", "rows": [], "extra": {},
                           "pid": os.getpid()}
    vehicle = study.is_vehicle
    limit = study.timeout if timeout is None else timeout
    deadline = None if not limit else time.monotonic() + float(limit)
    files = None
    if outdir is not None and study.keep_files:
        files = Path(outdir) / "runs" / variant.id
        files.mkdir(parents=True, exist_ok=True)
    try:
        params, pars, gamma_c = _split(study, variant)
        if study.base == "eba":
            from ...vehicle.model import Parameters
            from ..eba import level_flight
            res = level_flight(0.0 if gamma_c is None else gamma_c,
                               params=Parameters.from_dict(params) if params else None,
                               outdir=files)
            for name, r in res.results().items():
                out["rows"] += [point_row(name, p, True) for p in r.labelled]
            out["extra"] = {"schedule_de": list(res.schedule.de_nodes_deg),
                            "schedule_phi": list(res.schedule.phi_nodes),
                            "all_unstable": res.all_unstable()}
        else:
            for name, r in _run_sequence(study, params, pars, files, deadline):
                out["rows"] += [point_row(name, p, vehicle) for p in r.labelled]
                if r.kernel is not None and r.kernel.status != 0:
                    out["status"] = out["reason"] = "MX"
                    out["message"] = f"{name}: {r.kernel.message}"
    except Exception as exc:  # a failed variant is data, whatever failed
        partial = getattr(exc, "result", None)
        if partial is not None:
            out["rows"] += [point_row(partial.name, p, vehicle) for p in partial.labelled]
        out["status"] = "failed"
        msg = str(exc).strip().splitlines()
        first = msg[0] if msg else ""
        if isinstance(exc, VariantFailure):
            out["reason"], out["message"] = exc.reason, first
        else:
            kind = type(exc).__name__
            out["reason"] = _REASONS.get(kind, "error")
            out["message"] = f"{kind}: {first}"
            if kind == "RunTimeout":
                out["message"] += f" (the variant's timeout: {limit:g} s, study key 'timeout')"
        if os.environ.get("ABHV_AUTO_DEBUG"):
            out["message"] += "\n" + traceback.format_exc()
    out["seconds"] = time.perf_counter() - t0
    return out
