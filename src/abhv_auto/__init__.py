"""abhv_auto: AUTO-07p-style continuation over a bundled C kernel.

The ABHV (air-breathing hypersonic vehicle) longitudinal model is the first
user; the kernel is generic and takes any AUTO-style C equations file.

    import abhv_auto
    res = abhv_auto.run("constants/c.case1a", outdir="out")   # one AUTO constants file
    tr = abhv_auto.trim(phi=0.268, gamma=0.0)                  # level-flight trim
    m = abhv_auto.modal(tr)                                    # eigen-analysis, zeros
    sim = abhv_auto.simulate(tr.state, tr.de_deg, tr.phi, 10.0)
    bru = abhv_auto.Model([x, y], [a, b], [f1, f2], start={...})  # a model in sympy
    res = abhv_auto.run("c.brusselator.1", equations=bru)

Layers (imports point down only): `engine` (the generic AUTO-style driver),
`vehicle` (the ABHV model), `study` (the paper's cases, EBA, figures), `oracle`
(the stock AUTO-07p, comparison, benchmark), `cli` on top.  `abhv_auto.trim`,
`.modal` and `.simulate` are the functions; their modules are
`abhv_auto.vehicle.trim` etc. (e.g. `from abhv_auto.vehicle.trim import TrimError`).
"""
from typing import TYPE_CHECKING

__version__ = "0.1.0"

# The names are resolved on first use (PEP 562): `abhv-auto run` with a user file never
# pays for the vehicle model, scipy or sympy.  Importing the package registers the
# generated model with the engine (abhv_auto.vehicle does that without loading it).
from . import vehicle  # noqa: E402,F401

_EXPORTS = {
    "run": ("engine.runner", "run"), "Result": ("engine.runner", "Result"),
    "trim": ("vehicle.trim", "trim"), "modal": ("vehicle.modal", "modal"),
    "simulate": ("vehicle.simulate", "simulate"), "Parameters": ("vehicle.model", "Parameters"),
    "Constants": ("engine.constants", "Constants"),
    "parse_constants": ("engine.constants", "parse_constants"),
    "read_b": ("engine.io", "read_b"), "read_s": ("engine.io", "read_s"),
    "read_d": ("engine.io", "read_d"),
    # models written in Python (sympy -> generated C with exact Jacobians)
    "Model": ("engine.symbolic", "Model"),
    # results for pandas / xarray / NetCDF (engine/frames.py)
    "diagram_frame": ("engine.frames", "diagram_frame"),
    "solutions_dataset": ("engine.frames", "solutions_dataset"),
    "save_netcdf": ("engine.frames", "save_netcdf"),
    "load_netcdf": ("engine.frames", "load_netcdf"),
}

__all__ = list(_EXPORTS) + ["__version__"]

if TYPE_CHECKING:   # what type checkers see; at run time each name loads on first use
    from .engine.constants import Constants, parse_constants
    from .engine.frames import diagram_frame, load_netcdf, save_netcdf, solutions_dataset
    from .engine.io import read_b, read_d, read_s
    from .engine.runner import Result, run
    from .engine.symbolic import Model
    from .vehicle.model import Parameters
    from .vehicle.modal import modal
    from .vehicle.simulate import simulate
    from .vehicle.trim import trim


def __getattr__(name: str) -> object:
    try:
        module, attr = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'abhv_auto' has no attribute {name!r}") from None
    from importlib import import_module
    value = getattr(import_module(f".{module}", __name__), attr)
    globals()[name] = value
    return value


def __dir__() -> list:
    return sorted(set(globals()) | set(_EXPORTS))
