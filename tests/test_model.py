"""abhv_auto.vehicle.model against MODEL.md and the paper, with an independent numpy model."""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy

from abhv_auto.vehicle import model
from abhv_auto.vehicle.model import (NOMINAL_TRIM, PARNAMES, UNAMES, VALIDITY, ParameterError,
                             Parameters, PhiSchedule)

# MODEL.md's numbers (docs/model.md), kept as data in tests/data/model_md.json, not read from the package
_MODEL_MD_FILE = json.loads((Path(__file__).resolve().parent / "data" / "model_md.json").read_text())
MODEL_MD = _MODEL_MD_FILE["constants"]
TRIM_MD = _MODEL_MD_FILE["nominal_trim"]


def reference_rhs(x, de, phi, c=MODEL_MD, gamma_c=0.0):
    """MODEL.md's equations, written out plainly (de, gamma_c in radians)."""
    Ma, a, th, Q = x[:4]
    qbar = 0.5 * c["rho"] * (Ma * c["v"]) ** 2
    CL = c["CLa"] * a + c["CLde"] * de + c["CL0"]
    CD = c["CDa2"] * a * a + c["CDa"] * a + c["CDde2"] * de * de + c["CDde"] * de + c["CD0"]
    CMa = c["CMa2"] * a * a + c["CMa"] * a + c["CM0"]
    T = ((c["b1"] * phi + c["b2"]) * a ** 3 + (c["b3"] * phi + c["b4"]) * a ** 2
         + (c["b5"] * phi + c["b6"]) * a + c["b7"] * phi + c["b8"])
    L, D = qbar * c["S"] * CL, qbar * c["S"] * CD
    M = c["z_T"] * T + qbar * c["S"] * c["cbar"] * (CMa + c["c_e"] * de)
    return np.array([
        ((T * math.cos(a) - D) / c["m"] - c["g"] * math.sin(th - a)) / c["v"],
        (-T * math.sin(a) - L) / (c["m"] * Ma * c["v"]) + Q + c["g"] * math.cos(th - a) / (Ma * c["v"]),
        Q,
        M / c["Iyy"],
    ])


def test_default_parameters_are_model_md():
    p = Parameters.default()
    assert p.to_dict() == MODEL_MD
    assert list(p.to_dict()) == list(Parameters.names())


def test_describe_rows_have_units_and_provenance():
    rows = Parameters.default().describe()
    assert [r.name for r in rows] == list(MODEL_MD)
    by = {r.name: r for r in rows}
    assert by["rho"].unit == "slug/ft^3" and "85,000 ft" in by["rho"].provenance
    assert by["v"].value == 1125.33 and by["v"].unit == "ft/s"
    assert "Table 3" in by["b5"].provenance and by["b5"].unit == "lbf/ft/rad"
    assert all(r.unit and r.provenance for r in rows)


def test_replace_validates():
    p = Parameters.default().replace(m=310.0, z_T=-1.0)
    assert p.m == 310.0 and p.z_T == -1.0 and p.Iyy == 5.0e5
    with pytest.raises(ParameterError) as e:
        Parameters.default().replace(mass=1.0)
    assert "mass" in str(e.value) and "Iyy" in str(e.value) and "CLa" in str(e.value)
    for bad in (dict(m=0.0), dict(rho=-1e-5), dict(CLa=float("nan")), dict(v=float("inf")),
                dict(S="17"), dict(g=True)):
        with pytest.raises(ParameterError, match=list(bad)[0]):
            Parameters.default().replace(**bad)
    assert isinstance(ParameterError("x"), ValueError)


def test_content_hash_changes_with_values_and_is_stable_across_processes():
    p = Parameters.default()
    assert p.content_hash() == Parameters.default().content_hash()
    assert p.replace(cbar=17.000000001).content_hash() != p.content_hash()
    code = "from abhv_auto.vehicle.model import Parameters; print(Parameters.default().content_hash())"
    out = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                          env=dict(os.environ, PYTHONHASHSEED=s), timeout=600).stdout.strip() for s in ("1", "7")}
    assert out == {p.content_hash()}


def test_names_and_limits_match_the_contract_and_the_paper():
    assert PARNAMES == {1: "de", 2: "phi", 3: "gamma_c", 4: "gamma", 5: "alpha_deg",
                        6: "theta_deg", 7: "phi_out"}
    assert UNAMES == {1: "Ma", 2: "alpha", 3: "theta", 4: "Q", 5: "phi"}
    # paper, Table 'tab:curvefitting'
    assert VALIDITY["alpha_deg"][:2] == (-10.0, 10.0)
    assert VALIDITY["de_deg"][:2] == (-15.0, 15.0)
    assert VALIDITY["phi"][:2] == (0.1, 1.2)
    assert VALIDITY["qbar"][:2] == (500.0, 2000.0)
    assert VALIDITY["h_km"][:2] == (25.0, 40.0)
    assert VALIDITY["alpha_deg"].contains(9.9) and not VALIDITY["alpha_deg"].contains(-10.5)


def _lambdified(ndim, params=None, substitute=True):
    s = model.symbolic_rhs(params, ndim=ndim, substitute=substitute)
    args = list(s.u) + [s.par[k] for k in sorted(s.par)]
    if not substitute:
        return s, sympy.lambdify(args, [e.subs(s.constants) for e in s.f])
    return s, sympy.lambdify(args, list(s.f))


@pytest.mark.parametrize("substitute", [True, False])
def test_symbolic_rhs_matches_reference(substitute):
    rng = np.random.default_rng(1)
    _, f4 = _lambdified(4, substitute=substitute)
    _, f5 = _lambdified(5, substitute=substitute)
    for _ in range(20):
        x = np.array([rng.uniform(3, 9), rng.uniform(-0.15, 0.15), rng.uniform(-0.5, 0.5),
                      rng.uniform(-0.1, 0.1)])
        de_deg, phi, gc = rng.uniform(-15, 20), rng.uniform(0.05, 1.5), rng.uniform(-5, 5)
        ref = reference_rhs(x, math.radians(de_deg), phi)
        np.testing.assert_allclose(f4(*x, de_deg, phi), ref, rtol=1e-13, atol=1e-15)
        got5 = np.array(f5(*x, phi, de_deg, gc), dtype=float)
        np.testing.assert_allclose(got5[:4], ref, rtol=1e-13, atol=1e-15)
        assert got5[4] == pytest.approx((x[2] - x[1]) - math.radians(gc), abs=1e-15)


def test_symbolic_rhs_uses_changed_parameters():
    c = dict(MODEL_MD, m=250.0, z_T=5.0, v=1100.0)
    _, f4 = _lambdified(4, Parameters.default().replace(m=250.0, z_T=5.0, v=1100.0))
    x = np.array([6.0, 0.05, 0.02, 0.01])
    np.testing.assert_allclose(f4(*x, 10.0, 0.3), reference_rhs(x, math.radians(10.0), 0.3, c),
                               rtol=1e-13)


def test_symbolic_contract_indexing():
    s4 = model.symbolic_rhs(ndim=4)
    s5 = model.symbolic_rhs(ndim=5)
    assert [str(v) for v in s4.u] == ["Ma", "alpha", "theta", "Q"]
    assert [str(v) for v in s5.u] == ["Ma", "alpha", "theta", "Q", "phi"]
    assert sorted(s4.par) == [1, 2] and sorted(s5.par) == [1, 3]
    assert s4.dfdp().shape == (4, 2) and s5.dfdp().shape == (5, 3)
    assert all(e == 0 for e in s5.dfdp()[:, 1])  # PAR(2) is not read for NDIM 5
    with pytest.raises(ValueError):
        model.symbolic_rhs(ndim=3)
    with pytest.raises(ValueError):
        model.symbolic_rhs(ndim=5, schedule=([0, 10], [0.2, 0.4]))


def test_nominal_trim_is_an_equilibrium_with_the_published_eigenvalues():
    s, f4 = _lambdified(4)
    t = NOMINAL_TRIM
    assert t.de_deg == TRIM_MD["de_deg"] and t.phi == TRIM_MD["phi"]
    assert t.u == tuple(TRIM_MD["u"])
    assert math.degrees(t.u[1]) == pytest.approx(TRIM_MD["alpha_deg"], abs=1e-7)
    x = np.array(t.u)
    f = reference_rhs(x, math.radians(t.de_deg), t.phi)
    # the trim is printed to ~10 digits; the residual is at that level
    assert np.all(np.abs(f) < 1e-10)
    J = np.array(sympy.lambdify(list(s.u) + [s.par[1], s.par[2]], s.dfdu())(*x, t.de_deg, t.phi),
                 dtype=float)
    ev = np.sort_complex(np.linalg.eigvals(J))
    e = TRIM_MD["eigenvalues"]
    assert ev[0].real == pytest.approx(e["short_period_stable"], abs=e["abs_tol"])
    assert ev[-1].real == pytest.approx(e["short_period_unstable"], abs=e["abs_tol"])
    ph = ev[1:3]
    assert np.allclose(ph.real, e["phugoid_real"], atol=e["abs_tol"])
    assert sorted(ph.imag) == pytest.approx([-e["phugoid_imag"], e["phugoid_imag"]],
                                            abs=e["phugoid_imag_abs_tol"])
    np.testing.assert_array_equal(t.state(5), list(t.u) + [0.268])
    np.testing.assert_array_equal(t.par(36)[:4], [12.546604844712, 0.268, 0.0, 0.0])


def test_numpy_helpers():
    p = Parameters.default()
    a, de, phi = 0.04, math.radians(8.0), 0.5
    CL, CD, CM = model.aero_coefficients(a, de, p)
    assert CL == pytest.approx(4.6773 * a + 0.76224 * de - 1.8714e-2)
    assert CD == pytest.approx(5.8224 * a * a - 4.5315e-2 * a + 0.81993 * de * de
                               + 2.7699e-4 * de + 1.0131e-2)
    assert CM == pytest.approx(6.2926 * a * a + 2.1335 * a + 0.18979)
    T = model.thrust(a, phi, p)
    assert T == pytest.approx((-3.7693e5 * phi - 3.7225e4) * a ** 3 + (2.6814e4 * phi - 1.7277e4) * a ** 2
                              + (3.5542e4 * phi - 2.4216e3) * a + 6.3785e3 * phi - 1.0090e2)
    qbar = 0.5 * 6.7429e-5 * (6.84 * 1125.33) ** 2
    assert model.dynamic_pressure(6.84, p) == pytest.approx(qbar)
    # at the nominal trim qbar is inside the operational range
    assert VALIDITY["qbar"].contains(model.dynamic_pressure(NOMINAL_TRIM.u[0]))
    total, aero = model.pitching_moment_coefficients(a, de, phi, p, Ma=6.84)
    assert aero == pytest.approx(CM - 1.2897 * de)
    assert total - aero == pytest.approx(8.36 * T / (qbar * 17 * 17))
    # at a trim, the total moment vanishes (dQ/dt = M / Iyy = 0)
    t = NOMINAL_TRIM
    tot, _ = model.pitching_moment_coefficients(t.u[1], math.radians(t.de_deg), t.phi, p, Ma=t.u[0])
    assert abs(tot) < 1e-9
    arr = model.aero_coefficients(np.array([0.0, 0.1]), 0.0)[0]
    assert arr.shape == (2,)
    u = np.array([[6.8, 0.03, 0.05, 0.0], [5.0, 0.1, 0.0, 0.0]])
    np.testing.assert_allclose(model.flight_path_angle(u), [0.02, -0.1])


def test_schedule_validation_and_evaluation():
    s = PhiSchedule((10.0, 0.0, 5.0), (0.5, 0.1, 0.2))  # sorted on construction
    assert s.de_nodes_deg == (0.0, 5.0, 10.0) and s.phi_nodes == (0.1, 0.2, 0.5)
    assert s(5.0) == pytest.approx(0.2)
    assert model.as_schedule(([0, 1], [1, 2])).bc_type == "not-a-knot"
    with pytest.raises(ValueError, match="distinct"):
        PhiSchedule((0.0, 0.0), (1.0, 2.0))
    with pytest.raises(ValueError):
        PhiSchedule((0.0,), (1.0,))
    with pytest.raises(ValueError):
        PhiSchedule((0.0, 1.0), (1.0, 2.0), bc_type="clamped-ish")
    # symbolic schedule: phi is a function of PAR(1) with the spline's derivative
    sym = model.symbolic_rhs(ndim=4, schedule=s)
    assert sorted(sym.par) == [1]
    f = sympy.lambdify(list(sym.u) + [sym.par[1]], list(sym.f))
    dp = sympy.lambdify(list(sym.u) + [sym.par[1]], sym.dfdp())
    x = np.array([6.8, 0.03, 0.03, 0.0])
    de = 7.3
    np.testing.assert_allclose(f(*x, de), reference_rhs(x, math.radians(de), float(s(de))), rtol=1e-12)
    h = 1e-4
    fd = (reference_rhs(x, math.radians(de + h), float(s(de + h)))
          - reference_rhs(x, math.radians(de - h), float(s(de - h)))) / (2 * h)
    np.testing.assert_allclose(np.array(dp(*x, de), dtype=float)[:, 0], fd, rtol=1e-6, atol=1e-12)
