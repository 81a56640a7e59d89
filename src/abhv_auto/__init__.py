"""abhv_auto: AUTO-07p-style continuation over a bundled C kernel.

The ABHV (air-breathing hypersonic vehicle) longitudinal model is the first
user; the kernel is generic and takes any AUTO-style C equations file.

    import abhv_auto
    res = abhv_auto.run("constants/c.case1a", outdir="out")   # one AUTO constants file
    tr = abhv_auto.trim(phi=0.268, gamma=0.0)                  # level-flight trim
    m = abhv_auto.modal(tr)                                    # eigen-analysis, zeros
    sim = abhv_auto.simulate(tr.state, tr.de_deg, tr.phi, 10.0)

Layers (imports point down only): `engine` (the generic AUTO-style driver),
`vehicle` (the ABHV model), `study` (the paper's cases, EBA, figures), `oracle`
(the stock AUTO-07p, comparison, benchmark), `cli` on top.  `abhv_auto.trim`,
`.modal` and `.simulate` are the functions; their modules are
`abhv_auto.vehicle.trim` etc. (e.g. `from abhv_auto.vehicle.trim import TrimError`).
"""
__version__ = "0.1.0"

from .engine.constants import Constants, parse_constants  # noqa: E402
from .engine.io import read_b, read_d, read_s  # noqa: E402
from . import vehicle  # noqa: E402,F401 (registers the generated model)
from .vehicle.model import Parameters  # noqa: E402
from .engine.runner import Result, run  # noqa: E402
from .vehicle.modal import modal  # noqa: E402,F811
from .vehicle.simulate import simulate  # noqa: E402,F811
from .vehicle.trim import trim  # noqa: E402,F811

__all__ = ["run", "Result", "trim", "modal", "simulate", "Parameters", "Constants",
           "parse_constants", "read_b", "read_s", "read_d", "__version__"]
