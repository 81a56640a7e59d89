"""Generated inputs of the fuzz beyond byte mutations: user files whose functions
are named like the kernel's internals, models of any NDIM or broken at their
start, sizes at the fixed-width limits of b./s./d., AUTO scripts and study files
with their known configuration errors."""
from __future__ import annotations

import re
from pathlib import Path
from typing import List

REPO = Path(__file__).resolve().parents[1]
AB = REPO / "examples" / "ab.c"

# ------------------------------------------------------------ symbol clashes
#: routines of AUTO's user interface, and what the C runtime puts in every library
_NOT_INTERNAL = {"func", "stpnt", "bcnd", "icnd", "fopt", "pvls", "getp", "main",
                 "frame_dummy", "register_tm_clones", "deregister_tm_clones"}


def kernel_internal_names() -> List[str]:
    """The kernel's non-static functions other than its abk_* API, read from its sources
    (csrc/): the names a user file could clash with, whether or not the library exports
    them (so the list outlives the fix that hides them).  Fortran/LAPACK externs (a
    trailing underscore) are not the kernel's own."""
    from abhv_auto.engine.build import csrc_dir
    names = set()
    for f in sorted(csrc_dir().rglob("*.c")):
        names.update(re.findall(r"^(?!static\b)(?:const\s+|unsigned\s+|struct\s+)*"
                                r"[A-Za-z_]\w*[\s*]+\**([a-z_]\w*)\s*\(", f.read_text(), re.M))
    return sorted(n for n in names if not n.startswith(("abk_", "_")) and not n.endswith("_")
                  and n not in _NOT_INTERNAL)


#: how a user file can carry a kernel name: an unused function (the kernel must not call
#: it), a helper that func calls (func must get its own), a data object of that name
CLASH_FORMS = ("unused", "helper", "data")


def clash_source(names: List[str], form: str) -> str:
    """ab.c plus definitions named `names`; the model's values are unchanged."""
    text = AB.read_text()
    extra = []
    for n in names:
        if form == "unused":
            extra.append(f"int {n}(void) {{ return 0; }}")
        elif form == "helper":
            extra.append(f"double {n}(double x) {{ return x; }}")
        else:
            extra.append(f"double {n}[64] = {{0}};")
    if form == "helper":   # func uses them: exp(u2) -> exp(n1(n2(u2)))
        call = "u2"
        for n in names:
            call = f"{n}({call})"
        head = "\n".join(f"double {n}(double x);" for n in names)
        text = text.replace("#include \"auto_f2c.h\"\n", f"#include \"auto_f2c.h\"\n{head}\n")
        text = text.replace("double e = exp(u2);", f"double e = exp({call});")
    return text + "\n" + "\n".join(extra) + "\n"


# ------------------------------------------------------------ generated models
def linear_model() -> str:
    """u_i' = (i+1) PAR(1) - u_i for any NDIM (the branch u_i = (i+1) PAR(1) exactly),
    with its Jacobians: the cheapest model of a large NDIM."""
    return """#include "auto_f2c.h"
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)icp;
    for (integer i = 0; i < ndim; i++) f[i] = (i + 1) * par[0] - u[i];
    if (ijac == 0) return 0;
    for (integer k = 0; k < ndim * ndim; k++) dfdu[k] = 0;
    for (integer i = 0; i < ndim; i++) dfdu[i + i * ndim] = -1;
    if (ijac == 1) return 0;
    for (integer i = 0; i < ndim; i++) dfdp[i] = i + 1;
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ (void)t; for (integer i = 0; i < ndim; i++) u[i] = 0; par[0] = 0; return 0; }
int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
"""


NAN_START = """#include "auto_f2c.h"
#include <math.h>
/* NaN at the very first call: the start point cannot be accepted */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{ (void)ndim; (void)u; (void)icp; (void)par; (void)ijac; (void)dfdu; (void)dfdp;
  f[0] = NAN; return 0; }
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ (void)ndim; (void)t; u[0] = 0; par[0] = 0; return 0; }
int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
"""

# ------------------------------------------------------------ header widths
#: NTST of a periodic run around the s. header's I5 field; NCOL up to its limit
WIDE_NTST = (9999, 10000, 10001, 20000, 99999, 100000)
#: parameter indices and labels around AUTO's 9999
WIDE_INDEX = (9998, 9999, 10000, 99999)
#: NDIM of an equilibrium run of linear_model: wide records, not wide fields
WIDE_NDIM = (7, 8, 14, 15, 99, 400)

# ------------------------------------------------------------ AUTO scripts
#: scripts with a known bad step; each is one line appended to a correct first run
SCRIPT_LINES = [
    "x = 1 / 0",
    "undefined_name + 1",
    "run(e='ab', c='ab.1', restart=42)",
    "run(e='ab', c='ab.1', restart=[1, 2, 3])",
    "run(e='nosuch', c='ab.1')",
    "run(e='ab', c='nosuch')",
    "run(e='ab', c='ab.1', NMX=-1, DSMIN=1.0)",
    "run(e='ab', c='ab.1', ICP=[10000])",
    "run(ab('HB0'), c='ab.2')",
    "run(ab('XX9'), c='ab.2')",
    "run(ab(9999), c='ab.2')",
    "load('nosuch')",
    "sl('nosuch')",
    "loadbd('nosuch')",
    "save(ab, '')",
    "save(ab, 'no/such/dir/x')",
    "rl('nosuch')",
    "cl(); cl()",
    "import sys; sys.exit(0)",
    "raise ValueError('from the user')",
    "ab = ab + 1",
    "run(ab('UZ1'), NMX=5, sv='')",
    "run(ab('UZ1'), NMX=5, sv='a' * 300)",
    "print(ab['HB0'])",
    "def f(:",
]
SCRIPT_HEAD = "ab = run(e='ab', c='ab.1', NMX=60)\n"

# ------------------------------------------------------------ studies
RATE = REPO / "tests" / "models" / "rate_linear.c"
RATE_CONSTANTS = """NDIM = 1, IPS = 1, IRS = 0, ILP = 1, ISW = 1
ICP = [1]
NMX = 40, NPR = 0, RL0 = -1.0, RL1 = 0.5
DS = 0.01, DSMIN = 1e-05, DSMAX = 0.05
UZR = {1: [0.1, 0.25]}
"""


def study_text(constants: str = "c.rate", equations: str = str(RATE),
               grid: str = '"PAR(2)" = [1.0, 2.0]', extra: str = "") -> str:
    return (f'name = "fz"\nnominal = true\n[[runs]]\nconstants = "{constants}"\n'
            f'equations = "{equations}"\n{extra}[grid]\n{grid}\n')


#: (name, study text, files beside it): configuration errors every variant would share;
#: each must be one error before any variant runs (issue 20 item 3)
STUDY_CONFIG_ERRORS = [
    ("missing constants", study_text(constants="c.nosuch"), {}),
    ("missing equations", study_text(equations="nosuch.c"), {"c.rate": RATE_CONSTANTS}),
    ("constants not a constants file", study_text(constants="rate.c"),
     {"rate.c": RATE.read_text()}),
    ("NDIM = -1", study_text(), {"c.rate": RATE_CONSTANTS.replace("NDIM = 1", "NDIM = -1")}),
    ("DSMIN > DSMAX", study_text(), {"c.rate": RATE_CONSTANTS.replace("DSMIN = 1e-05",
                                                                      "DSMIN = 1.0")}),
    ("unknown key", study_text(), {"c.rate": RATE_CONSTANTS + "NOSUCHKEY = 1\n"}),
    ("restart of no run", study_text(extra='restart = "nosuch"\n'),
     {"c.rate": RATE_CONSTANTS}),
]
#: sampling with nothing to sample: a warning, then the nominal alone
STUDY_NOTHING_TO_SAMPLE = ('name = "fz"\n[[runs]]\nconstants = "c.rate"\n'
                           f'equations = "{RATE}"\n[monte_carlo]\nsamples = 2\n')
STUDY_TOKENS = ['"', "[", "]", "{", "}", "=", "0", "-1", "1e999", "nan", '"PAR(0)"',
                '"PAR(99999)"', "samples = 0", "samples = -1", "seed = -1", "num = 0",
                "step = 0", 'base = "case9"', "nominal = 3", "[[runs]]", "[grid]",
                '"PAR(2)" = []', '"PAR(2)" = [7.0]', "keep_files = true", "\\", "é"]
