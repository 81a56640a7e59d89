#!/usr/bin/env python3
"""Case 3 of the paper as a driver script: equilibria in phi at delta_e = 8.79
deg, restarted from the Case 1 point at that delta_e with alpha ~ 0 (the second
UZ of run case1a).  Runs Case 1's first leg itself if its s. file is missing.

    python scripts/case3.py [OUTDIR]
"""
import sys
from pathlib import Path

import abhv_auto
from abhv_auto.study.cases import constants_dir
from abhv_auto.study.plotting import diagram_figure

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
s_case1 = out / "s.case1a"
if not s_case1.exists():
    abhv_auto.run(constants_dir() / "c.case1a", outdir=out)
runs = [abhv_auto.run(constants_dir() / f"c.case3{d}", restart=s_case1, outdir=out) for d in "ab"]
for r in runs:
    print(r.summary())
level = [p for p in runs[0].special("UZ") if abs(p.par[3]) < 1e-9]
if level:
    print(f"level flight (gamma = 0) at phi = {level[0].par[1]:.6f}")
sections = [s for r in runs for s in r.sections]
diagram_figure(sections, "phi", ["alpha", "Ma", "theta", "Q"], out / "case3_states.png", title="Case 3")
diagram_figure(sections, "phi", ["gamma"], out / "case3_gamma.png", title="Case 3")
