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
