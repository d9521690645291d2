"""Faults: stuck/weakened actuators, impulses, a payload change mid-run, and noise.

Each fault is checked against an oracle independent of its implementation: the input the plant
gets vs the controller's own output at the recorded state, momentum balance for an impulse,
a point mass's closed-form contribution to M and G for a payload, sample statistics for noise.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import mmrbd
from mmrbd.faults import (
    ActuatorFault,
    Impulse,
    Noise,
    Payload,
    Stuck,
    Weakened,
    impulse,
    parse_fault,
    simulate_with_faults,
    with_payload,
)
from mmrbd.scenarios import ScenarioSetup
from mmrbd.scenarios.registry import scenario
from mmrbd.sensors import MeasurementNoise


class Ramp:
    """A stateful controller τ_i(t) = (i + 1) t + n / 1000 (n = calls since reset)."""

    def __init__(self, n_inputs: int) -> None:
        self.k = np.arange(1.0, n_inputs + 1)
        self.n = 0
        self.resets = 0

    def reset(self) -> None:
        self.n = 0
        self.resets += 1

    def __call__(self, t, q, nu):
        self.n += 1
        return self.k * t + self.n / 1000.0

    def log(self):
        return {"calls": float(self.n)}


def test_actuator_fault_wrapper_against_the_commanded_input(dongxu):
    ramp = Ramp(5)
    f = ActuatorFault(ramp, dongxu, [Stuck("joint3", 0.5), Weakened("wheel_right", 0.3, 0.25)])
    z6, z5 = np.zeros(6), np.zeros(5)
    seen = {}
    for t in (0.0, 0.2, 0.3, 0.5, 0.7, 1.0):
        raw = ramp.k * t + (ramp.n + 1) / 1000.0  # what the wrapped controller will return
        seen[t] = (raw, f(t, z6, z5))
    for t, (raw, out) in seen.items():
        want = raw.copy()
        if t >= 0.3:
            want[0] = 0.25 * raw[0]  # weakened from its time on (the boundary included)
        if t >= 0.5:
            want[4] = seen[0.5][0][4]  # held at its value at t = 0.5
        np.testing.assert_allclose(out, want, rtol=0, atol=1e-15, err_msg=f"t = {t}")
    assert f.log() == {"calls": 6.0}
    f.reset()  # clears the held value and resets the controller
    assert ramp.resets == 1 and ramp.n == 0
    out = f(0.8, z6, z5)
    assert out[4] == pytest.approx(5 * 0.8 + 0.001, abs=1e-15)  # held anew at t = 0.8
    assert out[4] == f(0.9, z6, z5)[4]


def test_actuator_faults_in_a_run_against_the_controller_at_the_recorded_state():
    """The applied τ (result.tau) is the computed-torque law at the recorded (t, q, ν), with
    wheel_right scaled by 0.5 from t = 0.2 s and joint3 held at its t = 0.3 s value."""
    setup = scenario("dongxu-ct-nominal").build(duration=0.5)
    res = simulate_with_faults(setup, [Weakened("wheel_right", 0.2, 0.5), Stuck("joint3", 0.3)])
    ctrl = setup.controller
    held = None
    # (the last row repeats the input held over the last step: no sample is taken there)
    for t, q, nu, tau in zip(res.t[:-1], res.q, res.nu, res.tau):
        want = ctrl(t, q, nu)
        if t >= 0.2 - 1e-12:
            want[0] *= 0.5
        if t >= 0.3 - 1e-12:
            held = want[4] if held is None else held
            want[4] = held
        np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12, err_msg=f"t = {t}")
    assert held is not None and np.ptp(res.tau[res.t >= 0.3, 4]) == 0.0
    assert res.meta["faults"] == ["Weakened(input='wheel_right', at=0.2, factor=0.5)",
                                  "Stuck(input='joint3', at=0.3)"]


def test_impulse_function_adds_the_pulse_on_its_half_open_window():
    base = lambda t, q, v: np.array([1.0, 2.0])  # noqa: E731
    d = impulse([Impulse(0.5, 0.25, (10.0, -3.0))], 2, base)
    q = np.zeros(2)
    for t, want in ((0.49, [1, 2]), (0.5, [11, -1]), (0.6, [11, -1]), (0.75, [1, 2])):
        np.testing.assert_array_equal(d(t, q, q), want)
    d0 = impulse([Impulse(0.0, 1.0, (1.0, 0.0)), Impulse(0.5, 1.0, (0.0, 4.0))], 2)
    np.testing.assert_array_equal(d0(0.7, q, q), [1.0, 4.0])  # pulses add up
    np.testing.assert_array_equal(d0(1.2, q, q), [0.0, 4.0])


def test_impulse_in_a_run_changes_the_momentum_by_force_times_duration(rigatos):
    """Rigatos' base is holonomic and x is cyclic: with zero inputs, the generalized momentum
    p_x = [M q̇]_x changes only by the impulse, ∫F dt = 20 N × 0.05 s = 1 N s (arm swinging)."""
    zero = lambda t, q, nu: np.zeros(5)  # noqa: E731
    q0 = rigatos.neutral()
    q0[3] = 0.3

    def outputs(t, q, nu):
        return q, q

    setup = ScenarioSetup(rigatos, zero, q0, np.zeros(5), 0.3, 1e-3, outputs, ("q",) * 5)
    res = simulate_with_faults(setup, [Impulse(0.1, 0.05, (20.0, 0, 0, 0, 0))])
    px = np.array([(rigatos.mass_matrix(q) @ nu)[0] for q, nu in zip(res.q, res.nu)])
    # RK4 samples the force at its stages: a step ending at a pulse edge sees it in its last
    # stage (weight 1/6), so the delivered impulse is F (duration ± h/3), a priori
    slack = 20.0 * 1e-3 / 3 + 1e-9
    before, after = res.t < 0.1 - 1e-3 / 2, res.t >= 0.15 + 1e-3 / 2
    np.testing.assert_allclose(px[before], 0.0, atol=1e-9)
    assert np.all(np.abs(px[after] - 1.0) <= slack) and np.ptp(px[after]) < 1e-9
    mid = np.flatnonzero(np.isclose(res.t, 0.125))[0]
    assert abs(px[mid] - 0.5) <= slack  # linear in between: a constant force


def _point_jacobian(robot, q, link, offset):
    """Translational Jacobian (3, nv) and world position of a point fixed in ``link``."""
    fid = robot.model.getFrameId(link)
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, q)
    pin.framesForwardKinematics(robot.model, data, q)
    oMf = data.oMf[fid]
    J6 = pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    r = oMf.rotation @ np.asarray(offset)  # from the frame origin to the point, world axes
    Jp = J6[:3] - pin.skew(r) @ J6[3:]  # v_p = v_o + ω × r
    return Jp, oMf.act(np.asarray(offset, float))


def test_payload_adds_a_point_mass_to_m_and_g(dongxu):
    """Point mass m at p(q): ΔM = m J_pᵀ J_p and ΔG = m g J_p[z]ᵀ (closed form)."""
    m, off = 0.7, (0.05, -0.02, 0.1)
    heavy = with_payload(dongxu, Payload(at=0.0, mass=m, link="link3", offset=off))
    assert sum(heavy.link_masses().values()) == pytest.approx(
        sum(dongxu.link_masses().values()) + m, abs=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = np.r_[rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)]
        Jp, _p = _point_jacobian(dongxu, q, "link3", off)
        np.testing.assert_allclose(heavy.mass_matrix(q) - dongxu.mass_matrix(q),
                                   m * Jp.T @ Jp, atol=1e-10)
        g = -dongxu.model.gravity.linear[2]
        np.testing.assert_allclose(heavy.gravity(q) - dongxu.gravity(q), m * g * Jp[2],
                                   atol=1e-10)
    # the default link is the last one, the default offset its frame origin
    q = np.array([0, 0, 0, 0.2, -0.3, 0.5])
    Jp, _ = _point_jacobian(dongxu, q, "link3", (0, 0, 0))
    dflt = with_payload(dongxu, Payload(at=0.0, mass=m))
    np.testing.assert_allclose(dflt.mass_matrix(q) - dongxu.mass_matrix(q), m * Jp.T @ Jp,
                               atol=1e-10)


def test_payload_run_switches_the_plant_and_keeps_the_controller_state(dongxu):
    """Before t = 0.2 s the run is the clean run; after, it is the heavy plant's run from the
    state at 0.2 s; the controller is reset once, at the start, and keeps counting after."""
    ramp = Ramp(5)
    small = lambda t, q, nu: 0.01 * ramp(t, q, nu)  # noqa: E731
    small.reset = ramp.reset  # type: ignore[attr-defined]
    small.log = ramp.log  # type: ignore[attr-defined]

    def outputs(t, q, nu):
        return q, q

    q0 = dongxu.neutral()
    setup = ScenarioSetup(dongxu, small, q0, np.zeros(5), 0.4, 1e-3, outputs, ("q",) * 6)
    res = simulate_with_faults(setup, [Payload(0.2, 2.0)])
    assert len(res) == 401 and res.t[-1] == pytest.approx(0.4)
    assert ramp.resets == 1
    # one sample per step, never reset again (the last row repeats the last step's record)
    np.testing.assert_array_equal(res.logs["calls"], np.r_[np.arange(1, 401), 400])
    clean = simulate_with_faults(setup, [])
    k = 200
    np.testing.assert_allclose(res.q[: k + 1], clean.q[: k + 1], atol=1e-14)
    np.testing.assert_allclose(res.nu[: k + 1], clean.nu[: k + 1], atol=1e-14)
    assert np.abs(res.q[-1] - clean.q[-1]).max() > 1e-6  # the payload matters
    # the heavy part, recomputed from the switching state with the same controller sequence
    ramp.n, ramp.resets = k, 0
    heavy = with_payload(dongxu, Payload(0.2, 2.0))
    tail = mmrbd.simulate(heavy, small, res.q[k], res.nu[k], 0.2, 1e-3, t0=res.t[k],
                          reset=False)
    np.testing.assert_allclose(res.q[k:], tail.q, atol=1e-12)
    np.testing.assert_allclose(res.tau[k:], tail.tau, atol=1e-12)


def test_measurement_noise_statistics_and_reproducibility():
    seen = []

    def ctrl(t, q, nu):
        seen.append((q.copy(), nu.copy()))
        return np.full(2, t)

    q_std = np.array([0.0, 1e-3, 5e-3])
    noisy = MeasurementNoise(ctrl, q_std=q_std, nu_std=0.02, seed=7)
    q, nu = np.array([1.0, -2.0, 3.0]), np.array([0.5, 0.0])
    n = 4000
    out = [noisy(0.1 * i, q, nu) for i in range(n)]
    np.testing.assert_array_equal(out[5], [0.5, 0.5])  # the controller's output, untouched
    dq = np.array([s[0] - q for s in seen])
    dn = np.array([s[1] - nu for s in seen])
    assert np.all(dq[:, 0] == 0.0)  # zero std: exact measurement
    np.testing.assert_allclose(dq.std(axis=0)[1:], q_std[1:], rtol=0.05)
    np.testing.assert_allclose(dn.std(axis=0), [0.02, 0.02], rtol=0.05)
    assert np.all(np.abs(dq.mean(axis=0)) <= 4 * q_std / np.sqrt(n) + 1e-300)
    assert np.all(np.abs(dn.mean(axis=0)) <= 4 * 0.02 / np.sqrt(n))
    assert abs(np.corrcoef(dq[:, 1], dn[:, 0])[0, 1]) < 0.1  # independent channels
    assert abs(np.corrcoef(dq[1:, 1], dq[:-1, 1])[0, 1]) < 0.1  # white in time
    first = [s[0].copy() for s in seen[:3]]
    seen.clear()
    noisy.reset()  # the same sequence again
    for i in range(3):
        noisy(0.1 * i, q, nu)
    np.testing.assert_array_equal([s[0] for s in seen], first)
    seen.clear()
    MeasurementNoise(ctrl, q_std=q_std, seed=8)(0.0, q, nu)
    assert not np.array_equal(seen[0][0], first[0])  # another seed, another sequence


def test_measurement_noise_reassigned_std_is_checked_again():
    """A std assigned after the first call is checked like the constructor's: its value at
    once, its shape against q / ν on the next call (the shape cache is reset)."""
    noisy = MeasurementNoise(_zero_ctrl, q_std=0.1, nu_std=0.0)
    q, nu = np.zeros(3), np.zeros(2)
    noisy(0.0, q, nu)
    with pytest.raises(mmrbd.ConfigurationError, match=r"^q_std must be finite and ≥ 0"):
        noisy.q_std = -0.1
    with pytest.raises(mmrbd.ConfigurationError, match=r"^nu_std must be a number"):
        noisy.nu_std = "x"
    noisy.q_std = [0.1]  # (1,) on a 3-vector: would broadcast silently
    with pytest.raises(mmrbd.ShapeError, match=r"MeasurementNoise.q_std .* must have shape \(3,\)"):
        noisy(0.1, q, nu)
    noisy.q_std = [0.0, 0.0, 0.0]
    noisy.nu_std = np.array([0.0, 0.0])
    assert noisy.q_std.dtype == float
    noisy(0.2, q, nu)  # valid again

def test_noise_fault_in_a_run_feeds_the_controller_noisy_measurements():
    """With Noise(σ), the applied τ is the law evaluated at the noisy state, not the true one."""
    setup = scenario("dongxu-ct-nominal").build(duration=0.05)
    res = simulate_with_faults(setup, [Noise(1e-3, 0.0, seed=5)])
    ctrl = setup.controller
    rng = np.random.default_rng(5)
    for t, q, nu, tau in zip(res.t[:-1], res.q, res.nu, res.tau):
        qm = q + 1e-3 * rng.standard_normal(q.shape)
        num = nu + 0.0 * rng.standard_normal(nu.shape)
        np.testing.assert_allclose(tau, ctrl(t, qm, num), rtol=1e-9, atol=1e-9)
        assert np.abs(tau - ctrl(t, q, nu)).max() > 1e-6


def test_parse_fault(dongxu):
    assert parse_fault("stuck:joint3@12", dongxu) == Stuck("joint3", 12.0)
    assert parse_fault("weak:wheel_left@3*0.3", dongxu) == Weakened("wheel_left", 3.0, 0.3)
    assert parse_fault("weak:wheel_left@3", dongxu) == Weakened("wheel_left", 3.0, 0.5)
    assert parse_fault("payload:0.5@10", dongxu) == Payload(10.0, 0.5, None)
    assert parse_fault("payload:0.5@10:link2", dongxu) == Payload(10.0, 0.5, "link2")
    assert parse_fault("impulse:x=20@5+0.2", dongxu) == Impulse(5.0, 0.2, (20.0, 0, 0, 0, 0, 0))
    assert parse_fault("impulse:joint2=-4@1", dongxu) == Impulse(1.0, 0.1, (0, 0, 0, 0, -4, 0))
    assert parse_fault("noise:0.01", dongxu) == Noise(0.01)
    for bad in ("melt:everything", "stuck:joint3", "stuck:joint3@x", "noise:", "payload:1",
                "impulse:x@1", "weak:joint3@1*y", "stuck"):
        with pytest.raises(mmrbd.ConfigurationError, match="cannot parse fault"):
            parse_fault(bad, dongxu)
    with pytest.raises(mmrbd.UnknownNameError, match="unknown input 'elbow'"):
        mmrbd.run_scenario("dongxu-ct-nominal", duration=0.1, faults=[Stuck("elbow", 0.0)])


def test_payload_needs_the_sampled_mode():
    setup = scenario("dongxu").build(duration=0.01, continuous=True) if "continuous" in \
        scenario("dongxu").options else None
    if setup is None:
        pytest.skip("no continuous option on this branch's dongxu scenario")
    with pytest.raises(mmrbd.ConfigurationError, match="payload faults need the digital"):
        simulate_with_faults(setup, [Payload(0.005, 1.0)])


@pytest.mark.parametrize("link, off", [("tool", (0.02, 0.0, -0.05)),  # no <inertial> at all
                                       ("wheel_right_link", (0.0, 0.01, 0.0))])  # no origin
def test_payload_on_a_link_without_inertia_or_inertial_origin(dongxu, link, off):
    m = 0.4
    heavy = with_payload(dongxu, Payload(0.0, m, link, off))
    q = np.array([0.1, -0.2, 0.3, 0.2, -0.4, 0.6])
    Jp, _ = _point_jacobian(dongxu, q, link, off)
    np.testing.assert_allclose(heavy.mass_matrix(q) - dongxu.mass_matrix(q), m * Jp.T @ Jp,
                               atol=1e-10)
    assert heavy.name == dongxu.name and heavy.base_model == dongxu.base_model
    assert heavy.visual_model is dongxu.visual_model
    assert heavy.collision_model is dongxu.collision_model


def test_two_payloads_join_three_runs_into_one_result(dongxu):
    """Three parts (payloads at 0.1 s and 0.25 s): one time grid, the names and outputs of the
    plant, and meta for the whole run."""
    def outputs(t, q, nu):
        return q[:2], np.array([t, -t])

    setup = ScenarioSetup(dongxu, _zero_ctrl, dongxu.neutral(), np.zeros(5), 0.4, 1e-3, outputs,
                          ("x", "y"))
    res = simulate_with_faults(setup, [Payload(0.25, 1.0), Payload(0.1, 0.5)])
    np.testing.assert_allclose(res.t, np.arange(401) * 1e-3, atol=1e-12)
    assert res.velocity_names == dongxu.velocity_names
    assert res.reduced_names == dongxu.reduced_names
    assert res.input_names == dongxu.input_names and res.y_names == ("x", "y")
    np.testing.assert_allclose(res.y, res.q[:, :2], atol=0)
    np.testing.assert_allclose(res.y_ref, np.c_[res.t, -res.t], atol=1e-12)
    assert res.meta["duration"] == pytest.approx(0.4, abs=1e-12)
    assert res.meta["wall_time"] > 0
    assert res.meta["real_time_factor"] == pytest.approx(0.4 / res.meta["wall_time"])
    assert len(res.meta["faults"]) == 2 and res.logs == {}
    # the plant really changes twice: gravity pulls the arm harder in each part
    clean = simulate_with_faults(setup, [])
    np.testing.assert_allclose(res.q[:101], clean.q[:101], atol=1e-14)
    assert np.abs(res.q[-1] - clean.q[-1]).max() > 1e-6


def _zero_ctrl(t, q, nu):
    return np.zeros(5)


def test_fault_fields_are_normalised():
    """Numbers become floats, sequences tuples of floats: frozen faults compare and print
    reliably (and a field set under a wrong name would show here)."""
    s = Stuck("joint3", np.int64(2))
    w = Weakened("joint1", 1, np.float32(0.25))
    i = Impulse(np.int32(1), 1, [1, 2])
    p = Payload(2, 3, offset=np.array([0, 1, 2]))
    n = Noise(np.int64(1), 2, seed=np.int64(3))
    for value in (s.at, w.at, w.factor, i.at, i.duration, p.at, p.mass, n.q_std, n.nu_std):
        assert type(value) is float
    assert i.force == (1.0, 2.0) and type(i.force) is tuple and type(i.force[0]) is float
    assert p.offset == (0.0, 1.0, 2.0) and type(p.offset) is tuple
    assert n.seed == 3 and type(n.seed) is int
    assert (s.input, w.input) == ("joint3", "joint1")


@pytest.mark.parametrize("build, message", [
    (lambda: Stuck(None, 1.0), r"^Stuck.input must be an input's name \(a str"),
    (lambda: Weakened(None, 1.0), r"^Weakened.input must be an input's name"),
    (lambda: Weakened("j", "x"), r"^Weakened.at must be a real number"),
    (lambda: Weakened("j", 1.0, None), r"^Weakened.factor must be a real number"),
    (lambda: Impulse("x", 1.0, (1.0,)), r"^Impulse.at must be a real number"),
    (lambda: Impulse(1.0, -1.0, (1.0,)), r"^Impulse.duration must be finite and > 0"),
    (lambda: Impulse(1.0, 1.0, ("a",)), r"^Impulse.force must be an array of numbers"),
    (lambda: Payload(None, 1.0), r"^Payload.at must be a real number"),
    (lambda: Payload(1.0, 0.0), r"^Payload.mass must be finite and > 0"),
    (lambda: Payload(1.0, 1.0, offset=(0, 0, np.nan)), r"^Payload.offset contains non-finite"),
    (lambda: Noise("big"), r"^Noise.q_std must be a real number"),
    (lambda: Noise(0.1, -1.0), r"^Noise.nu_std must be finite and ≥ 0"),
    (lambda: Noise(0.1, seed=-1), r"^Noise.seed must be an integer ≥ 0"),
    (lambda: impulse([], 2, base=3), r"^disturbance must be a callable \(t, q, qdot\) -> d"),
    (lambda: impulse([3], 2), r"^impulse\(\) takes Impulse objects, received 3"),
    (lambda: MeasurementNoise(3), r"^controller must be a callable \(t, q, nu\) -> tau"),
    (lambda: MeasurementNoise(_zero_ctrl, 0.1, -0.1), r"^nu_std must be finite and ≥ 0"),
    (lambda: MeasurementNoise(_zero_ctrl, 0.1, "x"), r"^nu_std must be a number"),
    (lambda: MeasurementNoise(_zero_ctrl, 0.1, seed=1.5), r"^seed must be an integer ≥ 0"),
    (lambda: MeasurementNoise(_zero_ctrl, 0.1, [0.1, 0.2])(0.0, np.zeros(2), np.zeros(3)),
     r"^MeasurementNoise.nu_std \(scalar or one per entry\) must have shape \(3,\)"),
])
def test_fault_and_noise_arguments_are_named_in_errors(build, message):
    with pytest.raises((mmrbd.ConfigurationError, mmrbd.ShapeError), match=message):
        build()


def test_actuator_fault_arguments_and_pass_through(dongxu):
    with pytest.raises(mmrbd.ConfigurationError,
                       match=r"^controller must be a callable \(t, q, nu\) -> tau"):
        ActuatorFault(None, dongxu, [])
    with pytest.raises(mmrbd.ConfigurationError,
                       match=r"^ActuatorFault takes Stuck and Weakened faults, received Noise"):
        ActuatorFault(_zero_ctrl, dongxu, [Noise(0.1)])
    # integer commands are weakened exactly (not truncated); two held inputs keep their values
    ints = ActuatorFault(lambda t, q, nu: [1, 2, 3, 4, 5], dongxu,
                         [Weakened("wheel_right", 0.0, 0.5), Stuck("joint1", 0.0),
                          Stuck("joint3", 0.0)])
    np.testing.assert_array_equal(ints(0.0, None, None), [0.5, 2, 3, 4, 5])
    bare = ActuatorFault(_zero_ctrl, dongxu, [])
    assert bare.log() == {}
    bare.reset()  # no reset on the controller: nothing to pass on


def test_measurement_noise_passes_reset_and_log_through_and_defaults():
    ramp = Ramp(2)
    noisy = MeasurementNoise(ramp, 0.01)
    q, nu = np.zeros(3), np.ones(2)
    seen = []
    probe = MeasurementNoise(lambda t, q, nu: seen.append((q, nu)), 0.01)
    probe(0.0, q, nu)
    np.testing.assert_array_equal(seen[0][1], nu)  # default nu_std = 0: ν measured exactly
    seen0 = []
    MeasurementNoise(lambda t, q, nu: seen0.append(q), 0.01, seed=0)(0.0, q, nu)
    np.testing.assert_array_equal(seen[0][0], seen0[0])  # default seed = 0
    noisy(0.0, q, nu)
    assert noisy.log() == {"calls": 1.0}
    noisy.reset()
    assert ramp.resets == 1 and ramp.n == 0
    assert MeasurementNoise(_zero_ctrl, 0.01).log() == {}
    MeasurementNoise(_zero_ctrl, 0.01).reset()  # nothing to pass on


def test_impulse_base_gets_the_time_and_state():
    base = lambda t, q, v: np.array([t, q[0], v[0]])  # noqa: E731
    d = impulse([Impulse(0.0, 1.0, (0.0, 0.0, 1.0))], 3, base)
    np.testing.assert_array_equal(d(0.5, np.array([2.0, 0, 0]), np.array([3.0, 0, 0])),
                                  [0.5, 2.0, 4.0])


def test_parse_fault_error_lists_every_form(dongxu):
    with pytest.raises(mmrbd.ConfigurationError, match=(
            r"cannot parse fault 'x'; forms: stuck:INPUT@T, weak:INPUT@T\*FACTOR, "
            r"payload:MASS@T\[:LINK\], impulse:COORD=FORCE@T\+DURATION, noise:STD$")):
        parse_fault("x", dongxu)


def test_payload_run_passes_every_setup_option_to_each_part(dongxu):
    """Sampling period, friction, disturbance, decimation and outputs reach every part: before
    the payload the run equals one plain simulate with the same options (state, inputs, rows)."""
    def friction(q, v):
        return -0.3 * v

    def disturbance(t, q, v):
        return 0.2 * np.sin(5 * t) * np.ones(6)

    def outputs(t, q, nu):
        return q[:1], q[1:2]

    ramp = Ramp(5)
    small = lambda t, q, nu: 0.05 * ramp(t, q, nu)  # noqa: E731
    small.reset = ramp.reset  # type: ignore[attr-defined]
    kw = dict(control_period=4e-3, friction=friction, disturbance=disturbance, record_every=2)
    setup = ScenarioSetup(dongxu, small, dongxu.neutral(), np.full(5, 0.1), 0.2, 1e-3, outputs,
                          ("x",), **kw)
    res = simulate_with_faults(setup, [Payload(0.1, 1.0)])
    plain = mmrbd.simulate(dongxu, small, dongxu.neutral(), np.full(5, 0.1), 0.2, 1e-3,
                           outputs=outputs, y_names=("x",), **kw)
    assert len(res) == len(plain) == 101 and res.meta["control_period"] == 4e-3
    k = 50  # t = 0.1 s: the junction
    for name in ("t", "q", "nu", "tau", "y", "y_ref"):
        np.testing.assert_allclose(getattr(res, name)[: k + 1], getattr(plain, name)[: k + 1],
                                   atol=1e-14, err_msg=name)
    assert np.abs(res.q[-1] - plain.q[-1]).max() > 1e-6
    # with no payload, the same options give exactly the plain run
    ramp.reset()
    again = simulate_with_faults(setup, [Noise(0.0)])
    np.testing.assert_allclose(again.q, plain.q, atol=1e-14)
