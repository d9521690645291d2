"""API fuzz: careless arguments to the public entry points give a success or an MmrbdError.

Hypothesis draws each argument either from valid values or from the ways a user gets it wrong:
wrong shapes, NaN/inf, zero or negative periods, wrong types, unknown names. Any exception that
is not an :class:`mmrbd.MmrbdError` (a raw TypeError, a numpy broadcast error, ...) fails the
test, and Hypothesis shrinks it to the smallest such call.

Derandomized, like every Hypothesis test here: the same examples on every run. More examples:
``MMRBD_HYPOTHESIS_EXAMPLES=500 .venv/bin/python -m pytest tests/test_fuzz_api.py``.
Simulated durations are drawn from a few milliseconds, so each example is cheap.
"""

from __future__ import annotations

import math
import os
import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mmrbd
from mmrbd.controllers import (
    CirclePath,
    ComputedTorque,
    DongXuGains,
    DongXuRobust,
    GPIFlatController,
    RigatosFlatController,
    RobustnessBound,
    SinusoidJoints,
    ThetaChain,
    UnicycleReference,
    XChain,
    circle_and_sinusoid,
)
from mmrbd.faults import Impulse, Noise, Payload, Stuck, Weakened

N = int(os.environ.get("MMRBD_HYPOTHESIS_EXAMPLES", "12"))
SETTINGS = settings(max_examples=N, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])

_robots: dict[str, mmrbd.Robot] = {}


def robot(name: str) -> mmrbd.Robot:
    if name not in _robots:
        _robots[name] = mmrbd.load_paper_robot(name, geometry=False)
    return _robots[name]


def outcome(fn: Any, *args: Any, **kwargs: Any) -> str:
    """Call; a success or an MmrbdError is fine, anything else fails (re-raised as is)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            fn(*args, **kwargs)
        except mmrbd.MmrbdError:
            return "error"
    return "ok"


# ------------------------------------------------------------------ careless values
BAD_SCALARS = [0.0, -1.0, math.nan, math.inf, -math.inf, "1", None, [1.0, 2.0], True,
               {"a": 1}, complex(1, 1), np.array([1.0]), (), object()]


def scalar(*good: Any) -> st.SearchStrategy[Any]:
    """One of the good values, or a careless one."""
    return st.one_of(st.sampled_from(good), st.sampled_from(BAD_SCALARS))


def vector(n: int, *extra: Any) -> st.SearchStrategy[Any]:
    """An (n,) array of finite values, or of the wrong length, with NaN/inf, a string, None."""
    good = st.lists(st.floats(-2, 2), min_size=n, max_size=n).map(np.array)
    wrong_len = st.integers(0, n + 2).filter(lambda k: k != n).map(np.zeros)
    bad = st.sampled_from([None, "zeros", np.full(n, np.nan), np.full(n, np.inf),
                           np.zeros((n, 1)), [[0.0] * n, [0.0]], {"x": 1.0}, *extra])
    return st.one_of(good, wrong_len, bad)


def gain(n: int) -> st.SearchStrategy[Any]:
    return st.one_of(st.floats(0.0, 10.0), vector(n), st.sampled_from(BAD_SCALARS))


def dx_reference(n_arm: int) -> UnicycleReference:
    z = [0.0] * n_arm
    return UnicycleReference(CirclePath(1.5, 0.3), SinusoidJoints(z, [0.1] * n_arm, [0.5] * n_arm))


REFERENCES = st.one_of(
    st.integers(1, 5).map(dx_reference),  # 3 arm joints is right for dongxu, others are not
    st.sampled_from([None, 3.0, "circle", lambda: None, lambda t: None, lambda t: (1, 2),
                     lambda t: 1 / 0, circle_and_sinusoid()]),
)


# ------------------------------------------------------------------ load_robot
CYL = '<visual><geometry><cylinder radius="0.1" length="0.03"/></geometry></visual>'
URDF = (
    '<robot name="t"><link name="base"><inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" '
    'izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    f'<link name="wl">{CYL}</link><link name="wr">{CYL}</link>'
    '<joint name="jl" type="continuous"><parent link="base"/><child link="wl"/>'
    '<origin xyz="0 0.2 0"/><axis xyz="0 1 0"/></joint>'
    '<joint name="jr" type="continuous"><parent link="base"/><child link="wr"/>'
    '<origin xyz="0 -0.2 0"/><axis xyz="0 1 0"/></joint>'
    '<link name="l1"><inertial><mass value="{m}"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
    'ixy="0" ixz="0" iyz="0"/></inertial></link>'
    '<joint name="j1" type="{jtype}"><parent link="base"/><child link="l1"/><axis xyz="{axis}"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
)
URDFS = st.one_of(
    st.builds(lambda m, jt, ax: URDF.format(m=m, jtype=jt, axis=ax),
              st.sampled_from(["1", "0", "-1", "nan", "inf", "x", ""]),
              st.sampled_from(["revolute", "prismatic", "continuous", "fixed", "floating",
                               "spiral"]),
              st.sampled_from(["0 0 1", "0 0 0", "1 0", "a b c", "nan 0 1"])),
    st.sampled_from([None, "", "<robot/>", "<robot name='x'>", "no/such/file.urdf", 42, b"<x/>",
                     "<sdf/>", ["a.urdf"]]),
)
BASE_MODELS = st.sampled_from([
    None, mmrbd.Holonomic(), "diff", 3, mmrbd.DifferentialDrive(0.1, 0.2),
    mmrbd.DifferentialDrive(0.1, 0.3, axle_midpoint=(0.1, 0.0)),
    mmrbd.CarLike(wheelbase=0.5, wheel_radius=0.1),
])


@SETTINGS
@given(urdf=URDFS, base_model=BASE_MODELS,
       lock=st.sampled_from([(), ("j1",), ("nope",), "j1", None, 3]),
       passive=st.sampled_from([None, {}, {"j1": {"stiffness": 1.0}}, {"j1": {"spring": 1}},
                                {"nope": mmrbd.PassiveJoint()}, {"j1": 3.0}, [1], "j1",
                                {"j1": {"stiffness": -1.0}}, {"j1": {"damping": "x"}}]),
       mount=st.sampled_from([None, "base", "nope", 3]),
       name=st.sampled_from([None, "r", 3]),
       params=st.sampled_from([None, {}, {"a": 1}, [1, 2], "p"]))
def test_fuzz_load_robot(urdf, base_model, lock, passive, mount, name, params):
    outcome(mmrbd.load_robot, urdf, base_model=base_model, lock=lock, passive=passive,
            mount=mount, name=name, params=params, geometry=False)


# ------------------------------------------------------------------ simulate (plain arguments)
def _zero(n: int):
    return lambda t, q, nu: np.zeros(n)


@SETTINGS
@given(q0=vector(6), nu0=vector(5), duration=scalar(0.004, 0.0105, 1e-4),
       dt=scalar(1e-3, 2e-3, 0.05), control_period=scalar(None, 2e-3, 1.5e-3, 1e-4),
       record_every=st.sampled_from([1, 2, 3.0, 0, -1, 2.5]),
       progress=st.sampled_from([None, False]), t0=scalar(0.0, 1.0),
       continuous=st.sampled_from([False, True]))
def test_fuzz_simulate_arguments(q0, nu0, duration, dt, control_period, record_every, progress,
                                 t0, continuous):
    d = robot("dongxu")
    outcome(mmrbd.simulate, d, _zero(5), q0, nu0, duration, dt, control_period=control_period,
            record_every=record_every, progress=progress, t0=t0, continuous=continuous)


@SETTINGS
@given(record_every=st.sampled_from([None, math.nan, math.inf, "2", 1]),
       duration=st.sampled_from([0.003, 1e300]))
def test_fuzz_simulate_follow_up(record_every, duration):
    d = robot("dongxu")
    outcome(mmrbd.simulate, d, _zero(5), d.neutral(), np.zeros(5), duration, 1e-3,
            record_every=record_every)


# ------------------------------------------------------------------ simulate (callbacks)
CALLBACKS = st.sampled_from([
    None, 3, lambda t, q, nu: np.zeros(5), lambda t, q, nu: np.zeros(4),
    lambda t, q, nu: np.full(5, np.nan), lambda t, q, nu: None, lambda t, q, nu: "tau",
    lambda t, q: np.zeros(5), lambda t, q, nu: [[0.0] * 5],
])
FRICTIONS = st.sampled_from([None, 3, lambda q, v: np.zeros(6), lambda q, v: np.zeros(5),
                             lambda q, v: None, lambda q, v: np.full(6, np.inf),
                             lambda q: np.zeros(6)])
DISTURBANCES = st.sampled_from([None, "d", lambda t, q, v: np.zeros(6),
                                lambda t, q, v: np.zeros((6, 2)), lambda t, q, v: [1.0]])
OUTPUTS = st.sampled_from([None, 1, lambda t, q, nu: (q, q), lambda t, q, nu: q,
                           lambda t, q, nu: (q, None), lambda t, q, nu: (q[:2], q)])


@SETTINGS
@given(controller=CALLBACKS, friction=FRICTIONS, disturbance=DISTURBANCES, outputs=OUTPUTS)
def test_fuzz_simulate_callbacks(controller, friction, disturbance, outputs):
    d = robot("dongxu")
    outcome(mmrbd.simulate, d, controller, d.neutral(), np.zeros(5), 0.003, 1e-3,
            friction=friction, disturbance=disturbance, outputs=outputs)


# ------------------------------------------------------------------ run_scenario
FAULTS = st.lists(st.one_of(
    st.builds(Stuck, st.sampled_from(["joint3", "wheel_left", "elbow", "F_X"]),
              st.sampled_from([0.0, 0.002, 1.0])),
    st.builds(Weakened, st.sampled_from(["joint1", "nope"]), st.sampled_from([0.0, 0.001]),
              st.sampled_from([0.0, 0.5, 2.0])),
    st.builds(Impulse, st.sampled_from([0.0, 0.001]), st.sampled_from([0.001, 0.1]),
              st.sampled_from([(1.0,) * 6, (1.0,) * 5, (1.0,) * 4])),
    st.builds(Payload, st.sampled_from([0.0, 0.002]), st.sampled_from([0.1, 1.0]),
              st.sampled_from([None, "link2", "hand"])),
    st.builds(Noise, st.sampled_from([0.0, 1e-3])),
    st.sampled_from(["stuck:joint3@0", 3, None]),
), max_size=3)


def _scenario_names() -> list[str]:
    return [s.name for s in mmrbd.list_scenarios() if s.name != "dongxu-panda"]  # (slow load)


@SETTINGS
@given(data=st.data())
def test_fuzz_run_scenario(data):
    name = data.draw(st.sampled_from([*_scenario_names(), "nope", ""]), label="name")
    kwargs: dict[str, Any] = {
        "duration": data.draw(scalar(0.003, 0.0045), label="duration"),
        "faults": data.draw(st.one_of(FAULTS, st.sampled_from([None, 3, Noise(0.1)])),
                            label="faults"),
    }
    if data.draw(st.booleans(), label="set dt"):
        kwargs["dt"] = data.draw(scalar(1e-3, 5e-4), label="dt")
    if name in _scenario_names():
        opts = [o for o in mmrbd.scenarios.registry.scenario(name).options
                if o not in ("duration", "dt")]
        for opt in data.draw(st.lists(st.sampled_from([*opts, "speed"]) if opts else
                                      st.just("speed"), max_size=2, unique=True),
                             label="options"):
            kwargs[opt] = data.draw(st.sampled_from([*BAD_SCALARS, "paper", "split", "centre"]),
                                    label=opt)
    outcome(mmrbd.run_scenario, name, progress=False, **kwargs)


# ------------------------------------------------------------------ controllers' constructors
@SETTINGS
@given(model=st.sampled_from(["dongxu", "rigatos", "gpi", "a string"]), ref=REFERENCES,
       kp=gain(5), kd=gain(5), lookahead=scalar(0.2, 1.0))
def test_fuzz_computed_torque(model, ref, kp, kd, lookahead):
    m = robot(model) if model != "a string" else model
    outcome(ComputedTorque, m, ref, kp=kp, kd=kd, lookahead=lookahead)


@SETTINGS
@given(model=st.sampled_from(["dongxu", "rigatos"]), ref=REFERENCES, dt=scalar(1e-3, 5e-3),
       chain=st.sampled_from([None, ThetaChain(), XChain(), "theta", 3]),
       rho=scalar(0.0, 0.5), c1=gain(6), c2=gain(6),
       delta=st.sampled_from([None, RobustnessBound(), 0.1, lambda t: 0.1]),
       gains=st.one_of(st.sampled_from([None, {"mu1": 1.0}, 3]),
                       st.builds(DongXuGains, K_II=st.sampled_from([2.0, [1.0] * 3, [1.0] * 2]),
                                 Kp=st.sampled_from([5.0, [1.0] * 5, [1.0] * 6]))),
       margin=scalar(1.25, 0.0), guard=st.sampled_from(["generalized", "errata", "x", None]),
       form=st.sampled_from(["paper", "split", "matrix", 1]),
       rho_bodies=st.sampled_from([None, {"link1": 0.1}, {"nope": 0.1}, {"link1": -1.0},
                                   ["link1"], {"link1": "x"}]),
       step_guard=st.sampled_from([True, False, "no", None]))
def test_fuzz_dongxu(model, ref, dt, chain, rho, c1, c2, delta, gains, margin, guard, form,
                     rho_bodies, step_guard):
    outcome(DongXuRobust, robot(model), ref, dt, chain=chain, rho=rho, c1=c1, c2=c2,
            delta=delta, gains=gains, sampling_margin=margin, guard=guard, form=form,
            rho_bodies=rho_bodies, step_guard=step_guard)


@SETTINGS
@given(model=st.sampled_from(["gpi", "dongxu"]), ref=REFERENCES, dt=scalar(1e-3),
       observer_rate=scalar(15.0), tracking_rate=scalar(0.5), v_min=scalar(0.05),
       order=scalar(5, 0, 2, 2.5, -1))
def test_fuzz_gpi(model, ref, dt, observer_rate, tracking_rate, v_min, order):
    outcome(GPIFlatController, robot(model), ref, dt, observer_rate=observer_rate,
            tracking_rate=tracking_rate, v_min=v_min, disturbance_order=order)


@SETTINGS
@given(params=st.sampled_from(["rigatos", {}, {"M": 1.0}, None, [1, 2]]), ref=REFERENCES,
       dt=scalar(1e-3), poles=st.sampled_from([(-3.0, -4.0), (3.0, -4.0), (-3.0,), "p", None]),
       meas_std=st.one_of(st.none(), vector(5)), dist=st.one_of(st.none(), vector(5)),
       compensate=st.sampled_from([True, False, "yes"]))
def test_fuzz_rigatos(params, ref, dt, poles, meas_std, dist, compensate):
    p = robot("rigatos").params if params == "rigatos" else params
    outcome(RigatosFlatController, p, ref, dt, poles=poles, meas_std=meas_std,
            dist_intensity=dist, compensate=compensate)


# ------------------------------------------------------------------ the scenario-file loader
@SETTINGS
@given(text=st.one_of(st.text(max_size=40), st.sampled_from([
    '[robot]\npaper = "dongxu"\n', '[robot]\npaper = "nope"\n', "[[[", 'robot = 3\n',
    '[run]\nduration = -1\n', '[run]\ndt = "x"\n', '[controller]\nkind = "nope"\n'])))
def test_fuzz_load_scenario(text, tmp_path_factory):
    load = getattr(mmrbd, "load_scenario", None)
    if load is None:
        pytest.skip("follow-up: mmrbd.load_scenario (the scenario-file loader) is not on this "
                    "branch yet; fuzz it once it is merged")
    path = tmp_path_factory.mktemp("scn") / "s.toml"
    path.write_text(text)
    outcome(load, path)
