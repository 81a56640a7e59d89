"""The generated ABHV model as an engine model provider.

`load_model(params, schedule, ndim)` prints the model's C from sympy (once per
content: parameters, schedule, generator), and hands it to the engine's build
cache like any user file.  Registered with the engine as provider 'abhv', so
`run()` without an equations file, and e='abhv', run this model.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Dict, Mapping, Optional, Sequence, Union

from ..engine import build
from ..engine.build import BUILD_STATS, Equations, atomic_write, cache_dir, load_source, sha
from ..engine.models import register_provider
from .model import Parameters, ScheduleLike, as_schedule

__all__ = ["load_model", "load_equations", "model_source"]

_GENERATED: Dict[str, Path] = {}  # key -> file already in the cache
_FINGERPRINT: Optional[str] = None


def _generator_fingerprint() -> str:
    """Everything besides the inputs that can change the generated text: the generator's
    version, sympy's, and the source of codegen.py, model.py and the engine's printer
    ccode.py (as imported)."""
    global _FINGERPRINT
    if _FINGERPRINT is None:
        import sympy

        from ..engine import ccode
        from . import codegen, model
        parts = [codegen.GENERATOR_VERSION, sympy.__version__]
        parts += [sha(Path(m.__file__).read_bytes()) for m in (codegen, model, ccode)]
        _FINGERPRINT = sha(json.dumps(parts))
    return _FINGERPRINT


def model_source(params: Parameters, schedule=None) -> Path:
    """The generated ABHV file for (params, schedule), in the cache, generated once."""
    key_parts = [_generator_fingerprint(), params.content_hash(),
                 None if schedule is None else schedule.content_hash()]
    key = sha(json.dumps(key_parts))[:20]
    path = cache_dir() / "src" / f"abhv-{key}.c"
    if _GENERATED.get(key) == path and path.is_file():
        return path
    if not path.is_file():
        from .codegen import generate_c
        atomic_write(path, generate_c(params, ndim=None, schedule=schedule))
        BUILD_STATS["generated"] += 1
    _GENERATED[key] = path
    return path


def load_model(params: Union[Parameters, Mapping[str, float], None] = None, *,
               ndim: Optional[int] = None, schedule: ScheduleLike = None,
               asan: Optional[bool] = None, kernel: bool = True,
               extra_cflags: Sequence[str] = ()) -> Equations:
    """The generated ABHV model for (params, schedule), built and loaded.

    params: a Parameters, or a mapping of changes to the defaults.  The generated file
    serves NDIM 4 and 5 (4 only with a schedule); `ndim` (default 4) is the NDIM the
    numpy wrappers use.
    """
    if params is None:
        params = Parameters.default()
    elif isinstance(params, Mapping):
        params = Parameters.from_dict(params)
    elif not isinstance(params, Parameters):
        raise TypeError(f"params must be an abhv_auto.vehicle.model.Parameters or a mapping of "
                        f"changes, got {type(params).__name__}")
    schedule = as_schedule(schedule)
    ndim = 4 if ndim is None else int(ndim)
    if ndim not in (4, 5) or (schedule is not None and ndim != 4):
        raise ValueError(f"the ABHV model has NDIM 4 or 5 (4 with a schedule), got {ndim}")
    return load_source(model_source(params, schedule), ndim=ndim, asan=asan, kernel=kernel,
                       extra_cflags=extra_cflags, params=params, schedule=schedule)


def load_equations(equations_c=None, *, params=None, ndim: Optional[int] = None,
                   schedule: ScheduleLike = None, asan: Optional[bool] = None,
                   kernel: bool = True, extra_cflags: Sequence[str] = ()) -> Equations:
    """A user file (path or text) through the engine, or (equations_c None) the
    generated ABHV model for (params, schedule)."""
    if equations_c is None:
        return load_model(params, ndim=ndim, schedule=schedule, asan=asan, kernel=kernel,
                          extra_cflags=extra_cflags)
    if params is not None or schedule is not None:
        raise ValueError("params and schedule apply to the generated ABHV model only, "
                         "not to a user equations file")
    return build.load_equations(equations_c, ndim=ndim, asan=asan, kernel=kernel,
                                extra_cflags=extra_cflags)


register_provider("abhv", load_model)
