"""Modal analysis: MODEL.md's eigenvalues/eigenvectors/zeros, the reference model, analytic facts."""
import json
import math

import numpy as np
import pytest
import scipy.linalg

from abhv_auto.vehicle import reference
from abhv_auto.vehicle.modal import Modal, modal, modal_report, normalise_eigenvector, transmission_zeros
from abhv_auto.vehicle.trim import trim

# MODEL.md, "Measured there": unit 2-norm eigenvectors, order (Ma, alpha, theta, Q)
MODEL_MD_VECTORS = {
    1: [0.0031, -0.4389, -0.4570, -0.7737],
    2: [-0.0026, -0.4570, -0.4389, 0.7737],
    3: [-0.9761, -0.0029, 0.0243 + 0.2159j, -0.0014],
    4: [-0.9761, -0.0029, 0.0243 - 0.2159j, -0.0014],
}


@pytest.fixture(scope="module")
def m() -> Modal:
    return modal(trim(phi=0.268, gamma=0.0))


def test_eigenvalues_as_printed_in_model_md(m):
    # +1.6931, -1.7627, -0.0008 +/- 0.00632i
    lam = m.eigenvalues
    assert round(lam[0].real, 4) == 1.6931 and lam[0].imag == 0
    assert round(lam[1].real, 4) == -1.7627 and lam[1].imag == 0
    for k, sign in ((2, 1), (3, -1)):
        assert round(lam[k].real, 4) == -0.0008
        assert round(lam[k].imag, 5) == sign * 0.00632
    assert [md.name for md in m.modes] == ["short period"] * 2 + ["phugoid"] * 2
    assert m.n_unstable == 1 and not m.stable


def test_eigenvalues_match_the_reference_model(m):
    tr = m.trim
    A = reference.jacobian(tr.state, tr.de_rad, tr.phi)
    ref = np.linalg.eigvals(A)
    for lam in m.eigenvalues:
        assert np.min(np.abs(ref - lam)) < 1e-7 * max(abs(lam), 1e-2)


def test_eigenvectors_equal_model_md_to_four_decimals(m):
    for i, expected in MODEL_MD_VECTORS.items():
        v = m.eigenvectors[:, i - 1]
        assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(v, np.array(expected, dtype=complex), rtol=0,
                                   atol=0.5e-4 + 1e-9)
        # and they are eigenvectors of the reference Jacobian
        A = reference.jacobian(m.trim.state, m.trim.de_rad, m.trim.phi)
        np.testing.assert_allclose(A @ v, m.eigenvalues[i - 1] * v, atol=1e-7)


def test_sign_convention_is_deterministic():
    v = np.array([0.1, 0.5, -0.2, 0.3])
    for phase in (1.0, -1.0, 1j, np.exp(0.7j)):
        w = normalise_eigenvector(phase * v)
        np.testing.assert_allclose(w, -v / np.linalg.norm(v), atol=1e-14)  # alpha made negative


def test_mode_characteristics_are_analytic(m):
    sp_unstable, sp_stable, ph, _ = m.modes
    lam = sp_unstable.eigenvalue.real
    assert sp_unstable.time_to_double == pytest.approx(math.log(2) / lam)
    assert sp_unstable.time_to_half is None and sp_unstable.period is None
    assert sp_unstable.damping_ratio == pytest.approx(-1.0)
    assert sp_stable.time_to_half == pytest.approx(math.log(2) / -sp_stable.eigenvalue.real)
    w = ph.eigenvalue
    assert ph.natural_frequency == pytest.approx(abs(w))
    assert ph.damping_ratio == pytest.approx(-w.real / abs(w))
    assert ph.period == pytest.approx(2 * math.pi / w.imag)
    assert 0 < ph.damping_ratio < 0.2  # "stable and very lightly damped"


def test_transmission_zeros(m):
    z = np.asarray(m.zeros)
    assert z.shape == (2,)
    assert np.all(np.abs(np.imag(z)) < 1e-9)
    assert [round(float(np.real(s)), 3) for s in z] == [3.306, -3.306]
    assert not m.minimum_phase
    # independent check: the Rosenbrock matrix from the reference model is singular there
    tr = m.trim
    A = reference.jacobian(tr.state, tr.de_rad, tr.phi)
    B = reference.input_jacobian(tr.state, tr.de_rad, tr.phi)[:, [1, 0]]
    C = np.array([[reference.REFERENCE_CONSTANTS["v"], 0, 0, 0], [0, -1, 1, 0]])
    for s in np.real(z):
        R = np.block([[A - s * np.eye(4), B], [C, np.zeros((2, 2))]])
        assert np.linalg.svd(R, compute_uv=False)[-1] < 1e-6 * np.linalg.norm(R)


def test_zeros_do_not_depend_on_input_scaling(m):
    per_degree = m.B * np.array([1.0, math.pi / 180])
    np.testing.assert_allclose(transmission_zeros(m.A, per_degree, m.C, m.D), m.zeros,
                               rtol=1e-8)


def test_transmission_zeros_analytic_siso():
    # G(s) = (s + 2) / ((s + 1)(s + 3)) in controllable canonical form: one zero at -2
    A = np.array([[0.0, 1.0], [-3.0, -4.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[2.0, 1.0]])
    np.testing.assert_allclose(transmission_zeros(A, B, C), [-2.0], atol=1e-12)
    # 2x2 diagonal plant with zeros at +1 and -5
    A = np.diag([-1.0, -2.0])
    B = np.eye(2)
    C = np.diag([1.0, 1.0])
    D = np.zeros((2, 2))
    assert transmission_zeros(A, B, C, D).size == 0  # no finite zeros
    A2 = scipy.linalg.block_diag(np.array([[0, 1], [-2, -3.0]]), np.array([[0, 1], [-12, -7.0]]))
    B2 = np.array([[0, 0], [1, 0], [0, 0], [0, 1.0]])
    C2 = np.array([[-1, 1, 0, 0], [0, 0, 5, 1.0]])  # (s - 1) and (s + 5) numerators
    np.testing.assert_allclose(sorted(np.real(transmission_zeros(A2, B2, C2))), [-5.0, 1.0],
                               atol=1e-10)


def test_stable_equilibrium_is_classified(m):
    eq = trim(de=m.trim.de_deg, phi=0.268, check_validity=False,
              guess=[3.1, math.radians(-17), math.radians(174), 0.0])
    s = modal(eq)
    assert s.stable and s.n_unstable == 0
    assert {md.name for md in s.modes} == {"short period", "phugoid"}
    assert all(md.period is not None for md in s.modes)


def test_report_and_dict(m):
    d = m.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert len(d["modes"]) == 4 and d["n_unstable"] == 1
    assert d["transmission_zeros"][0][0] == pytest.approx(3.306, abs=5e-4)
    text = modal_report(m)
    for s in ("1.6931", "-1.7627", "-0.0008+0.0063i", "-0.9761", "0.0243+0.2159i", "3.3057",
              "short period", "phugoid", "non-minimum phase"):
        assert s in text
