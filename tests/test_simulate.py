"""Time simulation: convergence to a stable equilibrium against a DOP853 reference run,
validity events, NaN/overflow handling, and the one-C-call-per-evaluation contract."""
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from abhv_auto.vehicle import reference
from abhv_auto.vehicle.model import Parameters
from abhv_auto.vehicle.simulate import SimulationError, simulate, validity_limits
from abhv_auto.vehicle.trim import default_equations, trim

T_END = 2000.0


@pytest.fixture(scope="module")
def nominal():
    return trim(phi=0.268, gamma=0.0)


@pytest.fixture(scope="module")
def stable_eq(nominal):
    """The stable Case 1 equilibrium (delta_e continuation at phi = 0.268) near Mach 3."""
    eq = trim(de=nominal.de_deg, phi=0.268, check_validity=False,
              guess=[3.1, math.radians(-17.0), math.radians(174.0), 0.0])
    ev = np.linalg.eigvals(reference.jacobian(eq.state, eq.de_rad, eq.phi))
    assert np.all(ev.real < 0), ev
    return eq


class CountingEquations:
    """Wraps the generated model; counts C calls and can poison the output."""

    def __init__(self, inner, poison_alpha_deg=None):
        self.inner, self.calls, self.poison = inner, 0, poison_alpha_deg
        self.params = inner.params

    def func(self, u, par, ijac=0):
        self.calls += 1
        f, dfdu, dfdp = self.inner.func(u, par, ijac)
        if self.poison is not None and math.degrees(u[1]) > self.poison:
            f = f * np.nan
        return f, dfdu, dfdp

    def stpnt(self):
        return self.inner.stpnt()


def test_converges_to_stable_equilibrium_and_matches_dop853_reference(stable_eq):
    x_eq = stable_eq.state
    x0 = 1.01 * x_eq
    t_eval = np.linspace(0.0, T_END, 241)  # every 8.3 s
    sim = simulate(x0, stable_eq.de_deg, stable_eq.phi, T_END, t_eval=t_eval, limits=None,
                   rtol=1e-10, atol=1e-12)
    assert sim.status == "completed" and sim.success
    np.testing.assert_array_equal(sim.t, t_eval)
    # the independent truth: numpy RHS, DOP853 at rtol 1e-12
    ref = solve_ivp(lambda t, y: reference.rhs(y, stable_eq.de_rad, stable_eq.phi),
                    (0.0, T_END), x0, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=t_eval)
    assert ref.success
    assert np.max(np.abs(sim.states - ref.y.T)) < 1e-6
    # converges: the distance to the equilibrium shrinks by orders of magnitude
    d0 = np.max(np.abs(x0 - x_eq))
    d_end = np.max(np.abs(sim.states[-1] - x_eq))
    assert d_end < 1e-3 * d0
    dist = np.max(np.abs(sim.states - x_eq), axis=1)
    assert np.all(np.diff([dist[i:i + 60].max() for i in range(0, 240, 60)]) < 0)
    assert sim.Q_deg[-1] == pytest.approx(0.0, abs=1e-3)


@pytest.mark.parametrize("method", ["Radau", "BDF", "RK45"])
def test_other_methods_agree(stable_eq, method):
    x0 = 1.01 * stable_eq.state
    t_eval = np.linspace(0.0, 100.0, 21)
    a = simulate(x0, stable_eq.de_deg, stable_eq.phi, 100.0, t_eval=t_eval, limits=None)
    b = simulate(x0, stable_eq.de_deg, stable_eq.phi, 100.0, t_eval=t_eval, limits=None,
                 method=method, rtol=1e-10)
    assert np.max(np.abs(a.states - b.states)) < 1e-6
    assert (b.njev > 0) == (method in ("Radau", "BDF"))  # stiff methods use the C Jacobian


def test_one_c_call_per_rhs_and_jacobian_evaluation(stable_eq):
    eq = CountingEquations(stable_eq.equations)
    sim = simulate(stable_eq.state * 1.01, stable_eq.de_deg, stable_eq.phi, 50.0,
                   limits=None, equations=eq, method="Radau")
    assert sim.nfev > 0 and sim.njev > 0
    assert eq.calls == sim.nfev + sim.njev


def test_divergent_open_loop_stops_at_the_alpha_bound(nominal):
    x0 = nominal.state + np.array([0.0, math.radians(0.1), 0.0, 0.0])
    sim = simulate(x0, nominal.de_deg, nominal.phi, 15.0)
    assert sim.status == "limit" and not sim.success
    assert sim.event["limit"] == "alpha_deg" and sim.event["side"] == "upper"
    assert sim.alpha_deg[-1] == pytest.approx(10.0, abs=1e-6)
    assert 1.0 < sim.t[-1] < 15.0 and sim.t[-1] == sim.event["t"]
    assert "alpha_deg reached its upper bound 10" in sim.message
    assert np.all(np.abs(sim.alpha_deg[:-1]) < 10.0)


def test_mach_bound_event(nominal):
    sim = simulate(nominal.state + np.array([0.0, -math.radians(0.1), 0.0, 0.0]),
                   nominal.de_deg, nominal.phi, 60.0, limits={"Ma": (6.838, 7.0)})
    assert sim.status == "limit" and sim.event["limit"] == "Ma" and sim.event["side"] == "lower"
    assert sim.Ma[-1] == pytest.approx(6.838, abs=1e-9)


def test_validity_limits_follow_the_dynamic_pressure_range():
    p = Parameters.default()
    lim = validity_limits(p)
    assert lim["alpha_deg"] == (-10.0, 10.0)
    for ma, qbar in zip(lim["Ma"], (500.0, 2000.0)):
        assert 0.5 * p.rho * (ma * p.v) ** 2 == pytest.approx(qbar, rel=1e-12)


def test_nan_from_the_model_stops_and_keeps_the_computed_part(nominal):
    eq = CountingEquations(nominal.equations, poison_alpha_deg=5.0)
    x0 = nominal.state + np.array([0.0, math.radians(0.1), 0.0, 0.0])
    sim = simulate(x0, nominal.de_deg, nominal.phi, 15.0, equations=eq, method="RK45")
    assert sim.status == "nonfinite"
    assert "NaN/Inf" in sim.message and "is kept" in sim.message
    assert sim.t.size > 10 and np.all(np.isfinite(sim.states))
    assert sim.t[-1] > 1.0 and np.all(sim.alpha_deg <= 5.0 + 1.0)


def test_finite_time_blow_up_stops_with_overflow(nominal):
    # negative zero-lift drag: dMa/dt ~ +Ma^2 blows up in finite time (about 7 s)
    p = Parameters.default().replace(CD0=-10.0)
    sim = simulate(nominal.state, nominal.de_deg, nominal.phi, 100.0, limits=None,
                   equations=default_equations(p))
    assert sim.status == "nonfinite" and "overflow" in sim.message
    assert 5.0 < sim.t[-1] < 10.0
    assert np.all(np.isfinite(sim.states)) and sim.Ma[-1] > 1e6
    assert np.all(np.diff(sim.Ma) > 0)


def test_requests_that_cannot_start(nominal):
    with pytest.raises(SimulationError, match="outside the limits: Ma"):
        simulate(nominal.state * 1.01, nominal.de_deg, nominal.phi, 10.0)
    with pytest.raises(SimulationError, match="unknown integration method"):
        simulate(nominal.state, nominal.de_deg, nominal.phi, 10.0, method="Euler")
    with pytest.raises(SimulationError, match="unknown limit"):
        simulate(nominal.state, nominal.de_deg, nominal.phi, 10.0, limits={"beta": (0, 1)})
    with pytest.raises(SimulationError, match="de"):
        simulate(nominal.state, None, 0.268, 10.0)


def test_trim_as_initial_state_stays_put_and_serialises(nominal):
    sim = simulate(nominal, t_end=1.0)  # de, phi from the trim
    assert sim.status == "completed"
    assert sim.de_deg == nominal.de_deg and sim.phi == nominal.phi
    np.testing.assert_allclose(sim.states[-1], nominal.state, atol=1e-9)
    d = sim.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["alpha_deg"][0] == pytest.approx(nominal.alpha_deg)
    assert len(d["t"]) == len(d["Ma"]) == sim.t.size
