"""numpy, loaded on first use.

`abhv-auto run` on a small problem must start faster than AUTO's own Python driver
(about 0.1 s here); importing numpy alone costs 60-120 ms.  A run that only writes
the b./s./d. files and prints the screen table never touches an array, so the engine
modules take numpy from here: a module object registered as ``numpy`` whose real
import happens at the first attribute access (importlib's LazyLoader).  Any later
``import numpy`` (the user's, scipy's) gets the same module, loaded or not, so
there is still exactly one numpy.
"""
from __future__ import annotations

import importlib.util
import sys


def _lazy(name: str):
    mod = sys.modules.get(name)
    if mod is not None:
        return mod
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:   # no numpy: fail where it is used, clearly
        raise ImportError(f"abhv_auto needs {name}: pip install {name}")
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    loader.exec_module(mod)
    return mod


np = _lazy("numpy")


def loaded() -> bool:
    """Whether numpy has really been imported (tests of the lean start-up use it)."""
    mod = sys.modules.get("numpy")
    return mod is not None and type(mod).__name__ != "_LazyModule"
