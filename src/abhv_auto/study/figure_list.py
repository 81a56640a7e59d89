"""out/figures.md: every figure of the paper, the file of ours that corresponds to it, and
what differs and why.  Written by `run_cases` beside the figures it made."""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, List, Sequence, Tuple

#: (paper figure, its subject as the paper captions it, our file stems, what differs and why)
PAPER_FIGURES: List[Tuple[str, str, Sequence[str], str]] = [
    ("1", "vehicle geometry (drawing from Bolender & Doman)", (),
     "a drawing, not a result: no counterpart."),
    ("2", "scramjet cross-section (drawing from Bolender & Doman)", (),
     "a drawing, not a result: no counterpart."),
    ("3 (a-d)", "aerodynamic coefficients C_L, C_D, C_M at three elevator settings; thrust vs "
     "phi for alpha = -5, 0, 5 deg", ("aero_data",),
     "same content; drawn over the validity ranges of alpha and phi only; C_D is almost even "
     "in delta_e, so its +-15 deg curves coincide (said in the panel title)."),
    ("4", "total vs aerodynamic pitching-moment coefficient", ("cm_total_vs_aero",),
     "C_M,total for five phi against C_M,aero, qbar of the nominal trim; the level trim marked."),
    ("5 (a)", "pole / transmission-zero map of the Jacobian linearisation", ("pole_zero_map",),
     "an inset magnifies the lightly damped phugoid pair (modulus ~ 0.006 1/s), which sits on "
     "the origin at the scale of the short-period poles."),
    ("5 (b)", "open-loop time simulation around the nominal condition", ("open_loop_nominal",),
     "the run stops where alpha reaches 10 deg, the edge of the validity envelope (about "
     "3 s): beyond it the curve fits would be extrapolated; the title says so."),
    ("6 (a-d)", "Case 1: bifurcation diagram in delta_e (alpha, Ma, theta, Q)", ("case1_states",),
     "Q = 0 at every equilibrium: no panel (the title says so); theta wrapped to (-180, 180] "
     "(the stable branch near +175 deg, not -185); insets magnify the fold with the two Hopf "
     "points beside it; branch parts outside the validity envelope are grey (the whole "
     "stable branch: alpha < -10 deg, qbar < 500 psf)."),
    ("7 (a)", "flight-path angle vs delta_e", ("case1_gamma",), "grey outside the envelope."),
    ("7 (b)", "time simulation settling to the stable point", ("settling_case1_stable",),
     "the title states that this equilibrium lies outside the envelope (alpha -17 deg, "
     "qbar 410 psf): simulated without limits."),
    ("8 (a-d)", "Case 2: bifurcation diagram in phi with the periodic branch", ("case2_states",
                                                                              "case2_period",
                                                                              "case2_phase",
                                                                              "case2_orbits_time"),
     "periodic orbits drawn as max/min envelopes (dotted: unstable); their folds marked LPC; "
     "almost all of it lies above the Mach range of the envelope (qbar > 2000 psf), so it is "
     "grey. Extra: the period along the branch, phase plots and time histories of four orbits "
     "of different size."),
    ("9 (a, b)", "time simulation near the Hopf point at phi = 0.8", ("hopf_case2_response",),
     "the Hopf equilibrium itself lies outside the envelope (Ma 7.68 > 6.84); the run stops at "
     "t = 4.9 s where alpha leaves -10..10 deg. The paper shows the long-time aperiodic "
     "response (erratic oscillations, theta diverging); integrated on, it reaches alpha of "
     "+-120 deg and Mach 1, far outside the curve fits' range, so we do not draw that part."),
    ("10", "flight-path angle in the phi continuation", ("case2_gamma",),
     "grey outside the envelope."),
    ("11 (a-d)", "Case 3: phi continuation around alpha = 0", ("case3_states", "case3_gamma"),
     "Q panel dropped (0 throughout); both branches of the paper's pair drawn: the one from "
     "the Case 1 trim at delta_e = 8.79 deg with alpha ~ 0 (its start and the level-flight "
     "point, phi = 0.5605, marked; Ma > 10 throughout, above the envelope's Mach range) and "
     "the one from the Case 1 trim at delta_e = 8.79 deg on the lower sheet (alpha -15.8 deg, "
     "Ma 3.2; its start marked): stable up to a Hopf point at phi = 1.685, then two folds "
     "near phi 1.95 and 1.90 (c.case3s, c.case3c, c.case3d); wherever phi <= 1.2 its alpha is "
     "below -10 deg (and qbar below 500 psf for phi < 0.5), so it is grey as well. Extra: "
     "gamma vs phi as its own figure."),
    ("12", "delta_e-phi schedule of the EBA level-flight continuation", ("case4_schedule",),
     "the optimal combination (least distance from the origin, with 15 deg and 1.2 of equal "
     "length) and the distance arc drawn and explained in the legend; it lies OUTSIDE the "
     "envelope (Ma 10.46, qbar > 2000 psf), and the legend says so; the best combination "
     "inside the envelope (the same distance, least over the schedule's part inside it) is "
     "marked too: delta_e 12.54 deg, phi 0.268, on the qbar = 2000 psf bound beside the "
     "nominal trim. The part of the schedule outside the envelope (delta_e > 15 deg, or "
     "Ma > 6.84) is grey."),
    ("13 (a, b)", "flight-path angle and Mach number along the schedule", ("case4_gamma_mach",),
     "(a) gamma = 0 by construction, a flat line; we plot the deviation of the step-2 trims "
     "from it instead (1e-5 deg, the spline error, zero at the nodes); (b) Mach coloured by "
     "phi, with the envelope's Mach band."),
    ("14 (a-d)", "locus of the level-flight trims from EBA (3-D and projections)",
     ("case4_locus3d", "case4_loci"),
     "theta = alpha on the schedule (gamma = 0), so theta has no panel; step 1 drawn as a wide "
     "light band under the step-2 line, so the dashes (unstable) stay visible."),
]


def write_figure_list(outdir, figures: Iterable) -> Path:
    """Write outdir/figures.md for the figure files made (their names, any format)."""
    outdir = Path(outdir)
    made = {Path(f).stem: Path(f).name for f in figures}
    lines = ["# Figures of the paper and their counterparts", "",
             "Generated by `abhv-auto cases`. Every figure marks what lies outside the model's "
             "validity envelope (paper Table 1: phi 0.1..1.2, delta_e -15..15 deg, alpha "
             "-10..10 deg, qbar 500..2000 psf, i.e. Ma 3.42..6.84 at the model's altitude) in "
             "grey; summary.txt says per labelled point whether it is inside.", "",
             "| paper figure | subject | our file(s) | what differs and why |",
             "|---|---|---|---|"]
    used = set()
    for num, subject, stems, note in PAPER_FIGURES:
        files = [made[s] for s in stems if s in made]
        used.update(stems)
        missing = [s for s in stems if s not in made]
        cell = ", ".join(f"`{f}`" for f in files) if files else "-"
        if missing:
            cell += " (not made in this run: " + ", ".join(missing) + ")"
        row = [num, subject, cell, note]
        lines.append("| " + " | ".join(c.replace("|", "/") for c in row) + " |")
    extra = [n for s, n in made.items() if s not in used]
    if extra:
        lines += ["", "Figures without a paper counterpart: " + ", ".join(f"`{n}`" for n in extra)]
    path = outdir / "figures.md"
    path.write_text("\n".join(lines) + "\n")
    return path
