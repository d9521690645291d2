"""The simulator's machinery against an independent reference and its documented contract.

The reference is a plain loop written here from the module docstring alone: classical RK4 on
x = [q, ν, x_c] with q̇ = S(q) ν and ν̇ = :func:`mmrbd.reduced_acceleration` (checked against the
KKT solution in test_mutants_reduced*.py), τ sampled at t0 + k·control_period and held, the last
step shortened to end at t0 + duration, every ``record_every``-th step kept. The error messages
(naming the quantity, its index and name, the callback, the time) are the contract and are
checked in full.
"""

from __future__ import annotations

import math
import re
import sys
from typing import ClassVar

import numpy as np
import pytest

import mmrbd
from mmrbd.simulate import ControlLaw


@pytest.fixture(scope="module")
def gpi():
    return mmrbd.load_paper_robot("gpi", geometry=False)


@pytest.fixture(scope="module")
def dongxu():
    return mmrbd.load_paper_robot("dongxu", geometry=False)


def zero(robot):
    return lambda t, q, nu: np.zeros(robot.n_inputs)


GAIN = np.array([[1.0, 0.5, 0.0, 0.0], [-0.5, 1.0, 0.2, 0.0], [0.0, 0.0, 2.0, 0.3]])


def law(t, q, nu):
    """A time-dependent damping law for gpi (3 inputs, 4 reduced velocities)."""
    return -GAIN @ nu + np.array([math.sin(3 * t), 0.5, -0.2 * t])


def friction(q, qd):
    return -0.3 * qd - 0.2 * np.sin(q)


def disturbance(t, q, qd):
    return 0.1 * np.cos(t) * np.arange(1.0, 1.0 + qd.size)


def _rhs(robot, tau, with_hooks):
    def f(t, x):
        q, nu = x[:robot.nq], x[robot.nq:]
        qd = robot.null_space(q) @ nu
        ext = friction(q, qd) + disturbance(t, q, qd) if with_hooks else None
        return np.r_[qd, mmrbd.reduced_acceleration(robot, q, nu, tau, ext)]
    return f


def _rk4(f, t, x, h):
    k1 = f(t, x)
    k2 = f(t + h / 2, x + h / 2 * k1)
    k3 = f(t + h / 2, x + h / 2 * k2)
    k4 = f(t + h, x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _reference(robot, q0, nu0, t0, dt, steps, h_last, hold, with_hooks=True):
    """Rows (t, x, held τ) at every step 0..steps (τ of the last row: the one held before)."""
    t, x, tau = t0, np.r_[q0, nu0], None
    rows = []
    for i in range(steps):
        if i % hold == 0:
            tau = law(t, x[:robot.nq], x[robot.nq:])
        rows.append((t, x, tau))
        h = dt if i + 1 < steps else h_last
        x = _rk4(_rhs(robot, tau, with_hooks), t, x, h)
        t = t0 + (i + 1) * dt if i + 1 < steps else t0 + (steps - 1) * dt + h_last
    rows.append((t, x, tau))
    return rows


def _start(robot):
    q0 = robot.neutral() + np.array([0.3, -0.2, 0.4, 0.5, -0.3])
    return q0, np.array([0.4, 0.3, -0.5, 0.2])


@pytest.mark.parametrize("duration, steps, h_last, every", [
    (0.0105, 11, 0.0005, 2),      # a shortened last step, decimated: the last step not recorded
    (0.012, 12, 0.001, 3),        # a multiple of dt: the final state recorded
    (0.012 * (1 + 1e-12), 12, 0.001, 4),  # a multiple of dt to 1e-9 dt
])
def test_sampled_run_matches_the_reference_loop(gpi, duration, steps, h_last, every):
    q0, nu0 = _start(gpi)
    t0, dt, hold = 0.5, 1e-3, 3
    res = mmrbd.simulate(gpi, law, q0, nu0, duration, dt, control_period=hold * dt,
                         friction=friction, disturbance=disturbance, record_every=every,
                         t0=t0, meta={"tag": "x"})
    ref = _reference(gpi, q0, nu0, t0, dt, steps, h_last, hold)[::every]
    assert res.t.shape == (steps // every + 1,)
    np.testing.assert_allclose(res.t, [r[0] for r in ref], rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.q, [r[1][:gpi.nq] for r in ref], rtol=0, atol=1e-11)
    np.testing.assert_allclose(res.nu, [r[1][gpi.nq:] for r in ref], rtol=0, atol=1e-11)
    np.testing.assert_allclose(res.tau, [r[2] for r in ref], rtol=0, atol=1e-12)
    info = res.meta
    assert (info["dt"], info["steps"], info["record_every"], info["robot"], info["tag"]) == (
        dt, steps, every, "gpi", "x")
    assert info["control_period"] == pytest.approx(hold * dt, rel=1e-15)
    assert info["duration"] == pytest.approx(duration, rel=1e-9)
    assert info["wall_time"] > 0
    assert info["real_time_factor"] == pytest.approx(info["duration"] / info["wall_time"])
    assert res.y.shape == (len(res.t), 0) and res.y_ref.shape == (len(res.t), 0)
    assert res.logs == {}


def test_the_final_time_is_t0_plus_duration(gpi):
    res = mmrbd.simulate(gpi, zero(gpi), gpi.neutral(), np.zeros(4), 0.0035, 1e-3, t0=2.0)
    assert res.t.tolist() == pytest.approx([2.0, 2.001, 2.002, 2.003, 2.0035], abs=1e-15)
    assert res.meta["duration"] == pytest.approx(0.0035, abs=1e-15)
    assert res.meta["steps"] == 4


def test_the_controller_gets_copies(gpi):
    """A controller that scribbles on its q and ν arguments does not change the run."""
    def scribbler(t, q, nu):
        tau = law(t, q, nu)
        q[:] = 1e3
        nu[:] = -1e3
        return tau

    q0, nu0 = _start(gpi)
    a = mmrbd.simulate(gpi, scribbler, q0, nu0, 0.004, 1e-3)
    b = mmrbd.simulate(gpi, law, q0, nu0, 0.004, 1e-3)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


class Integral:
    """A continuous law with internal state: τ = −G ν − k_i x_c, ẋ_c = ν[:3] − x_c (its state
    kept as a (3, 1) array; initial x_c depends on t0 and ν0)."""

    def __init__(self, scribble=False):
        self.scribble, self.init = scribble, None

    def initial_state(self, t, q, nu):
        self.init = (t, q.copy(), nu.copy())
        return (t + nu[:3]).reshape(3, 1)

    def evaluate(self, t, q, nu, xc):
        tau, xcd = -GAIN @ nu - 2.0 * xc + np.array([math.sin(t), 0, 0]), nu[:3] - xc
        if self.scribble:
            q[:], nu[:], xc[:] = 1e3, 1e3, 1e3
        return list(tau), xcd.reshape(3, 1)


def _reference_continuous(robot, q0, nu0, t0, dt, steps):
    n = robot.nq + robot.n_reduced

    def f(t, x):
        q, nu, xc = x[:robot.nq], x[robot.nq:n], x[n:]
        tau = -GAIN @ nu - 2.0 * xc + np.array([math.sin(t), 0, 0])
        qd = robot.null_space(q) @ nu
        return np.r_[qd, mmrbd.reduced_acceleration(robot, q, nu, tau), nu[:3] - xc]

    t, x = t0, np.r_[q0, nu0, t0 + nu0[:3]]
    rows = []
    for i in range(steps + 1):
        xc = x[n:]
        rows.append((t, x, -GAIN @ x[robot.nq:n] - 2.0 * xc + np.array([math.sin(t), 0, 0])))
        if i < steps:
            x, t = _rk4(f, t, x, dt), t0 + (i + 1) * dt
    return rows


@pytest.mark.parametrize("every", [1, 2, 3])
def test_continuous_run_matches_the_reference_loop(gpi, every):
    q0, nu0 = _start(gpi)
    ctrl = Integral(scribble=True)
    res = mmrbd.simulate(gpi, ctrl, q0, nu0, 0.006, 1e-3, continuous=True, t0=0.25,
                         record_every=every)
    assert ctrl.init[0] == 0.25
    np.testing.assert_array_equal(ctrl.init[1], q0)
    np.testing.assert_array_equal(ctrl.init[2], nu0)
    ref = _reference_continuous(gpi, q0, nu0, 0.25, 1e-3, 6)[::every]
    np.testing.assert_allclose(res.t, [r[0] for r in ref], rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.q, [r[1][:gpi.nq] for r in ref], rtol=0, atol=1e-11)
    np.testing.assert_allclose(res.nu, [r[1][gpi.nq:gpi.nq + 4] for r in ref], rtol=0,
                               atol=1e-11)
    # the final row's τ is the law at the final state (not at the last RK4 stage's)
    np.testing.assert_allclose(res.tau, [r[2] for r in ref], rtol=0, atol=1e-11)


def test_a_control_law_object_and_its_mode(gpi):
    q0, nu0 = _start(gpi)
    wrapped = ControlLaw.wrap(law, gpi)
    a = mmrbd.simulate(gpi, wrapped, q0, nu0, 0.003, 1e-3)
    b = mmrbd.simulate(gpi, law, q0, nu0, 0.003, 1e-3)
    np.testing.assert_array_equal(a.q, b.q)
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.simulate(gpi, wrapped, q0, nu0, 0.003, 1e-3, continuous=True)
    assert str(info.value) == ("the ControlLaw is continuous=False but simulate() was given "
                               "continuous=True")
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.simulate(gpi, 3, q0, nu0, 0.003, 1e-3)
    assert str(info.value) == "controller must be callable (t, q, nu) -> tau, got int"
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.simulate(gpi, law, q0, nu0, 0.003, 1e-3, continuous=True)
    assert str(info.value) == ("continuous=True needs a controller with initial_state() and "
                               "evaluate(), and no control_period")


class Logging:
    def __init__(self):
        self.t, self.calls = None, 0

    def reset(self):
        self.calls = 100

    def __call__(self, t, q, nu):
        self.t, self.calls = t, self.calls + 1
        return law(t, q, nu)

    def log(self):
        return {"t": self.t, "calls": [self.calls, 2 * self.calls]}


@pytest.mark.parametrize("reset, first", [(True, 101), (False, 1)])
def test_logs_and_reset(gpi, reset, first):
    ctrl = Logging()
    ctrl.calls = 0
    res = mmrbd.simulate(gpi, ctrl, gpi.neutral(), np.zeros(4), 0.004, 1e-3, reset=reset)
    # log() is read at each recorded step after that step's sample (the final row: no sample)
    np.testing.assert_allclose(res.logs["t"][:-1], res.t[:-1], atol=1e-15)
    assert res.logs["t"][-1] == res.t[-2]
    assert res.logs["calls"].shape == (5, 2)
    np.testing.assert_array_equal(res.logs["calls"][:, 0], [first + k for k in (0, 1, 2, 3, 3)])
    np.testing.assert_array_equal(res.logs["calls"][:, 1], 2 * res.logs["calls"][:, 0])


def test_outputs_recorded_every_kept_step(gpi):
    def outputs(t, q, nu):
        return [q[0], q[1]], (t, 2 * t)

    res = mmrbd.simulate(gpi, law, *_start(gpi), 0.005, 1e-3, outputs=outputs,
                         y_names=("x", "y"), record_every=2)
    np.testing.assert_array_equal(res.y, res.q[:, :2])
    np.testing.assert_allclose(res.y_ref, np.c_[res.t, 2 * res.t], atol=1e-15)
    assert res.y_names == ("x", "y")
    # without names the width is y's size
    res = mmrbd.simulate(gpi, law, *_start(gpi), 0.002, 1e-3,
                         outputs=lambda t, q, nu: (q[:3], np.zeros(3)))
    assert res.y.shape == (3, 3) and res.y_names == ()


@pytest.mark.parametrize("ret, got", [(np.zeros(2), "ndarray"), ((1.0, 2.0, 3.0), "tuple"),
                                      (None, "NoneType")])
def test_outputs_must_be_a_pair(gpi, ret, got):
    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(gpi, law, *_start(gpi), 0.002, 1e-3, outputs=lambda t, q, nu: ret,
                       t0=0.125)
    assert str(info.value) == ("at t = 0.125 s: the outputs callback must return a pair "
                               f"(y, y_ref), got {got}")
    assert (info.value.time, info.value.quantity) == (0.125, "y")


def test_outputs_shape_against_the_names(gpi):
    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(gpi, law, *_start(gpi), 0.002, 1e-3, y_names=("a", "b", "c"),
                       outputs=lambda t, q, nu: (q[:2], q[:2]))
    assert str(info.value).startswith("at t = 0 s: the outputs callback returned a bad y: y must "
                                      "have shape (3,)")
    assert info.value.quantity == "y"
    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(gpi, law, *_start(gpi), 0.002, 1e-3,
                       outputs=lambda t, q, nu: (q[:2], q[:3]))
    assert str(info.value).startswith("at t = 0 s: the outputs callback returned a bad y_ref: "
                                      "y_ref must have shape (2,)")
    assert info.value.quantity == "y_ref"


def test_input_saturation_is_reported(gpi):
    """theta1's limit is 20 N m: a constant 30 N m is over it at every sample, the wheels have
    no limit (not reported)."""
    res = mmrbd.simulate(gpi, lambda t, q, nu: np.array([0.0, 0.0, 30.0]), gpi.neutral(),
                         np.zeros(4), 0.003, 1e-3)
    assert res.meta["inputs_over_limit"] == ["theta1"]
    sat = res.meta["input_saturation"]
    assert list(sat) == ["theta1"] and sat["theta1"]["fraction_over_limit"] == 1.0
    res = mmrbd.simulate(gpi, zero(gpi), gpi.neutral(), np.zeros(4), 0.003, 1e-3)
    assert res.meta["inputs_over_limit"] == []


# ------------------------------------------------------------------ the state check's messages
def _raises(robot, controller, q0, nu0, **kwargs):
    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(robot, controller, q0, nu0, kwargs.pop("duration", 0.005), 1e-3, **kwargs)
    return info.value


def test_a_finite_but_huge_state_is_divergence(dongxu):
    """x = 1e160 along the base x (translation leaves the dynamics unchanged): |x|² overflows
    though every entry is finite; detected after the first step."""
    q0 = dongxu.neutral()
    q0[0] = 1e160
    err = _raises(dongxu, zero(dongxu), q0, np.zeros(5))
    assert str(err) == "at t = 0.001 s: state diverged (max |x| = 1e+160)"
    assert (err.time, err.quantity) == (0.001, "x")
    # 1e150 is finite and so is its square: the run completes, the position unchanged
    q0[0] = 1e150
    res = mmrbd.simulate(dongxu, zero(dongxu), q0, np.zeros(5), 0.002, 1e-3)
    assert res.q[-1, 0] == 1e150


def test_nan_reduced_velocity_is_named(dongxu):
    """A NaN force at the last RK4 stage of step 2 (t = 2 ms) reaches ν (through ν̇ of that
    stage) but not q (whose last stage uses the finite ν of stage 3)."""
    def dist(t, q, qd):
        return np.full(6, np.nan) if t > 0.0019 else np.zeros(6)

    err = _raises(dongxu, zero(dongxu), dongxu.neutral(), np.zeros(5), disturbance=dist)
    assert str(err) == "at t = 0.002 s: state became non-finite: nu[0] (v) = nan"
    assert (err.time, err.quantity) == (0.002, "nu")


def test_nan_configuration_is_named(dongxu):
    """A NaN force from the first RK4 stage of step 3 on (the hook's 9th call: 4 per step):
    ν̇ of stage 1 makes the ν, hence the q̇, of stages 2-4 NaN; q is named first (x)."""
    calls = []

    def dist(t, q, qd):
        calls.append(t)
        return np.full(6, np.nan) if len(calls) > 8 else np.zeros(6)

    err = _raises(dongxu, zero(dongxu), dongxu.neutral(), np.zeros(5), disturbance=dist)
    assert calls[8] == pytest.approx(0.002, abs=1e-15)
    assert str(err) == "at t = 0.003 s: state became non-finite: q[0] (x) = nan"
    assert (err.time, err.quantity) == (0.003, "q")


class BadState:
    """A continuous law whose internal-state derivative turns NaN at t ≥ 2 ms."""

    def initial_state(self, t, q, nu):
        return np.zeros(2)

    def evaluate(self, t, q, nu, xc):
        return np.zeros(5), np.full(2, np.nan if t > 0.0019 else 0.0)


def test_nan_controller_state_is_named(dongxu):
    err = _raises(dongxu, BadState(), dongxu.neutral(), np.zeros(5), continuous=True)
    assert str(err) == ("at t = 0.002 s: state became non-finite: the controller's internal "
                        "state")
    assert err.time == 0.002


def test_a_non_finite_input_names_its_index_and_input(dongxu):
    err = _raises(dongxu, lambda t, q, nu: np.array([0, 0, 0, math.inf if t > 0.0015 else 0, 0]),
                  dongxu.neutral(), np.zeros(5))
    assert str(err) == "at t = 0.002 s: controller returned tau[3] (joint2) = inf"
    assert (err.time, err.quantity) == (0.002, "tau")


# ------------------------------------------------------------------ the schedule's messages
def _config_error(robot, **kwargs):
    args = {"duration": 0.003, "dt": 1e-3, **kwargs}
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.simulate(robot, zero(robot), robot.neutral(), np.zeros(robot.n_reduced), **args)
    return str(info.value)


@pytest.mark.parametrize("cp", [1.5e-3, 4e-4, 2.0001e-3])
def test_control_period_must_be_a_multiple_of_dt(gpi, cp):
    assert _config_error(gpi, control_period=cp) == (
        f"control_period {cp} s must be a positive multiple of dt = 0.001 s")


def test_control_period_multiple_to_rounding(gpi):
    res = mmrbd.simulate(gpi, law, *_start(gpi), 0.006, 1e-3, control_period=2e-3 * (1 + 1e-12))
    assert res.meta["control_period"] == pytest.approx(2e-3, rel=1e-15)
    np.testing.assert_array_equal(res.tau[0], res.tau[1])
    np.testing.assert_array_equal(res.tau[2], res.tau[3])
    assert not np.array_equal(res.tau[1], res.tau[2])


@pytest.mark.parametrize("every", [0, -1, 2.5, None, math.nan, math.inf, -math.inf, "2", True,
                                   1j])
def test_record_every_must_be_a_positive_integer(gpi, every):
    assert _config_error(gpi, record_every=every) == (
        f"record_every must be an integer ≥ 1, got {every!r}")


def test_record_every_accepts_integral_numbers(gpi):
    res = mmrbd.simulate(gpi, law, *_start(gpi), 0.004, 1e-3, record_every=np.float64(2.0))
    assert res.meta["record_every"] == 2 and type(res.meta["record_every"]) is int
    assert res.t.shape == (3,)


def test_continuous_refuses_a_control_period(gpi):
    assert _config_error(gpi, continuous=True, control_period=1e-3) == (
        "continuous=True needs a controller with initial_state() and evaluate(), and no "
        "control_period")


@pytest.mark.parametrize("t0", [math.nan, math.inf, "0", None])
def test_t0_must_be_finite(gpi, t0):
    assert _config_error(gpi, t0=t0) == f"t0 must be a finite number, got {t0!r}"


@pytest.mark.parametrize("duration, dt", [(1e300, 1e-3), (1e6, 1e-4), (1e300, 1e-300)])
def test_absurd_step_counts_are_refused(gpi, duration, dt):
    msg = _config_error(gpi, duration=duration, dt=dt)
    ratio = duration / dt
    assert msg == (f"duration {duration} s with dt = {dt} s is {ratio:.3g} steps, more than the "
                   "1e+09 one run may take (check the units of duration and dt)")


def test_the_step_limit_is_one_billion(gpi):
    """10⁹ steps pass the schedule (the error then comes from the initial state, checked after
    it); 10⁹ (1 + 10⁻⁶) do not."""
    with pytest.raises(mmrbd.ShapeError):
        mmrbd.simulate(gpi, law, np.zeros(2), np.zeros(4), 1e6, 1e-3)
    assert "is 1e+09 steps, more than" in _config_error(gpi, duration=1e6 * (1 + 1e-6), dt=1e-3)


# ------------------------------------------------------------------ callbacks' signatures
@pytest.mark.parametrize("kw, fn, msg", [
    ("friction", 3, "friction must be a callable (q, qdot) -> f, received int 3"),
    ("disturbance", "d", "disturbance must be a callable (t, q, qdot) -> d, received str 'd'"),
    ("outputs", 1.5, "outputs must be a callable (t, q, nu) -> (y, y_ref), received float 1.5"),
    ("friction", lambda q: q, "the friction callback must be callable as (q, qdot) -> f: "),
    ("disturbance", lambda t, q, v, w: q,
     "the disturbance callback must be callable as (t, q, qdot) -> d: "),
    ("outputs", lambda t, q: (q, q),
     "the outputs callback must be callable as (t, q, nu) -> (y, y_ref): "),
])
def test_callbacks_of_the_wrong_kind_are_named(gpi, kw, fn, msg):
    assert _config_error(gpi, **{kw: fn}).startswith(msg)


def test_controllers_of_the_wrong_arity_are_named(gpi):
    with pytest.raises(mmrbd.ConfigurationError, match=re.escape(
            "the controller must be callable as (t, q, nu) -> tau: ")):
        mmrbd.simulate(gpi, lambda t, q: np.zeros(3), gpi.neutral(), np.zeros(4), 0.003)

    class Cont(Integral):
        def evaluate(self, t, q, nu):
            return np.zeros(3), np.zeros(3)

    with pytest.raises(mmrbd.ConfigurationError, match=re.escape(
            "the controller's evaluate must be callable as (t, q, nu, xc) -> (tau, xc_dot): ")):
        mmrbd.simulate(gpi, Cont(), gpi.neutral(), np.zeros(4), 0.003, continuous=True)

    class Init(Integral):
        def initial_state(self):
            return np.zeros(3)

    with pytest.raises(mmrbd.ConfigurationError, match=re.escape(
            "the controller's initial_state must be callable as (t, q, nu) -> xc: ")):
        mmrbd.simulate(gpi, Init(), gpi.neutral(), np.zeros(4), 0.003, continuous=True)


def test_flexible_signatures_are_accepted(gpi):
    """*args, defaults and builtins without a signature pass the arity check."""
    calls = []
    res = mmrbd.simulate(gpi, lambda *a: np.zeros(3), gpi.neutral(), np.zeros(4), 0.002,
                         friction=lambda q, v, extra=0.0: np.zeros(5),
                         outputs=lambda *a, **k: (calls.append(a) or a[1], a[1]))
    assert res.y.shape == (3, 5) and len(calls) == 3


# ------------------------------------------------------------------ the progress bar
class FakeBar:
    made: ClassVar[list[FakeBar]] = []

    def __init__(self, **kwargs):
        self.kwargs, self.updates, self.closed = kwargs, [], False
        FakeBar.made.append(self)

    def update(self, n):
        self.updates.append(n)

    def close(self):
        self.closed = True


@pytest.fixture
def bars(monkeypatch):
    import tqdm.auto

    FakeBar.made = []
    monkeypatch.setattr(tqdm.auto, "tqdm", FakeBar)
    return FakeBar.made


@pytest.mark.parametrize("steps", [30, 400, 401])
def test_progress_bar_counts_steps_in_two_hundredths(gpi, bars, steps):
    mmrbd.simulate(gpi, zero(gpi), gpi.neutral(), np.zeros(4), steps * 1e-3, progress=True)
    (bar,) = bars
    assert bar.kwargs["total"] == steps and bar.kwargs["unit"] == "step"
    assert bar.kwargs["desc"] == "simulate gpi"
    chunk = max(1, steps // 200)
    assert bar.updates == [chunk] * (steps // chunk)
    assert bar.closed


def test_no_progress_bar_when_off(gpi, bars):
    mmrbd.simulate(gpi, zero(gpi), gpi.neutral(), np.zeros(4), 0.003, progress=False)
    assert bars == []


class Stop:
    def __call__(self, t, q, nu):
        raise mmrbd.ControllerError("stop here")


@pytest.mark.parametrize("steps, tty, shown", [(20000, True, True), (19999, True, False),
                                               (20000, False, False)])
def test_default_progress_on_a_terminal_for_long_runs(gpi, bars, monkeypatch, steps, tty, shown):
    """The default shows a bar on a terminal for ≥ 20 000 steps; the run is stopped at once by
    its controller, and the bar is closed all the same."""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: tty, raising=False)
    with pytest.raises(mmrbd.ControllerError) as info:
        mmrbd.simulate(gpi, Stop(), gpi.neutral(), np.zeros(4), steps * 1e-3)
    assert str(info.value) == "at t = 0 s: stop here" and info.value.time == 0.0
    assert len(bars) == int(shown)
    assert all(b.closed for b in bars)


# ------------------------------------------------------------------ more of the contract
class Counted(Integral):
    def __init__(self):
        super().__init__()
        self.calls = 0

    def evaluate(self, t, q, nu, xc):
        self.calls += 1
        return super().evaluate(t, q, nu, xc)


@pytest.mark.parametrize("every, final", [(1, 1), (2, 1), (4, 0)])
def test_continuous_law_evaluated_once_per_rk4_stage(gpi, every, final):
    """4 evaluations per step (one per RK4 stage, the first reused as the step's k1), plus one
    for the final row when it is recorded (steps a multiple of record_every)."""
    ctrl = Counted()
    mmrbd.simulate(gpi, ctrl, gpi.neutral(), np.zeros(4), 0.006, 1e-3, continuous=True,
                   record_every=every)
    assert ctrl.calls == 4 * 6 + final


def test_a_non_finite_first_input_is_named(gpi):
    """The first τ (a list, so the slow path) with a NaN: named by index and input, at t0."""
    err = _raises(gpi, lambda t, q, nu: [0.0, math.nan, 0.0], gpi.neutral(), np.zeros(4),
                  t0=0.25)
    assert str(err) == "at t = 0.25 s: controller returned tau[1] (wheel_left) = nan"
    assert (err.time, err.quantity) == (0.25, "tau")


class NanTau(Integral):
    def evaluate(self, t, q, nu, xc):
        _, xcd = super().evaluate(t, q, nu, xc)
        return np.array([0.0, 0.0, math.inf if t > 0.0015 else 0.0]), xcd


def test_a_non_finite_continuous_input_is_named(gpi):
    """In the continuous mode τ is checked at every stage: the stage at t = 2 ms (step 2's
    last) is the first with τ = inf."""
    err = _raises(gpi, NanTau(), gpi.neutral(), np.zeros(4), continuous=True)
    assert str(err) == "at t = 0.002 s: controller returned tau[2] (theta1) = inf"
    assert (err.time, err.quantity) == (0.002, "tau")


def test_outputs_may_be_non_finite_and_are_float_arrays(gpi):
    """y and y_ref are recorded as given (NaN included, e.g. an undefined error), as floats."""
    res = mmrbd.simulate(gpi, law, *_start(gpi), 0.003, 1e-3,
                         outputs=lambda t, q, nu: ([1, math.nan], [nu[0], 2]))
    assert res.y.dtype == np.float64 and res.y_ref.dtype == np.float64
    np.testing.assert_array_equal(res.y[:, 0], 1.0)
    assert np.isnan(res.y[:, 1]).all()
    np.testing.assert_array_equal(res.y_ref, np.c_[res.nu[:, 0], np.full(4, 2.0)])
    res = mmrbd.simulate(gpi, law, *_start(gpi), 0.003, 1e-3,
                         outputs=lambda t, q, nu: ([1, 2], [3, 4]))
    assert res.y.dtype == np.float64 and res.y_ref.dtype == np.float64


@pytest.mark.parametrize("duration, rows, last", [
    (1e-3, 2, 1e-3),                          # one step of dt
    (1e-3 * (1 + 1.5e-9), 3, 1e-3 * (1 + 1.5e-9)),  # beyond 1e-9 dt: a (tiny) extra step
    (0.003 + 1e-7, 5, 0.003 + 1e-7),          # a 0.1 µs last step
])
def test_durations_are_honoured_exactly(gpi, duration, rows, last):
    res = mmrbd.simulate(gpi, zero(gpi), gpi.neutral(), np.zeros(4), duration, 1e-3)
    assert len(res.t) == rows
    assert res.t[-1] == pytest.approx(last, rel=1e-15)


def test_control_period_is_named(gpi):
    assert _config_error(gpi, control_period=-1) == (
        "control_period must be finite and > 0, received -1.0")


def test_logs_are_float_arrays(gpi):
    ctrl = Logging()
    res = mmrbd.simulate(gpi, ctrl, gpi.neutral(), np.zeros(4), 0.002, 1e-3)
    assert res.logs["calls"].dtype == np.float64


def test_a_continuous_law_with_a_control_period_is_refused(gpi):
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.simulate(gpi, Integral(), gpi.neutral(), np.zeros(4), 0.003, 1e-3,
                       control_period=2e-3, continuous=True)
    assert str(info.value) == ("continuous=True needs a controller with initial_state() and "
                               "evaluate(), and no control_period")


class OnlyEvaluate:
    def evaluate(self, t, q, nu, xc):
        return np.zeros(3), np.zeros(0)


def test_continuous_needs_both_methods(gpi):
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.simulate(gpi, OnlyEvaluate(), gpi.neutral(), np.zeros(4), 0.003, 1e-3,
                       continuous=True)
    assert str(info.value) == ("continuous=True needs a controller with initial_state() and "
                               "evaluate(), and no control_period")


class WrongTau(Integral):
    def evaluate(self, t, q, nu, xc):
        return np.zeros(2), nu[:3] - xc


class WrongXcDot(Integral):
    def evaluate(self, t, q, nu, xc):
        return np.zeros(3), np.zeros(4)


def test_continuous_returns_are_checked_with_the_time(gpi):
    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(gpi, WrongTau(), gpi.neutral(), np.zeros(4), 0.003, 1e-3,
                       continuous=True, t0=0.5)
    assert str(info.value).startswith("at t = 0.5 s: the controller's evaluate() returned a "
                                      "bad tau: tau must have shape (3,)")
    assert (info.value.time, info.value.quantity) == (0.5, "tau")
    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(gpi, WrongXcDot(), gpi.neutral(), np.zeros(4), 0.003, 1e-3,
                       continuous=True, t0=0.5)
    assert str(info.value).startswith("at t = 0.5 s: the controller's evaluate() returned a "
                                      "bad xc_dot: xc_dot must have shape (3, 1)")
