"""`mmrbd.check_robot`: the self-checks pass on every robot the tests use, and each check fails
when the quantity it covers is broken on purpose (the way to show a check can fail)."""

from __future__ import annotations

import copy
import os
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings

import mmrbd
import mmrbd.check as chk
import mmrbd.reduced as red
from mmrbd.paper_robots import urdf_path

from .conftest import ALL_ROBOTS
from .test_random_robots import robots as random_robots

CHECK_NAMES = (
    "M symmetric, = RNEA columns", "M positive definite", "Ṁ − 2C skew",
    "C q̇ = Coriolis force (RNEA)", "J S = 0", "S spans null(J)", "Ṡ = dS/dt",
    "base model = URDF wheels",
    "reduced ν̇ = KKT solution", "constraint force λ = KKT multiplier",
    "energy conserved, unforced", "link inertias physical",
)


def _arm_on_base(erd: Path, arm: str, base_model=None) -> mmrbd.Robot:
    return mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=erd / arm,
                            mount="arm_mount", base_model=base_model, geometry=False)


@pytest.fixture(scope="module")
def ur5(erd) -> mmrbd.Robot:
    return _arm_on_base(erd, "ur_description/urdf/ur5_robot.urdf")


@pytest.fixture(scope="module")
def ur5_holonomic(erd) -> mmrbd.Robot:
    return _arm_on_base(erd, "ur_description/urdf/ur5_robot.urdf", mmrbd.Holonomic())


@pytest.fixture(scope="module")
def z1_carlike(erd) -> mmrbd.Robot:
    return _arm_on_base(erd, "z1_description/urdf/z1.urdf",
                        mmrbd.CarLike(wheelbase=0.5, wheel_radius=0.1))


@pytest.fixture(scope="module")
def gpi_damped(gpi) -> mmrbd.Robot:
    return gpi.with_passive({"theta2": mmrbd.PassiveJoint(stiffness=1.0, damping=0.5)})


def _result(report: mmrbd.CheckReport, name: str) -> mmrbd.CheckResult:
    (res,) = [c for c in report.checks if c.name == name]
    return res


# ---------------------------------------------------------------------------- passes


@pytest.mark.parametrize("name", [*ALL_ROBOTS, "ur5", "ur5_holonomic", "z1_carlike",
                                  "gpi_damped"])
def test_check_passes_on_every_test_robot(request, name):
    robot = request.getfixturevalue(name)
    report = mmrbd.check_robot(robot, samples=3)
    assert report.ok, report.format()
    assert tuple(c.name for c in report.checks) == CHECK_NAMES
    for c in report.checks:
        assert np.isfinite(c.value) and c.value <= c.limit


def test_report_is_deterministic_and_formatted(dongxu):
    a, b = mmrbd.check_robot(dongxu, seed=3), mmrbd.check_robot(dongxu, seed=3)
    assert [c.value for c in a.checks] == [c.value for c in b.checks]
    text = a.format()
    assert text.count("[PASS]") == len(CHECK_NAMES) and "FAIL" not in text
    assert text.splitlines()[-1] == f"all {len(CHECK_NAMES)} checks pass"


def test_energy_check_zeroes_damping_and_says_so(gpi_damped, monkeypatch):
    res = _result(mmrbd.check_robot(gpi_damped, samples=1), "energy conserved, unforced")
    assert res.passed and "damping zeroed" in res.detail
    # without zeroing it, the damper's dissipation is caught as drift
    monkeypatch.setattr(chk, "conservative", lambda robot: robot)
    res = _result(mmrbd.check_robot(gpi_damped, samples=1), "energy conserved, unforced")
    assert not res.passed and res.value > 1e-3


def test_energy_check_refines_the_step_for_a_stiff_spring(gpi):
    """k = 1000 N m/rad on GPI's elbow: RK4 at 1 ms drifts 3e-5 (integration, not the model);
    at dt/4 the drift falls ~1000× (RK4: h⁵ over a fixed time) and the check passes."""
    stiff = gpi.with_passive({"theta2": mmrbd.PassiveJoint(stiffness=1000.0)})
    res = _result(mmrbd.check_robot(stiff, samples=1), "energy conserved, unforced")
    assert res.passed and "dt = 0.00025 s" in res.detail


def test_report_as_dict_is_json(dongxu, monkeypatch):
    import json

    data = json.loads(json.dumps(mmrbd.check_robot(dongxu, samples=1).as_dict()))
    assert data["ok"] is True and [c["name"] for c in data["checks"]] == list(CHECK_NAMES)
    monkeypatch.setattr(mmrbd.Robot, "constraint_jacobian", lambda self, q: 1 / 0)
    data = json.loads(json.dumps(mmrbd.check_robot(dongxu, samples=1).as_dict()))
    assert data["ok"] is False and data["checks"][4]["value"] is None


def test_notes(gpi, panda_on_base, tiago, carlike):
    assert mmrbd.check_robot(gpi, samples=1).notes == chk.robot_notes(gpi)
    for robot in (gpi, panda_on_base, tiago, carlike):
        notes = chk.robot_notes(robot)
        total = float(re.match(r"total mass ([0-9.e+-]+) kg", notes[0]).group(1))
        assert total == pytest.approx(pin.computeTotalMass(robot.model), rel=1e-3)
    text = "\n".join(chk.robot_notes(gpi))
    assert "unactuated (passive) joints: theta2 (K = 1" in text
    assert "inputs without an effort limit (treated as unbounded): ['wheel_right'" in text
    assert "locked wheel joints" in text
    text = "\n".join(chk.robot_notes(panda_on_base))
    assert "panda_finger_joint2 = 1 × panda_finger_joint1 + 0" in text
    assert "unactuated joints: none" in text
    assert "not modelled" in text  # the Panda's <dynamics damping>
    text = "\n".join(chk.robot_notes(tiago))
    assert "near the physical limit" in text and "base_antenna_left_link" in text


def test_bad_arguments(gpi):
    with pytest.raises(mmrbd.ConfigurationError, match="needs an mmrbd.Robot, got str"):
        mmrbd.check_robot("gpi")
    with pytest.raises(mmrbd.ConfigurationError, match="samples must be an integer ≥ 1"):
        mmrbd.check_robot(gpi, samples=0)
    with pytest.raises(mmrbd.ConfigurationError, match="dt must be finite and > 0"):
        mmrbd.check_robot(gpi, dt=float("nan"))


# ---------------------------------------------------------------------------- each check fails


def _break(monkeypatch, method: str, wrap):
    """Replace Robot.<method> by wrap(original) for the test's duration."""
    orig = getattr(mmrbd.Robot, method)
    monkeypatch.setattr(mmrbd.Robot, method, wrap(orig))


def _fails(robot, *names, samples=2) -> mmrbd.CheckResult:
    """Run the checks once; each of ``names`` must fail. Returns the first one's result."""
    report = mmrbd.check_robot(robot, samples=samples)
    assert not report.ok
    for name in names:
        res = _result(report, name)
        assert not res.passed, res
        assert f"[FAIL] {name}" in report.format()
    return _result(report, names[0])


def test_asymmetric_mass_matrix_fails(dongxu, monkeypatch):
    def wrap(orig):
        def bad(self, q, ws=None):
            M = orig(self, q, ws)
            M[0, 3] += 1e-6 * np.abs(M).max()
            return M
        return bad
    _break(monkeypatch, "mass_matrix", wrap)
    _fails(dongxu, "M symmetric, = RNEA columns")


def test_wrong_mass_matrix_fails(dongxu, monkeypatch):
    _break(monkeypatch, "mass_matrix", lambda orig: lambda self, q, ws=None: 1.001 * orig(self, q))
    _fails(dongxu, "M symmetric, = RNEA columns")


def test_indefinite_mass_matrix_fails(dongxu, monkeypatch):
    def wrap(orig):
        def bad(self, q, ws=None):
            M = orig(self, q)
            return M - 1.01 * np.linalg.eigvalsh(M)[0] * np.eye(len(M))
        return bad
    _break(monkeypatch, "mass_matrix", wrap)
    res = _fails(dongxu, "M positive definite")
    assert res.value == np.inf


@pytest.mark.parametrize("name", ["dongxu", "tiago"])
def test_wrong_sign_coriolis_fails_skew(request, name, monkeypatch):
    robot = request.getfixturevalue(name)
    _break(monkeypatch, "coriolis_matrix",
           lambda orig: lambda self, q, v, ws=None: -orig(self, q, v))
    res = _fails(robot, "Ṁ − 2C skew", "C q̇ = Coriolis force (RNEA)")
    assert res.value > 1e3 * chk.LIMITS["Ṁ − 2C skew"]


def test_non_skew_coriolis_perturbation_fails(dongxu, monkeypatch):
    """C + P with P symmetric ∝ |q̇| (so C q̇ changes too): Ṁ − 2C − 2P is not skew."""
    def wrap(orig):
        def bad(self, q, v, ws=None):
            C = orig(self, q, v)
            P = np.zeros_like(C)
            P[3, 4] = P[4, 3] = 1e-3 * np.abs(v).max()
            return C + P
        return bad
    _break(monkeypatch, "coriolis_matrix", wrap)
    _fails(dongxu, "Ṁ − 2C skew")


def test_transposed_coriolis_is_caught_by_the_force_check(dongxu, monkeypatch):
    """Cᵀ keeps Ṁ − 2Cᵀ skew (it is −(Ṁ − 2C)ᵀ), so the skew check cannot see it; C q̇ can."""
    _break(monkeypatch, "coriolis_matrix",
           lambda orig: lambda self, q, v, ws=None: orig(self, q, v).T)
    report = mmrbd.check_robot(dongxu, samples=2)
    assert _result(report, "Ṁ − 2C skew").passed
    _fails(dongxu, "C q̇ = Coriolis force (RNEA)")


@pytest.mark.parametrize("name", ["dongxu", "carlike"])
def test_wrong_sign_null_space_fails(request, name, monkeypatch):
    robot = request.getfixturevalue(name)

    def wrap(orig):
        def bad(self, q):
            S = orig(self, q)
            S[1, 0] = -S[1, 0]  # ẏ = −v sin θ
            return S
        return bad
    _break(monkeypatch, "null_space", wrap)
    _fails(robot, "J S = 0")


def test_rank_deficient_null_space_fails(dongxu, monkeypatch):
    def wrap(orig):
        def bad(self, q):
            S = orig(self, q)
            S[:, 1] = S[:, 0]
            return S
        return bad
    _break(monkeypatch, "null_space", wrap)
    assert _result(mmrbd.check_robot(dongxu, samples=2), "J S = 0").passed
    _fails(dongxu, "S spans null(J)")


def test_wrong_sign_null_space_dot_fails(dongxu, monkeypatch):
    _break(monkeypatch, "null_space_dot", lambda orig: lambda self, q, nu: -orig(self, q, nu))
    _fails(dongxu, "Ṡ = dS/dt")


@pytest.mark.parametrize("name", ["dongxu", "carlike", "rigatos"])
def test_wrong_reduced_acceleration_fails(request, name, monkeypatch):
    """ν̇ with the gravity term's sign flipped."""
    robot = request.getfixturevalue(name)

    def bad(robot, q, nu, tau, f=None, ws=None):
        r = red.reduced_dynamics(robot, q, nu)
        return np.linalg.solve(r.M, r.B @ tau - r.C @ nu + r.G)
    monkeypatch.setattr(red, "reduced_acceleration", bad)
    _fails(robot, "reduced ν̇ = KKT solution")


def test_reduced_acceleration_without_mSdot_fails(dongxu, monkeypatch):
    """ν̇ without the Sᵀ M Ṡ ν term of C̄ (the commonest slip in a hand derivation)."""
    def bad(robot, q, nu, tau, f=None, ws=None):
        r = red.reduced_dynamics(robot, q, nu)
        Cbar = r.S.T @ robot.coriolis_matrix(q, r.S @ nu) @ r.S
        return np.linalg.solve(r.M, r.B @ tau - Cbar @ nu - r.G)
    monkeypatch.setattr(red, "reduced_acceleration", bad)
    _fails(dongxu, "reduced ν̇ = KKT solution")


def test_wrong_sign_constraint_force_fails(dongxu, monkeypatch):
    orig = red.constraint_force
    monkeypatch.setattr(red, "constraint_force", lambda *a, **k: -orig(*a, **k))
    _fails(dongxu, "constraint force λ = KKT multiplier")


def test_energy_not_matching_the_dynamics_fails(dongxu, monkeypatch):
    """An energy function off by 1 % in T (e.g. a wrong inertia in it) drifts along the run."""
    def wrap(orig):
        return lambda self, q, v, ws=None: orig(self, q, v) + 0.01 * self.kinetic_energy(q, v)
    _break(monkeypatch, "energy", wrap)
    _fails(dongxu, "energy conserved, unforced")


@pytest.mark.parametrize("dd", [
    mmrbd.DifferentialDrive(0.1, 0.3, wheel_names=("wheel_right", "wheel_left")),  # b is 0.25
    mmrbd.DifferentialDrive(0.1, 0.25, axle_midpoint=(0.05, 0.0),  # O is on the axle at x = 0
                            wheel_names=("wheel_right", "wheel_left")),
    mmrbd.DifferentialDrive(0.1, 0.25, axle_midpoint=(0.0, 0.02),  # O is midway, y = 0
                            wheel_names=("wheel_right", "wheel_left")),
])
def test_base_model_not_matching_the_wheels_fails(dd):
    """A hand-written base model with a wrong half-track or no-slip point: the other checks pass
    (the model is self-consistent), the wheel check does not. (The radius is the base model's:
    the URDF's wheel geometry is not authoritative.)"""
    robot = mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=urdf_path("dongxu_arm.urdf"),
                             mount="arm_mount", base_model=dd, geometry=False)
    report = mmrbd.check_robot(robot, samples=2)
    assert [c.name for c in report.failed] == ["base model = URDF wheels"], report.format()
    right = mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=urdf_path("dongxu_arm.urdf"),
                             mount="arm_mount", geometry=False)
    assert mmrbd.check_robot(right, samples=2).ok


def test_non_physical_inertia_fails(gpi):
    composed = copy.deepcopy(gpi.composed)
    (link,) = [lk for lk in composed.robot.links if lk.name == "link1"]
    link.inertial.inertia = np.diag([0.01, 0.01, 0.03])  # I3 > I1 + I2 by 0.01 kg m²
    bad = mmrbd.Robot(gpi.model, gpi.base_model, composed, passive=gpi.passive, name="bad")
    res = _fails(bad, "link inertias physical", samples=1)
    assert res.value == pytest.approx(0.01) and "'link1'" in res.detail


def test_a_check_that_raises_is_a_failure(dongxu, monkeypatch):
    def boom(self, q):
        raise np.linalg.LinAlgError("singular")
    monkeypatch.setattr(mmrbd.Robot, "constraint_jacobian", boom)
    res = _fails(dongxu, "J S = 0")
    assert np.isnan(res.value) and "LinAlgError: singular" in res.detail


# ---------------------------------------------------------------------------- random robots


@settings(max_examples=int(os.environ.get("MMRBD_HYPOTHESIS_EXAMPLES", "10")), deadline=None,
          derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(random_robots())
def test_check_passes_on_random_robots(sample):
    """No false alarm on random serial and branched arms on random bases (test_random_robots)."""
    robot = sample[0]
    report = mmrbd.check_robot(robot, samples=2, energy_duration=0.5)
    assert report.ok, report.format()


_DX_WHEELS = ("wheel_right", "wheel_left")



def _assert_wheel_verdict(robot, what, details):
    """The wheel check on ``robot``: its detail names each of ``details``; a "recognised"
    model passes everything at 1e-3 of the limit, a broken one fails only the wheel check, by
    more than 1e6 × the limit."""
    report = mmrbd.check_robot(robot, samples=2)
    res = _result(report, "base model = URDF wheels")
    assert all(d in res.detail for d in details), res.detail
    if what == "recognised":
        assert report.ok, report.format()
        assert res.value < 1e-3 * res.limit
    else:
        assert [c.name for c in report.failed] == ["base model = URDF wheels"], report.format()
        assert res.value > 1e6 * res.limit

@pytest.mark.parametrize(("dd", "what"), [
    (None, "recognised"),
    (mmrbd.DifferentialDrive(0.12, 0.25, wheel_names=_DX_WHEELS), "R"),  # the cylinder's is 0.1
    (mmrbd.DifferentialDrive(0.1, 0.3, wheel_names=_DX_WHEELS), "b"),
    (mmrbd.DifferentialDrive(0.1, 0.25, axle_midpoint=(0.05, 0.0), wheel_names=_DX_WHEELS),
     "O"),
])
def test_wheel_coordinates_checked_against_the_urdf_wheels(dd, what):
    """wheels="coordinates": the wheels' contact points (R_urdf, the cylinder's radius, below
    the centres) must not slip under q̇ = S ν. A wrong radius, half-track or no-slip point keeps
    the model self-consistent (every other check passes) but fails this one by far."""
    robot = mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=urdf_path("dongxu_arm.urdf"),
                             mount="arm_mount", base_model=dd, geometry=False,
                             wheels="coordinates")
    assert isinstance(robot.base_model, mmrbd.DifferentialDriveWheels)
    _assert_wheel_verdict(robot, what, ("contact-point slip", "R_urdf = 0.1, 0.1 m"))


@pytest.mark.parametrize("what", ["R", "a", "b", "order"])
def test_mecanum_base_checked_against_the_urdf_wheels(what):
    """A hand-written Mecanum for examples/robots/mecanum_base.urdf with one thing wrong (the
    radius, half-length or half-width, or the wheels named in another order): only the wheel
    check fails. (The roller angle is the model's: a URDF has no rollers.)"""
    from mmrbd.scenarios.mecanum import MECANUM_URDF

    good = dict(wheel_radius=0.1, half_length=0.25, half_width=0.25)
    names = ("wheel_front_left", "wheel_front_right", "wheel_rear_right", "wheel_rear_left")
    bad = {"R": dict(wheel_radius=0.12), "a": dict(half_length=0.3), "b": dict(half_width=0.2),
           "order": dict(wheel_names=names[1:] + names[:1])}[what]
    robot = mmrbd.load_robot(base=MECANUM_URDF, base_model=mmrbd.Mecanum(**{**good, **bad}),
                             geometry=False)
    report = mmrbd.check_robot(robot, samples=2)
    res = _result(report, "base model = URDF wheels")
    assert res.detail.startswith("mecanum: B vs wheel forces")
    assert [c.name for c in report.failed] == ["base model = URDF wheels"], report.format()
    assert res.value > 1e6 * res.limit
    right = mmrbd.load_robot(base=MECANUM_URDF, base_model=mmrbd.Mecanum(**good), geometry=False)
    assert _result(mmrbd.check_robot(right, samples=2), "base model = URDF wheels").value < 1e-12


def test_mimic_note_says_whether_enforced(erd):
    kw = dict(base=urdf_path("dongxu_base.urdf"), arm=erd / "panda_description/urdf/panda.urdf",
              mount="arm_mount", geometry=False)
    rule = "panda_finger_joint2 = 1 × panda_finger_joint1 + 0"
    free = "\n".join(chk.robot_notes(mmrbd.load_robot(**kw)))
    tied = "\n".join(chk.robot_notes(mmrbd.load_robot(**kw, mimic=True)))
    assert f"not enforced: load with mimic=True to enforce them): {rule}" in free
    assert "mimic joints (enforced through S" in tied and rule in tied
    assert "not enforced" not in tied


_CASTER_BASE = Path(__file__).resolve().parents[1] / "examples" / "robots" / "caster_base.urdf"


@pytest.mark.parametrize(("change", "what"), [
    ({}, "recognised"),
    ({"trail": 0.044}, "trail"),  # the URDF's is 0.04 (the fork's wheel at x = −0.04)
    ({"wheel_radius": 0.055}, "r"),  # the cylinder's is 0.05
    ({"wheel_sign": -1.0}, "sign"),  # the left caster wheel's axis is +y
    ({"pivot": (-0.2, 0.16)}, "pivot"),  # the swivel is at y = 0.15
])
def test_kinematic_casters_checked_against_the_urdf_wheels(change, what):
    """casters="kinematic": each caster wheel's contact point (r_urdf, its cylinder's radius,
    below the centre) must not slip under q̇ = S ν. A SwivelCaster with a wrong trail, radius,
    wheel sign or pivot keeps the model self-consistent (every other check passes) but fails
    this one by far."""
    import dataclasses

    right = mmrbd.load_robot(base=_CASTER_BASE, casters="kinematic", geometry=False)
    base = right.base_model
    assert isinstance(base, mmrbd.DifferentialDriveCasters)
    left = base.casters[0]
    assert left.wheel_name == "caster_left_wheel"
    model = dataclasses.replace(base, casters=(dataclasses.replace(left, **change),
                                               *base.casters[1:]))
    robot = mmrbd.load_robot(base=_CASTER_BASE, casters="kinematic", geometry=False,
                             base_model=model)
    _assert_wheel_verdict(robot, what, ("caster contact-point slip", "r_urdf = 0.05, 0.05 m"))
