"""Physics self-checks on a robot: ``check_robot(robot)`` → a :class:`CheckReport`.

Each check compares one of mmrbd's model quantities with an independent reference, at random
states (q within the joint limits, random ν, random τ), and reports one number against a limit
set a priori (loose enough for rounding on real URDFs, tight enough to catch a wrong sign):

====================================  =====================================================  ======
check                                 value (max over the samples)                           limit
====================================  =====================================================  ======
M symmetric, = RNEA columns           max(‖M − Mᵀ‖, ‖M − M_rnea‖) / ‖M‖ (Frobenius), with    1e-10
                                      M_rnea e_i = RNEA(q, 0, e_i) − RNEA(q, 0, 0)
M positive definite                   condition number λmax(M)/λmin(M) (∞ when λmin ≤ 0)     1e12
Ṁ − 2C skew                           ‖(Ṁ − 2C) + (Ṁ − 2C)ᵀ‖ / (‖M‖ ‖q̇‖∞), Ṁ by central     1e-6
                                      differences of M along a random q̇
C q̇ = Coriolis force (RNEA)           ‖C q̇ − (RNEA(q, q̇, 0) − G)‖ / (‖M‖ ‖q̇‖∞²)              1e-9
J S = 0                               ‖J S‖ / (‖J‖ ‖S‖)                                      1e-12
S spans null(J)                       condition number of [S/‖S‖, Jᵀ/‖J‖] (nv × nv)          1e8
Ṡ = dS/dt                             ‖Ṡ − (S(q + h q̇) − S(q − h q̇))/2h‖ / (‖S‖ ‖q̇‖∞)        1e-6
base model = URDF wheels              differential drive with URDF wheels: ‖B_w − J_wᵀ        1e-9
                                      (cos θ, sin θ, 0)/R‖ / ‖·‖ per wheel (J_w the wheel
                                      centre's Jacobian; checks b and O, R is the model's),
                                      and the wheel centres' velocity along their axles /
                                      their speed. wheels="coordinates": the contact point's
                                      velocity v_c + ω_w × (0, 0, −R_urdf) / max(‖v_c‖,
                                      R_urdf ‖ω_w‖) (Pinocchio's wheel-frame velocity, spin
                                      included; R_urdf the wheel link's cylinder: checks R, b,
                                      O, signs) and Sᵀ B_w vs Sᵀ J_wᵀ (cos θ, sin θ, 0)/R.
                                      casters="kinematic": the drive's check, and each caster
                                      wheel's contact point (r_urdf below its centre) as for
                                      wheel coordinates: checks pivot, trail, r, sign.
                                      Mecanum: ‖B_i − J_iᵀ (d_i + tan γ_i z × d_i)/R‖ / ‖·‖,
                                      d_i = R(θ)(axis_i × z) (positions, headings, senses;
                                      γ is the model's) and |R − R_urdf| / R_urdf
                                      (0 when not applicable)
reduced ν̇ = KKT solution              ‖q̈ − q̈_kkt‖_M / ‖q̈_kkt‖_M, q̈ = S ν̇ + Ṡ ν               1e-8
constraint force λ = KKT multiplier   ‖λ − λ_kkt‖ / ‖λ_kkt‖                                  1e-7
energy conserved, unforced            max_t |E(t) − E(0)| / max_t T(t) over a short run      1e-6
link inertias physical                worst violation of λ_i ≥ 0, triangle inequality [kg m²] 1e-6
====================================  =====================================================  ======

The KKT reference solves, with Pinocchio's M (CRBA) and h = nonLinearEffects + K(q − q_rest)
+ D q̇, and J̇ q̇ by central differences of J along q̇ (independent of S, Ṡ and mmrbd.reduced):

    [[M, Jᵀ], [J, 0]] [q̈; −λ] = [B τ − h; −J̇ q̇]

The energy run is :func:`mmrbd.simulate` with zero input, no friction and the passive joints'
**damping set to zero** (springs kept): the energy E = T + V (robot.energy) of the remaining
conservative system must stay constant; the ideal rolling constraint does no work.

Notes (not failures): total and per-link masses, inertias near the physical limits (triangle
inequality nearly tight, a tiny principal moment), inputs without an effort limit, unactuated
joints, locked wheels, mimic joints (enforced with mimic=True, or not), URDF joint
damping/friction (not modelled).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from . import reduced as _reduced
from ._checks import FloatArray
from .bases import DifferentialDrive, DifferentialDriveCasters, DifferentialDriveWheels, Mecanum
from .compose import urdf_wheel_radius
from .contact import ContactDrive
from .errors import ConfigurationError, SimulationError
from .joint_states import joint_names, locked_axis
from .robot import PassiveJoint, Robot, Workspace
from .simulate import simulate

__all__ = ["LIMITS", "CheckReport", "CheckResult", "check_robot", "conservative", "robot_notes",
           "sample_configuration"]

_FD_STEP = 1e-5  # central-difference step [m or rad] along a unit-∞-norm direction


@dataclass(frozen=True)
class CheckResult:
    """One self-check: ``passed`` is ``value ≤ limit`` (and the check could be computed).

    Attributes:
        name: what is checked.
        value: the measured number (dimensionless unless ``detail`` says otherwise).
        limit: the a-priori bound the value must not exceed.
        passed: the verdict.
        detail: how the number was obtained, or why the check failed.
    """

    name: str
    value: float
    limit: float
    passed: bool
    detail: str


@dataclass(frozen=True)
class CheckReport:
    """The result of :func:`check_robot`: the checks with their verdicts, and notes."""

    robot_name: str
    checks: list[CheckResult] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    samples: int = 0
    seed: int = 0

    @property
    def ok(self) -> bool:
        """True when every check passed."""
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> list[CheckResult]:
        """The checks that failed."""
        return [c for c in self.checks if not c.passed]

    def as_dict(self) -> dict[str, Any]:
        """The report as JSON-serialisable data (a non-finite value becomes None)."""
        def num(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {
            "robot": self.robot_name, "ok": self.ok, "samples": self.samples, "seed": self.seed,
            "checks": [{"name": c.name, "value": num(c.value), "limit": c.limit,
                        "passed": c.passed, "detail": c.detail} for c in self.checks],
            "notes": list(self.notes),
        }

    def format(self) -> str:
        """A human-readable report: one line per check, then the notes and the verdict."""
        width = max((len(c.name) for c in self.checks), default=10)
        lines = [f"mmrbd check: robot {self.robot_name!r}, {self.samples} random states, "
                 f"seed {self.seed}"]
        for c in self.checks:
            verdict = "PASS" if c.passed else "FAIL"
            lines.append(f"  [{verdict}] {c.name:<{width}}  {c.value:9.2e} ≤ {c.limit:7.1e}"
                         f"   {c.detail}")
        if self.notes:
            lines.append("notes:")
            lines += [f"  - {n}" for n in self.notes]
        n_bad = len(self.failed)
        lines.append(f"all {len(self.checks)} checks pass" if n_bad == 0
                     else f"{n_bad} of {len(self.checks)} checks FAILED: "
                          + ", ".join(c.name for c in self.failed))
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# sampling


@dataclass(frozen=True)
class _State:
    q: FloatArray
    nu: FloatArray
    v: FloatArray  # a random q̇ (not necessarily feasible), unit ∞-norm
    tau: FloatArray


def sample_configuration(robot: Robot, rng: np.random.Generator) -> FloatArray:
    """A random q (nq,) within the joint limits: uniform on finite limits, base x, y in
    [−3, 3] m, unbounded angles in [−π, π], a car-like steering angle in [−1, 1] rad."""
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    q = np.empty(robot.nq)
    for i in range(robot.nq):
        a, b = float(lo[i]), float(hi[i])
        if math.isfinite(a) and math.isfinite(b):
            q[i] = rng.uniform(a, b)
        else:
            q[i] = rng.uniform(-3.0, 3.0) if i < 2 else rng.uniform(-np.pi, np.pi)
    if robot.n_base == 4:
        q[3] = rng.uniform(-1.0, 1.0)
    return q


def _states(robot: Robot, samples: int, seed: int) -> list[_State]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(samples):
        q = sample_configuration(robot, rng)
        nu = 0.5 * rng.standard_normal(robot.n_reduced)
        v = rng.standard_normal(robot.nv)
        out.append(_State(q, nu, v / np.max(np.abs(v)), rng.standard_normal(robot.n_inputs)))
    return out


def _fd(fun: Callable[[FloatArray], FloatArray], q: FloatArray, qd: FloatArray) -> FloatArray:
    """d/dt fun(q) along q̇ by central differences (step _FD_STEP in ∞-norm)."""
    scale = float(np.max(np.abs(qd)))
    if scale == 0.0:
        return np.zeros_like(fun(q))
    h = _FD_STEP / scale
    return (fun(q + h * qd) - fun(q - h * qd)) / (2.0 * h)


def _norm(a: Any) -> float:
    return float(np.linalg.norm(a))


# --------------------------------------------------------------------------------------------
# the checks: each returns (value, detail)


def _mass_symmetric(robot: Robot, states: list[_State]) -> tuple[float, str]:
    ws = robot.workspace()
    model, data = robot.model, ws.data
    worst = 0.0
    for s in states:
        M = robot.mass_matrix(s.q, ws)
        zero = np.zeros(robot.nv)
        g = pin.rnea(model, data, s.q, zero, zero).copy()
        cols = [pin.rnea(model, data, s.q, zero, e) - g for e in np.eye(robot.nv)]
        M_rnea = np.column_stack(cols)
        worst = max(worst, _norm(M - M.T) / _norm(M), _norm(M - M_rnea) / _norm(M))
    return worst, "robot.mass_matrix vs its transpose and RNEA columns"


def _mass_definite(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst, lam_min, ws = 1.0, math.inf, robot.workspace()
    for s in states:
        M = robot.mass_matrix(s.q, ws)
        lam = np.linalg.eigvalsh(0.5 * (M + M.T))
        lam_min = min(lam_min, float(lam[0]))
        worst = max(worst, float(lam[-1] / lam[0]) if lam[0] > 0 else math.inf)
    return worst, f"condition number; smallest eigenvalue {lam_min:.3g}"


def _skew(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst, ws = 0.0, robot.workspace()
    for s in states:
        Mdot = _fd(lambda q: robot.mass_matrix(q, ws), s.q, s.v)
        A = Mdot - 2.0 * robot.coriolis_matrix(s.q, s.v, ws)
        worst = max(worst, _norm(A + A.T) / _norm(robot.mass_matrix(s.q, ws)))
    return worst, "Ṁ by central differences along a random q̇ (‖q̇‖∞ = 1)"


def _coriolis_force(robot: Robot, states: list[_State]) -> tuple[float, str]:
    ws = robot.workspace()
    model, data = robot.model, ws.data
    worst = 0.0
    for s in states:
        ref = pin.nonLinearEffects(model, data, s.q, s.v) - pin.computeGeneralizedGravity(
            model, data, s.q)
        err = robot.coriolis_matrix(s.q, s.v, ws) @ s.v - ref
        worst = max(worst, _norm(err) / _norm(robot.mass_matrix(s.q, ws)))
    return worst, "vs Pinocchio's nonLinearEffects − gravity (catches a transposed C)"


def _null_space(robot: Robot, states: list[_State]) -> tuple[float, str]:
    if robot.base_model.n_constraints == 0:
        return 0.0, "no constraint (holonomic base)"
    worst = 0.0
    for s in states:
        J, S = robot.constraint_jacobian(s.q), robot.null_space(s.q)
        worst = max(worst, _norm(J @ S) / (_norm(J) * _norm(S)))
    return worst, f"{robot.base_model.n_constraints} constraint(s), m = {robot.n_reduced}"


def _spans(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst = 1.0
    for s in states:
        J, S = robot.constraint_jacobian(s.q), robot.null_space(s.q)
        if S.shape != (robot.nv, robot.nv - J.shape[0]):
            return math.inf, f"S has shape {S.shape}, expected {(robot.nv, robot.nv - J.shape[0])}"
        blocks = [S / _norm(S)] + ([J.T / _norm(J)] if J.size else [])
        worst = max(worst, float(np.linalg.cond(np.hstack(blocks))))
    return worst, "S full column rank and, with Jᵀ, spanning R^nv"


def _sdot(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst = 0.0
    for s in states:
        qd = robot.velocity(s.q, s.nu)
        ref = _fd(robot.null_space, s.q, qd)
        err = robot.null_space_dot(s.q, s.nu) - ref
        worst = max(worst, _norm(err) / (_norm(robot.null_space(s.q)) * max(
            float(np.max(np.abs(qd))), 1e-300)))
    return worst, "central differences of S along q̇ = S ν"


def _wheels(robot: Robot, states: list[_State]) -> tuple[float, str]:
    """The base model against its URDF wheels (module docstring), per kind of base."""
    base = robot.base_model
    locked = all(w in robot.composed.locked_wheels for w in getattr(base, "wheel_names", ("",)))
    if isinstance(base, DifferentialDriveWheels):
        return _rolling_wheels(robot, states)
    if isinstance(base, DifferentialDriveCasters) and locked:
        drive, drive_detail = _locked_drive(robot, states)
        casters, caster_detail = _caster_contacts(robot, states)
        return max(drive, casters), f"{drive_detail}; {caster_detail}"
    if isinstance(base, DifferentialDrive) and locked:
        return _locked_drive(robot, states)
    if isinstance(base, Mecanum) and locked:
        return _mecanum_wheels(robot, states)
    return 0.0, "not checked: no URDF wheel joints known for this base model"


def _wheel_jacobians(robot: Robot, ws: Workspace, q: FloatArray,
                     wheels: Sequence[str]) -> list[FloatArray]:
    """Each wheel joint frame's (6, nv) Jacobian at q, LOCAL_WORLD_ALIGNED (linear: the wheel
    centre's velocity; angular: the wheel's angular velocity, spin included)."""
    model, data = robot.model, ws.data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    return [pin.getFrameJacobian(model, data, robot.frame_id(w), pin.LOCAL_WORLD_ALIGNED)
            for w in wheels]


def _turn(theta: float, a: FloatArray) -> FloatArray:
    """A base-frame vector in the world frame (a turn by θ about z)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([c * a[0] - s * a[1], s * a[0] + c * a[1], a[2]])


def _locked_drive(robot: Robot, states: list[_State]) -> tuple[float, str]:
    """A differential drive against its URDF wheels: B's wheel columns are the virtual work of a
    forward force τ/R at each wheel centre, J_wᵀ (cos θ, sin θ, 0)/R (this checks b and O; R is
    the base model's own); and q̇ = S ν moves no wheel centre along its axle (O on the axle)."""
    base = robot.base_model
    assert isinstance(base, DifferentialDrive)
    ws = robot.workspace()
    axes = [locked_axis(robot, w) for w in base.wheel_names]
    worst_b = worst_slip = 0.0
    for s in states:
        qd = robot.velocity(s.q, s.nu)
        B = robot.input_matrix(s.q)
        forward = _turn(s.q[2], np.array([1.0, 0.0, 0.0]))
        jacs = _wheel_jacobians(robot, ws, s.q, base.wheel_names)
        for col, (J, a) in enumerate(zip(jacs, axes)):
            ref = J[:3].T @ forward / base.wheel_radius
            worst_b = max(worst_b, _norm(B[:, col] - ref) / _norm(ref))
            vel = J[:3] @ qd
            worst_slip = max(worst_slip, abs(float(vel @ _turn(s.q[2], a)))
                             / max(_norm(vel), 1e-300))
    wheels = ", ".join(base.wheel_names)
    return max(worst_b, worst_slip), (f"B vs wheel forces {worst_b:.1e}, lateral slip of the "
                                      f"wheel centres {worst_slip:.1e} ({wheels})")


def _urdf_radius(robot: Robot, wheel: str, model_radius: float) -> tuple[float, str]:
    """The wheel link's cylinder/sphere radius [m] from the URDF, or the model's (and a word)."""
    r = urdf_wheel_radius(robot.composed.robot, wheel)
    return (model_radius, " (no URDF radius: the model's)") if r is None else (r, "")


def _contact_slip(J: FloatArray, qd: FloatArray, r: float) -> float:
    """The relative velocity of a wheel's material contact point, r [m] below its centre:
    ‖v + ω × (0, 0, −r)‖ / max(‖v‖, r ‖ω‖) [-] (v, ω = J q̇: the wheel frame's (6, nv) Jacobian,
    LOCAL_WORLD_ALIGNED, spin included); 0 for a wheel that rolls without slipping."""
    v, w = J[:3] @ qd, J[3:] @ qd
    contact = v + np.cross(w, [0.0, 0.0, -r])
    return _norm(contact) / max(_norm(v), r * _norm(w), 1e-300)


def _caster_contacts(robot: Robot, states: list[_State]) -> tuple[float, str]:
    """Kinematic casters: each caster wheel's contact point, r_urdf (its link's cylinder) below
    its centre, does not move under q̇ = S ν (:func:`_contact_slip`; checks each SwivelCaster's
    pivot, trail, radius and wheel sign against the URDF)."""
    base = robot.base_model
    assert isinstance(base, DifferentialDriveCasters)
    ws = robot.workspace()
    wheels = [c.wheel_name for c in base.casters]
    radii = [_urdf_radius(robot, c.wheel_name, c.wheel_radius) for c in base.casters]
    worst = 0.0
    for s in states:
        qd = robot.velocity(s.q, s.nu)
        for J, (r, _) in zip(_wheel_jacobians(robot, ws, s.q, wheels), radii):
            worst = max(worst, _contact_slip(J, qd, r))
    note = "".join(sorted({n for _, n in radii}))
    return worst, (f"caster contact-point slip {worst:.1e} (r_urdf = "
                   f"{', '.join(f'{r:g}' for r, _ in radii)} m{note}; {', '.join(wheels)})")


def _rolling_wheels(robot: Robot, states: list[_State]) -> tuple[float, str]:
    """Wheel angles as coordinates: the contact point of each wheel, R_urdf below its centre,
    does not move under q̇ = S ν, v_c + ω × (0, 0, −R_urdf) = 0 (Pinocchio's wheel-frame
    velocity, spin included; R_urdf the wheel link's cylinder: checks R, b, O and the signs),
    and Sᵀ B's wheel columns are Sᵀ J_wᵀ (cos θ, sin θ, 0)/R, a forward force τ/R at the centre."""
    base = robot.base_model
    assert isinstance(base, DifferentialDriveWheels)
    ws = robot.workspace()
    radii = [_urdf_radius(robot, w, base.wheel_radius) for w in base.wheel_names]
    worst_b = worst_slip = 0.0
    for s in states:
        qd, S, B = robot.velocity(s.q, s.nu), robot.null_space(s.q), robot.input_matrix(s.q)
        forward = _turn(s.q[2], np.array([1.0, 0.0, 0.0]))
        jacs = _wheel_jacobians(robot, ws, s.q, base.wheel_names)
        for col, (J, (r, _)) in enumerate(zip(jacs, radii)):
            ref = S.T @ J[:3].T @ forward / base.wheel_radius
            worst_b = max(worst_b, _norm(S.T @ B[:, col] - ref) / _norm(ref))
            worst_slip = max(worst_slip, _contact_slip(J, qd, r))
    note = "".join(sorted({n for _, n in radii}))
    return max(worst_b, worst_slip), (
        f"wheel coordinates: contact-point slip {worst_slip:.1e} (R_urdf = "
        f"{', '.join(f'{r:g}' for r, _ in radii)} m{note}), reduced B vs wheel forces "
        f"{worst_b:.1e} ({', '.join(base.wheel_names)})")


def _mecanum_wheels(robot: Robot, states: list[_State]) -> tuple[float, str]:
    """A mecanum/omni base against its URDF wheels: B's column i is the virtual work of wheel i,
    J_iᵀ (d_i + tan γ_i n_i)/R with d_i = axis × z (the rolling direction of the URDF axis) and
    n_i = z × d_i at the wheel centre (Modern Robotics (13.5); checks positions, headings and
    senses; γ is the model's, a URDF has no rollers); and R against the wheel links' radius."""
    base = robot.base_model
    assert isinstance(base, Mecanum)
    ws = robot.workspace()
    axes = [locked_axis(robot, w.name) for w in base.wheels]
    radii = [_urdf_radius(robot, w.name, base.wheel_radius) for w in base.wheels]
    worst_r = max(abs(base.wheel_radius - r) / r for r, _ in radii)
    worst_b = 0.0
    z = np.array([0.0, 0.0, 1.0])
    for s in states:
        B = robot.input_matrix(s.q)
        jacs = _wheel_jacobians(robot, ws, s.q, base.wheel_names)
        for col, (J, a, w) in enumerate(zip(jacs, axes, base.wheels)):
            d = _turn(s.q[2], np.cross(a, z))
            ref = J[:3].T @ (d + math.tan(w.roller_angle) * np.cross(z, d)) / base.wheel_radius
            worst_b = max(worst_b, _norm(B[:, col] - ref) / _norm(ref))
    note = "".join(sorted({n for _, n in radii}))
    return max(worst_b, worst_r), (
        f"mecanum: B vs wheel forces {worst_b:.1e}, |R − R_urdf|/R_urdf {worst_r:.1e}{note} "
        f"({', '.join(base.wheel_names)})")


def _kkt(robot: Robot, s: _State, ws: Workspace) -> tuple[FloatArray, FloatArray]:
    """(q̈, λ) from the constrained equations of motion, by the KKT system (module docstring)."""
    model, data = robot.model, ws.data
    q, qd = s.q, robot.velocity(s.q, s.nu)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nonLinearEffects(model, data, q, qd) + robot.spring_forces(q) \
        - robot.damping_forces(qd)
    J = robot.constraint_jacobian(q)
    k = J.shape[0]
    Jdot_qd = _fd(robot.constraint_jacobian, q, qd) @ qd
    K = np.block([[M, J.T], [J, np.zeros((k, k))]])
    rhs = np.concatenate((robot.input_matrix(q) @ s.tau - h, -Jdot_qd))
    sol = np.linalg.solve(K, rhs)
    return sol[: robot.nv], -sol[robot.nv:]


def _reduced_kkt(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst, ws = 0.0, robot.workspace()
    for s in states:
        qdd_ref, _ = _kkt(robot, s, ws)
        nud = _reduced.reduced_acceleration(robot, s.q, s.nu, s.tau, ws=ws)
        qdd = robot.null_space(s.q) @ nud + robot.null_space_dot(s.q, s.nu) @ s.nu
        M = robot.mass_matrix(s.q, ws)
        e = qdd - qdd_ref
        err, ref = float(e @ M @ e), float(qdd_ref @ M @ qdd_ref)
        worst = max(worst, math.sqrt(max(err, 0.0) / max(ref, 1e-300)))
    what = "mmrbd.reduced_acceleration vs [[M, Jᵀ], [J, 0]] with Pinocchio's M, h"
    if isinstance(robot.base_model, ContactDrive):
        what += (" (wheels=\"contact\": both without the ground friction, which only "
                 "simulate applies)")
    return worst, what


def _multiplier(robot: Robot, states: list[_State]) -> tuple[float, str]:
    if robot.base_model.n_constraints == 0:
        return 0.0, "no constraint (holonomic base)"
    worst, ws = 0.0, robot.workspace()
    for s in states:
        _, lam_ref = _kkt(robot, s, ws)
        lam = _reduced.constraint_force(robot, s.q, s.nu, s.tau, ws=ws)
        worst = max(worst, _norm(lam - lam_ref) / max(_norm(lam_ref), 1e-300))
    return worst, "mmrbd.constraint_force vs the KKT multiplier"


def conservative(robot: Robot) -> Robot:
    """``robot`` with every passive joint's damping set to zero (springs kept)."""
    damped = {n: PassiveJoint(p.stiffness, p.rest, 0.0)
              for n, p in robot.passive.items() if p.damping != 0.0}
    return robot.with_passive(damped) if damped else robot


def _drift(plant: Robot, q0: FloatArray, nu0: FloatArray, duration: float,
           dt: float) -> tuple[float, float]:
    """(max_t |E(t) − E(0)| [J], max_t T(t) [J]) of an unforced run of ``plant``."""
    zero = np.zeros(plant.n_inputs)
    res = simulate(plant, lambda t, q, nu: zero, q0, nu0, duration, dt,
                   record_every=max(1, round(0.01 / dt)), progress=False)
    E: list[float] = []
    T: list[float] = []
    ws = plant.workspace()
    for q, nu in zip(res.q, res.nu):
        v = plant.velocity(q, nu)
        T.append(plant.kinetic_energy(q, v, ws))
        E.append(plant.energy(q, v, ws))
    return float(np.max(np.abs(np.array(E) - E[0]))), float(np.max(T))


def _energy(robot: Robot, seed: int, duration: float, dt: float) -> tuple[float, str]:
    """Relative energy drift. A run over the limit, or one that diverges, is repeated once at
    dt/4 (RK4's energy error then falls ~256×, a non-conservative model term does not), and that
    run is reported. Not checked on a wheels="contact" robot: its ground friction (applied by
    simulate) dissipates energy by design (tests/test_contact.py checks the friction work)."""
    if isinstance(robot.base_model, ContactDrive):
        return 0.0, ("not checked: wheels=\"contact\" ground friction dissipates energy "
                     "(simulate applies it; mmrbd.contact_report gives the slip)")
    plant = conservative(robot)
    rng = np.random.default_rng(seed + 1)
    q0 = sample_configuration(plant, rng)
    nu0 = 0.5 * rng.standard_normal(plant.n_reduced)
    step = dt
    try:
        drift, t_max = _drift(plant, q0, nu0, duration, step)
        retry = drift > LIMITS["energy conserved, unforced"] * max(t_max, 1e-300)
    except SimulationError:
        retry = True
    if retry:
        step = dt / 4
        drift, t_max = _drift(plant, q0, nu0, duration, step)
    what = "damping zeroed, " if plant is not robot else ""
    return drift / max(t_max, 1e-300), (
        f"{duration:g} s at dt = {step:g} s, zero input, {what}"
        f"|ΔE| = {drift:.2e} J, max T = {t_max:.3g} J")


def _inertia_violation(robot: Robot) -> tuple[float, str]:
    worst, where = 0.0, "none"
    for name, mass, lam in _link_inertias(robot):
        bad = max(-mass, -lam[0], lam[2] - lam[0] - lam[1])
        if bad > worst:
            worst, where = bad, name
    return worst, f"kg m², worst link {where!r} (loader tolerance 1e-6 kg m²)"


# --------------------------------------------------------------------------------------------
# notes


def _link_inertias(robot: Robot) -> Iterator[tuple[str, float, FloatArray]]:
    """(link name, mass [kg], sorted principal moments [kg m²]) of the URDF links."""
    for link in robot.composed.robot.links:
        inertial = link.inertial
        if inertial is None or inertial.inertia is None:
            continue
        I3 = np.asarray(inertial.inertia, dtype=float)
        yield link.name, float(inertial.mass or 0.0), np.linalg.eigvalsh(0.5 * (I3 + I3.T))


def _inertia_note(robot: Robot) -> list[str]:
    near = []
    for name, mass, lam in _link_inertias(robot):
        if mass <= 0.0 or lam[2] <= 0.0:
            continue
        if lam[0] < 1e-3 * lam[2]:
            near.append(f"{name} (principal moments {lam[0]:.2g}, {lam[1]:.2g}, {lam[2]:.2g})")
        elif lam[0] + lam[1] - lam[2] < 1e-3 * lam[2]:
            near.append(f"{name} (I1 + I2 − I3 = {lam[0] + lam[1] - lam[2]:.2g} kg m²)")
    return (["inertias near the physical limit (a rod, a plate, or a placeholder?): "
             + "; ".join(near)] if near else [])


def _joint_notes(robot: Robot) -> list[str]:
    notes = []
    if robot.passive:
        notes.append("unactuated (passive) joints: " + ", ".join(
            f"{n} (K = {p.stiffness:g}, rest = {p.rest:g}, D = {p.damping:g})"
            for n, p in robot.passive.items()))
    else:
        notes.append("unactuated joints: none")
    if robot.composed.locked_wheels:
        notes.append(f"locked wheel joints (rigid with the base, spin inertia not modelled): "
                     f"{list(robot.composed.locked_wheels)}")
    names = joint_names(robot)
    for enforced, what in ((False, "independent coordinates in mmrbd, not enforced: load with "
                                   "mimic=True to enforce them"),
                           (True, "enforced through S, mimic=True: the follower's rate is "
                                  "multiplier × its leader's; q keeps the offset when q0 does")):
        rules = [f"{n} = {mult:g} × {leader} + {offset:g}"
                 for n, (leader, mult, offset) in names.mimic.items()
                 if (n in names.enforced) == enforced]
        if rules:
            notes.append(f"mimic joints ({what}): " + "; ".join(rules))
    dyn = [j.name for j in robot.composed.robot.joints
           if j.type != "fixed" and j.dynamics is not None
           and ((j.dynamics.damping or 0.0) != 0.0 or (j.dynamics.friction or 0.0) != 0.0)]
    if dyn:
        notes.append(f"URDF <dynamics damping/friction> not modelled (use PassiveJoint or "
                     f"friction=): {dyn}")
    return notes


def robot_notes(robot: Robot) -> list[str]:
    """The notes of :func:`check_robot` (masses, inertias near the limits, missing effort
    limits, unactuated joints, locked wheels, mimic joints, unmodelled URDF dynamics)."""
    masses = robot.link_masses()
    notes = [f"total mass {sum(masses.values()):.4g} kg over {len(masses)} links with "
             "<inertial>",
             "link masses [kg]: " + ", ".join(f"{n} {m:.4g}" for n, m in masses.items()),
             *_inertia_note(robot)]
    missing = [n for n, lim in zip(robot.input_names, robot.input_limits) if not np.isfinite(lim)]
    if missing:
        notes.append(f"inputs without an effort limit (treated as unbounded): {missing}")
    return notes + _joint_notes(robot)


# --------------------------------------------------------------------------------------------


#: a-priori bound of each check (see the module docstring for what each value measures)
LIMITS = {
    "M symmetric, = RNEA columns": 1e-10,
    "M positive definite": 1e12,
    "Ṁ − 2C skew": 1e-6,
    "C q̇ = Coriolis force (RNEA)": 1e-9,
    "J S = 0": 1e-12,
    "S spans null(J)": 1e8,
    "Ṡ = dS/dt": 1e-6,
    "base model = URDF wheels": 1e-9,
    "reduced ν̇ = KKT solution": 1e-8,
    "constraint force λ = KKT multiplier": 1e-7,
    "energy conserved, unforced": 1e-6,
    "link inertias physical": 1e-6,
}


def _run(name: str, fn: Callable[[], tuple[float, str]]) -> CheckResult:
    limit = LIMITS[name]
    try:
        value, detail = fn()
    except Exception as exc:  # a diagnostic: any failure to compute is a failed check
        return CheckResult(name, math.nan, limit, False,
                           f"could not be computed: {type(exc).__name__}: {exc}")
    value = float(value)
    return CheckResult(name, value, limit, bool(value <= limit), detail)


def check_robot(robot: Robot, *, samples: int = 5, seed: int = 0,
                energy_duration: float = 1.0, dt: float = 1e-3) -> CheckReport:
    """Run the physics self-checks of the module docstring on ``robot``.

    Args:
        robot: any :class:`mmrbd.Robot`.
        samples: number of random states (q, ν, q̇, τ) per check, ≥ 1.
        seed: seed of the random states (the report is deterministic).
        energy_duration: length of the unforced energy run [s].
        dt: its integration step [s].

    Returns:
        A :class:`CheckReport`; ``report.ok`` is True when every check passed.

    Raises:
        ConfigurationError: not a Robot, samples < 1, or a non-positive duration or step.
    """
    if not isinstance(robot, Robot):
        raise ConfigurationError(f"check_robot needs an mmrbd.Robot, got {type(robot).__name__}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ConfigurationError(f"samples must be an integer ≥ 1, got {samples!r}")
    for label, x in (("energy_duration", energy_duration), ("dt", dt)):
        if not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
            raise ConfigurationError(f"{label} must be finite and > 0 s, got {x!r}")
    seed = int(seed)
    states = _states(robot, int(samples), seed)
    fns: dict[str, Callable[[], tuple[float, str]]] = {
        "M symmetric, = RNEA columns": lambda: _mass_symmetric(robot, states),
        "M positive definite": lambda: _mass_definite(robot, states),
        "Ṁ − 2C skew": lambda: _skew(robot, states),
        "C q̇ = Coriolis force (RNEA)": lambda: _coriolis_force(robot, states),
        "J S = 0": lambda: _null_space(robot, states),
        "S spans null(J)": lambda: _spans(robot, states),
        "Ṡ = dS/dt": lambda: _sdot(robot, states),
        "base model = URDF wheels": lambda: _wheels(robot, states),
        "reduced ν̇ = KKT solution": lambda: _reduced_kkt(robot, states),
        "constraint force λ = KKT multiplier": lambda: _multiplier(robot, states),
        "energy conserved, unforced": lambda: _energy(robot, seed, energy_duration, dt),
        "link inertias physical": lambda: _inertia_violation(robot),
    }
    checks = [_run(name, fn) for name, fn in fns.items()]
    return CheckReport(robot.name, checks, robot_notes(robot), int(samples), seed)
