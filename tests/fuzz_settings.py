"""What every fuzz test shares: paths, the scale and budget, the per-input check."""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Optional

from hypothesis import HealthCheck, Phase, settings

from fuzzing import BAD, KNOWN, PENDING, TALLY

REPO = Path(__file__).resolve().parents[1]
AB = REPO / "examples" / "ab.c"
F90 = REPO / "examples" / "ab.f90"
CRASHY = REPO / "tests" / "models" / "crashy.c"
AB_TEXT = ("NDIM=2, IPS=1, IRS=0, ILP=1, ICP=[1], NMX=60, NPR=20, RL0=0.0, RL1=0.15\n"
           "DS=0.01, DSMIN=0.005, DSMAX=0.05, UZR={1: 0.1}, ISP=2, ISW=1\n"
           "EPSL=1e-7, EPSU=1e-7, EPSS=1e-5, ITMX=9, ITNW=5, NWTN=3, JAC=0, MXBF=10\n")
#: `make test` runs scale 1 (a small part of the suite's time), `make fuzz` scale 12
SCALE = float(os.environ.get("ABHV_FUZZ_SCALE", "1"))
TIMEOUT = 20.0   # per run, seconds: a run that was not meant to loop and takes that long hangs


def budget(n: int, cap: int = 10**9) -> settings:
    """n inputs at scale 1, seeded; no shrinking (a failing input is reported as it was
    generated, with its reproducer, and shrinking a child process costs minutes)."""
    return settings(max_examples=max(1, min(cap, int(n * SCALE))), derandomize=True,
                    deadline=None, database=None, print_blob=True,
                    phases=[Phase.explicit, Phase.generate],
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much,
                                           HealthCheck.function_scoped_fixture])


def check(surface: str, kind: str, what: Optional[str] = None) -> None:
    """A bug of a class in neither PENDING nor KNOWN fails at once, with its reproducer;
    a listed one is counted for the tally.  what: the class's middle part, if any (the
    class is the one the input was filed under, which already says it)."""
    if kind not in BAD:
        return
    cls = TALLY.last_class   # as filed (outcome() may file under a class of its own)
    if cls not in PENDING and cls not in KNOWN:
        raise AssertionError(f"{cls}: {TALLY.bugs[cls][-1]}")


def fresh(template: Path) -> Path:
    """A new working directory holding a copy of template's files."""
    d = Path(tempfile.mkdtemp(prefix="abhv-fuzz-cli-"))
    for f in template.iterdir():
        if f.is_file():
            shutil.copy(f, d / f.name)
    return d
