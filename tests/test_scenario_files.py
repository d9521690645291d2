"""Scenario files (mmrbd.scenarios.files) and the reference paths they use.

Oracles: masses read from the URDF files with xml.etree (not mmrbd), the closed-form circle,
sinusoid, friction and disturbance laws written out here, finite differences for every
path's derivatives, and an independent quadrature of the eased turn.
"""

from __future__ import annotations

import math
import os
import shutil
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import quad

import mmrbd
from mmrbd.controllers.references import (
    CirclePath,
    FigureEightPath,
    HolonomicReference,
    LinePath,
    SinusoidJoints,
    UnicycleReference,
    WaypointsPath,
)
from mmrbd.faults import Stuck
from mmrbd.scenarios.files import load_scenario_robot

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "examples" / "robots" / "my_base.urdf"
UR5_URI = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
UR5_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint")


def ur5_file() -> Path:
    for f in metadata.files("example-robot-data") or []:
        if str(f).endswith("ur_description/urdf/ur5_robot.urdf"):
            return Path(str(f.locate()))
    pytest.skip("example-robot-data not installed")


def urdf_masses(path: Path) -> dict[str, float]:
    """{link: mass} straight from the XML."""
    out = {}
    for link in ET.parse(path).getroot().iter("link"):
        m = link.find("inertial/mass")
        if m is not None:
            out[link.get("name")] = float(m.get("value"))
    return out


def write(tmp_path: Path, body: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(body)
    return p


ROBOT = f'[robot]\nbase = "{BASE}"\narm = "{UR5_URI}"\nmount = "arm_mount"\n'
REF = ('[reference]\nbase = { kind = "circle", radius = 2.0, speed = 0.3 }\n'
       'arm = { kind = "sinusoid", amplitude = 0.3, period = 10.0 }\n')
CT = '[controller]\nkind = "computed-torque"\n'


def scenario(tmp_path: Path, extra: str = "", ref: str = REF, robot: str = ROBOT,
             ctrl: str = CT) -> mmrbd.ScenarioSetup:
    return mmrbd.load_scenario(write(tmp_path, robot + ref + ctrl + extra))


# ------------------------------------------------------------ [robot], [plant]
def test_mass_scale_scales_every_arm_link_by_exactly_the_factor(tmp_path):
    setup = scenario(tmp_path, "[plant]\nmass_scale = 1.15\n")
    arm, base = urdf_masses(ur5_file()), urdf_masses(BASE)
    got = setup.plant.link_masses()
    nominal = setup.robot.link_masses()
    renamed = setup.plant.composed.renamed  # the UR5's base_link clashes with the base's
    for link, m in arm.items():
        name = renamed.get(link, link)
        assert got[name] == pytest.approx(1.15 * m, rel=1e-12, abs=1e-15), name
        assert nominal[name] == pytest.approx(m, rel=1e-12, abs=1e-15)
    for link, m in base.items():
        assert got[link] == pytest.approx(m, rel=1e-12)
    links = {lk.name: lk for lk in setup.plant.composed.robot.links}
    nom = {lk.name: lk for lk in setup.robot.composed.robot.links}
    I_p = np.asarray(links["forearm_link"].inertial.inertia)
    I_n = np.asarray(nom["forearm_link"].inertial.inertia)
    np.testing.assert_allclose(I_p, 1.15 * I_n, rtol=1e-12)
    assert setup.robot.visual_model is not None and setup.robot.visual_model.ngeoms > 0


def test_mass_scale_on_a_paper_robot_scales_the_links_of_its_arm_joints(tmp_path):
    setup = scenario(tmp_path, "[plant]\nmass_scale = 1.2\n", robot='[robot]\npaper = "dongxu"\n')
    arm = urdf_masses(ROOT / "urdf" / "dongxu_arm.urdf")
    base = urdf_masses(ROOT / "urdf" / "dongxu_base.urdf")
    got = setup.plant.link_masses()
    moving = {k: v for k, v in arm.items() if k.startswith("link")}  # carried by joint1..3
    assert moving and all(got[k] == pytest.approx(1.2 * m) for k, m in moving.items())
    assert all(got[k] == pytest.approx(m) for k, m in base.items())
    assert setup.y_names == ("x", "y", "theta", "joint1", "joint2", "joint3")


def test_masses_table_scales_named_links(tmp_path):
    setup = scenario(tmp_path, "[plant]\nmasses = { base_link = 1.2, wrist_3_link = 0.5 }\n")
    got = setup.plant.link_masses()
    assert got["base_link"] == pytest.approx(1.2 * urdf_masses(BASE)["base_link"])
    assert got["wrist_3_link"] == pytest.approx(0.5 * urdf_masses(ur5_file())["wrist_3_link"])
    assert got["forearm_link"] == pytest.approx(urdf_masses(ur5_file())["forearm_link"])


def test_paths_are_relative_to_the_file(tmp_path, monkeypatch):
    folder = tmp_path / "project"
    (folder / "robots").mkdir(parents=True)
    shutil.copy(BASE, folder / "robots" / "base.urdf")
    shutil.copy(ur5_file(), folder / "robots" / "arm.urdf")
    # package_dirs too: the folder holding example-robot-data, relative to the file
    share = os.path.relpath(ur5_file().parents[4], folder)
    write(folder, '[robot]\nbase = "robots/base.urdf"\narm = "robots/arm.urdf"\n'
                 f'mount = "arm_mount"\npackage_dirs = ["{share}"]\n' + REF + CT)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    setup = mmrbd.load_scenario("../project/s.toml")
    total = sum(urdf_masses(BASE).values()) + sum(urdf_masses(ur5_file()).values())
    assert sum(setup.plant.link_masses().values()) == pytest.approx(total, rel=1e-12)
    assert setup.robot.arm_joint_names == UR5_JOINTS
    # relative to the file, wherever the file is named from
    monkeypatch.chdir(tmp_path)
    assert mmrbd.load_scenario("project/s.toml").robot.arm_joint_names == UR5_JOINTS


def test_base_model_key_makes_a_holonomic_base(tmp_path):
    robot = (f'[robot]\nbase = "{BASE}"\narm = "{UR5_URI}"\nmount = "arm_mount"\n'
             'base_model = { kind = "holonomic" }\n')
    setup = scenario(tmp_path, robot=robot)
    assert isinstance(setup.robot.base_model, mmrbd.Holonomic)
    assert setup.robot.input_names[:3] == ("F_X", "F_Y", "T_Z")
    r = setup.controller.reference(2.0)
    w = 0.3 / 2.0
    np.testing.assert_allclose(r.nu[:3], [0.3 * math.cos(2 * w), 0.3 * math.sin(2 * w), w],
                               atol=1e-12)


# ------------------------------------------------------------ [reference], outputs
def test_y_ref_is_the_closed_form_circle_and_sinusoids(tmp_path):
    setup = scenario(tmp_path, "[run]\nduration = 0.05\n")
    assert setup.y_names == ("x", "y", "theta", *UR5_JOINTS)
    R, v, A, P = 2.0, 0.3, 0.3, 10.0
    res = mmrbd.run_scenario(setup)
    for t, yr in zip(res.t[::10], res.y_ref[::10]):
        w = v / R
        expect = [R * math.sin(w * t), R * (1 - math.cos(w * t)), w * t,
                  *(A * math.sin(2 * math.pi * t / P) for _ in UR5_JOINTS)]  # neutral = 0
        np.testing.assert_allclose(yr, expect, atol=1e-12)
    for t in (3.0, 17.5, 29.0):
        w = v / R
        yr = setup.outputs(t, setup.q0, setup.nu0)[1]
        np.testing.assert_allclose(yr[:3], [R * math.sin(w * t), R * (1 - math.cos(w * t)),
                                            w * t], atol=1e-12)
    np.testing.assert_allclose(res.y, res.q, atol=0)  # diff drive: y is q itself


def test_arm_reference_per_joint_tables_and_hold(tmp_path):
    ref = ('[reference]\nbase = { kind = "line", speed = 0.5 }\n'
           'arm = { kind = "sinusoid", amplitude = { elbow_joint = 0.2 }, period = 4.0, '
           'phase = 0.5, offset = [0.1, -1.0, 1.5, 0.0, 0.0, 0.0] }\n')
    setup = scenario(tmp_path, ref=ref)
    t = 1.3
    yr = setup.outputs(t, setup.q0, setup.nu0)[1]
    np.testing.assert_allclose(yr[:3], [0.5 * t, 0.0, 0.0], atol=1e-12)
    expect = np.array([0.1, -1.0, 1.5, 0, 0, 0])
    expect[2] += 0.2 * math.sin(2 * math.pi * t / 4.0 + 0.5)
    np.testing.assert_allclose(yr[3:], expect, atol=1e-12)
    held = scenario(tmp_path, ref='[reference]\nbase = { kind = "line", speed = 0.5 }\n')
    np.testing.assert_allclose(held.outputs(7.0, held.q0, held.nu0)[1][3:], 0.0, atol=0)


@pytest.mark.parametrize("base", [
    '{ kind = "figure-eight", length = 4.0, width = 2.0, period = 40.0 }',
    '{ kind = "waypoints", points = [[0, 0], [2, 0.5], [4, 2], [5, 4]], speed = 0.3 }',
    '{ kind = "line", speed = 0.4, turn_after = 1.0, turn_angle = 1.5, turn_radius = 1.5 }',
])
def test_every_base_kind_loads_and_starts_on_its_path(tmp_path, base):
    setup = scenario(tmp_path, ref=f"[reference]\nbase = {base}\n")
    r0 = setup.controller.reference(0.0)
    np.testing.assert_allclose(setup.q0, r0.q, atol=0)
    np.testing.assert_allclose(r0.q[:2], [0.0, 0.0], atol=1e-12)


# ------------------------------------------------------------ [plant] forces, [initial]
def test_friction_and_disturbance_are_the_documented_laws(tmp_path):
    extra = ("[plant.friction]\nviscous = { x = 0.5, elbow_joint = 2.0 }\ncoulomb = 0.3\n"
             "smoothing = 0.02\n[plant.disturbance]\namplitude = [1, 2, 3, 4, 5, 6, 7, 8, 9]\n"
             "frequency = 0.7\nphase = { y = 0.25 }\noffset = 0.1\n")
    setup = scenario(tmp_path, extra)
    names = setup.plant.velocity_names
    v = np.linspace(-0.05, 0.05, 9)
    cv = np.zeros(9)
    cv[names.index("x")], cv[names.index("elbow_joint")] = 0.5, 2.0
    expect = -cv * v - 0.3 * np.tanh(v / 0.02)
    np.testing.assert_allclose(setup.friction(np.zeros(9), v), expect, atol=1e-15)
    t = 2.5
    phase = np.zeros(9)
    phase[1] = 0.25
    d = 0.1 + np.arange(1, 10) * np.sin(0.7 * t + phase)
    np.testing.assert_allclose(setup.disturbance(t, np.zeros(9), v), d, atol=1e-15)


def test_initial_offset_and_velocity(tmp_path):
    setup = scenario(tmp_path, '[initial]\noffset = { x = -0.2, theta = 0.1, elbow_joint = 0.3 }'
                     '\nvelocity = "reference"\n')
    dq = np.zeros(9)
    dq[0], dq[2], dq[5] = -0.2, 0.1, 0.3
    np.testing.assert_allclose(setup.q0, dq, atol=1e-15)  # the reference starts at q = 0
    w = 2 * math.pi / 10.0
    np.testing.assert_allclose(setup.nu0, [0.3, 0.15, *(0.3 * w,) * 6], atol=1e-12)
    rest = scenario(tmp_path)
    np.testing.assert_array_equal(rest.nu0, np.zeros(8))


# ------------------------------------------------------------ [actuators], [run]
def test_effort_limits_override_and_saturation(tmp_path):
    extra = ("[actuators]\neffort = { elbow_joint = 5.0, wheel_left = 2.5 }\n"
             "[run]\nduration = 0.05\n")
    setup = scenario(tmp_path, extra)
    lim = dict(zip(setup.plant.input_names, setup.plant.input_limits))
    assert lim["elbow_joint"] == 5.0 and lim["wheel_left"] == 2.5
    assert lim["shoulder_lift_joint"] == 150.0  # the URDF's, untouched
    res = mmrbd.run_scenario(setup)  # gravity on the elbow needs far more than 5 N m
    assert "elbow_joint" in res.meta["inputs_over_limit"]
    clipped = scenario(tmp_path, extra.replace("[run]", "saturate = true\n[run]"))
    res = mmrbd.run_scenario(clipped)
    k = clipped.plant.input_names.index("elbow_joint")
    assert np.max(np.abs(res.tau[:, k])) == pytest.approx(5.0)
    assert "elbow_joint" not in res.meta["inputs_over_limit"]


def test_run_table_and_faults(tmp_path):
    setup = scenario(tmp_path, '[run]\nduration = 2.5\ndt = 0.002\ncontrol_rate = 250.0\n'
                     'record_every = 5\nfaults = ["stuck:elbow_joint@0.1", "noise:0.001"]\n')
    assert (setup.duration, setup.dt, setup.record_every) == (2.5, 0.002, 5)
    assert setup.control_period == pytest.approx(0.004)
    assert setup.faults[0] == Stuck("elbow_joint", 0.1)
    assert setup.faults[1].q_std == 0.001
    short = mmrbd.load_scenario(write(tmp_path, ROBOT + REF + CT), run={"duration": 0.5})
    assert short.duration == 0.5


def test_run_scenario_takes_a_name_a_path_or_a_setup(tmp_path):
    path = write(tmp_path, ROBOT + REF + CT + "[run]\nduration = 0.02\n")
    a = mmrbd.run_scenario(path)
    b = mmrbd.run_scenario(str(path), duration=0.01)
    c = mmrbd.run_scenario(mmrbd.load_scenario(path))
    assert a.t[-1] == pytest.approx(0.02) and b.t[-1] == pytest.approx(0.01)
    np.testing.assert_array_equal(a.q, c.q)
    assert a.meta["scenario"] == "s" and a.meta["scenario_file"] == str(path)
    d = mmrbd.run_scenario("rigatos-ct-nominal", duration=0.01)
    assert d.meta["scenario"] == "rigatos-ct-nominal"
    with pytest.raises(mmrbd.ConfigurationError, match="no overrides"):
        mmrbd.run_scenario(mmrbd.load_scenario(path), duration=1.0)


# ------------------------------------------------------------ bad files
@pytest.mark.parametrize(("extra", "table", "valid"), [
    ("[plant]\nmass_scal = 1.1\n", "[plant]", "mass_scale"),
    ("[plant.friction]\nviscus = 1.0\n", "[plant.friction]", "viscous"),
    ("[run]\nduraton = 1.0\n", "[run]", "duration"),
    ("[initial]\noffsets = 0.1\n", "[initial]", "offset"),
    ("[actuators]\neffort = { elbw_joint = 1.0 }\n", "[actuators] effort input", "elbow_joint"),
    ("[plants]\nmass_scale = 1.1\n", "[top level]", "plant"),
])
def test_unknown_keys_list_the_valid_ones(tmp_path, extra, table, valid):
    with pytest.raises(mmrbd.UnknownNameError) as exc:
        scenario(tmp_path, extra)
    msg = str(exc.value)
    assert table in msg and valid in msg


def test_unknown_reference_key_and_kind(tmp_path):
    bad = '[reference]\nbase = { kind = "circle", radius = 2.0, speed = 0.3, sped = 1 }\n'
    with pytest.raises(mmrbd.UnknownNameError, match=r"reference\.base \(circle\).*speed"):
        scenario(tmp_path, ref=bad)
    with pytest.raises(mmrbd.UnknownNameError, match="figure-eight.*waypoints"):
        scenario(tmp_path, ref='[reference]\nbase = { kind = "spiral", speed = 0.3 }\n')
    with pytest.raises(mmrbd.UnknownNameError, match="robot.*urdf"):
        scenario(tmp_path, robot=ROBOT + 'urdff = "x.urdf"\n')


@pytest.mark.parametrize(("text", "key"), [
    ('[reference]\nbase = { kind = "circle", radius = "two", speed = 0.3 }\n', "radius"),
    ('[reference]\nbase = { kind = "circle", radius = 2.0, speed = -0.3 }\n', "speed"),
    ('[reference]\nbase = { kind = "circle", radius = 2.0 }\n', "speed"),
    (REF + CT + "[plant]\nmass_scale = 0\n", "mass_scale"),
    (REF + CT + "[run]\nduration = true\n", "duration"),
    (REF + CT + "[plant.friction]\nviscous = [1.0, 2.0]\n", "viscous"),
    (REF + CT + '[run]\nfaults = "stuck:elbow_joint@1"\n', "faults"),
    (REF + CT + '[initial]\nvelocity = "fast"\n', "velocity"),
])
def test_wrong_values_name_the_key(tmp_path, text, key):
    body = ROBOT + text + ("" if "[controller]" in text else CT)
    with pytest.raises(mmrbd.MmrbdError, match=key):
        mmrbd.load_scenario(write(tmp_path, body))


def test_controller_options_go_to_build_controller(tmp_path):
    dx = '[controller]\nkind = "dongxu"\nrho_fraction = { forearm_link = 0.3, default = 0.2 }\n'
    setup = scenario(tmp_path, ctrl=dx)
    assert type(setup.controller).__name__ == "DongXuRobust"
    ct = scenario(tmp_path, ctrl=CT + "kp = 9.0\nkd = 6.0\n")
    np.testing.assert_array_equal(ct.controller.kp, 9.0)
    np.testing.assert_array_equal(ct.controller.kd, 6.0)
    with pytest.raises(mmrbd.UnknownNameError, match="rho_fraction"):
        scenario(tmp_path, ctrl='[controller]\nkind = "dongxu"\nrho_fractoin = 0.2\n')
    with pytest.raises(mmrbd.UnknownNameError, match="computed-torque"):
        scenario(tmp_path, ctrl='[controller]\nkind = "pid"\n')
    with pytest.raises(mmrbd.ConfigurationError, match="kind"):
        scenario(tmp_path, ctrl='[controller]\nkp = 1.0\n')


def test_missing_file_and_bad_toml_are_mmrbd_errors(tmp_path):
    with pytest.raises(mmrbd.ConfigurationError, match="cannot read scenario file"):
        mmrbd.load_scenario(tmp_path / "nope.toml")
    with pytest.raises(mmrbd.ConfigurationError, match="not valid TOML"):
        mmrbd.load_scenario(write(tmp_path, "[robot\nbase = 1"))
    with pytest.raises(mmrbd.ConfigurationError, match="exactly one of"):
        mmrbd.load_scenario(write(tmp_path, '[robot]\nurdf = "a"\npaper = "gpi"\n' + REF + CT))


# ------------------------------------------------------------ built-in setups
def test_builtin_setups_carry_their_robot():
    from mmrbd.scenarios import build_setup

    setup = build_setup("dongxu-panda", duration=0.01)
    assert setup.robot.arm_joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert setup.robot.visual_model is not None and setup.robot.visual_model.ngeoms > 0
    assert build_setup("gpi", duration=0.01).robot.name == mmrbd.load_paper_robot("gpi").name


# ------------------------------------------------------------ reference paths
def _fd_check(path, times, h=1e-5, tol=1e-6):
    for t in times:
        a, b, c = path(t + h), path(t - h), path(t)
        for i in range(3):
            np.testing.assert_allclose((a[i] - b[i]) / (2 * h), c[i + 1], atol=tol,
                                       err_msg=f"d/dt of derivative {i} at t = {t}")
        # heading: tangent direction, and its rate = (ẋÿ − ẏẍ)/|ṗ|²
        th = path.tangent_heading(t)
        pd, pdd = c[1], c[2]
        assert math.cos(th) == pytest.approx(pd[0] / np.linalg.norm(pd), abs=1e-9)
        assert math.sin(th) == pytest.approx(pd[1] / np.linalg.norm(pd), abs=1e-9)
        rate = (path.tangent_heading(t + h) - path.tangent_heading(t - h)) / (2 * h)
        assert rate == pytest.approx((pd[0] * pdd[1] - pd[1] * pdd[0]) / (pd @ pd), abs=tol)


PATHS = {
    "line-turn": LinePath(0.5, heading=0.3, start=(1.0, 2.0), turn_after=1.0, turn_angle=1.2,
                          turn_radius=0.8),
    "line-right-turn": LinePath(0.4, turn_after=0.5, turn_angle=-2.5, turn_radius=1.0),
    "figure-eight": FigureEightPath(4.0, 2.0, 20.0),
    "waypoints": WaypointsPath([[0, 0], [2, 0.5], [3, 2], [2, 4]], 0.4),
    "closed-waypoints": WaypointsPath([[0, 0], [2, 0], [2, 2], [0, 2]], 0.4, closed=True),
}


@pytest.mark.parametrize("name", sorted(PATHS))
def test_path_derivatives_by_finite_differences(name):
    # times avoid the spline knots (p⃛ of a cubic spline jumps there: it is C² only)
    _fd_check(PATHS[name], np.linspace(0.1537, 31.3, 47))


def test_line_turn_position_by_independent_quadrature():
    v, h0, a, r, d = 0.5, 0.3, 1.2, 0.8, 1.0
    path = PATHS["line-turn"]
    t1, T = d / v, abs(a) * r / v

    def theta(t):
        u = min(max((t - t1) / T, 0.0), 1.0)
        return h0 + a * (35 * u**4 - 84 * u**5 + 70 * u**6 - 20 * u**7)

    for t in (0.5, t1 + 0.3 * T, t1 + T, t1 + T + 3.0):
        x = 1.0 + quad(lambda s: v * math.cos(theta(s)), 0, t, points=[t1, t1 + T])[0]
        y = 2.0 + quad(lambda s: v * math.sin(theta(s)), 0, t, points=[t1, t1 + T])[0]
        np.testing.assert_allclose(path(t)[0], [x, y], atol=1e-10)
    assert path.tangent_heading(t1 + T + 1.0) == pytest.approx(h0 + a)


def test_waypoints_pass_through_the_points_and_closed_loops_wind():
    pts = np.array([[0, 0], [2, 0.5], [3, 2], [2, 4]], float)
    path = PATHS["waypoints"]
    s = np.concatenate(([0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    for p, si in zip(pts, s):
        np.testing.assert_allclose(path(si / 0.4)[0], p, atol=1e-12)
    # after the last point: straight on at the end velocity, p̈ = 0 (natural end)
    t_end = s[-1] / 0.4
    _, pd_end, pdd_end, _ = path(t_end)
    np.testing.assert_allclose(pdd_end, 0.0, atol=1e-12)
    np.testing.assert_allclose(path(t_end + 2.0)[0], path(t_end)[0] + 2.0 * pd_end, atol=1e-12)
    loop = PATHS["closed-waypoints"]
    T = 8.0 / 0.4  # perimeter of the chords / speed
    np.testing.assert_allclose(loop(0.3 + T)[0], loop(0.3)[0], atol=1e-12)
    assert loop.tangent_heading(0.3 + T) - loop.tangent_heading(0.3) == pytest.approx(2 * math.pi)


def test_figure_eight_closed_form_and_heading_continuity():
    path = PATHS["figure-eight"]
    w = 2 * math.pi / 20.0
    t = 3.7
    np.testing.assert_allclose(path(t)[0], [2.0 * math.sin(w * t), 1.0 * math.sin(2 * w * t)],
                               atol=1e-14)
    ts = np.linspace(0, 60, 6001)
    th = np.array([path.tangent_heading(x) for x in ts])
    assert np.max(np.abs(np.diff(th))) < 0.05  # continuous, no 2π jumps
    assert path.tangent_heading(5.0 + 20.0) == pytest.approx(path.tangent_heading(5.0))


@pytest.mark.parametrize("name", sorted(PATHS))
def test_references_are_feasible_and_consistent(name):
    arm = SinusoidJoints([0.1, -0.2], [0.3, 0.2], [0.5, 0.7])
    uni, hol = UnicycleReference(PATHS[name], arm), HolonomicReference(PATHS[name], arm)
    h = 1e-5
    for t in (0.77, 4.31, 12.9):
        r, rp, rm = uni(t), uni(t + h), uni(t - h)
        qdot = (rp.q - rm.q) / (2 * h)
        th, v, w = r.q[2], r.nu[0], r.nu[1]
        np.testing.assert_allclose(qdot, [v * math.cos(th), v * math.sin(th), w, *r.nu[2:]],
                                   atol=1e-6)  # q̇* = S(q*) ν*
        np.testing.assert_allclose((rp.nu - rm.nu) / (2 * h), r.nudot, atol=1e-6)
        s = hol(t)
        np.testing.assert_allclose(s.q, r.q, atol=1e-12)
        np.testing.assert_allclose(s.nu, qdot, atol=1e-6)  # holonomic: ν* = q̇*
        np.testing.assert_allclose((hol(t + h).nu - hol(t - h).nu) / (2 * h), s.nudot, atol=1e-6)


def test_bad_paths_are_refused():
    with pytest.raises(mmrbd.MmrbdError, match="speed"):
        LinePath(0.0)
    with pytest.raises(mmrbd.MmrbdError, match="coincide"):
        WaypointsPath([[0, 0], [0, 0], [1, 1]], 0.3)
    with pytest.raises(mmrbd.MmrbdError, match="pairs"):
        WaypointsPath([[0, 0, 0]], 0.3)
    with pytest.raises(mmrbd.MmrbdError, match="period"):
        FigureEightPath(1.0, 1.0, -2.0)
    assert CirclePath(1.0, 0.5)(0.0)[0].tolist() == [0.0, 0.0]


# ------------------------------------------------------------ [robot] wheels, mimic
def _continuous_on(path: Path, link: str) -> list[str]:
    """Continuous joints whose parent is ``link``, from the XML (the base's wheels)."""
    return [j.get("name") for j in ET.parse(path).getroot().iter("joint")
            if j.get("type") == "continuous" and j.find("parent").get("link") == link]


def test_wheels_coordinates_key_puts_the_wheel_joints_in_q_and_runs(tmp_path):
    """my_base's two wheel joints (read from the XML) become q's entries after θ; a short
    computed-torque run closes the 5 cm start error, and the wheel angles roll the distance O
    travelled: R (s_r Δφ_r + s_l Δφ_l) / 2 = ∫ v dt, the arc length of the recorded (x, y)."""
    setup = scenario(tmp_path, '[initial]\noffset = { x = 0.05 }\n[run]\nduration = 2.0\n'
                               'dt = 0.002\n', robot=ROBOT + 'wheels = "coordinates"\n')
    robot = setup.plant
    wheels = robot.velocity_names[3:5]
    assert sorted(wheels) == sorted(_continuous_on(BASE, "base_link"))
    assert robot.velocity_names[5:] == UR5_JOINTS and robot.n_base == 5
    assert setup.y_names == ("x", "y", "theta", *UR5_JOINTS)  # pose and arm, as before
    res = mmrbd.run_scenario(setup)
    err = np.linalg.norm((res.y - res.y_ref)[:, :2], axis=1)
    assert err[0] == pytest.approx(0.05, rel=1e-9) and err[-1] < 0.5 * err[0]
    # the arm's outputs: the sinusoid written out, after the two wheel angles in q
    arm_ref = robot.neutral()[5:] + 0.3 * np.sin(2 * np.pi * res.t / 10.0)[:, None]
    np.testing.assert_allclose(res.y_ref[:, 3:], arm_ref, atol=1e-12)
    assert np.max(np.abs(res.y[-1, 3:] - arm_ref[-1])) < 1e-2
    base = robot.base_model
    sim = mmrbd.simulate(robot, setup.controller, setup.q0, setup.nu0, 0.5, 0.002,
                         progress=False)  # the same loop, with the whole q recorded
    dphi = sim.q[-1, 3:5] - sim.q[0, 3:5]
    rolled = base.wheel_radius * float(np.dot(base.wheel_signs, dphi)) / 2.0
    arc = float(np.sum(np.linalg.norm(np.diff(sim.q[:, :2], axis=0), axis=1)))
    assert arc > 0.05
    assert rolled == pytest.approx(arc, rel=1e-4)


def test_mimic_key_enforces_the_urdf_mimic_joints(tmp_path):
    panda = (f'[robot]\nbase = "{BASE}"\narm = "package://example-robot-data/robots/'
             'panda_description/urdf/panda.urdf"\nmount = "arm_mount"\n')
    free = load_scenario_robot(write(tmp_path, panda), geometry=False)
    tied = load_scenario_robot(write(tmp_path, panda + "mimic = true\n"), geometry=False)
    assert "panda_finger_joint2" in free.reduced_names
    assert "panda_finger_joint2" not in tied.reduced_names
    assert tied.n_reduced == free.n_reduced - 1
    assert [f for f, *_ in tied.composed.mimic] == ["panda_finger_joint2"]


@pytest.mark.parametrize(("line", "error", "match"), [
    ('wheels = "free"\n', mmrbd.UnknownNameError,
     "unknown wheels mode 'free'; valid wheels modes are: contact, coordinates, locked"),
    ("wheels = 2\n", mmrbd.ConfigurationError, r"\[robot\] wheels must be a string"),
    ('mimic = "yes"\n', mmrbd.ConfigurationError, r"\[robot\] mimic must be true or false"),
])
def test_bad_wheels_and_mimic_values(tmp_path, line, error, match):
    with pytest.raises(error, match=match):
        load_scenario_robot(write(tmp_path, ROBOT + line), geometry=False)


# ------------------------------------------------------------ [robot] casters
CASTER_BASE = BASE.with_name("caster_base.urdf")


def _caster_wheels(path: Path) -> list[tuple[str, str, float, float]]:
    """(swivel joint, wheel joint, radius [m], sign of the wheel axis along y) of each swivel
    caster, from the XML: a continuous joint on base_link whose child carries a continuous joint
    (the wheel), the radius its link's cylinder."""
    root = ET.parse(path).getroot()
    joints = [j for j in root.iter("joint") if j.get("type") == "continuous"]
    radius = {link.get("name"): float(link.find("collision/geometry/cylinder").get("radius"))
              for link in root.iter("link") if link.find("collision/geometry/cylinder") is not None}
    out = []
    for sw in joints:
        for wh in joints:
            if wh.find("parent").get("link") == sw.find("child").get("link"):
                axis_y = float(wh.find("axis").get("xyz").split()[1])
                out.append((sw.get("name"), wh.get("name"), radius[wh.find("child").get("link")],
                            math.copysign(1.0, axis_y)))
    return out


def test_casters_kinematic_key_moves_the_casters_and_keeps_the_layout(tmp_path):
    """caster_base.urdf + UR5, casters = "kinematic": the four caster joints (from the XML) are
    q's entries after θ, the outputs stay pose + arm; a short computed-torque run closes the 5 cm
    start error, the arm follows the sinusoid written out, and each caster wheel rolls the
    distance its contact point travelled (Pinocchio's placements of the recorded q, R from the
    XML): R s Δψ = arc length, while the offset caster swivels back towards trailing."""
    robot_spec = ROBOT.replace(str(BASE), str(CASTER_BASE)) + 'casters = "kinematic"\n'
    setup = scenario(tmp_path, '[initial]\noffset = { x = 0.05, caster_left_swivel = 0.5 }\n'
                               '[run]\nduration = 2.0\ndt = 0.002\n', robot=robot_spec)
    robot = setup.plant
    casters = _caster_wheels(CASTER_BASE)
    assert len(casters) == 2
    assert sorted(robot.velocity_names[3:7]) == sorted(n for c in casters for n in c[:2])
    assert robot.velocity_names[7:] == UR5_JOINTS and robot.n_base == 7
    assert robot.reduced_names == ("v", "omega", *UR5_JOINTS)
    assert setup.y_names == ("x", "y", "theta", *UR5_JOINTS)
    k = robot.velocity_names.index("caster_left_swivel")
    assert setup.q0[k] == 0.5 and setup.q0[0] == pytest.approx(0.05, abs=1e-15)
    res = mmrbd.run_scenario(setup)
    err = np.linalg.norm((res.y - res.y_ref)[:, :2], axis=1)
    assert err[0] == pytest.approx(0.05, rel=1e-9) and err[-1] < 0.5 * err[0]
    arm_ref = robot.neutral()[7:] + 0.3 * np.sin(2 * np.pi * res.t / 10.0)[:, None]
    np.testing.assert_allclose(res.y_ref[:, 3:], arm_ref, atol=1e-12)
    assert np.max(np.abs(res.y[-1, 3:] - arm_ref[-1])) < 1e-2
    sim = mmrbd.simulate(robot, setup.controller, setup.q0, setup.nu0, 1.0, 0.002,
                         progress=False)  # the same loop, with the whole q recorded
    data = robot.model.createData()
    for _, wheel, r, sign in casters:
        contact = []
        for q in sim.q:
            pin.framesForwardKinematics(robot.model, data, q)
            contact.append(data.oMf[robot.frame_id(wheel)].translation - [0.0, 0.0, r])
        arc = float(np.sum(np.linalg.norm(np.diff(contact, axis=0), axis=1)))
        j = robot.velocity_names.index(wheel)
        assert arc > 0.05
        assert r * sign * (sim.q[-1, j] - sim.q[0, j]) == pytest.approx(arc, rel=1e-5), wheel
    assert abs(sim.q[-1, k]) < 0.25  # the left caster swung from 0.5 rad towards trailing


def test_bad_casters_value(tmp_path):
    with pytest.raises(mmrbd.UnknownNameError, match="'free'.*kinematic, locked|kinematic"):
        load_scenario_robot(write(tmp_path, ROBOT + 'casters = "free"\n'), geometry=False)
    with pytest.raises(mmrbd.ConfigurationError, match=r"\[robot\] casters must be a string"):
        load_scenario_robot(write(tmp_path, ROBOT + "casters = 1\n"), geometry=False)
