"""What a study can be refused for before any variant runs.

A constants file that is missing or is not a constants file, a bad value in it
(NDIM = -1), an equations file that is missing or does not compile, a restart
selection naming no parameter: each would fail every variant the same way.
`check_study` finds them first, once, in the client (so also before a Dask
cluster is asked for anything) and raises one StudyError line naming the study
file, the run's key and the constants' own file, line and key.
"""
from __future__ import annotations

from pathlib import Path

from ...engine.errors import AbhvAutoError
from .spec import Study, StudyError

__all__ = ["check_study"]


def _first_line(exc: BaseException) -> str:
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    return lines[0] if lines else type(exc).__name__


def _step_settings(c, path) -> None:
    """The kernel's own start checks on the continuation settings (csrc/work.c refuses the
    same at every variant's start): a file with DSMIN > DSMAX would fail each variant alike."""
    import math

    def bad(key, why):
        line = c.line_of(key)
        raise StudyError(f"{path}" + (f" line {line}" if line else "") + f", key {key}: {why}")
    ds, dsmin, dsmax = (c.get(k) for k in ("DS", "DSMIN", "DSMAX"))
    if ds is not None and not math.isfinite(ds):
        bad("DS", f"DS = {ds:g} must be finite")
    if dsmin is not None and dsmax is not None and dsmin > 0 and dsmin > dsmax:
        bad("DSMIN", f"need DSMIN <= DSMAX (DSMIN = {dsmin:g}, DSMAX = {dsmax:g})")
    for key in ("EPSL", "EPSU"):
        v = c.get(key)
        if v is not None and not v > 0:
            bad(key, f"{key} = {v:g} must be > 0")
    if c.get("ITNW") is not None and c.get("ITNW") < 1:
        bad("ITNW", f"ITNW = {c.get('ITNW')} must be at least 1")
    if c.get("NMX") is not None and c.get("NMX") < 0:
        bad("NMX", f"NMX = {c.get('NMX')} must be >= 0")


def check_study(study: Study, *, build: bool = True) -> None:
    """StudyError (one line) for the first configuration error of `study`'s runs."""
    from ...engine.constants import parse_constants
    from ...engine.selection import check_criteria
    from .task import sequence
    src = study.source or "study"
    for k, spec in enumerate(sequence(study), 1):
        key = (f"base '{study.base}' run {spec.name}" if isinstance(study.base, str)
               else f"key 'runs[{k}]")
        path = Path(spec.constants)
        what = f"{src}: {key}.constants'" if not isinstance(study.base, str) else f"{src}: {key}"
        if not path.is_file():
            raise StudyError(f"{what}: the constants file {path} "
                             + ("is not a file" if path.exists() else "does not exist"))
        try:
            c = parse_constants(path)
            for name, value in spec.overrides:
                c = c.copy(**{name: value})
        except AbhvAutoError as exc:
            raise StudyError(f"{what}: not a usable constants file: {_first_line(exc)}") from None
        try:
            _step_settings(c, path)
        except StudyError as exc:
            raise StudyError(f"{what}: {exc}") from None
        if spec.restart_at is not None:
            crit = {n: (list(v) if isinstance(v, tuple) else v) for n, v in spec.restart_at}
            try:
                check_criteria(crit, c, f"{path}")
            except AbhvAutoError as exc:
                where = f"{src}: key 'runs[{k}].restart_at'" if not isinstance(study.base, str) \
                    else f"{src}: {key}"
                raise StudyError(f"{where}: {_first_line(exc)}") from None
        if spec.equations is not None:
            eq = Path(spec.equations)
            what = f"{src}: key 'runs[{k}].equations'"
            if not eq.is_file():
                raise StudyError(f"{what}: the equations file {eq} "
                                 + ("is not a file" if eq.exists() else "does not exist"))
            if build:
                # built once here; the workers find it in the content-hash cache
                from ...engine.build import load_equations
                try:
                    load_equations(eq)
                except AbhvAutoError as exc:
                    raise StudyError(f"{what}: {eq} does not build: {_first_line(exc)}") from None
