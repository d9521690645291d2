"""``load_robot(..., wheels="coordinates")``: the wheel angles as coordinates, with the
Yamamoto–Yun rolling constraints.

Independent oracles: the wheels' inertia read from the URDF text with xml.etree (the exact
change of the reduced mass matrix relative to the locked model), the wheels' contact points'
velocities from Pinocchio's frame Jacobians (J S = 0 and the signs of the rolling rows), a KKT
solution with Pinocchio's M and nonLinearEffects and a constraint Jacobian written here, the
energy of an unforced run, and the locked model itself (I_spin → 0).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import mmrbd
from mmrbd.controllers import CirclePath, SinusoidJoints, UnicycleReference
from mmrbd.controllers.gains import build_controller
from mmrbd.joint_states import joint_names, joint_velocities
from mmrbd.paper_robots import urdf_path

MY_BASE = Path(__file__).resolve().parents[1] / "examples" / "robots" / "my_base.urdf"
DONGXU_BASE = urdf_path("dongxu_base.urdf")


def _flipped_base() -> str:
    """The Dong–Xu base with the left wheel's axle pointing −y (forward rolling is negative
    joint rotation) and the axle 0.1 m ahead of base_link's origin (O ≠ the root origin)."""
    xml = DONGXU_BASE.read_text()
    for y in ("-0.25", "0.25"):
        old = f'<origin xyz="0 {y} 0" rpy="0 0 0"/>'
        assert xml.count(old) == 1
        xml = xml.replace(old, f'<origin xyz="0.1 {y} 0" rpy="0 0 0"/>')
    left = '<child link="wheel_left_link"/>\n    <origin xyz="0.1 0.25 0" rpy="0 0 0"/>\n' \
           '    <axis xyz="0 1 0"/>'
    assert xml.count(left) == 1
    return xml.replace(left, left.replace('"0 1 0"', '"0 -1 0"'))


def _sources(erd: Path) -> dict[str, dict]:
    return {
        "dongxu_base": dict(base=DONGXU_BASE),
        "flipped_base": dict(base=_flipped_base()),
        "dongxu_panda": dict(base=DONGXU_BASE, arm=erd / "panda_description/urdf/panda.urdf",
                             mount="arm_mount",
                             lock=("panda_finger_joint1", "panda_finger_joint2")),
        "my_base_ur5": dict(base=MY_BASE, arm=erd / "ur_description/urdf/ur5_robot.urdf"),
        "tiago": dict(urdf=erd / "tiago_description/robots/tiago.urdf"),
    }


ROBOTS = ["dongxu_base", "flipped_base", "dongxu_panda", "my_base_ur5", "tiago"]
_cache: dict[tuple[str, str], mmrbd.Robot] = {}


def _load(erd: Path, name: str, wheels: str) -> mmrbd.Robot:
    key = (name, wheels)
    if key not in _cache:
        _cache[key] = mmrbd.load_robot(**_sources(erd)[name], geometry=False, wheels=wheels)
    return _cache[key]


@pytest.fixture(params=ROBOTS)
def pair(request, erd) -> tuple[str, mmrbd.Robot, mmrbd.Robot]:
    """(name, wheels="coordinates" robot, locked robot)."""
    return (request.param, _load(erd, request.param, "coordinates"),
            _load(erd, request.param, "locked"))


# ---------------------------------------------------------------- oracle from the URDF text
def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _floats(el, attr: str, default: str = "0 0 0") -> np.ndarray:
    return np.array([float(x) for x in (el.get(attr) if el is not None else default).split()])


def urdf_wheels(xml: str, names: tuple[str, str]) -> dict:
    """R, b, and per wheel (right, left): I_spin = aᵀ I a, c = ẑᵀ I a (ẑ the base's vertical in
    the wheel frame at φ = 0), the sign of the axle along the base's y; all from the URDF text
    (wheel joints' parent assumed to be the base link, as in the robots tested)."""
    root = ET.fromstring(xml)
    joints = {j.get("name"): j for j in root.findall("joint")}  # not transmissions
    links = {link.get("name"): link for link in root.findall("link")}
    out: dict = {"I": [], "c": [], "s": [], "y": []}
    for n in names:
        j = joints[n]
        o = j.find("origin")
        Rj = _rpy(*_floats(o, "rpy"))
        a = _floats(j.find("axis"), "xyz", "1 0 0")
        a = a / np.linalg.norm(a)
        link = links[j.find("child").get("link")]
        inert = link.find("inertial")
        io = inert.find("origin")
        com = _floats(io, "xyz")
        # the wheel's centre of mass on its axle: its translation does not change with φ
        assert np.linalg.norm(np.cross(com, a)) < 1e-12
        el = inert.find("inertia")
        g = {k: float(el.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        Ic = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                       [g["ixz"], g["iyz"], g["izz"]]])
        Ri = _rpy(*_floats(io, "rpy"))
        Il = Ri @ Ic @ Ri.T
        out["I"].append(float(a @ Il @ a))
        out["c"].append(float((Rj.T @ np.array([0.0, 0.0, 1.0])) @ Il @ a))
        out["s"].append(float(np.sign((Rj @ a)[1])))
        out["y"].append(float(_floats(o, "xyz")[1]))
        cyl = link.find("collision/geometry/cylinder")
        out["R"] = float(cyl.get("radius"))
    out["b"] = 0.5 * abs(out["y"][1] - out["y"][0])
    return out


def _urdf_text(name: str, erd: Path) -> str:
    src = _sources(erd)[name]
    s = src.get("urdf", src.get("base"))
    return s.read_text() if isinstance(s, Path) else s


def _states(W: mmrbd.Robot, L: mmrbd.Robot, rng: np.random.Generator, wheel_angles: bool):
    """(q_W, q_L, ν): the same pose, arm and ν for both models; wheel angles random or 0."""
    qL = np.asarray(rng.uniform(-1.0, 1.0, L.nq))
    lo, hi = L.model.lowerPositionLimit, L.model.upperPositionLimit
    fin = np.isfinite(lo) & np.isfinite(hi)
    qL[fin] = rng.uniform(lo[fin], hi[fin])
    phi = rng.uniform(-3.0, 3.0, 2) if wheel_angles else np.zeros(2)
    qW = np.concatenate((qL[:3], phi, qL[3:]))
    return qW, qL, rng.standard_normal(W.n_reduced)


# ---------------------------------------------------------------- layout
def test_layout_and_names(pair):
    _, W, L = pair
    dd = W.base_model
    assert isinstance(dd, mmrbd.DifferentialDriveWheels)
    assert W.velocity_names[:5] == ("x", "y", "theta", *dd.wheel_names)
    assert W.velocity_names[5:] == L.velocity_names[3:]
    assert W.reduced_names == L.reduced_names
    assert W.input_names == L.input_names
    assert W.n_base == 5 and W.nq == L.nq + 2 and W.n_reduced == L.n_reduced
    assert not set(dd.wheel_names) & set(W.composed.locked_wheels)
    assert W.arm_joint_names == L.arm_joint_names


# ---------------------------------------------------------------- M̄, B̄ against the URDF
def test_reduced_mass_matrix_grows_by_the_wheels_spin_inertia(pair, erd):
    """M̄_W − M̄_L = Σ_i I_i d_i d_iᵀ + c_i (e_ω d_iᵀ + d_i e_ωᵀ), d_i = s_i (1, ±b)/R (the
    wheel rate per (v, ω)); nothing else changes (1e-12). For symmetric wheels (c = 0) that is
    +2 I/R² in v–v and +2 I b²/R² in ω–ω. Wheel angles 0 (TIAGo's wheels are not exactly
    symmetric about their axles), and random for the symmetric ones."""
    name, W, L = pair
    w = urdf_wheels(_urdf_text(name, erd), W.base_model.wheel_names)
    R, b = w["R"], w["b"]
    assert (W.base_model.wheel_radius, W.base_model.half_track) == pytest.approx((R, b))
    dM = np.zeros((W.n_reduced, W.n_reduced))
    e_w = np.array([0.0, 1.0])
    for I, c, s, side in zip(w["I"], w["c"], w["s"], (1.0, -1.0)):
        d = s * np.array([1.0, side * b]) / R
        dM[:2, :2] += I * np.outer(d, d) + c * (np.outer(e_w, d) + np.outer(d, e_w))
    if max(abs(c) for c in w["c"]) == 0.0:
        I = w["I"][0]
        assert w["I"][1] == I
        np.testing.assert_allclose(dM[:2, :2], np.diag([2 * I / R**2, 2 * I * b**2 / R**2]),
                                   rtol=1e-14)
    symmetric = name != "tiago"
    if name == "flipped_base":
        assert W.base_model.wheel_signs == (1.0, -1.0)
        assert W.base_model.axle_midpoint == (0.1, 0.0)
    rng = np.random.default_rng(1)
    for k in range(4):
        qW, qL, nu = _states(W, L, rng, wheel_angles=symmetric and k % 2 == 1)
        MW, ML = W.reduced(qW, nu).M, L.reduced(qL, nu).M
        np.testing.assert_allclose(MW - ML, dM, rtol=0, atol=1e-12)


def test_input_map_unit_on_wheels_and_same_reduced_b(pair, erd):
    """B's wheel columns are ±1 (the URDF axle's sign along y) on the wheel coordinates only;
    SᵀB = the locked model's B̄."""
    name, W, L = pair
    signs = urdf_wheels(_urdf_text(name, erd), W.base_model.wheel_names)["s"]
    rng = np.random.default_rng(2)
    for _ in range(3):
        qW, qL, nu = _states(W, L, rng, wheel_angles=True)
        B = W.input_matrix(qW)
        expect = np.zeros((W.nv, 2))
        expect[3, 0], expect[4, 1] = signs
        np.testing.assert_array_equal(B[:, :2], expect)
        R, b = W.base_model.wheel_radius, W.base_model.half_track
        closed = np.array([[1 / R, 1 / R], [b / R, -b / R]])  # Dong–Xu B11's reduction
        BW, BL = W.reduced(qW, nu).B, L.reduced(qL, nu).B
        np.testing.assert_array_equal(BW[:2, :2], closed)  # exact: no cos² + sin² here
        np.testing.assert_allclose(BW, BL, rtol=1e-15, atol=1e-15)  # BL's has c² + s²


# ---------------------------------------------------------------- constraints
def test_rolling_constraint_closed_form_and_contact_points_at_rest(pair, erd):
    """J is the Yamamoto–Yun form written here, J S = 0, and with q̇ = S ν each wheel's
    contact point (its centre − R ẑ) has zero world velocity, by Pinocchio's frame Jacobians."""
    name, W, L = pair
    dd = W.base_model
    R, b = dd.wheel_radius, dd.half_track
    sr, sl = urdf_wheels(_urdf_text(name, erd), dd.wheel_names)["s"]
    model, data = W.model, W.model.createData()
    child = {j.name: j.child for j in W.composed.robot.joints}
    rng = np.random.default_rng(3)
    for _ in range(4):
        qW, _, nu = _states(W, L, rng, wheel_angles=True)
        th = qW[2]
        J = np.zeros((3, W.nv))
        J[0, :3] = [math.sin(th), -math.cos(th), 0.0]
        J[1, :5] = [math.cos(th), math.sin(th), b, -R * sr, 0.0]
        J[2, :5] = [math.cos(th), math.sin(th), -b, 0.0, -R * sl]
        np.testing.assert_allclose(W.constraint_jacobian(qW), J, atol=1e-15)
        S = W.null_space(qW)
        np.testing.assert_allclose(J @ S, 0.0, atol=1e-14)
        assert np.linalg.matrix_rank(S) == W.n_reduced
        v = S @ nu
        pin.computeJointJacobians(model, data, qW)
        pin.framesForwardKinematics(model, data, qW)
        for wheel in dd.wheel_names:
            fid = model.getFrameId(child[wheel])
            Jf = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            twist = Jf @ v
            contact = twist[:3] + np.cross(twist[3:], [0.0, 0.0, -R])
            np.testing.assert_allclose(contact, 0.0, atol=1e-12 * (1 + np.abs(v).max()))


def test_reduced_acceleration_matches_kkt(pair):
    """ν̇ vs [[M, Jᵀ], [J, 0]] [q̈; −λ] = [Bτ − h; −J̇ q̇] with Pinocchio's M, h and J̇ q̇ from
    the closed form (J depends on θ only): J̇ q̇ = θ̇ (ẋ cθ + ẏ sθ, ẏ cθ − ẋ sθ, same)."""
    _, W, L = pair
    model, data = W.model, W.model.createData()
    rng = np.random.default_rng(4)
    for _ in range(3):
        qW, _, nu = _states(W, L, rng, wheel_angles=True)
        tau = rng.standard_normal(W.n_inputs)
        v = W.null_space(qW) @ nu
        M = pin.crba(model, data, qW)
        h = pin.nonLinearEffects(model, data, qW, v)
        J = W.constraint_jacobian(qW)
        c, s, thd = math.cos(qW[2]), math.sin(qW[2]), v[2]
        Jdv = thd * np.array([v[0] * c + v[1] * s, v[1] * c - v[0] * s,
                              v[1] * c - v[0] * s])
        n, k = W.nv, 3
        K = np.block([[M, J.T], [J, np.zeros((k, k))]])
        sol = np.linalg.solve(K, np.concatenate((W.input_matrix(qW) @ tau - h, -Jdv)))
        qdd = sol[:n]
        expect = np.concatenate(([qdd[0] * c + qdd[1] * s, qdd[2]], qdd[5:]))
        got = mmrbd.reduced_acceleration(W, qW, nu, tau)
        np.testing.assert_allclose(got, expect, atol=1e-9 * (1 + np.abs(expect).max()))


def test_unforced_run_conserves_energy(erd):
    robot = _load(erd, "my_base_ur5", "coordinates")
    q0 = robot.neutral()
    q0[5:] = [0.3, -1.0, 1.2, -0.5, 0.8, 0.1]
    nu0 = np.array([0.5, 0.8, 0.4, -0.3, 0.2, 0.5, -0.4, 0.6])
    res = mmrbd.simulate(robot, lambda t, q, nu: np.zeros(robot.n_inputs), q0, nu0,
                         duration=1.0, dt=1e-3)
    E = np.array([robot.energy(q, robot.velocity(q, nu)) for q, nu in zip(res.q, res.nu)])
    T = max(robot.kinetic_energy(q, robot.velocity(q, nu)) for q, nu in zip(res.q, res.nu))
    assert np.abs(E - E[0]).max() < 1e-6 * T
    # and the wheel angles integrate the rolling rates: φ(t) − φ(0) = ∫ (v ± b ω)/R dt
    dd = robot.base_model
    rates = np.array([dd.wheel_rates(nu[:2]) for nu in res.nu])
    dt = np.diff(res.t)[:, None]
    integral = np.sum(0.5 * (rates[1:] + rates[:-1]) * dt, axis=0)
    np.testing.assert_allclose(res.q[-1, 3:5] - res.q[0, 3:5], integral, atol=1e-5)


# ---------------------------------------------------------------- I_spin → 0, armature
def _zero_spin(xml: str) -> str:
    """Dong–Xu base with the wheels' axle inertia iyy set to 0 (ixx = izz kept)."""
    old = 'iyy="0.005"'
    assert xml.count(old) == 2
    return xml.replace(old, 'iyy="0"')


def test_zero_spin_inertia_equals_locked_model(erd):
    xml = _zero_spin(DONGXU_BASE.read_text())
    arm = urdf_path("dongxu_arm.urdf")
    W0 = mmrbd.load_robot(base=xml, arm=arm, mount="arm_mount", geometry=False,
                          wheels="coordinates")
    L = mmrbd.load_robot(base=DONGXU_BASE, arm=arm, mount="arm_mount", geometry=False)
    rng = np.random.default_rng(5)
    for _ in range(3):
        qW, qL, nu = _states(W0, L, rng, wheel_angles=True)
        tau = rng.standard_normal(L.n_inputs)
        rW, rL = W0.reduced(qW, nu), L.reduced(qL, nu)
        for a, b in ((rW.M, rL.M), (rW.C, rL.C), (rW.G, rL.G), (rW.B, rL.B)):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(mmrbd.reduced_acceleration(W0, qW, nu, tau),
                                   mmrbd.reduced_acceleration(L, qL, nu, tau), atol=1e-10)


def test_armature_on_wheel_coordinates_enters_reduced_mass(erd):
    """A motor inertia on the wheel coordinates (``model.armature``, Pinocchio adds it to M's
    diagonal) adds 2 a/R² in v–v and 2 a b²/R² in ω–ω."""
    W = _load(erd, "dongxu_base", "coordinates")
    model = W.model.copy()
    a = 0.03
    model.armature[3:5] = a
    Wa = mmrbd.Robot(model=model, base_model=W.base_model, composed=W.composed,
                     name="armature")
    R, b = W.base_model.wheel_radius, W.base_model.half_track
    q = W.neutral()
    q[2], q[3] = 0.4, 1.1
    nu = np.array([0.3, -0.2])
    dM = Wa.reduced(q, nu).M - W.reduced(q, nu).M
    np.testing.assert_allclose(dM, np.diag([2 * a / R**2, 2 * a * b**2 / R**2]), atol=1e-12)


# ---------------------------------------------------------------- tools keep working
def test_check_robot_passes(erd):
    report = mmrbd.check_robot(_load(erd, "my_base_ur5", "coordinates"))
    assert report.ok, report.failed


def test_computed_torque_tracks_like_the_locked_model(erd):
    """The same computed-torque law (same gains) on each model, each plant its own model:
    exact feedback linearisation makes the closed loops of (x, y, θ, arm) the same."""
    ref = UnicycleReference(CirclePath(radius=2.0, rate=0.15),
                            SinusoidJoints(np.zeros(6), np.full(6, 0.3),
                                           np.full(6, 2 * math.pi / 10)))
    out = {}
    for wheels in ("locked", "coordinates"):
        robot = _load(erd, "my_base_ur5", wheels)
        r0 = ref(0.0)
        q0 = np.concatenate((r0.q[:3], np.zeros(robot.n_base - 3), r0.q[3:]))
        q0[0] += 0.05  # start 5 cm off the reference
        ctrl = build_controller("computed-torque", robot, ref, control_period=2e-3, q0=q0,
                                options={"kp": 9.0, "kd": 6.0})
        res = mmrbd.simulate(robot, ctrl, q0, r0.nu, duration=2.0, dt=2e-3)
        nb = robot.n_base
        out[wheels] = np.hstack((res.q[:, :3], res.q[:, nb:]))
        err = np.array([np.linalg.norm(ref(t).q[:2] - q[:2]) for t, q in zip(res.t, res.q)])
        assert err[0] == pytest.approx(0.05)
        assert err[-1] < 0.01
    np.testing.assert_allclose(out["coordinates"], out["locked"], atol=1e-6)


# ---------------------------------------------------------------- bad input
def test_bad_wheels_arguments(erd):
    with pytest.raises(mmrbd.UnknownNameError, match=r"unknown wheels mode 'free'; valid wheels "
                                                     r"modes are: contact, coordinates, locked"):
        mmrbd.load_robot(base=DONGXU_BASE, geometry=False, wheels="free")
    with pytest.raises(mmrbd.ModelError, match="needs a differential drive"):
        mmrbd.load_robot(base=DONGXU_BASE, geometry=False, wheels="coordinates",
                         base_model=mmrbd.Holonomic())
    with pytest.raises(mmrbd.UnknownNameError, match="'nope'"):
        mmrbd.load_robot(base=DONGXU_BASE, geometry=False, wheels="coordinates",
                         base_model=mmrbd.DifferentialDrive(0.1, 0.25, wheel_names=("nope",
                                                                                     "wheel_left")))
    with pytest.raises(mmrbd.ModelError, match="cannot lock 'wheel_left'"):
        mmrbd.load_robot(base=DONGXU_BASE, geometry=False, wheels="coordinates",
                         lock=("wheel_left",))
    with pytest.raises(mmrbd.ModelError, match="wheel_signs"):
        mmrbd.DifferentialDriveWheels(0.1, 0.25, wheel_signs=(1.0, 0.5))


def _skewed_drive(deg: float) -> str:
    """The Dong–Xu base with both wheels on one axle turned ``deg`` about z (still coaxial:
    centres ±0.25 m along the turned axle)."""
    s, c = math.sin(math.radians(deg)), math.cos(math.radians(deg))
    xml = DONGXU_BASE.read_text()
    for sign in (-1.0, 1.0):  # right, left
        old = f'<origin xyz="0 {sign * 0.25:g} 0" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>'
        assert xml.count(old) == 1
        xml = xml.replace(old, f'<origin xyz="{-sign * 0.25 * s!r} {sign * 0.25 * c!r} 0" '
                               f'rpy="0 0 0"/>\n    <axis xyz="{-s!r} {c!r} 0"/>')
    return xml


def test_a_differential_drive_axle_a_little_off_y_is_refused():
    """5° off ±y was taken as ±y (0.99 on the cosine) and the lateral-slip check failed; the
    recognised and the wheel-coordinate bases now refuse it naming the wheel and the angle, and
    an explicit base's wheel rates are then not reported (joint_states)."""
    xml = _skewed_drive(5.0)
    angle = r"0.0873 rad \(5°\) off ±y"
    with pytest.raises(mmrbd.ModelError, match=rf"'wheel_right' has .* {angle}; a differential "
                                               r"drive needs .*; pass base_model="):
        mmrbd.load_robot(base=xml, geometry=False)
    dd = mmrbd.DifferentialDrive(wheel_radius=0.1, half_track=0.25,
                                 wheel_names=("wheel_right", "wheel_left"))
    with pytest.raises(mmrbd.ModelError, match=rf"'wheel_right' has .* {angle}; "
                                               r"wheels='coordinates' needs"):
        mmrbd.load_robot(base=xml, geometry=False, base_model=dd, wheels="coordinates")
    locked = mmrbd.load_robot(base=xml, geometry=False, base_model=dd)  # R, b, O agree
    assert joint_names(locked).wheels == ()
    assert "wheel_right" not in joint_velocities(locked, locked.neutral(), [1.0, 0.0])
    assert mmrbd.load_robot(base=_skewed_drive(0.0), geometry=False).base_model == dd
