"""Case 5 (stability map) acceptance on the vehicle: the fold curve from the
Case 1 fold and the Hopf curve from the Case 2 Hopf point, as shipped; the
Hopf curve passes through the Case 3 Hopf point (delta_e 8.79); the sign of
l1 at the Case 2 Hopf point against the stock AUTO-07p's own GH test
function on the same curve (its d. file, same generated C file).
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from abhv_auto.oracle import auto07p
from abhv_auto.study.cases import constants_dir
from abhv_auto.study.stability_map import findings, stability_map_figure
from abhv_auto.vehicle import codegen
from abhv_auto.engine.runner import run


@pytest.fixture(scope="module")
def ours(tmp_path_factory):
    out = tmp_path_factory.mktemp("case5")
    res = {"case1a": run(constants_dir() / "c.case1a", outdir=out)}
    for n, r in (("case2a", "case1a"), ("case3a", "case1a"), ("case5a", "case1a"), ("case5b", "case1a"),
                 ("case5c", "case2a"), ("case5d", "case2a")):
        res[n] = run(constants_dir() / f"c.{n}", restart=res[r], outdir=out)
    res["_out"] = out
    return res


def test_fold_curve_through_the_case1_fold(ours):
    lp = ours["case1a"].special("LP")[0]
    fold = ours["case5a"].points + ours["case5b"].points
    start = ours["case5a"].points[0]
    assert start.par[0] == pytest.approx(lp.par[0], abs=1e-8) and start.par[1] == pytest.approx(0.268)
    phi = np.array([p.par[1] for p in fold])
    assert phi.min() == pytest.approx(0.1, abs=1e-9) and phi.max() == pytest.approx(1.2, abs=1e-9)
    # every point is a fold: F_u has an eigenvalue 0 (relative to the spectrum)
    for p in fold[::10]:
        ev = np.abs(p.ev)
        assert ev.min() <= 1e-7 * ev.max()


def test_hopf_curve_passes_through_the_case3_hopf_point(ours):
    hb3 = ours["case3a"].special("HB")[0]
    uz = [p for p in ours["case5d"].special("UZ") if abs(p.par[0] - 8.79) < 1e-12]
    assert len(uz) == 1
    assert abs(uz[0].par[1] - hb3.par[1]) < 1e-6
    # a Hopf point: a pair on the imaginary axis with the curve's omega
    omega = np.sqrt(uz[0].u[0, 2 * 4])
    pair = [z for z in uz[0].ev if abs(z.real) < 1e-9 * max(1.0, abs(z)) and z.imag > 0]
    assert len(pair) == 1 and pair[0].imag == pytest.approx(omega, rel=1e-8)


def test_case2_hopf_point_is_subcritical_and_map_is_drawn(ours):
    hb2 = ours["case2a"].special("HB")[0]
    assert hb2.l1 > 0 and hb2.criticality == "subcritical"
    # l1 along the curve starts at the one-parameter value
    assert ours["case5c"].points[0].l1 == pytest.approx(hb2.l1, rel=1e-4)
    lines = findings(ours)
    assert any("subcritical" in ln and "Case 2 Hopf point" in ln for ln in lines)
    fig = stability_map_figure(ours, ours["_out"] / "case5_stability_map.png")
    assert fig.stat().st_size > 20000


def test_l1_sign_agrees_with_stock_auto(ours, tmp_path):
    if not auto07p.ensure_installed():
        pytest.skip(f"stock AUTO-07p not available: {auto07p.unavailable_reason()}")
    c_file = codegen.write_model_c(tmp_path / "abhv.c")
    r1 = auto07p.run(constants_dir() / "c.case1a", c_file, workdir=tmp_path, timeout=600)
    r2 = auto07p.run(constants_dir() / "c.case2a", c_file, restart=r1.s, workdir=tmp_path)
    r5 = auto07p.run(constants_dir() / "c.case5c", c_file, restart=r2.s, workdir=tmp_path)
    gh = re.findall(r"^\s*\d+\s+(\d+)\s+GH   Function:\s+(\S+) \((\w+)\)", r5.d.read_text(), re.M)
    assert gh, "the stock AUTO-07p wrote no GH test function"
    pt, value, word = gh[0]   # its first GH line: the first step off the Case 2 Hopf point
    ours_pt = ours["case5c"].points[int(pt) - 1]
    assert np.sign(float(value)) == np.sign(ours_pt.l1) == 1 and word == "subcritical"
    assert ours_pt.l1 == pytest.approx(float(value), rel=5e-3)
