"""A study: a base run sequence and the variations applied to it.

A study is written as a small TOML file (or built as a `Study` object):

    name = "fold-uncertainty"
    base = "case1"                 # case1 | case2 | case3 | eba, or [[runs]] tables
    nominal = true                 # also run the unvaried problem (variant 'nominal')

    [grid]                         # every combination of these values
    gamma_c = [-2.0, 0.0, 2.0, 5.0]            # a list, or
    m = { start = 280.0, stop = 320.0, num = 3 } # start/stop with num (or step)

    [monte_carlo]                  # N samples of named distributions, seeded
    samples = 40
    seed = 7
    [monte_carlo.parameters]
    CMa = { dist = "normal", rel_sd = 0.05 }     # sd relative to the nominal value
    CLa = { dist = "uniform", rel = 0.05 }       # nominal * (1 +- 0.05)
    Iyy = { dist = "normal", mean = 5e5, sd = 2e4 }

With both a grid and samples every grid point is crossed with every sample.
A varied name is one of: a field of the vehicle's `Parameters` (the model is
regenerated and rebuilt for it), 'PAR(i)' or a parameter name of the
constants files (an override of PAR(i) in every run), or, for base 'eba',
'gamma_c' (the constrained flight-path angle).

Custom sequences: `[[runs]]` tables with `constants` (a c. file, relative to the
study file), optional `restart` (the name of an earlier run of the list:
its s. records) and `equations` (a user C file; default the generated model).
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from ...engine.errors import AbhvAutoError

__all__ = ["StudyError", "RunSpec", "Distribution", "Study", "Variant", "load_study",
           "BASES", "DEFAULT_TIMEOUT"]

@dataclass(frozen=True)
class RunSpec:
    """One run of a sequence.

    restart: the name of an earlier run (its s. records), or a tuple of names: the first
    that holds the `restart_at` point.  restart_at: ((name, value), ...): the restart point
    chosen by its values (a number, or a (lo, hi) range), verified to be the only one
    (engine/selection.py); None: the constants' IRS by position.  overrides: ((key,
    value), ...) set on top of the constants file.
    """
    constants: str
    restart: Union[None, str, Tuple[str, ...]] = None
    equations: Optional[str] = None
    restart_at: Optional[Tuple[Tuple[str, Any], ...]] = None
    overrides: Tuple[Tuple[str, Any], ...] = ()

    @property
    def name(self) -> str:
        n = Path(self.constants).name
        return n[2:] if n.startswith("c.") else n

    @property
    def sources(self) -> Tuple[str, ...]:
        """The runs it may restart from, in order."""
        if self.restart is None:
            return ()
        return (self.restart,) if isinstance(self.restart, str) else tuple(self.restart)


def _frozen(d: Dict[str, Any]) -> Tuple[Tuple[str, Any], ...]:
    return tuple((k, tuple(v) if isinstance(v, (list, tuple)) else v) for k, v in d.items())


def _builtin_bases() -> Dict[str, List[RunSpec]]:
    # Case 2 starts from the Case 1 point at delta_e = 12.5 deg on the level-trim branch,
    # Case 3 from the one at 8.79 (study/restarts.py): by value, never by UZ position.  A
    # vehicle whose level trim lies below 12.5 deg reaches 12.5 going UP from its trim, so
    # case1b runs too, with those values among its UZR (the nominal trim, 12.5466, lies
    # above both: its case1b labels are the shipped file's)
    from ..restarts import CASE_STARTS
    up = RunSpec("case1b", overrides=(("UZR", {"de": [8.79, 12.5, 15.0, 25.0]}),))
    return {
        "case1": [RunSpec("case1a")],
        "case2": [RunSpec("case1a"), up,
                  RunSpec("case2a", ("case1a", "case1b"), restart_at=_frozen(CASE_STARTS["case2a"]))],
        "case3": [RunSpec("case1a"), up,
                  RunSpec("case3a", ("case1a", "case1b"), restart_at=_frozen(CASE_STARTS["case3a"]))],
        "eba": [],
    }


#: The built-in run sequences: name -> list of RunSpec (constants by name, in constants/).
BASES: Dict[str, List[RunSpec]] = _builtin_bases()

#: seconds a variant may take (study key 'timeout'): a variant that loops forever is a
#: failed row after this, not a stalled study; the demo variants take about 1 s
DEFAULT_TIMEOUT = 600.0

#: PAR names of the vehicle's constants files (PAR(i), 1-based).
_ABHV_PARS = {"de": 1, "phi": 2, "gamma_c": 3}


class StudyError(AbhvAutoError):
    """A bad study description; the message names the file and the key."""


@dataclass(frozen=True)
class Distribution:
    """normal (mean, sd) or uniform (lo, hi), already made absolute."""
    kind: str
    a: float
    b: float

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.kind == "normal":
            return rng.normal(self.a, self.b, n)
        return rng.uniform(self.a, self.b, n)

    def describe(self) -> str:
        if self.kind == "normal":
            return f"normal(mean {self.a:.6g}, sd {self.b:.4g})"
        return f"uniform({self.a:.6g}, {self.b:.6g})"


@dataclass(frozen=True)
class Variant:
    """One problem of the study: its id and the values it varies."""
    id: str
    values: Tuple[Tuple[str, float], ...]

    def as_dict(self) -> Dict[str, float]:
        return dict(self.values)


@dataclass
class Study:
    """A base run sequence and its variations (see the module docstring)."""
    name: str
    base: Union[str, List[RunSpec]] = "case1"
    grid: Dict[str, List[float]] = field(default_factory=dict)
    samples: int = 0
    seed: int = 0
    distributions: Dict[str, Distribution] = field(default_factory=dict)
    nominal: bool = True
    keep_files: bool = False
    source: Optional[str] = None   # the file it was read from
    timeout: Optional[float] = DEFAULT_TIMEOUT   # seconds per variant; None: no limit

    def __post_init__(self):
        where = self.source or "study"
        if isinstance(self.base, str):
            if self.base not in BASES:
                raise StudyError(f"{where}: key 'base': unknown base {self.base!r}; use one of "
                                 f"{', '.join(BASES)} or [[runs]] tables")
        elif not self.base:
            raise StudyError(f"{where}: key 'runs': the run list is empty")
        for name in list(self.grid) + list(self.distributions):
            self.target(name)  # validates the name
        for name, vals in self.grid.items():
            if not vals:
                raise StudyError(f"{where}: key 'grid.{name}': no values")
            if not all(math.isfinite(v) for v in vals):
                raise StudyError(f"{where}: key 'grid.{name}': values must be finite")
        if self.distributions and self.samples < 1:
            raise StudyError(f"{where}: key 'monte_carlo.samples': distributions need "
                             "samples >= 1")
        if self.samples < 0 or self.samples > 1_000_000:
            raise StudyError(f"{where}: key 'monte_carlo.samples': {self.samples} is out of "
                             "range 0..1000000")
        if self.timeout is not None and not (isinstance(self.timeout, (int, float))
                                             and 0 < self.timeout < math.inf):
            raise StudyError(f"{where}: key 'timeout': seconds per variant must be a "
                             f"positive number, not {self.timeout!r}")
        clash = set(self.grid) & set(self.distributions)
        if clash:
            raise StudyError(f"{where}: {sorted(clash)} both on the grid and sampled")

    def warnings(self) -> List[str]:
        """What the study asks for but will not do (printed before it runs)."""
        where = self.source or "study"
        out = []
        if self.samples > 0 and not self.distributions:
            out.append(f"{where}: key 'monte_carlo.samples': {self.samples} samples asked, "
                       "but [monte_carlo.parameters] names nothing to sample: "
                       + ("only the grid and the nominal run" if self.grid else
                          "only the nominal run" if self.nominal else "nothing runs"))
        return out

    # ---------------------------------------------------------------- names
    @property
    def is_vehicle(self) -> bool:
        return isinstance(self.base, str) or all(r.equations is None for r in self.base)

    def target(self, name: str) -> Tuple[str, Any]:
        """('param', field) | ('par', index) | ('gamma_c', None) for a varied name."""
        from ...vehicle.model import Parameters
        where = self.source or "study"
        if self.base == "eba" and name == "gamma_c":
            return ("gamma_c", None)
        if name in Parameters.names():
            if not self.is_vehicle:
                raise StudyError(f"{where}: {name!r} is a vehicle parameter, but the runs use "
                                 "their own equations files: vary PAR(i) instead")
            return ("param", name)
        if name.startswith("PAR(") and name.endswith(")"):
            try:
                i = int(name[4:-1])
            except ValueError:
                i = 0
            if 1 <= i <= 36:
                return ("par", i)
        if self.is_vehicle and name in _ABHV_PARS and self.base != "eba":
            return ("par", _ABHV_PARS[name])
        raise StudyError(f"{where}: cannot vary {name!r}: use a field of Parameters "
                         f"({', '.join(Parameters.names()[:6])}, ...), PAR(i)"
                         + (", gamma_c" if self.base == "eba" else ", de, phi, gamma_c"))

    # ---------------------------------------------------------------- variants
    def variants(self) -> List[Variant]:
        """Every variant, in a fixed order (the same for the same study and seed)."""
        grid_names = list(self.grid)
        grid_pts = list(itertools.product(*(self.grid[n] for n in grid_names))) or [()]
        mc_names = list(self.distributions)
        mc_rows: List[Tuple[float, ...]] = [()]
        if mc_names:
            rng = np.random.default_rng(self.seed)
            cols = [self.distributions[n].sample(rng, self.samples) for n in mc_names]
            mc_rows = [tuple(float(c[k]) for c in cols) for k in range(self.samples)]
        out = []
        if self.nominal:
            out.append(Variant("nominal", ()))
        k = 0
        for g in grid_pts:
            for s in mc_rows:
                vals = tuple(zip(grid_names, (float(x) for x in g))) + tuple(zip(mc_names, s))
                if not vals:
                    continue
                out.append(Variant(f"v{k:05d}", vals))
                k += 1
        return out

    def content_hash(self) -> str:
        """Identifies the variants and the base: a resumed study must have the same."""
        base = self.base if isinstance(self.base, str) else [dataclasses.astuple(r) for r in self.base]
        runs = BASES[self.base] if isinstance(self.base, str) else []
        payload = json.dumps({"base": base, "runs": repr([dataclasses.astuple(r) for r in runs]),
                              "variants": [(v.id, [(n, repr(x)) for n, x in v.values])
                                                          for v in self.variants()]})
        return hashlib.sha256(payload.encode()).hexdigest()[:16]


# -------------------------------------------------------------------- TOML
def _grid_values(spec: Any, where: str) -> List[float]:
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return [float(spec)]
    if isinstance(spec, list):
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in spec):
            raise StudyError(f"{where}: a grid list must hold numbers")
        return [float(x) for x in spec]
    if isinstance(spec, dict):
        unknown = set(spec) - {"start", "stop", "num", "step"}
        if unknown or "start" not in spec or "stop" not in spec:
            raise StudyError(f"{where}: a grid range is {{start, stop, num}} or "
                             "{start, stop, step}")
        a, b = float(spec["start"]), float(spec["stop"])
        if "num" in spec:
            n = spec["num"]
            if not isinstance(n, int) or not 1 <= n <= 100_000:
                raise StudyError(f"{where}: 'num' must be an integer 1..100000")
            return [float(x) for x in np.linspace(a, b, n)]
        step = float(spec.get("step", 0.0))
        if not step > 0 or (b - a) / step > 100_000:
            raise StudyError(f"{where}: 'step' must be positive (at most 100000 values)")
        n = int(math.floor((b - a) / step + 1e-9)) + 1
        return [a + k * step for k in range(max(n, 0))]
    raise StudyError(f"{where}: give a number, a list or {{start, stop, num}}")


def _distribution(name: str, spec: Any, where: str) -> Distribution:
    from ...vehicle.model import Parameters
    if not isinstance(spec, dict) or "dist" not in spec:
        raise StudyError(f"{where}: a distribution is a table with 'dist' (normal | uniform)")
    kind = spec["dist"]
    nominal = Parameters.default().to_dict().get(name)
    keys = set(spec) - {"dist"}

    def num(k):
        v = spec[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise StudyError(f"{where}: '{k}' must be a finite number")
        return float(v)

    def center():
        if "mean" in spec:
            return num("mean")
        if nominal is None:
            raise StudyError(f"{where}: {name!r} has no nominal value: give 'mean'")
        return nominal

    if kind == "normal":
        if keys - {"mean", "sd", "rel_sd"} or ("sd" in spec) == ("rel_sd" in spec):
            raise StudyError(f"{where}: normal takes 'sd' or 'rel_sd' (and optional 'mean')")
        mu = center()
        sd = num("sd") if "sd" in spec else abs(mu) * num("rel_sd")
        if not sd >= 0:
            raise StudyError(f"{where}: the standard deviation must be >= 0")
        return Distribution("normal", mu, sd)
    if kind == "uniform":
        if "lo" in spec or "hi" in spec:
            if keys != {"lo", "hi"}:
                raise StudyError(f"{where}: uniform takes 'lo' and 'hi', or 'rel' (and 'mean')")
            lo, hi = num("lo"), num("hi")
        else:
            if keys - {"rel", "mean"} or "rel" not in spec:
                raise StudyError(f"{where}: uniform takes 'lo' and 'hi', or 'rel' (and 'mean')")
            mu, r = center(), num("rel")
            lo, hi = mu - abs(mu) * r, mu + abs(mu) * r
        if not hi >= lo:
            raise StudyError(f"{where}: uniform needs lo <= hi")
        return Distribution("uniform", lo, hi)
    raise StudyError(f"{where}: unknown distribution {kind!r}: use normal or uniform")


_TOP_KEYS = {"name", "base", "runs", "grid", "monte_carlo", "nominal", "keep_files",
             "timeout"}
_RUN_KEYS = {"constants", "restart", "restart_at", "equations"}


def _restart_at(spec: Any, where: str) -> Optional[Tuple[Tuple[str, Any], ...]]:
    """A [[runs]] table's restart_at: {name = number or [lo, hi], TY = "UZ"}."""
    if spec is None:
        return None
    if not isinstance(spec, dict) or not spec:
        raise StudyError(f"{where}: restart_at is a table of values, e.g. "
                         "{ de = 12.5, alpha_deg = [-10.0, 10.0] }")
    out = []
    for k, v in spec.items():
        num = (lambda x: isinstance(x, (int, float)) and not isinstance(x, bool)
               and math.isfinite(x))
        if k == "TY" and isinstance(v, str):
            out.append((k, v))
        elif num(v):
            out.append((k, float(v)))
        elif isinstance(v, list) and len(v) == 2 and all(num(x) for x in v) and v[0] <= v[1]:
            out.append((k, (float(v[0]), float(v[1]))))
        else:
            raise StudyError(f"{where}.{k}: a number or a range [lo, hi] with lo <= hi, "
                             f"not {v!r}")
    return tuple(out)


def study_from_dict(d: Dict[str, Any], source: Optional[str] = None,
                    root: Optional[Path] = None) -> Study:
    """A Study from the parsed TOML (relative run paths against `root`)."""
    src = source or "study"
    unknown = sorted(set(d) - _TOP_KEYS)
    if unknown:
        raise StudyError(f"{src}: unknown key(s) {unknown}; known: {', '.join(sorted(_TOP_KEYS))}")
    if "runs" in d and "base" in d:
        raise StudyError(f"{src}: give 'base' or [[runs]], not both")
    base: Union[str, List[RunSpec]] = d.get("base", "case1")
    if "runs" in d:
        runs = d["runs"]
        if not isinstance(runs, list):
            raise StudyError(f"{src}: key 'runs': use [[runs]] tables")
        specs = []
        for k, r in enumerate(runs, 1):
            if not isinstance(r, dict) or "constants" not in r or set(r) - _RUN_KEYS:
                raise StudyError(f"{src}: runs[{k}]: a run has 'constants' and optional "
                                 "'restart', 'restart_at', 'equations'")
            for key in ("constants", "equations"):
                if key in r and not (isinstance(r[key], str) and r[key].strip()):
                    raise StudyError(f"{src}: key 'runs[{k}].{key}': a file name, not "
                                     f"{r[key]!r}")
            restart = r.get("restart")
            if isinstance(restart, list) and restart and all(isinstance(x, str) for x in restart):
                restart = tuple(restart)
            elif restart is not None and not isinstance(restart, str):
                raise StudyError(f"{src}: key 'runs[{k}].restart': the name of an earlier "
                                 f"run (or a list of names), not {restart!r}")
            at = _restart_at(r.get("restart_at"), f"{src}: key 'runs[{k}].restart_at'")
            if at is not None and restart is None:
                raise StudyError(f"{src}: key 'runs[{k}].restart_at': needs 'restart' (the "
                                 "run whose points it chooses from)")
            resolve = (lambda p: str((root / p).resolve()) if root is not None and p else p)
            specs.append(RunSpec(resolve(r["constants"]), restart,
                                 resolve(r.get("equations")), restart_at=at))
        names = [s.name for s in specs]
        for s in specs:
            for earlier in s.sources:
                if earlier not in names[:names.index(s.name)]:
                    raise StudyError(f"{src}: run {s.name!r} restarts from {earlier!r}, which "
                                     "is not an earlier run of the list")
        base = specs
    elif not isinstance(base, str):
        raise StudyError(f"{src}: key 'base' must be a string")
    grid = {}
    for n, spec in dict(d.get("grid", {})).items():
        grid[n] = _grid_values(spec, f"{src}: key 'grid.{n}'")
    mc = d.get("monte_carlo", {})
    if not isinstance(mc, dict) or set(mc) - {"samples", "seed", "parameters"}:
        raise StudyError(f"{src}: [monte_carlo] takes samples, seed and [monte_carlo.parameters]")
    samples, seed = mc.get("samples", 0), mc.get("seed", 0)
    for k, v in (("samples", samples), ("seed", seed)):
        if isinstance(v, bool) or not isinstance(v, int):
            raise StudyError(f"{src}: key 'monte_carlo.{k}' must be an integer")
    dists = {n: _distribution(n, s, f"{src}: key 'monte_carlo.parameters.{n}'")
             for n, s in dict(mc.get("parameters", {})).items()}
    name = d.get("name") or (Path(source).stem if source else "study")
    for k in ("nominal", "keep_files"):
        if k in d and not isinstance(d[k], bool):
            raise StudyError(f"{src}: key '{k}' must be true or false")
    timeout = d.get("timeout", DEFAULT_TIMEOUT)
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)):
        raise StudyError(f"{src}: key 'timeout': seconds per variant (a number), not "
                         f"{timeout!r}")
    return Study(name=str(name), base=base, grid=grid, samples=samples, seed=seed,
                 distributions=dists, nominal=d.get("nominal", True),
                 keep_files=d.get("keep_files", False), source=source,
                 timeout=float(timeout))


def load_study(path: Union[str, Path]) -> Study:
    """Read a study TOML file; errors name the file (and line for TOML syntax)."""
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        import tomli as tomllib
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise StudyError(f"cannot read study file {p}: {exc.strerror or exc}") from None
    try:
        d = tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise StudyError(f"{p}: line {line}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{p}: {exc}") from None
    return study_from_dict(d, source=str(p), root=p.resolve().parent)
