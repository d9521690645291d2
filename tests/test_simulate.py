"""The simulator: integration accuracy, hooks, controller protocol, failure reporting, I/O."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd


def zero(robot):
    return lambda t, q, nu: np.zeros(robot.n_inputs)


def test_rk4_is_fourth_order(dongxu):
    """Halving dt divides the end-point error by ≈ 16 (2nd order would give 4, 3rd 8)."""
    q0 = np.array([0, 0, 0, 0.3, -0.4, 0.6])
    nu0 = np.array([0.3, 0.2, 0.5, 0.1, -0.2])
    tau = lambda t, q, nu: np.array([1.0, -0.5, 0.2, 3.0, 1.0])  # noqa: E731
    ends = {dt: mmrbd.simulate(dongxu, tau, q0, nu0, 1.0, dt).q[-1]
            for dt in (0.005, 0.0025, 0.000625)}
    e1 = np.abs(ends[0.005] - ends[0.000625]).max()
    e2 = np.abs(ends[0.0025] - ends[0.000625]).max()
    assert 12 < e1 / e2 < 24


def test_friction_and_disturbance_hooks(gpi):
    """A viscous friction hook removes exactly its work; a disturbance acts like an input."""
    c = 0.5
    res = mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.array([0.4, 0.2, 0.3, 0.1]), 2.0,
                         1e-3, friction=lambda q, v: -c * v)
    qd = np.array([gpi.velocity(q, nu) for q, nu in zip(res.q, res.nu)])
    E = np.array([gpi.energy(q, v) for q, v in zip(res.q, qd)])
    p = -c * np.sum(qd * qd, axis=1)
    work = np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(res.t))
    assert E[-1] - E[0] == pytest.approx(work, abs=1e-6)
    assert work < -0.1
    tau = np.array([0.3, 0.1, 0.05])
    a = mmrbd.simulate(gpi, lambda t, q, nu: tau, np.zeros(5), np.zeros(4), 1.0, 1e-3)
    b = mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.zeros(4), 1.0, 1e-3,
                       disturbance=lambda t, q, v: gpi.input_matrix(q) @ tau)
    np.testing.assert_allclose(a.q, b.q, atol=1e-12)


class Counter:
    """A stateful controller: counts calls, logs its count."""

    def __init__(self, n):
        self.n = n
        self.calls = -1

    def reset(self):
        self.calls = 0

    def __call__(self, t, q, nu):
        self.calls += 1
        return np.zeros(self.n)

    def log(self):
        return {"calls": self.calls}


def test_control_period_and_logging(gpi):
    c = Counter(gpi.n_inputs)
    res = mmrbd.simulate(gpi, c, np.zeros(5), np.zeros(4), 0.1, 1e-3, control_period=5e-3)
    assert c.calls == 20
    assert res.calls.shape == (101,)
    assert res.calls[0] == 1 and res.calls[-1] == 20
    with pytest.raises(mmrbd.ConfigurationError, match="multiple of dt"):
        mmrbd.simulate(gpi, c, np.zeros(5), np.zeros(4), 0.1, 1e-3, control_period=2.5e-3)


def test_record_every_decimates(gpi):
    res = mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.zeros(4), 1.0, 1e-3, record_every=10)
    assert len(res) == 101
    assert res.t[-1] == pytest.approx(1.0)


def test_non_finite_input_stops_with_time_and_name(gpi):
    def ctrl(t, q, nu):
        return np.array([0.0, np.nan if t > 0.05 else 0.0, 0.0])

    with pytest.raises(mmrbd.SimulationError, match=r"t = 0.051 s: .*tau\[1\] \(wheel_left\)") \
            as info:
        mmrbd.simulate(gpi, ctrl, np.zeros(5), np.zeros(4), 1.0, 1e-3)
    assert info.value.quantity == "tau"
    assert info.value.time == pytest.approx(0.051)


def test_divergence_stops_with_quantity(gpi):
    with pytest.raises(mmrbd.SimulationError, match="non-finite|diverged"):
        mmrbd.simulate(gpi, lambda t, q, nu: np.full(3, 1e200), np.zeros(5), np.zeros(4),
                       1.0, 1e-3)


def test_bad_controller_output_shape(gpi):
    with pytest.raises(mmrbd.SimulationError, match=r"tau must have shape \(3,\)"):
        mmrbd.simulate(gpi, lambda t, q, nu: np.zeros(2), np.zeros(5), np.zeros(4), 0.1)


def test_controller_error_gets_the_time(gpi):
    def ctrl(t, q, nu):
        if t >= 0.02:
            raise mmrbd.ControllerError("singular configuration (v = 0)")
        return np.zeros(3)

    with pytest.raises(mmrbd.ControllerError, match=r"t = 0.02 s: singular") as info:
        mmrbd.simulate(gpi, ctrl, np.zeros(5), np.zeros(4), 1.0, 1e-3)
    assert info.value.time == pytest.approx(0.02)


def test_initial_state_checked(gpi):
    with pytest.raises(mmrbd.ShapeError, match=r"nu0 must have shape \(4,\)"):
        mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.zeros(5), 1.0)
    with pytest.raises(mmrbd.ConfigurationError, match="duration must be finite and > 0"):
        mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.zeros(4), -1.0)


def test_result_round_trip(tmp_path, gpi):
    c = Counter(gpi.n_inputs)
    res = mmrbd.simulate(gpi, c, np.zeros(5), np.array([0.1, 0, 0, 0]), 0.05, 1e-3,
                         outputs=lambda t, q, nu: (q[:2], np.zeros(2)), y_names=("x", "y"))
    path = res.save(tmp_path / "r.npz")
    back = mmrbd.SimulationResult.load(path)
    for k in ("t", "q", "nu", "tau", "y", "y_ref"):
        np.testing.assert_array_equal(getattr(back, k), getattr(res, k))
    np.testing.assert_array_equal(back.calls, res.calls)
    assert back.y_names == ("x", "y")
    assert back.input_names == gpi.input_names
    assert back.meta["dt"] == 1e-3
    with pytest.raises(AttributeError, match="logged arrays: \\['calls'\\]"):
        _ = back.nonexistent


def test_plant_differs_from_controller_model(dongxu):
    """with_parameters makes a different plant: same input, different motion."""
    heavy = dongxu.with_parameters(masses={"link2": 1.2, "link3": 1.2})
    tau = lambda t, q, nu: np.array([1.0, 1.0, 0.0, 5.0, 1.0])  # noqa: E731
    q0 = dongxu.neutral()
    a = mmrbd.simulate(dongxu, tau, q0, np.zeros(5), 0.5, 1e-3)
    b = mmrbd.simulate(heavy, tau, q0, np.zeros(5), 0.5, 1e-3)
    assert np.abs(a.q[-1] - b.q[-1]).max() > 1e-3
