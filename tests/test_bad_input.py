"""Bad input gets an mmrbd error that names the problem and the file or argument."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd
import mmrbd.allocation
import mmrbd.sensors
from mmrbd.paper_robots import urdf_path

CYL = '<visual><geometry><cylinder radius="0.1" length="0.03"/></geometry></visual>'
WHEELS = f"""
  <link name="wl">{CYL}</link>
  <link name="wr">{CYL}</link>
  <joint name="jl" type="continuous"><parent link="base"/><child link="wl"/>
    <origin xyz="0 0.2 0"/><axis xyz="0 1 0"/></joint>
  <joint name="jr" type="continuous"><parent link="base"/><child link="wr"/>
    <origin xyz="0 -0.2 0"/><axis xyz="0 1 0"/></joint>
"""


def urdf(body: str = "", base_inertial: str | None = None, wheels: bool = True) -> str:
    inertial = base_inertial if base_inertial is not None else (
        '<inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" '
        'iyz="0"/></inertial>')
    return (f'<robot name="t"><link name="base">{inertial}</link>'
            f'{WHEELS if wheels else ""}{body}</robot>')


LINK = ('<link name="l1"><inertial><mass value="{m}"/><inertia ixx="{ixx}" iyy="{iyy}" '
        'izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial></link>')
JOINT = ('<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
         '<axis xyz="{axis}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')


def arm(m="1", ixx="0.01", iyy="0.01", izz="0.01", axis="0 0 1") -> str:
    return LINK.format(m=m, ixx=ixx, iyy=iyy, izz=izz) + JOINT.format(axis=axis)


def test_valid_minimal_robot_loads():
    r = mmrbd.load_robot(urdf(arm()))
    assert r.velocity_names == ("x", "y", "theta", "j1")
    assert r.base_model.wheel_radius == pytest.approx(0.1)
    assert r.base_model.half_track == pytest.approx(0.2)
    assert r.input_names == ("jr", "jl", "j1")


def test_missing_file(tmp_path):
    with pytest.raises(mmrbd.URDFError, match="file not found") as info:
        mmrbd.load_robot(tmp_path / "nope.urdf")
    assert "nope.urdf" in str(info.value)
    assert isinstance(info.value, mmrbd.MmrbdError)


def test_malformed_xml(tmp_path):
    f = tmp_path / "bad.urdf"
    f.write_text('<robot name="x"><link name="a"></robot>')
    with pytest.raises(mmrbd.URDFError, match="malformed XML") as info:
        mmrbd.load_robot(f)
    assert "bad.urdf" in str(info.value)


def test_not_a_robot():
    with pytest.raises(mmrbd.URDFError, match="root element must be <robot>"):
        mmrbd.load_robot("<sdf></sdf>")


def test_entities_refused():
    bomb = ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
            '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><robot name="&b;"/>')
    with pytest.raises(mmrbd.URDFError, match="entities"):
        mmrbd.load_robot(bomb)


def test_moving_link_without_inertia():
    body = '<link name="l1"/>' + JOINT.format(axis="0 0 1")
    with pytest.raises(mmrbd.URDFError, match="moving link 'l1'.*no inertia"):
        mmrbd.load_robot(urdf(body))


def test_negative_mass():
    with pytest.raises(mmrbd.URDFError, match="link 'l1': negative mass -1"):
        mmrbd.load_robot(urdf(arm(m="-1")))


def test_non_finite_mass():
    with pytest.raises(mmrbd.URDFError, match="mass is not finite"):
        mmrbd.load_robot(urdf(arm(m="nan")))


def test_inertia_triangle_inequality():
    with pytest.raises(mmrbd.URDFError, match="triangle inequality"):
        mmrbd.load_robot(urdf(arm(ixx="0.01", iyy="0.01", izz="0.5")))


def test_inertia_not_positive():
    with pytest.raises(mmrbd.URDFError, match="not positive semi-definite"):
        mmrbd.load_robot(urdf(arm(ixx="-0.01")))


def test_zero_axis():
    with pytest.raises(mmrbd.URDFError, match="joint 'j1': axis has zero length"):
        mmrbd.load_robot(urdf(arm(axis="0 0 0")))


def test_floating_joint_refused():
    body = LINK.format(m=1, ixx=0.1, iyy=0.1, izz=0.1) + (
        '<joint name="j1" type="floating"><parent link="base"/><child link="l1"/></joint>')
    with pytest.raises(mmrbd.URDFError, match="mmrbd adds the planar base pose"):
        mmrbd.load_robot(urdf(body))


def test_two_roots():
    with pytest.raises(mmrbd.URDFError, match="exactly one root"):
        mmrbd.load_robot(urdf(LINK.format(m=1, ixx=0.1, iyy=0.1, izz=0.1)))


def test_base_not_recognised_says_what_to_pass():
    with pytest.raises(mmrbd.ModelError, match="base_model=mmrbd.DifferentialDrive"):
        mmrbd.load_robot(urdf(arm(), wheels=False))
    r = mmrbd.load_robot(urdf(arm(), wheels=False), base_model=mmrbd.Holonomic())
    assert r.input_names == ("F_X", "F_Y", "T_Z", "j1")


def test_unknown_mount_frame_lists_frames():
    with pytest.raises(mmrbd.UnknownNameError) as info:
        mmrbd.load_robot(base=urdf_path("gpi_base.urdf"), arm=urdf_path("gpi_arm.urdf"),
                         mount="shoulder")
    msg = str(info.value)
    assert "'shoulder'" in msg and "arm_mount" in msg and "base_link" in msg
    assert isinstance(info.value, KeyError) and isinstance(info.value, mmrbd.MmrbdError)


def test_name_clash_is_prefixed():
    """Mounting the GPI arm on a base that already has a link 'link1' renames the arm's."""
    base = urdf_path("gpi_base.urdf").read_text().replace(
        '<link name="arm_mount"/>', '<link name="arm_mount"/><link name="link1"/>'
        '<joint name="extra" type="fixed"><parent link="base_link"/><child link="link1"/>'
        '</joint>')
    r = mmrbd.load_robot(base=base, arm=urdf_path("gpi_arm.urdf"), mount="arm_mount",
                         geometry=False)
    assert r.composed.renamed == {"link1": "arm_link1"}
    assert r.model.existFrame("arm_link1") and r.model.existFrame("link1")


def test_wrong_shapes_say_expected_and_received(gpi):
    with pytest.raises(mmrbd.ShapeError) as info:
        gpi.mass_matrix(np.zeros(4))
    assert "q must have shape (5,), received shape (4,)" in str(info.value)
    with pytest.raises(mmrbd.ShapeError, match=r"nu must have shape \(4,\)"):
        gpi.reduced(np.zeros(5), np.zeros(5))
    with pytest.raises(mmrbd.ShapeError, match=r"tau must have shape \(3,\)"):
        mmrbd.reduced_acceleration(gpi, np.zeros(5), np.zeros(4), np.zeros(2))


def test_nan_in_configuration(gpi):
    q = np.zeros(5)
    q[3] = np.nan
    with pytest.raises(mmrbd.ConfigurationError, match=r"q contains non-finite values .* \[3\]"):
        gpi.gravity(q)


def test_unknown_names():
    with pytest.raises(mmrbd.UnknownNameError, match="valid paper robots are: dongxu, gpi"):
        mmrbd.load_paper_robot("husky")
    with pytest.raises(mmrbd.UnknownNameError, match="valid scenarios are"):
        mmrbd.run_scenario("nope")
    with pytest.raises(mmrbd.ConfigurationError, match="has no option 'speed'"):
        mmrbd.run_scenario("dongxu-ct-nominal", speed=2)


def test_unknown_frame_and_passive_joint(gpi):
    with pytest.raises(mmrbd.UnknownNameError, match="unknown frame 'hand'.*tool"):
        gpi.frame_position(gpi.neutral(), "hand")
    with pytest.raises(mmrbd.UnknownNameError, match="unknown passive joint 'elbow'"):
        gpi.with_passive({"elbow": mmrbd.PassiveJoint(stiffness=1.0)})
    with pytest.raises(mmrbd.ModelError, match="stiffness must be ≥ 0"):
        mmrbd.PassiveJoint(stiffness=-1.0)
    with pytest.raises(mmrbd.UnknownNameError, match="unknown link 'linkX'"):
        gpi.with_parameters(masses={"linkX": 1.1})


def test_bad_base_parameters():
    with pytest.raises(mmrbd.ConfigurationError, match="wheel_radius must be finite and > 0"):
        mmrbd.DifferentialDrive(wheel_radius=0.0, half_track=0.2)


# ---------------------------------------------------------------------------------------------
# careless inputs at every boundary: constructors of controllers, references, faults,
# allocators, and scenario options. Each gives an MmrbdError naming the argument.

def _ct(r, ref=None, **kw):
    from mmrbd.controllers import ComputedTorque

    return ComputedTorque(r, ref or _dx_ref(), **kw)


def _dx_ref(n_arm: int = 3):
    from mmrbd.controllers import CirclePath, SinusoidJoints, UnicycleReference

    z = [0.0] * n_arm
    return UnicycleReference(CirclePath(1.5, 0.3), SinusoidJoints(z, z, z))


def _dxr(r, ref=None, **kw):
    from mmrbd.controllers import DongXuRobust

    return DongXuRobust(r, ref or _dx_ref(), kw.pop("dt", 1e-3), **kw)


def _gpi(r, ref=None, **kw):
    from mmrbd.controllers import GPIFlatController, circle_and_sinusoid

    return GPIFlatController(r, ref or circle_and_sinusoid(), kw.pop("dt", 1e-3), **kw)


def _rig(r, ref=None, **kw):
    from mmrbd.controllers import FlatSample, RigatosFlatController

    z = np.zeros(5)
    return RigatosFlatController(r.params, ref or (lambda t: FlatSample(z, z, z)),
                                 kw.pop("dt", 1e-3), **kw)


def _faults():
    from mmrbd import faults

    return faults


def _ctrl():
    from mmrbd import controllers

    return controllers


E, S, U = mmrbd.ConfigurationError, mmrbd.ShapeError, mmrbd.UnknownNameError
CARELESS = {
    # controllers: the reference's arm dimension must match the robot's (refused when built)
    "ct reference with 2 arm joints on a 3-joint arm": (
        lambda d, g, r: _ct(d, _dx_ref(2)), S,
        r"reference\(0.0\)\.q must have shape \(6,\), received shape \(5,\)"),
    "dongxu reference with 4 arm joints": (
        lambda d, g, r: _dxr(d, _dx_ref(4)), S, r"reference\(0.0\)\.q must have shape \(6,\)"),
    "ct reference not callable": (lambda d, g, r: _ct(d, ref=42), E,
                                  "reference must be a callable"),
    "ct reference returns a tuple": (
        lambda d, g, r: _ct(d, ref=lambda t: (1, 2)), E, r"fields \['q', 'nu', 'nudot'\]"),
    "ct reference raises TypeError": (
        lambda d, g, r: _ct(d, ref=lambda: None), E, r"reference\(0.0\) raised TypeError"),
    "ct reference with NaN": (
        lambda d, g, r: _ct(r, ref=lambda t: _ctrl().RefSample(
            np.full(5, np.nan), np.zeros(5), np.zeros(5))), E, "non-finite"),
    "ct model is a path": (lambda d, g, r: _ct("dongxu.urdf"), E, "model must be an mmrbd.Robot"),
    "ct kp of wrong length": (lambda d, g, r: _ct(d, kp=[1.0, 2.0]), S,
                              r"kp \(a scalar or one gain per axis\) must have shape \(5,\)"),
    "ct kd negative": (lambda d, g, r: _ct(d, kd=-1.0), E, "kd must be finite and ≥ 0"),
    "ct kp a string": (lambda d, g, r: _ct(d, kp="4"), E, "kp must be ≥ 0"),
    "ct kp NaN": (lambda d, g, r: _ct(d, kp=np.nan), E, "kp must be finite"),
    "ct lookahead zero": (lambda d, g, r: _ct(d, lookahead=0.0), E, "lookahead must be finite"),
    "ct lookahead None": (lambda d, g, r: _ct(d, lookahead=None), E,
                          "lookahead must be a real number"),
    "dongxu dt zero": (lambda d, g, r: _dxr(d, dt=0.0), E, "dt must be finite and > 0"),
    "dongxu dt negative": (lambda d, g, r: _dxr(d, dt=-1e-3), E, "dt must be finite and > 0"),
    "dongxu dt inf": (lambda d, g, r: _dxr(d, dt=np.inf), E, "dt must be finite and > 0"),
    "dongxu form unknown": (lambda d, g, r: _dxr(d, form="matrix"), mmrbd.ModelError,
                            "form must be 'paper' or 'split', got 'matrix'"),
    "dongxu guard unknown": (lambda d, g, r: _dxr(d, guard="strict"), mmrbd.ModelError,
                             "guard must be 'generalized' or 'errata'"),
    "dongxu rho negative": (lambda d, g, r: _dxr(d, rho=-1.0), E, "rho must be finite and ≥ 0"),
    "dongxu rho a list": (lambda d, g, r: _dxr(d, rho=[1.0]), E, "rho must be a real number"),
    "dongxu c1 wrong length": (lambda d, g, r: _dxr(d, form="split", c1=np.ones(4)), S, "c1"),
    "dongxu chain a string": (lambda d, g, r: _dxr(d, chain="theta"), E,
                              "chain must be a ChainedForm"),
    "dongxu gains a dict": (lambda d, g, r: _dxr(d, gains={"mu1": 1}), E,
                            "gains must be a DongXuGains"),
    "dongxu Kp wrong length": (
        lambda d, g, r: _dxr(d, gains=_ctrl().DongXuGains(Kp=[1.0, 2.0])), S, "gains.Kp"),
    "dongxu gains mu1 zero": (lambda d, g, r: _ctrl().DongXuGains(mu1=0.0), E,
                              "DongXuGains.mu1 must be finite and > 0"),
    "dongxu rho_bodies a list": (lambda d, g, r: _dxr(d, form="split", rho_bodies=["link1"]), E,
                                 "rho_bodies must be a dict"),
    "dongxu rho_bodies value a string": (
        lambda d, g, r: _dxr(d, form="split", rho_bodies={"link1": "big"}), E,
        r"rho_bodies\['link1'\] must be a real number"),
    "dongxu step_guard a string": (lambda d, g, r: _dxr(d, step_guard="no"), E,
                                   "step_guard must be True or False"),
    "robustness bound kind": (lambda d, g, r: _ctrl().RobustnessBound(kind="linear"), U,
                              "unknown RobustnessBound.kind 'linear'"),
    "robustness bound delta0 string": (lambda d, g, r: _ctrl().RobustnessBound(delta0="1"), E,
                                       "RobustnessBound.delta0 must be a real number"),
    "gpi dt zero": (lambda d, g, r: _gpi(g, dt=0), E, "dt must be finite and > 0"),
    "gpi disturbance_order negative": (lambda d, g, r: _gpi(g, disturbance_order=-1), E,
                                       "disturbance_order must be an integer ≥ 0"),
    "gpi disturbance_order 2.5": (lambda d, g, r: _gpi(g, disturbance_order=2.5), E,
                                  "disturbance_order must be an integer"),
    "gpi observer_rate negative": (lambda d, g, r: _gpi(g, observer_rate=-15), E,
                                   "observer_rate must be finite and > 0"),
    "gpi clutch a number": (lambda d, g, r: _gpi(g, clutch=3.0), E, "clutch must be a Clutch"),
    "gpi reference of the wrong kind": (lambda d, g, r: _gpi(g, ref=_dx_ref()), E,
                                        r"fields \['x', 'y', 'F'\]"),
    "clutch odd power": (lambda d, g, r: _ctrl().Clutch(3.0, 7), E, "even power"),
    "clutch epsilon string": (lambda d, g, r: _ctrl().Clutch("3"), E,
                              "Clutch.epsilon must be a real number"),
    "rigatos params missing": (lambda d, g, r: _ctrl().RigatosModel({"M": 1.0}), E,
                               r"params lacks \['Iz', "),
    "rigatos params a list": (lambda d, g, r: _ctrl().RigatosModel([1, 2]), E,
                              "params must be a dict"),
    "rigatos meas_std wrong length": (lambda d, g, r: _rig(r, meas_std=[1e-3] * 4), S,
                                      r"meas_std must have shape \(5,\)"),
    "rigatos meas_std zero": (lambda d, g, r: _rig(r, meas_std=np.zeros(5)), E,
                              "meas_std must be > 0"),
    "rigatos poles wrong count": (lambda d, g, r: _rig(r, poles=(-3.0,)), S, "poles"),
    "rigatos poles unstable": (lambda d, g, r: _rig(r, poles=(3.0, -4.0)), mmrbd.ModelError,
                               "open left half-plane"),
    "gpi observer n zero": (lambda d, g, r: _ctrl().GPIObserver(0, 5, 1e-3, rate=15), E,
                            "n must be an integer ≥ 1"),
    "gpi observer both rate and roots": (
        lambda d, g, r: _ctrl().GPIObserver(3, 1, 1e-3, rate=1, roots=[-1] * 4), E,
        "exactly one of rate= or roots="),
    "chain tracker roots a string": (lambda d, g, r: _ctrl().ChainTracker(2, roots="ab"),
                                     mmrbd.ModelError, "roots must be"),
    "repeated root rate string": (lambda d, g, r: _ctrl().repeated_root("1", 3), E,
                                  "rate must be a real number"),
    "kalman A a list of lists": (lambda d, g, r: _ctrl().LinearKalmanFilter(
        [[1.0]], [[1.0]], [[1.0, 2.0]], [[1.0]], [[1.0]]), S, "C must have shape"),
    "theta chain origin of 3": (lambda d, g, r: _ctrl().ThetaChain(origin=(0, 0, 0)), S,
                                r"ThetaChain.origin must have shape \(2,\)"),
    # references
    "circle radius zero": (lambda d, g, r: _ctrl().CirclePath(0.0, 0.3), E,
                           "radius must be ≠ 0"),
    "circle rate NaN": (lambda d, g, r: _ctrl().CirclePath(1.0, np.nan), E,
                        "CirclePath.rate must be finite"),
    "circle start of 3": (lambda d, g, r: _ctrl().CirclePath(1.0, 0.3, (0, 0, 0)), S,
                          "CirclePath.start"),
    "sinusoid lengths differ": (lambda d, g, r: _ctrl().SinusoidJoints([0, 0], [1], [1, 1]), S,
                                r"SinusoidJoints.amplitude .* must have shape \(2,\)"),
    "sinusoid with inf": (lambda d, g, r: _ctrl().SinusoidJoints([0], [np.inf], [1]), E,
                          "non-finite"),
    "unicycle path not callable": (
        lambda d, g, r: _ctrl().UnicycleReference((1, 2), lambda t: None), E,
        "UnicycleReference.path must be a callable"),
    "unicycle min_speed negative": (lambda d, g, r: _ctrl().UnicycleReference(
        _ctrl().CirclePath(1, 1), lambda t: None, min_speed=-1), E, "min_speed must be finite"),
    # faults
    "stuck at a string time": (lambda d, g, r: _faults().Stuck("joint3", "soon"), E,
                               "Stuck.at must be a real number"),
    "stuck input an index": (lambda d, g, r: _faults().Stuck(3, 1.0), E,
                             "Stuck.input must be an input's name"),
    "weakened factor negative": (lambda d, g, r: _faults().Weakened("joint3", 1.0, -0.5), E,
                                 "Weakened.factor must be finite and ≥ 0"),
    "weakened at NaN": (lambda d, g, r: _faults().Weakened("joint3", np.nan), E,
                        "Weakened.at must be finite"),
    "impulse zero duration": (lambda d, g, r: _faults().Impulse(1.0, 0.0, (1.0,)), E,
                              "Impulse.duration must be finite and > 0"),
    "impulse force NaN": (lambda d, g, r: _faults().Impulse(1.0, 0.1, (np.nan,)), E,
                          "Impulse.force contains non-finite"),
    "impulse force of the wrong length": (
        lambda d, g, r: _faults().impulse([_faults().Impulse(0, 1, (1.0, 2.0))], 6), S,
        r"Impulse.force .* must have shape \(6,\), received shape \(2,\)"),
    "payload negative mass": (lambda d, g, r: _faults().Payload(1.0, -0.5), E,
                              "Payload.mass must be finite and > 0"),
    "payload offset of 2": (lambda d, g, r: _faults().Payload(1.0, 0.5, offset=(0, 0)), S,
                            r"Payload.offset must have shape \(3,\)"),
    "payload link an int": (lambda d, g, r: _faults().Payload(1.0, 0.5, link=3), E,
                            "Payload.link must be a link name"),
    "payload unknown link": (lambda d, g, r: _faults().with_payload(
        d, _faults().Payload(0.0, 0.5, "hand")), U, "unknown link 'hand'"),
    "noise negative std": (lambda d, g, r: _faults().Noise(-1e-3), E,
                           "Noise.q_std must be finite and ≥ 0"),
    "noise seed a float": (lambda d, g, r: _faults().Noise(1e-3, seed=1.5), E,
                           "Noise.seed must be an integer ≥ 0"),
    "measurement noise std of 2-D": (
        lambda d, g, r: mmrbd.sensors.MeasurementNoise(lambda t, q, nu: q, np.ones((2, 2))), E,
        "q_std must be finite and ≥ 0, a scalar or one value per entry"),
    "measurement noise controller None": (
        lambda d, g, r: mmrbd.sensors.MeasurementNoise(None, 0.1), E,
        "controller must be a callable"),
    "measurement noise std of the wrong length": (
        lambda d, g, r: mmrbd.sensors.MeasurementNoise(lambda t, q, nu: q, [0.1, 0.1])(
            0.0, np.zeros(6), np.zeros(5)), S,
        r"MeasurementNoise.q_std .* must have shape \(6,\), received shape \(2,\)"),
    "fault of an unknown type": (
        lambda d, g, r: mmrbd.run_scenario("dongxu-ct-nominal", duration=0.01,
                                           faults=["stuck:joint3@0"]), E, "unknown fault"),
    "a single fault, not in a list": (
        lambda d, g, r: mmrbd.run_scenario("dongxu-ct-nominal", duration=0.01,
                                           faults=_faults().Noise(0.1)), E,
        "faults must be a list of faults"),
    "parse fault negative mass": (lambda d, g, r: _faults().parse_fault("payload:-1@3", d), E,
                                  "Payload.mass must be finite and > 0"),
    "parse fault unknown input": (lambda d, g, r: _faults().parse_fault("stuck:elbow@1", d), U,
                                  "unknown input 'elbow'"),
    "parse fault not a str": (lambda d, g, r: _faults().parse_fault(3, d), E,
                              "a fault to parse must be a str"),
    "parse fault impulse unknown coordinate": (
        lambda d, g, r: _faults().parse_fault("impulse:z=1@1", d), U, "unknown coordinate 'z'"),
    # allocators
    "allocate ragged Bbar": (lambda d, g, r: mmrbd.allocation.allocate(
        [[1.0, 2.0], [3.0]], [0, 0], [1, 1]), E, "Bbar must be a matrix of numbers"),
    "allocate Bbar a vector": (lambda d, g, r: mmrbd.allocation.allocate(
        np.ones(3), [0.0], [1.0]), S, "Bbar must have shape"),
    "allocate Bbar with NaN": (lambda d, g, r: mmrbd.allocation.allocate(
        np.full((2, 2), np.nan), [0, 0], [1, 1]), E, "Bbar contains non-finite"),
    "allocate w of the wrong length": (lambda d, g, r: mmrbd.allocation.allocate(
        np.eye(2), [0.0], [1, 1]), S, r"w must have shape \(2,\)"),
    "allocate eps negative": (lambda d, g, r: mmrbd.allocation.allocate(
        np.eye(2), [0, 0], [1, 1], eps=-1.0), E, "eps must be finite and ≥ 0"),
    "allocate eps a string": (lambda d, g, r: mmrbd.allocation.allocate(
        np.eye(2), [0, 0], [1, 1], eps="small"), E, "eps must be a real number"),
    "allocate limits NaN": (lambda d, g, r: mmrbd.allocation.allocate(
        np.eye(2), [0, 0], [np.nan, 1]), E, "limits must be > 0"),
    "allocate unknown solver (even when unbounded)": (
        lambda d, g, r: mmrbd.allocation.allocate(np.eye(2), [0, 0], [np.inf] * 2,
                                                  solver="cplex"),
        mmrbd.allocation.AllocationError, "QP solver 'cplex' is not installed"),
    "allocator robot a string": (lambda d, g, r: mmrbd.allocation.InputAllocator("dongxu"), E,
                                 "robot must be an mmrbd.Robot"),
    "allocator limit zero by name": (
        lambda d, g, r: mmrbd.allocation.InputAllocator(d, limits={"joint3": 0.0}), E,
        "limits must be > 0"),
    "allocator limit a string by name": (
        lambda d, g, r: mmrbd.allocation.InputAllocator(d, limits={"joint3": "big"}), E,
        r"limits\['joint3'\] must be an array of numbers"),
    "allocator limits of the wrong length": (
        lambda d, g, r: mmrbd.allocation.InputAllocator(d, limits=[1.0, 2.0]), S,
        r"limits must have shape \(5,\)"),
    "allocator eps inf": (lambda d, g, r: mmrbd.allocation.InputAllocator(d, eps=np.inf), E,
                          "eps must be finite"),
    "allocator unknown solver": (
        lambda d, g, r: mmrbd.allocation.InputAllocator(d, solver="gurobi"),
        mmrbd.allocation.AllocationError, "QP solver 'gurobi' is not installed"),
    # scenario options
    "scenario kp a string": (lambda d, g, r: mmrbd.run_scenario("dongxu-ct-nominal", kp="x"),
                             E, "kp must be ≥ 0"),
    "scenario kd of the wrong length": (
        lambda d, g, r: mmrbd.run_scenario("dongxu-ct-nominal", kd=[1.0, 2.0]), S, "kd"),
    "scenario dt zero": (lambda d, g, r: mmrbd.run_scenario("dongxu-ct-nominal", dt=0.0), E,
                         "dt must be finite and > 0"),
    "scenario duration negative": (
        lambda d, g, r: mmrbd.run_scenario("dongxu-ct-nominal", duration=-1.0), E,
        "duration must be finite and > 0"),
    "scenario duration a string": (
        lambda d, g, r: mmrbd.run_scenario("dongxu-ct-nominal", duration="1"), E,
        "duration must be a real number"),
    # robot and simulate arguments
    "simulate controller not callable": (
        lambda d, g, r: mmrbd.simulate(d, None, d.neutral(), np.zeros(5), 0.01), E,
        "controller must be callable"),
    "simulate q0 a string": (lambda d, g, r: mmrbd.simulate(
        d, lambda t, q, nu: np.zeros(5), "zero", np.zeros(5), 0.01), E,
        "q0 must be an array of numbers"),
    "simulate record_every zero": (lambda d, g, r: mmrbd.simulate(
        d, lambda t, q, nu: np.zeros(5), d.neutral(), np.zeros(5), 0.01, record_every=0), E,
        "record_every"),
    "load_robot lock a number": (lambda d, g, r: mmrbd.load_robot(urdf(arm()), lock=3),
                                 mmrbd.ModelError, "lock must be a list of joint names"),
    "load_robot lock None": (lambda d, g, r: mmrbd.load_robot(urdf(arm()), lock=None),
                             mmrbd.ModelError, "lock must be a list of joint names"),
    "load_robot lock unknown": (lambda d, g, r: mmrbd.load_robot(urdf(arm()), lock=["j9"]), U,
                                "unknown joint to lock 'j9'"),
    "load_robot passive with a bad key": (
        lambda d, g, r: mmrbd.load_robot(urdf(arm()), passive={"j1": {"spring": 1.0}}),
        mmrbd.ModelError, r"passive\['j1'\] must be a PassiveJoint or a dict with keys "
        r"\['stiffness', 'rest', 'damping'\]"),
    "load_robot passive a list": (
        lambda d, g, r: mmrbd.load_robot(urdf(arm()), passive=["j1"]), mmrbd.ModelError,
        "passive must be a dict or None"),
    "load_robot mount a number": (
        lambda d, g, r: mmrbd.load_robot(base=urdf(), arm=urdf(arm()), mount=3),
        mmrbd.ModelError, "mount must be a str or None"),
    "load_robot name a number": (lambda d, g, r: mmrbd.load_robot(urdf(arm()), name=3),
                                 mmrbd.ModelError, "name must be a str or None"),
    "load_robot geometry a string": (
        lambda d, g, r: mmrbd.load_robot(urdf(arm()), geometry="no"), mmrbd.ModelError,
        "geometry must be True or False"),
    "load_robot base_model a string": (
        lambda d, g, r: mmrbd.load_robot(urdf(arm()), base_model="diff"), mmrbd.ModelError,
        "base_model must be a DifferentialDrive, CarLike or Holonomic"),
}


@pytest.mark.parametrize("case", list(CARELESS))
def test_careless_input_gives_a_clear_mmrbd_error(case, dongxu, gpi, rigatos):
    fn, exc, match = CARELESS[case]
    with pytest.raises(exc, match=match) as info:
        fn(dongxu, gpi, rigatos)
    assert isinstance(info.value, mmrbd.MmrbdError)


def test_explicit_differential_drive_disagreeing_with_the_urdf_warns():
    """Wheels 5 cm ahead of the root link's origin: an explicit DifferentialDrive(R, b) puts the
    no-slip point at the origin. mmrbd keeps the explicit model and warns, naming both."""
    ahead = urdf(arm()).replace('<origin xyz="0 0.2 0"/>', '<origin xyz="0.05 0.2 0"/>') \
        .replace('<origin xyz="0 -0.2 0"/>', '<origin xyz="0.05 -0.2 0"/>')
    auto = mmrbd.load_robot(ahead, geometry=False)
    assert auto.base_model.axle_midpoint == pytest.approx((0.05, 0.0))
    with pytest.warns(UserWarning, match=r"axle_midpoint=\(0, 0\) m\) differs from the URDF's "
                      r"wheels 'jr'/'jl': .*axle_midpoint=\(0.05, 0\) m.*pass "
                      r"axle_midpoint=\(0.05, 0\)"):
        explicit = mmrbd.load_robot(ahead, base_model=mmrbd.DifferentialDrive(0.1, 0.2),
                                    geometry=False)
    # the warning is about a real difference: the base's inertia about O changes (the base link,
    # 5 kg, now sits 5 cm from O: Δ M_ωω = m d² = 5 · 0.05² = 0.0125 kg m² exactly, with the
    # arm link (1 kg at the root origin) adding 1 · 0.05² = 0.0025)
    q = auto.neutral()
    dM = explicit.reduced(q, np.zeros(3)).M - auto.reduced(q, np.zeros(3)).M
    assert dM[1, 1] == pytest.approx(-(5.0 + 1.0) * 0.05**2, rel=1e-9)
    # the URDF's axle point passed explicitly: same model, no warning
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        same = mmrbd.load_robot(ahead, base_model=mmrbd.DifferentialDrive(
            0.1, 0.2, axle_midpoint=(0.05, 0.0)), geometry=False)
        mmrbd.load_robot(urdf(arm(), wheels=False), base_model=mmrbd.DifferentialDrive(
            0.1, 0.2), geometry=False)  # no wheels in the URDF: nothing to compare with
    np.testing.assert_allclose(same.reduced(q, np.zeros(3)).M, auto.reduced(q, np.zeros(3)).M,
                               atol=1e-12)
    with pytest.warns(UserWarning, match=r"half_track=0.25 m.* differs .*half_track=0.2 m"):
        mmrbd.load_robot(urdf(arm()), base_model=mmrbd.DifferentialDrive(0.1, 0.25),
                         geometry=False)


def test_lock_takes_a_single_name_as_one_joint():
    r = mmrbd.load_robot(urdf(arm()), lock="j1", geometry=False)
    assert r.velocity_names == ("x", "y", "theta")


def test_rk4_step_checks_its_public_arguments():
    """mmrbd.simulate.rk4_step is public: array-likes are accepted (the same numbers as float64
    arrays); a 2-d or scalar x, a k1 of the wrong length, or an f returning the wrong shape
    (it used to be read past, silently) are mmrbd errors naming what was wrong."""
    from mmrbd.simulate import rk4_step

    def decay(t, x):
        return -x

    x = np.array([1.0, 2.0])
    want = x * (1 - 0.1 + 0.1**2 / 2 - 0.1**3 / 6 + 0.1**4 / 24)  # RK4 on ẋ = −x, exactly
    np.testing.assert_allclose(rk4_step(decay, 0.0, [1.0, 2.0], 0.1), want, rtol=1e-15)
    np.testing.assert_array_equal(rk4_step(lambda t, x: list(-x), 0, [1, 2], 0.1),
                                  rk4_step(decay, 0.0, x, 0.1))
    strided = np.array([1.0, 9.0, 2.0, 9.0])[::2]
    np.testing.assert_array_equal(rk4_step(decay, 0.0, strided, 0.1, k1=-strided),
                                  rk4_step(decay, 0.0, x, 0.1))
    with pytest.raises(mmrbd.ShapeError, match="x") as info:
        rk4_step(decay, 0.0, np.ones((2, 2)), 0.1)
    assert info.value.received == (2, 2)
    with pytest.raises(mmrbd.ShapeError, match="x"):
        rk4_step(decay, 0.0, 1.0, 0.1)
    with pytest.raises(mmrbd.ShapeError, match="k1") as info:
        rk4_step(decay, 0.0, x, 0.1, k1=np.ones(3))
    assert (info.value.expected, info.value.received) == ((2,), (3,))
    for bad in (lambda t, x: -x[:1], lambda t, x: np.ones((2, 1)), lambda t, x: None):
        with pytest.raises(mmrbd.SimulationError, match=r"f returned a bad f\(t, x\)"):
            rk4_step(bad, 0.0, x, 0.1)
    with pytest.raises(mmrbd.SimulationError, match=r"must have shape \(2,\), received shape "
                                                    r"\(1,\)"):
        rk4_step(lambda t, x: x[:1] if t > 0 else -x, 0.0, x, 0.1)  # a later stage
    with pytest.raises(mmrbd.ConfigurationError, match="h"):
        rk4_step(decay, 0.0, x, "0.1")
    with pytest.raises(mmrbd.ConfigurationError, match="x"):
        rk4_step(decay, 0.0, ["a", "b"], 0.1)
