#!/usr/bin/env python3
"""Case 2 of the paper as a driver script: equilibria in phi at delta_e = 12.5
deg from the Case 1 UZ point, the Hopf point near phi = 0.80, and the branch
of periodic orbits born there (NTST 50, NCOL 4), drawn on the same diagram.

    python scripts/case2.py [OUTDIR]
"""
import sys
from pathlib import Path

import abhv_auto
from abhv_auto.study.cases import constants_dir, periodic_figures
from abhv_auto.study.plotting import diagram_figure

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
s_case1 = out / "s.case1a"
if not s_case1.exists():
    abhv_auto.run(constants_dir() / "c.case1a", outdir=out)
up = abhv_auto.run(constants_dir() / "c.case2a", restart=s_case1, outdir=out)
down = abhv_auto.run(constants_dir() / "c.case2b", restart=s_case1, outdir=out)
orbits = abhv_auto.run(constants_dir() / "c.case2po", restart=up, outdir=out)   # from 'HB1'
for r in (up, down, orbits):
    print(r.summary())
sections = up.sections + down.sections + orbits.sections
diagram_figure(sections, "phi", ["alpha", "Ma", "theta", "Q"], out / "case2_states.png",
               start=up.points[0], periodic=True, title="Case 2")
periodic_figures(orbits, out)
