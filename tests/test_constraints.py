"""Constraints as objects: validation, the augmented sympy system, the generated C
(against the plain-numpy reference model and central differences), the NDIM 5 contract."""
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sympy

from abhv_auto.vehicle import codegen
from abhv_auto.vehicle import model
from abhv_auto.vehicle import reference
from abhv_auto.engine.build import csrc_dir, load_equations
from abhv_auto.vehicle.constraints import (ConstraintError, FixedAlpha, FixedMach, FlightPathAngle,
                                   as_constraints, augmented_names, augmented_rhs, freed_value,
                                   is_ndim5_contract)

STOCK_HEADER = Path("/usr/include/auto_f2c.h")
# the nominal trim of MODEL.md, typed in again
NOMINAL_U = np.array([6.839997313668657, 0.0287519188, 0.0287519188, 0.0])
NOMINAL_DE, NOMINAL_PHI = 12.546604844712, 0.268
SETS = {
    "mach_phi": [FixedMach(7.5)],
    "alpha_de": [FixedAlpha(2.0)],
    "gamma_phi+mach_de": [FlightPathAngle(1.0), FixedMach(7.0, frees="de")],
    "alpha_phi+gamma_de": [FixedAlpha(1.0, frees="phi"), FlightPathAngle(2.0, frees="de")],
}


def test_validation_and_names():
    assert FlightPathAngle().frees == "phi" and FixedAlpha().frees == "de"
    assert FixedMach().frees == "phi" and FixedMach().mach == pytest.approx(6.84, abs=1e-5)
    with pytest.raises(ConstraintError, match="freed input"):
        FlightPathAngle(0.0, frees="theta")
    with pytest.raises(ConstraintError, match="finite"):
        FlightPathAngle(float("nan"))
    with pytest.raises(ConstraintError, match="positive"):
        FixedMach(0.0)
    with pytest.raises(ConstraintError, match="freed by one constraint"):
        as_constraints([FlightPathAngle(), FixedMach(7.0)])
    with pytest.raises(ConstraintError, match="twice"):
        as_constraints([FlightPathAngle(frees="phi"), FlightPathAngle(frees="de")])
    with pytest.raises(ConstraintError, match="not a Constraint"):
        as_constraints(["gamma = 0"])
    with pytest.raises(ConstraintError, match="at least one"):
        as_constraints([])
    assert str(FlightPathAngle(3.0)) == "FlightPathAngle(gamma = 3 deg, frees phi)"
    assert is_ndim5_contract([FlightPathAngle(5.0)])
    assert not is_ndim5_contract([FlightPathAngle(5.0, frees="de")])
    un, pn = augmented_names(SETS["gamma_phi+mach_de"])
    assert un == {1: "Ma", 2: "alpha", 3: "theta", 4: "Q", 5: "phi", 6: "de"}
    assert pn[3] == "gamma_c" and pn[8] == "Ma_c" and pn[10] == "de_out" and pn[7] == "phi_out"
    # the value each constraint sees at the nominal trim
    assert FlightPathAngle().value(NOMINAL_U) == 0.0
    assert FixedAlpha().value(NOMINAL_U) == pytest.approx(1.6473636, abs=1e-7)


def test_gamma_freeing_phi_is_the_ndim5_problem():
    aug = augmented_rhs(None, [FlightPathAngle()])
    s5 = model.symbolic_rhs(ndim=5)
    assert aug.u == s5.u and aug.par == s5.par
    assert all(sympy.simplify(a - b) == 0 for a, b in zip(aug.f, s5.f))
    assert aug.dfdu() == s5.dfdu() and aug.dfdp() == s5.dfdp()
    # the very same C file, whatever the target (targets live in PAR(3), not in the text)
    assert codegen.generate_c(constraints=[FlightPathAngle(7.0)]) == codegen.generate_c()
    assert codegen.generate_c(ndim=5, constraints=[FlightPathAngle()]) == codegen.generate_c(ndim=5)


def test_bad_codegen_requests():
    with pytest.raises(ValueError, match="cannot be combined"):
        codegen.generate_c(constraints=[FixedMach(7.0)], schedule=([0, 10, 20], [0.3, 0.3, 0.4]))
    with pytest.raises(ValueError, match="NDIM 4 and 6"):
        codegen.generate_c(ndim=5, constraints=SETS["gamma_phi+mach_de"])


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    d = tmp_path_factory.mktemp("gen")
    return {k: codegen.write_model_c(d / f"abhv_{k}.c", constraints=cs) for k, cs in SETS.items()}


@pytest.mark.parametrize("name", list(SETS))
def test_constrained_file_compiles_warning_free(sources, name, tmp_path):
    src = tmp_path / "abhv.c"   # alone in its folder: "auto_f2c.h" must come from -I or /usr/include
    shutil.copy(sources[name], src)
    includes = [["-I" + str(csrc_dir() / "include")]] + ([[]] if STOCK_HEADER.exists() else [])
    for inc in includes:
        r = subprocess.run(["gcc", "-std=gnu17", "-Wall", "-Wextra", *inc, "-c", str(src), "-o",
                            str(tmp_path / "x.o")], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0 and r.stderr == "", r.stderr


def _reference_residual(cs, u, par):
    """F of the augmented problem from the numpy reference model and the constraints'
    definitions written out here."""
    de = par[0]
    phi = par[1]
    for j, c in enumerate(cs):
        if c.frees == "phi":
            phi = u[4 + j]
        else:
            de = u[4 + j]
    f = list(reference.rhs(u[:4], math.radians(de), phi))
    for c in cs:
        if c.quantity == "gamma":
            f.append((u[2] - u[1]) - math.radians(par[2]))
        elif c.quantity == "Ma":
            f.append(u[0] - par[7])
        else:
            f.append(u[1] - math.radians(par[8]))
    return np.array(f)


@pytest.mark.parametrize("name", list(SETS))
def test_constrained_model_matches_reference(name):
    cs = SETS[name]
    n = 4 + len(cs)
    eq = load_equations(codegen.generate_c(constraints=cs), kernel=False)
    # stpnt: the nominal trim with the freed inputs as states and every target met
    u0, par0 = eq.stpnt(ndim=n)
    np.testing.assert_array_equal(u0[:4], NOMINAL_U)
    for j, c in enumerate(cs):
        assert u0[4 + j] == {"phi": NOMINAL_PHI, "de": NOMINAL_DE}[c.frees]
        assert par0[c.target_index - 1] == pytest.approx(c.value(NOMINAL_U), abs=1e-15)
    assert np.max(np.abs(_reference_residual(cs, u0, par0))) < 1e-10
    assert np.max(np.abs(eq.func(u0, par0)[0])) < 1e-10
    rng = np.random.default_rng(7)
    for _ in range(8):
        u = np.concatenate([[rng.uniform(4, 9), rng.uniform(-0.1, 0.1), rng.uniform(-0.3, 0.3),
                             rng.uniform(-0.05, 0.05)],
                            [rng.uniform(0.1, 1.0) if c.frees == "phi" else rng.uniform(5, 20)
                             for c in cs]])
        par = np.zeros(36)
        par[:3] = rng.uniform(5, 20), rng.uniform(0.1, 1.0), rng.uniform(-5, 5)
        par[7], par[8] = rng.uniform(5, 9), rng.uniform(-3, 3)
        f, dfdu, dfdp = eq.func(u, par, ijac=2)
        np.testing.assert_allclose(f, _reference_residual(cs, u, par), rtol=1e-12, atol=1e-14)
        # exact Jacobians against central differences of the reference
        h = 1e-6 * np.maximum(np.abs(u), 1e-2)
        fd = np.array([(_reference_residual(cs, u + h[j] * np.eye(n)[j], par)
                        - _reference_residual(cs, u - h[j] * np.eye(n)[j], par)) / (2 * h[j])
                       for j in range(n)]).T
        np.testing.assert_allclose(dfdu, fd, rtol=1e-5, atol=1e-9)
        for k in (0, 1, 2, 7, 8):   # PAR(1), PAR(2), PAR(3), PAR(8), PAR(9)
            e = np.zeros(36)
            e[k] = 1e-6 * max(abs(par[k]), 1e-2)
            col = (_reference_residual(cs, u, par + e) - _reference_residual(cs, u, par - e)) / (2 * e[k])
            np.testing.assert_allclose(dfdp[:, k], col, rtol=1e-5, atol=1e-9)
        # pvls: gamma, alpha, theta [deg], phi and (when freed) delta_e
        out = eq.pvls(u, par)
        assert out[3] == pytest.approx(math.degrees(u[2] - u[1]), rel=1e-14, abs=1e-14)
        assert out[6] == freed_value(cs, "phi", u, par)
        if any(c.frees == "de" for c in cs):
            assert out[9] == freed_value(cs, "de", u, par)
    # the same file still serves the unconstrained NDIM 4 problem
    u4, p4 = eq.stpnt(ndim=4)
    np.testing.assert_allclose(eq.func(u4, p4)[0], reference.rhs(u4, math.radians(p4[0]), p4[1]),
                               rtol=1e-12, atol=1e-14)


# ------------------------------------------------------------------ the validity envelope's bounds
# Paper Table 1 (typed in again): phi 0.1..1.2, delta_e -15..15 deg, alpha -10..10 deg,
# qbar 500..2000 psf; a point put on a bound by a continuation arrives there to rounding.
TABLE1 = {"phi": (0.1, 1.2), "de_deg": (-15.0, 15.0), "alpha_deg": (-10.0, 10.0)}


def test_envelope_bounds_are_closed_and_robust_to_rounding():
    from abhv_auto.vehicle.envelope import envelope
    env = envelope()
    kw = {"phi": "phi", "de_deg": "de_deg", "alpha_deg": "alpha_deg"}
    name = {"phi": "phi", "de_deg": "de", "alpha_deg": "alpha"}
    for key, (lo, hi) in TABLE1.items():
        for b in (lo, hi):
            for x in (b, np.nextafter(b, -np.inf), np.nextafter(b, np.inf),
                      b * (1 - 4e-16), b * (1 + 4e-16), b + 1e-9, b - 1e-9):
                assert env.violations(**{kw[key]: x}) == [], (key, x)
        # a real excursion (1e-5 of the width) is outside, on both sides
        w = hi - lo
        assert env.violations(**{kw[key]: lo - 1e-5 * w}) == [name[key]]
        assert env.violations(**{kw[key]: hi + 1e-5 * w}) == [name[key]]
    # the report's case: phi = 0.1 and 0.09999999999999988 (a UZ at phi = 0.1) agree
    assert env.violations(phi=0.09999999999999988) == env.violations(phi=0.1) == []
    # Mach: the qbar bounds at the model's altitude, from qbar = rho (v Ma)^2 / 2 again
    p = model.Parameters.default()
    mlo, mhi = (math.sqrt(2.0 * q / p.rho) / p.v for q in (500.0, 2000.0))
    for m in (mlo, mhi, mlo * (1 - 1e-14), mhi * (1 + 1e-14)):
        assert env.violations(Ma=m) == []
        assert env.state_inside(np.array([[m, 0.0, 0.0, 0.0]]), 0.0, 0.5).all()
    assert env.violations(Ma=mhi * (1 + 1e-5)) == ["qbar"]
    assert env.violations(Ma=[mlo, 5.0, mhi * (1 + 1e-5)]) == ["qbar"]   # an orbit leaving it
    assert not env.state_inside(np.array([[mlo * (1 - 1e-5), 0.0, 0.0, 0.0]]), 0.0, 0.5).any()


def test_inside_flag_of_a_user_point_on_the_phi_bound(tmp_path):
    """c.case3b's UZ at phi = 0.1 (located, so phi is 0.1 only to rounding): its 'inside'
    text never lists phi, whichever side of 0.1 the located value fell on."""
    from abhv_auto.engine.runner import run
    from abhv_auto.study.cases import constants_dir, inside_text
    c1 = run(constants_dir() / "c.case1a", outdir=tmp_path)
    b = run(constants_dir() / "c.case3b", restart=c1, outdir=tmp_path)
    uz = [p for p in b.labelled if p.type_name == "UZ"]
    assert len(uz) == 1 and uz[0].par[1] == pytest.approx(0.1, abs=1e-9)
    assert "phi" not in inside_text(uz[0])
    nudged = uz[0].replace(par=uz[0].par.copy())
    for phi in (0.09999999999999988, 0.1000000000000001):
        nudged.par[1] = nudged.par[6] = phi
        assert "phi" not in inside_text(nudged)
    nudged.par[1] = nudged.par[6] = 0.0999
    assert inside_text(nudged).startswith("no:") and "phi" in inside_text(nudged)


def test_envelope_reads_phi_of_a_fold_locus_point_from_par(tmp_path):
    """A point of the fold curve (c.case5a, ISW = 2, extended U of 9 columns) is judged by
    its states and PAR(2)/PAR(7) = phi, not by U(5), a null-vector component.  Truth: the
    Case 1 fold itself (its first point) by Table 1 typed in, qbar from the model."""
    from abhv_auto.engine.runner import run
    from abhv_auto.study.cases import constants_dir
    from abhv_auto.vehicle.envelope import envelope
    c1 = run(constants_dir() / "c.case1a", outdir=tmp_path)
    fold = run(constants_dir() / "c.case5a", restart=c1, outdir=tmp_path)
    p = fold.points[0]
    assert p.u.shape[1] > 5 and p.par[1] == pytest.approx(0.268)
    ma, alpha = p.u[0, 0], math.degrees(p.u[0, 1])
    qbar = float(model.dynamic_pressure(ma, model.Parameters.default()))
    assert -10 <= alpha <= 10 and 500 <= qbar <= 2000 and -15 <= p.par[0] <= 15
    assert envelope().point_violations(p) == []
    nudged = p.replace(par=p.par.copy())
    nudged.par[1] = nudged.par[6] = 1.3
    assert envelope().point_violations(nudged) == ["phi"]


def test_a_sweep_rows_envelope_flag_asks_the_whole_envelope_mach_included():
    """The sweep table's inside_envelope column: the nominal trim (Ma 6.84) is inside; the
    same inputs at Ma 7.68 (the Case 2 Hopf point's Mach, qbar > 2000 psf) are not, nor is
    anything off by more than the bound tolerance; phi placed on its bound to rounding is."""
    from types import SimpleNamespace

    from abhv_auto.study.sweep.task import point_row
    from abhv_auto.vehicle.model import NOMINAL_TRIM

    def row(ma, phi=0.268, de=12.5466):
        par = np.zeros(12)
        par[0], par[6] = de, phi
        u = np.array([ma, NOMINAL_TRIM.u[1], NOMINAL_TRIM.u[2], 0.0])
        p = SimpleNamespace(ips=1, u=[u], umax=u, ibr=1, ntot=1, type_name="UZ", lab=1,
                            par=par, stable=True)
        return point_row("r", p, vehicle=True)["inside_envelope"]

    assert row(6.839997313668657) is True
    assert row(7.68) is False
    assert row(6.84, phi=0.09999999999999988) is True
    assert row(6.84, phi=0.0999) is False
