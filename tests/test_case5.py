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
from abhv_auto.study import stability_map as sm
from abhv_auto.study.stability_map import findings, stability_map_figure
from abhv_auto.study.trim_sheets import trims_at
from abhv_auto.vehicle import reference
from abhv_auto.vehicle import codegen
from abhv_auto.engine.runner import run
from figcheck import assert_drawn_png  # noqa: E402


@pytest.fixture(scope="module")
def ours(tmp_path_factory):
    out = tmp_path_factory.mktemp("case5")
    res = {"case1a": run(constants_dir() / "c.case1a", outdir=out)}
    res["case4a"] = run(constants_dir() / "c.case4a", outdir=out)
    for n, r in (("case2a", "case1a"), ("case3a", "case1a"), ("case5a", "case1a"), ("case5b", "case1a"),
                 ("case5c", "case2a"), ("case5d", "case2a"), ("case5s", "case1a"), ("case5g", "case5s"),
                 ("case5h", "case5s")):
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
    assert_drawn_png(fig)


def test_case2_hopf_l1_is_kuznetsovs(ours):
    """l1 at the Case 2 Hopf point against tests/hopf_reference.py (exact derivatives of
    the sympy equations, numpy eigenvectors, Kuznetsov's formula) at the root-finder's
    Hopf point: 0.0055283740; ours reaches 8.3e-6 relative."""
    import hopf_reference
    from test_periodic import _case2_hopf_reference
    hb2 = ours["case2a"].special("HB")[0]
    _, ref = _case2_hopf_reference(list(hb2.u[0]) + [12.5, hb2.par[1]])
    l1, omega = hopf_reference.first_lyapunov(ref.state, 12.5, ref.phi)
    assert l1 == pytest.approx(0.0055283740, rel=1e-8)
    assert hb2.l1 == pytest.approx(l1, rel=1e-4)
    assert 2 * np.pi / omega == pytest.approx(hb2.par[10], rel=1e-10)


def test_generalized_hopf_truth_of_case5e():
    """The GH point that data/known_differences.json pins case5e's to: l1 = 0 on the Hopf
    curve, by brentq in phi (Hopf, at fixed Ma) inside brentq in Ma (l1), the reference
    above; the listed truth is this, to the 15 digits it is written with."""
    import hopf_reference
    from scipy.optimize import brentq
    from abhv_auto.oracle.compare import load_known
    from abhv_auto.vehicle.trim import default_equations, trim
    eq = default_equations()
    guess = [11.349, -0.0357, -3.503, 0.0, 6.795, 1.1634]
    tight = dict(xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)

    def point(ma, phi):
        return trim(Ma=ma, phi=phi, guess=guess, equations=eq, check_validity=False, tol=1e-14)

    def pair_real(ma, phi):
        t = point(ma, phi)
        ev = np.linalg.eigvals(np.asarray(eq.func(np.asarray(t.state), np.asarray(t.par), 1)[1]))
        return min((z for z in ev if z.imag > 0), key=lambda z: abs(z.real)).real

    def hopf_phi(ma):
        return brentq(lambda phi: pair_real(ma, phi), 1.10, 1.24, **tight)

    def l1(ma):
        phi = hopf_phi(ma)
        t = point(ma, phi)
        return hopf_reference.first_lyapunov(t.state, t.de_deg, phi)[0]

    ma = brentq(l1, 11.3, 11.4, xtol=1e-14, rtol=4 * np.finfo(float).eps, maxiter=200)
    phi = hopf_phi(ma)
    ref = {"Ma": ma, "phi": phi, "de": point(ma, phi).de_deg}
    (kd,) = [k for k in load_known() if k.job == "case5e" and k.type == "GH"]
    assert set(kd.truth) == set(ref)
    for col, value in kd.truth.items():
        assert value == pytest.approx(ref[col], rel=1e-12), col


def test_l1_sign_agrees_with_stock_auto(ours, tmp_path):
    if not auto07p.available():   # never apt-get from a test (no network, no 30 min wait)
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


# ----------------------------------------------------------------------------- shading data

def _match(trims, u):
    """index of the trim with state u (theta modulo 2 pi), and the distance"""
    d = np.abs(trims.states[:, :2] - u[:2]).max(axis=1)
    d = d + np.abs((trims.states[:, 2] - u[2] + np.pi) % (2 * np.pi) - np.pi)
    k = int(np.argmin(d))
    return k, float(d[k])


def test_trims_and_their_stability_agree_with_the_case_1_3_branches(ours):
    """Every sampled equilibrium of the Case 1-3 cuts is one of the trims found at its (de, phi),
    with the kernel's stability and eigenvalues; at the nominal point the level trim is
    unstable (numpy eigenvalues of the independent reference model) and a stable trim of the
    Case 1 branch (gamma -169 deg) lies above the same point."""
    n = 0
    for name in ("case1a", "case2a", "case3a"):
        for p in ours[name].points[::23]:
            tr = trims_at(p.par[0], p.par[1])
            k, dist = _match(tr, p.u[0])
            assert dist < 1e-7, (name, p.par[:2])
            assert bool(tr.stable[k]) == bool(p.stable), (name, p.par[:2])
            assert sorted(tr.eigenvalues[k].real) == pytest.approx(sorted(p.ev.real), rel=1e-6, abs=1e-9)
            n += 1
    assert n >= 15
    de, phi = reference.REFERENCE_TRIM_DE_DEG, reference.REFERENCE_TRIM_PHI
    tr = trims_at(de, phi)
    k, dist = _match(tr, reference.REFERENCE_TRIM_STATE)
    assert dist < 1e-8 and not tr.stable[k]
    lam = np.linalg.eigvals(reference.jacobian(reference.REFERENCE_TRIM_STATE, np.radians(de), phi))
    assert tr.eigenvalues[k][0].real == pytest.approx(lam.real.max(), rel=1e-6)   # +1.693 1/s
    assert lam.real.max() > 1.6
    stable = [j for j in range(len(tr.stable)) if tr.stable[j]]
    assert len(stable) == 1 and tr.gamma_deg[stable[0]] == pytest.approx(-168.7, abs=0.1)


def test_shading_grid_regions(ours):
    g = sm.trim_grid()
    assert g.max_residual < 1e-10
    # Case 3 cut at phi ~ 2: the kernel's trim there is unstable, and so is every other trim
    p3 = min(ours["case3a"].points, key=lambda p: abs(p.par[1] - 2.0))
    assert not p3.stable and g.at(8.79, 2.0) == 1
    # the nominal point: the level trim is unstable but the Case 1 branch has a stable trim there
    st1 = [p for p in ours["case1a"].points if p.stable and abs(p.par[0] - 12.5) < 0.3]
    assert st1 and g.at(12.5, 0.268) == 2
    # left of the fold curve every trim is unstable
    assert g.at(-5.0, 0.6) == 1
    lines = sm.shading_findings()
    assert len(lines) == 1 and "have a stable trim" in lines[0]
    # with the HB2 Hopf curve: the stable region's left edge follows it to one grid step
    lines = sm.shading_findings(ours)
    edge = [ln for ln in lines if "leftmost node" in ln]
    assert len(edge) == 1
    worst = float(re.search(r"within ([0-9.]+) deg", edge[0]).group(1))
    assert worst <= g.de[1] - g.de[0] + 1e-9


def test_closest_approach_of_two_polylines():
    line = np.array([[0.0, 0.0], [10.0, 2.0]])
    poly = np.array([[5.0, 3.0], [5.0, 1.5]])
    d, ps, pc, i, t = sm.closest_approach(line, poly)
    # perpendicular distance of (5, 1.5) from phi = 0.2 de: |1.5 - 1| / sqrt(1.04)
    assert d == pytest.approx(0.5 / np.sqrt(1.04), rel=1e-12)
    assert ps == pytest.approx([5.0, 1.5]) and i == 0


def test_level_flight_findings_in_numbers(ours):
    """Level flight is unstable on the whole schedule (a real eigenvalue > 0), its complex
    pair stays left of the axis, and the near approach to the HB2 Hopf curve at the
    schedule's end is stated as a number, with the two trims told apart."""
    lines = sm.level_flight_findings(ours)
    head = [ln for ln in lines if "is unstable everywhere" in ln]
    assert len(head) == 1 and "no Hopf point on the schedule" in head[0]
    m = re.search(r"(\d+) of (\d+) trims unstable", head[0])
    assert m and m.group(1) == m.group(2)
    near = [ln for ln in lines if "closest approach" in ln and "HB2" in ln]
    assert len(near) == 1
    d = float(re.search(r"curve: ([0-9.]+)", near[0]).group(1))
    assert 0.0 < d < 0.05
    end = [ln for ln in lines if "schedule ends" in ln]
    assert len(end) == 1 and "not a Hopf point of level flight" in end[0]


# ----------------------------------------------------------------------------- envelope-aware shading

def _stable_trims_inside_slow(de_deg: float, phi: float, env) -> int:
    """Independent count of the stable trims at (de, phi) that lie inside the validity
    envelope, from the reference model's right-hand side alone (vehicle/reference.py):
    for each alpha of a fine scan over the envelope's alpha range, Ma from the pitching
    moment (linear in Ma^2 at fixed alpha), then the gravity direction (sin, cos gamma)
    from the Ma and alpha equations (each affine in sin and cos gamma); a trim is a zero
    of sin^2 + cos^2 - 1.  Roots by brentq, stability by finite-difference eigenvalues."""
    from scipy.optimize import brentq
    de = np.radians(de_deg)

    def solve(alpha):
        m1 = reference.rhs([1.0, alpha, alpha, 0.0], de, phi)[3]
        m2 = reference.rhs([2.0, alpha, alpha, 0.0], de, phi)[3]
        b = (m2 - m1) / 3.0
        ma2 = -(m1 - b) / b if b != 0 else -1.0
        if not ma2 > 0:
            return None
        ma = np.sqrt(ma2)
        f = [reference.rhs([ma, alpha, alpha + g, 0.0], de, phi)[:2] for g in (0.0, np.pi / 2, np.pi)]
        f0 = 0.5 * (f[0] + f[2])          # f(g) = f0 + fs sin g + fc cos g
        fc = 0.5 * (f[0] - f[2])
        fs = f[1] - f0
        sc = np.linalg.solve(np.array([[fs[0], fc[0]], [fs[1], fc[1]]]), -f0)
        return ma, sc

    def h(alpha):
        r = solve(alpha)
        return np.nan if r is None else float(r[1] @ r[1] - 1.0)

    lo, hi = env.ranges["alpha_deg"].lo, env.ranges["alpha_deg"].hi
    grid = np.radians(np.arange(lo - 0.2, hi + 0.2 + 1e-9, 0.05))
    hv = np.array([h(a) for a in grid])
    count = 0
    for k in range(len(grid) - 1):
        if not (np.isfinite(hv[k]) and np.isfinite(hv[k + 1])) or (hv[k] > 0) == (hv[k + 1] > 0):
            continue
        a = brentq(h, grid[k], grid[k + 1], xtol=1e-14)
        ma, (s, c) = solve(a)
        x = np.array([ma, a, a + np.arctan2(s, c), 0.0])
        assert np.abs(reference.rhs(x, de, phi)).max() < 1e-8
        stable = np.linalg.eigvals(reference.jacobian(x, de, phi)).real.max() < 0
        inside = lo <= np.degrees(a) <= hi and env.mach[0] <= ma <= env.mach[1]
        count += int(stable and inside)
    return count


def test_shading_counts_stable_trims_inside_the_envelope_against_a_slow_recount():
    """Issue 21 item 2: the map shades 'a stable trim inside the envelope'.  Per node of three
    grid rows (phi 0.2, 0.6, 1.2: bottom, middle and the bound of the envelope) the grid's
    count of stable trims inside the envelope equals an independent recount from the
    reference model; the region codes follow, and the counts over the whole envelope box
    are the ones the findings state (48 of 5445 nodes with a stable trim inside, 2011 more
    with stable trims only outside it)."""
    from abhv_auto.study.trim_sheets import STABLE_INSIDE, STABLE_OUTSIDE_ONLY
    from abhv_auto.vehicle.envelope import envelope
    env = envelope()
    g = sm.trim_grid()
    jj = np.nonzero((g.de >= -15.0) & (g.de <= 15.0))[0]
    assert len(jj) == 121
    nonzero = 0
    for phi in (0.2, 0.6, 1.2):
        i = int(np.nonzero(g.phi == phi)[0][0])    # the grid holds the bound exactly
        for j in jj:
            slow = _stable_trims_inside_slow(float(g.de[j]), phi, env)
            assert g.n_stable_inside[i, j] == slow, (g.de[j], phi)
            nonzero += slow > 0
            reg = g.valid_region()[i, j]
            if slow:
                assert reg == STABLE_INSIDE
            elif g.n_stable[i, j]:
                assert reg == STABLE_OUTSIDE_ONLY
    assert nonzero >= 3   # the rows do cross the small valid-stable region
    c = sm.shading_counts(g)
    assert c["nodes"] == 5445
    assert c["stable_inside"] + c["stable_outside_only"] == int((g.region()[_box(g)] == 2).sum())
    line = sm.shading_findings()[0]
    assert f"{c['stable_inside']} have a stable trim inside the envelope" in line
    assert f"{c['stable_outside_only']} have stable trims only outside it" in line


def _box(g):
    from abhv_auto.study.trim_sheets import envelope_nodes
    return envelope_nodes(g)


def test_curve_validity_findings_count_trims_inside_the_envelope(ours):
    """Per fold / Hopf curve the findings count the points whose trim is inside the envelope;
    recounted here from the points' own states against the bounds of paper Table 1 (alpha
    -10..10 deg, qbar 500..2000 psf from Ma with the model's rho and v), not through
    vehicle/envelope.py.  The bounds are closed, to the documented 1e-7 of each range's
    width (the curves reach phi = 0.1 and 1.2 at UZ points, to rounding)."""
    from abhv_auto.vehicle.model import Parameters
    prm = Parameters.default()

    def inside(x, lo, hi):
        return lo - 1e-7 * (hi - lo) <= x <= hi + 1e-7 * (hi - lo)

    lines = sm.curve_validity_findings(ours)
    for name, runs in (("fold", sm.FOLD_RUNS), ("Case 2 Hopf", sm.HOPF_CASE2),
                       ("Case 1 Hopf (HB2)", ("case5g", "case5h"))):
        pts = sm._curve(ours, runs)
        box = [p for p in pts if inside(p.par[0], -15, 15) and inside(p.par[1], 0.1, 1.2)]
        ma_lo, ma_hi = (np.sqrt(2 * q / prm.rho) / prm.v for q in (500, 2000))
        ok = sum(1 for p in box
                 if inside(np.degrees(p.u[0, 1]), -10, 10) and inside(p.u[0, 0], ma_lo, ma_hi))
        line = [ln for ln in lines if f"the {name} curve" in ln]
        assert len(line) == 1
        assert f"of the {len(box)} points" in line[0] and f", {ok} have their trim inside" in line[0]
    # the Case 2 Hopf point itself (Ma 7.68) is outside: the curve is inside only in part
    c2 = [ln for ln in lines if "Case 2 Hopf curve" in ln][0]
    n_box, n_ok = map(int, re.search(r"of the (\d+) points .*?, (\d+) have", c2).groups())
    assert 0 < n_ok < n_box
