#!/usr/bin/env python3
"""Case 1 of the paper as a driver script (copy and edit it).

Equilibria of the ABHV in delta_e at phi = 0.268 from the nominal level trim,
both directions; the fold near delta_e = 1.76 deg and the Hopf points beside
it.  Writes b./s./d. files and the diagrams into OUTDIR (default out/).

    python scripts/case1.py [OUTDIR]
"""
import sys
from pathlib import Path

import abhv_auto
from abhv_auto.study.cases import constants_dir
from abhv_auto.study.plotting import diagram_figure

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
down = abhv_auto.run(constants_dir() / "c.case1a", outdir=out)   # toward the fold
up = abhv_auto.run(constants_dir() / "c.case1b", outdir=out)     # toward larger delta_e
print(down.summary())
print(up.summary())

lp = down["LP1"]
print(f"fold: delta_e = {lp.par[0]:.6f} deg, Mach = {lp.u[0, 0]:.5f}")
for hb in down.special("HB"):
    print(f"Hopf: delta_e = {hb.par[0]:.6f} deg, period estimate {hb.par[10]:.2f} s")

sections = down.sections + up.sections
diagram_figure(sections, "de", ["alpha", "Ma", "theta", "Q"], out / "case1_states.png",
               start=down.points[0], title="Case 1")
diagram_figure(sections, "de", ["gamma"], out / "case1_gamma.png", start=down.points[0])
