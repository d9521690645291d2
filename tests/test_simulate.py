"""The simulator: integration accuracy, hooks, controller protocol, failure reporting, I/O."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd
from mmrbd.simulate import ControlLaw, rk4_step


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


# ---------------------------------------------------------------- boundaries (issue 17)
@pytest.mark.parametrize("hook", ["friction", "disturbance"])
def test_force_callback_of_wrong_shape_names_callback_shapes_and_time(gpi, hook):
    bad = {"friction": lambda q, v: np.zeros(4), "disturbance": lambda t, q, v: np.zeros(4)}
    with pytest.raises(mmrbd.SimulationError,
                       match=rf"t = 0 s: the {hook} callback returned a bad {hook}: "
                             rf"{hook} must have shape \(5,\), received shape \(4,\)") as info:
        mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.zeros(4), 0.01, 1e-3,
                       **{hook: bad[hook]})
    assert info.value.time == 0.0 and info.value.quantity == hook


def test_outputs_callback_checked_on_first_call(gpi):
    with pytest.raises(mmrbd.SimulationError, match=r"outputs callback returned a bad y_ref: "
                       r"y_ref must have shape \(2,\), received shape \(3,\)"):
        mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.zeros(4), 0.01,
                       outputs=lambda t, q, nu: (q[:2], np.zeros(3)))
    with pytest.raises(mmrbd.SimulationError, match=r"y must have shape \(3,\), received "
                       r"shape \(2,\)"):
        mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.zeros(4), 0.01, y_names=("a", "b", "c"),
                       outputs=lambda t, q, nu: (q[:2], np.zeros(2)))
    with pytest.raises(mmrbd.SimulationError, match=r"pair \(y, y_ref\)"):
        mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.zeros(4), 0.01,
                       outputs=lambda t, q, nu: q)


def test_controller_output_checked_with_its_time(gpi):
    def late(t, q, nu):
        return np.zeros(3) if t < 0.004 else [0.0, 1.0]

    with pytest.raises(mmrbd.SimulationError, match=r"t = 0.004 s: the controller returned a "
                       r"bad tau: tau must have shape \(3,\), received shape \(2,\)"):
        mmrbd.simulate(gpi, late, np.zeros(5), np.zeros(4), 0.01, 1e-3)
    with pytest.raises(mmrbd.SimulationError, match="the controller returned a bad tau"):
        mmrbd.simulate(gpi, lambda t, q, nu: "abc", np.zeros(5), np.zeros(4), 0.01)


class _Continuous:
    def __init__(self, n_xc_dot):
        self.n = n_xc_dot

    def initial_state(self, t, q, nu):
        return np.zeros(2)

    def evaluate(self, t, q, nu, xc):
        return np.zeros(3), np.zeros(self.n)


def test_continuous_controller_state_derivative_checked(gpi):
    with pytest.raises(mmrbd.SimulationError, match=r"evaluate\(\) returned a bad xc_dot: "
                       r"xc_dot must have shape \(2,\), received shape \(3,\)"):
        mmrbd.simulate(gpi, _Continuous(3), np.zeros(5), np.zeros(4), 0.01, continuous=True)
    res = mmrbd.simulate(gpi, _Continuous(2), np.zeros(5), np.zeros(4), 0.01, continuous=True)
    assert len(res) == 11


def test_callbacks_are_called_exactly_as_often_as_the_integrator_needs(gpi):
    """The first-call check adds no call: 4 RK4 stages per step, one output per record."""
    calls = {"friction": 0, "disturbance": 0, "outputs": 0}

    def counting(name, value):
        def fn(*args):
            calls[name] += 1
            return value
        return fn

    mmrbd.simulate(gpi, zero(gpi), np.zeros(5), np.zeros(4), 0.02, 1e-3,
                   friction=counting("friction", np.zeros(5)),
                   disturbance=counting("disturbance", np.zeros(5)),
                   outputs=counting("outputs", (np.zeros(1), np.zeros(1))))
    assert calls == {"friction": 80, "disturbance": 80, "outputs": 21}


def test_duration_is_honoured_exactly_with_a_shortened_last_step(gpi):
    """0.0105 s at dt = 1 ms ends at 0.0105 s (10 steps and one of 0.5 ms), on the state a
    run with dt = 0.5 ms reaches (21 exact steps); before, it silently stopped at 0.010 s."""
    tau = lambda t, q, nu: np.array([0.5, -0.3, 0.2])  # noqa: E731
    nu0 = np.array([0.4, 0.2, 0.3, 0.1])
    res = mmrbd.simulate(gpi, tau, np.zeros(5), nu0, 0.0105, 1e-3)
    fine = mmrbd.simulate(gpi, tau, np.zeros(5), nu0, 0.0105, 5e-4)
    assert len(res) == 12 and res.t[-1] == pytest.approx(0.0105, abs=1e-15)
    np.testing.assert_allclose(res.t[:-1], np.arange(11) * 1e-3, atol=1e-15)
    assert res.meta["duration"] == pytest.approx(0.0105, abs=1e-15)
    np.testing.assert_allclose(res.q[-1], fine.q[-1], atol=1e-10)
    np.testing.assert_allclose(res.nu[-1], fine.nu[-1], atol=1e-9)
    assert np.abs(res.q[-2] - fine.q[-1]).max() > 1e-5  # the short step moved the state
    short = mmrbd.simulate(gpi, tau, np.zeros(5), nu0, 4e-4, 1e-3)  # shorter than one step
    assert len(short) == 2 and short.t[-1] == pytest.approx(4e-4, abs=1e-15)
    dec = mmrbd.simulate(gpi, tau, np.zeros(5), nu0, 0.0105, 1e-3, record_every=11)
    assert len(dec) == 2 and dec.t[-1] == pytest.approx(0.0105, abs=1e-15)
    np.testing.assert_array_equal(dec.q[-1], res.q[-1])


def test_a_ten_line_controller_and_the_adapter(gpi):
    """The module docstring's controller, and a ControlLaw passed directly."""
    class Damping:
        def __init__(self, robot, k):
            self.robot, self.k = robot, k

        def __call__(self, t, q, nu):
            return -self.k * self.robot.reduced(q, nu).B.T @ nu

    nu0 = np.array([0.4, 0.2, 0.3, 0.0])
    res = mmrbd.simulate(gpi, Damping(gpi, 2.0), np.zeros(5), nu0, 0.5)
    E = [gpi.kinetic_energy(q, gpi.velocity(q, nu)) for q, nu in zip(res.q, res.nu)]
    assert E[-1] < 0.8 * E[0]
    law = ControlLaw.wrap(Damping(gpi, 2.0), gpi)
    again = mmrbd.simulate(gpi, law, np.zeros(5), nu0, 0.5)
    np.testing.assert_array_equal(again.q, res.q)
    q = np.zeros(5)
    assert rk4_step(lambda t, x: -x, 0.0, np.ones(1), 0.1)[0] == \
        pytest.approx(np.exp(-0.1), abs=1e-6)
    with pytest.raises(mmrbd.ConfigurationError, match="must be callable"):
        mmrbd.simulate(gpi, 3.0, q, np.zeros(4), 0.1)


def _tau_kinds():
    """τ as a controller might return it: read-only, strided, float32, Fortran column of a
    2-d array (a non-contiguous float64 view), a list; each with the float64 array it holds."""
    def read_only(tau):
        tau = tau.copy()
        tau.setflags(write=False)
        return tau

    def strided(tau):
        out = np.zeros(2 * tau.size)
        out[::2] = tau
        return out[::2]

    def f32(tau):
        return tau.astype(np.float32)

    def column(tau):
        return np.asfortranarray(np.stack([tau, tau]))[0]

    def plain_f32(tau):
        return tau.astype(np.float32).astype(np.float64)

    return [(read_only, None), (strided, None), (column, None), (list, None),
            (f32, plain_f32)]


class _Shaped:
    """A damping law −K B̄ᵀ ν (sampled: __call__; continuous: evaluate, with x_c = ∫ ν₀ dt)
    whose τ goes through ``shape``."""

    def __init__(self, robot, shape):
        self.robot, self.shape = robot, shape

    def _tau(self, q, nu):
        return self.shape(-1.5 * self.robot.reduced(q, nu).B.T @ nu + 0.1)

    def __call__(self, t, q, nu):
        return self._tau(q, nu)

    def initial_state(self, t, q, nu):
        return np.zeros(1)

    def evaluate(self, t, q, nu, xc):
        return self._tau(q, nu), nu[:1].copy()


@pytest.mark.parametrize("continuous", [False, True])
def test_odd_tau_arrays_compile_nothing_new_and_change_nothing(gpi, continuous):
    """The plant's kernels are compiled for C-contiguous writable float64 τ: a read-only,
    strided, Fortran-ordered, float32 or list τ is converted at the controller boundary, so
    _motion keeps the signatures it had (before: one more compile per kind), with the same
    numbers as a controller returning the plain float64 array."""
    from mmrbd.reduced import _motion
    from mmrbd.simulate import _combine, _stage

    q0, nu0 = np.zeros(5), np.array([0.4, 0.2, 0.3, 0.1])

    def run(shape):
        return mmrbd.simulate(gpi, _Shaped(gpi, shape), q0, nu0, 0.02, 1e-3,
                              continuous=continuous)

    plain = run(lambda tau: tau)
    kernels = (_motion, _stage, _combine)
    before = [list(k.signatures) for k in kernels]
    for shape, same in _tau_kinds():
        res = run(shape)
        ref = plain if same is None else run(same)
        np.testing.assert_array_equal(res.q, ref.q)
        np.testing.assert_array_equal(res.tau, ref.tau)
        assert [list(k.signatures) for k in kernels] == before, shape.__name__
