#!/usr/bin/env python3
"""Case 4 of the paper as a driver script: level flight (or any climb angle)
by Extended Bifurcation Analysis.

    python scripts/case4.py [GAMMA_DEG] [OUTDIR]
"""
import sys
from pathlib import Path

from abhv_auto.study import eba

gamma = float(sys.argv[1]) if len(sys.argv) > 1 else 0.0
out = Path(sys.argv[2] if len(sys.argv) > 2 else "out")
res = eba.level_flight(gamma_c=gamma, outdir=out, figures=True)
print(f"schedule phi(delta_e) over {len(res.nodes)} nodes; all trims unstable: {res.all_unstable()}")
print(f"optimal combination: {res.optimal}")
print(f"step 2 retraces step 1: {res.retrace}")
print("figures:", ", ".join(str(f) for f in res.figures))
