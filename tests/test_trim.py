"""Trim solver: against MODEL.md's numbers and the independent numpy reference."""
import json
import math

import numpy as np
import pytest

from abhv_auto.vehicle import reference
from abhv_auto.engine.errors import AbhvAutoError
from abhv_auto.vehicle.trim import Trim, TrimError, trim, trim_report

STABLE_GUESS = [3.1, math.radians(-17.0), math.radians(174.0), 0.0]


@pytest.fixture(scope="module")
def nominal() -> Trim:
    return trim(phi=0.268, gamma=0.0)


def _reference_residual(tr: Trim) -> float:
    """max |dx/dt| of the numpy reference at the trim (shares no code with the C)."""
    return float(np.max(np.abs(reference.rhs(tr.state, math.radians(tr.de_deg), tr.phi))))


def test_level_trim_matches_model_md(nominal):
    assert round(nominal.Ma, 4) == 6.8400
    assert round(nominal.alpha_deg, 4) == 1.6474
    assert round(nominal.theta_deg, 4) == 1.6474
    assert round(nominal.de_deg, 4) == 12.5466
    assert nominal.state[3] == 0.0 and nominal.gamma_deg == 0.0
    assert nominal.unknowns == ("Ma", "alpha", "de")
    assert nominal.kind == "level" and nominal.outside_validity == []
    assert nominal.residual < 1e-12


def test_level_trim_matches_reference_newton(nominal):
    x, de = reference.solve_level_trim(0.268)
    np.testing.assert_allclose(nominal.state, x, rtol=0, atol=1e-10)
    assert nominal.de_deg == pytest.approx(math.degrees(de), abs=1e-9)
    assert _reference_residual(nominal) < 1e-10
    # MODEL.md's printed stpnt values
    np.testing.assert_allclose(nominal.state, reference.REFERENCE_TRIM_STATE, atol=1e-9)


def test_exact_jacobian_gives_quadratic_convergence():
    # from the paper's Table 4 point (not an equilibrium: 1.1 deg of elevator off) Newton
    # needs a handful of steps; a finite-difference or wrong Jacobian would need more
    guess = [6.84, math.radians(1.5153), math.radians(1.5153), 0.0, 11.4635, 0.268]
    tr = trim(phi=0.268, gamma=0.0, guess=guess)
    assert tr.iterations <= 7
    assert tr.de_deg == pytest.approx(12.546604844712, abs=1e-8)


def test_climb_at_given_phi():
    tr = trim(phi=0.5, gamma=3.0)
    assert tr.gamma_deg == pytest.approx(3.0, abs=1e-12)
    assert tr.phi == 0.5 and tr.kind == "climb"
    assert _reference_residual(tr) < 1e-10
    assert tr.unknowns == ("Ma", "alpha", "de")
    x, de = reference.solve_level_trim(0.5, math.radians(3.0), guess=[tr.Ma, tr.state[1],
                                                                      tr.de_rad])
    np.testing.assert_allclose(tr.state, x, atol=1e-9)


def test_level_flight_at_given_elevator_solves_for_phi():
    tr = trim(de=12.5, gamma=0.0)
    assert tr.unknowns == ("Ma", "alpha", "phi")
    assert tr.de_deg == 12.5 and abs(tr.gamma_deg) < 1e-12
    assert 0.26 < tr.phi < 0.28  # a hair above the nominal 0.268 (less elevator)
    assert _reference_residual(tr) < 1e-10


def test_one_input_given_defaults_to_level_flight():
    assert trim(phi=0.268).constraints == {"phi": 0.268, "gamma": 0.0}


def test_plain_equilibrium_on_the_stable_case1_branch(nominal):
    tr = trim(de=nominal.de_deg, phi=0.268, guess=STABLE_GUESS, check_validity=False)
    assert tr.kind == "equilibrium" and tr.unknowns == ("Ma", "alpha", "theta")
    assert _reference_residual(tr) < 1e-10
    assert 2.9 < tr.Ma < 3.3 and abs(tr.theta_deg) > 150  # "near Mach 3 at large |theta|"
    ev = np.linalg.eigvals(reference.jacobian(tr.state, tr.de_rad, tr.phi))
    assert np.all(ev.real < 0)
    assert any("alpha_deg" in v for v in tr.outside_validity)


def test_other_constraint_choices():
    # Mach and flight-path angle fixed: alpha, de, phi free (qbar at Mach 7 is above 2000)
    tr = trim(Ma=7.0, gamma=0.0, check_validity=False)
    assert tr.Ma == 7.0 and abs(tr.gamma_deg) < 1e-12
    assert tr.unknowns == ("alpha", "de", "phi")
    assert _reference_residual(tr) < 1e-10
    tr = trim(alpha=1.0, phi=0.268, check_validity=False)  # alpha and phi: Ma, theta, de
    assert tr.alpha_deg == pytest.approx(1.0, abs=1e-12)
    assert tr.unknowns == ("Ma", "theta", "de")
    assert _reference_residual(tr) < 1e-10


def test_solver_is_independent_of_the_model_implementation(nominal):
    # the same Newton on the reference model (central-difference Jacobian) agrees
    tr = trim(phi=0.268, gamma=0.0, equations=reference.ReferenceEquations())
    np.testing.assert_allclose(tr.state, nominal.state, atol=1e-9)
    assert tr.de_deg == pytest.approx(nominal.de_deg, abs=1e-7)


def test_generated_jacobian_matches_central_differences(nominal):
    par = nominal.par.copy()
    _, dfdu, dfdp = nominal.equations.func(nominal.state, par, 2)
    _, rdfdu, rdfdp = reference.ReferenceEquations().func(nominal.state, par, 2)
    np.testing.assert_allclose(dfdu, rdfdu, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(dfdp[:, :2], rdfdp[:, :2], rtol=1e-6, atol=1e-9)


def test_impossible_climb_names_the_constraint():
    with pytest.raises(TrimError) as exc:
        trim(phi=0.1, gamma=60.0)
    msg = str(exc.value)
    assert "gamma = 60 deg" in msg and "phi = 0.1" in msg
    assert "could not be met" in msg
    assert exc.value.constraints == {"phi": 0.1, "gamma": 60.0}
    assert exc.value.equation is not None
    assert isinstance(exc.value, AbhvAutoError)


def test_guess_outside_validity_is_refused():
    with pytest.raises(TrimError, match=r"alpha_deg = 20 deg above the range \[-10, 10\]"):
        trim(phi=0.268, guess=[6.84, math.radians(20.0), math.radians(20.0), 0.0])
    with pytest.raises(TrimError, match="phi = 2 - above"):
        trim(phi=2.0)


@pytest.mark.parametrize("kwargs, word", [
    (dict(phi=0.3, de=10.0, gamma=0.0), "over-determined"),
    (dict(phi=0.3, de=None, gamma=None, Ma=None), None),
])
def test_constraint_count(kwargs, word):
    if word is None:
        assert trim(**kwargs).constraints == {"phi": 0.3, "gamma": 0.0}
    else:
        with pytest.raises(TrimError, match=word):
            trim(**kwargs)


def test_bad_guess_shape():
    with pytest.raises(TrimError, match="trim guess must be"):
        trim(guess=[1.0, 2.0])


def test_report_and_dict(nominal):
    d = nominal.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["Ma"] == nominal.Ma and d["de_deg"] == nominal.de_deg
    assert d["constraints"] == {"phi": 0.268, "gamma": 0.0}
    text = trim_report(nominal)
    for s in ("6.8400", "1.6474", "12.5466", "0.2680"):
        assert s in text


def test_reference_constants_are_the_model_defaults():
    # the reference keeps its own copy of MODEL.md's numbers; they must be the defaults
    from abhv_auto.vehicle.model import Parameters
    rename = {"c_e": "ce", "z_T": "zT"}
    p = Parameters.default().to_dict()
    assert {rename.get(k, k): v for k, v in p.items()} == reference.REFERENCE_CONSTANTS
