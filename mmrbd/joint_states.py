"""Joint names both ways: q, ν ↔ ``{URDF joint name: value}`` as in ROS ``sensor_msgs/JointState``.

A ROS message converts with ``dict(zip(msg.name, msg.position))`` (``msg.velocity`` likewise).
Which names appear:

* **Coordinates**: every URDF joint that is a coordinate of q, in q order, under the composed
  model's names (an arm name that clashed with the base's carries the ``arm_`` prefix:
  ``robot.composed.renamed``): with ``wheels="coordinates"`` the two drive wheels' joints (q's
  entries after x, y, θ), with ``casters="kinematic"`` each swivel caster's swivel angle β and
  wheel angle ψ (q's entries after x, y, θ, in the order of ``base_model.casters``), then
  ``robot.arm_joint_names``. A continuous joint is one unwrapped
  angle [rad], as ROS reports it; prismatic joints in m. Wheel-coordinate angles are required
  on input like any coordinate; their rates are optional (see wheel rates below).
* **Caster rates** (``casters="kinematic"``): a caster's swivel and wheel rates are fixed by ν
  (its wheel rolls without slipping: q̇ = S ν, :class:`~mmrbd.bases.DifferentialDriveCasters`).
  ``joint_velocities`` reports them from S(q) ν; on input they are optional and, when given,
  must agree with S(q) ν at the given q (|given − S(q) ν| ≤ 1e-9 (1 + |S(q) ν|), the
  tolerance of the wheel rates and mimic followers) or a ConfigurationError names the caster
  joint and by how much: leave them out when they come from a sensor that is not exact.
* **Mimic joints** (URDF ``<mimic>``), follower f of leader l, q_f = multiplier × q_l + offset:

  - not enforced (``mimic=False``, the default): the follower is an independent coordinate of q
    and is reported from q. On input it may be left out: it then gets ``multiplier × leader +
    offset`` (velocities: ``multiplier × leader rate``); a follower that is given is used as
    given, so that q round-trips exactly even when it differs from its leader.
  - enforced (``mimic=True``): the follower is computed from its leader, both ways: reported as
    ``multiplier × q_l + offset`` (= q_f for a q on the constraint, :meth:`Robot.apply_mimic`)
    and rate ``multiplier × q̇_l``; on input it may be left out, and a follower that is given
    must agree with its leader's value (to 1e-9 (1 + |value|)) or a ConfigurationError says
    by how much.
* **Wheel rates**: the drive wheels' joint rates follow from ν for a differential drive and a
  :class:`~mmrbd.bases.Mecanum` base whose ``wheel_names`` are URDF wheel joints (locked, or
  coordinates with ``wheels="coordinates"``) with axles across their driving direction. Rates
  are about each joint's own axis (a wheel whose axis points along −y turns negative when driving
  forward). ``joint_velocities`` reports them; ``nu_from_joint_velocities`` derives the base's ν
  from them when no ``base_twist`` is given (a mecanum base's wheel rates must then be a rigid
  motion of the chassis: 4 rates, 3 DoF), or requires them to agree with it.
* **Locked wheels** (``robot.composed.locked_wheels``): their angles are not coordinates (the base
  pose is, and ROS keeps it in ``odom``/``tf``), so positions do not report them and accept and
  ignore them. Other locked joints' rates (casters, ``lock=``) are accepted and ignored.
* The base pose ``(x, y, θ)`` (car-like: ``(x, y, θ, φ)``) and twist are separate arguments.

Unknown names raise :class:`UnknownNameError` listing the valid ones; missing coordinates raise
:class:`ConfigurationError` listing what is missing.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._checks import FloatArray, as_array
from .bases import DifferentialDrive, DifferentialDriveCasters, DifferentialDriveWheels, Mecanum
from .compose import AXLE_TOLERANCE, axle_misalignment
from .errors import ConfigurationError, ModelError, UnknownNameError
from .robot import Robot

__all__ = [
    "JointNames",
    "joint_names",
    "joint_positions",
    "joint_velocities",
    "locked_axis",
    "nu_from_joint_velocities",
    "q_from_joint_positions",
]

_AGREE = 1e-9  # values that must agree (twist vs wheels, mimic): |a − b| ≤ _AGREE (1 + |b|)


@dataclass(frozen=True)
class JointNames:
    """The name bookkeeping of one robot (see the module docstring).

    Attributes:
        coordinates: the URDF joints that are coordinates, in q order (q[n_pose:]).
        n_pose: the index in q of ``coordinates[0]``: the base pose's size (3, car-like 4).
        mimic: follower → (leader, multiplier, offset), for followers that are coordinates and
            whose leader is one.
        enforced: the followers of ``mimic`` that ``mimic=True`` enforces.
        locked: URDF joints that are not coordinates (locked wheels, ``lock=``): accepted, ignored.
        wheels: drive wheel joints whose rates follow from ν (module docstring), or ().
        wheel_signs: +1 where the wheel joint's axis points left of its driving direction (a
            positive rate drives forward: the base's +y for heading 0), −1 where it points right.
        casters: the kinematic casters' swivel and wheel joints (coordinates whose rates follow
            from ν, module docstring), or ().
    """

    coordinates: tuple[str, ...]
    n_pose: int
    mimic: Mapping[str, tuple[str, float, float]]
    enforced: frozenset[str]
    locked: tuple[str, ...]
    wheels: tuple[str, ...]
    wheel_signs: tuple[float, ...]
    casters: tuple[str, ...] = ()

    @property
    def accepted(self) -> tuple[str, ...]:
        """Every name an input mapping may contain."""
        return (*self.coordinates, *self.locked)

    def follower_value(self, name: str, values: Mapping[str, float], rate: bool) -> float:
        """multiplier × leader (+ offset for a position) of follower ``name``."""
        leader, mult, offset = self.mimic[name]
        return mult * values[leader] + (0.0 if rate else offset)


_CACHE: weakref.WeakKeyDictionary[Robot, JointNames] = weakref.WeakKeyDictionary()


def joint_names(robot: Robot) -> JointNames:
    """The :class:`JointNames` of ``robot`` (computed once per robot)."""
    names = _CACHE.get(robot)
    if names is None:
        names = _build(robot)
        _CACHE[robot] = names
    return names


def _build(robot: Robot) -> JointNames:
    base = robot.base_model
    wheel_coords = (tuple(base.wheel_names) if isinstance(base, DifferentialDriveWheels)
                    else ())
    caster_coords = _caster_joints(robot)
    coords = (*wheel_coords, *caster_coords, *robot.arm_joint_names)
    joints = {j.name: j for j in robot.composed.robot.joints}
    mimic = {}
    for name in coords:
        m = joints[name].mimic
        if m is not None and m.joint in coords:
            mult = 1.0 if m.multiplier is None else float(m.multiplier)
            mimic[name] = (m.joint, mult, 0.0 if m.offset is None else float(m.offset))
    enforced = frozenset(f for f, *_ in robot.composed.mimic)
    locked = tuple(robot.composed.locked_wheels)
    wheels, signs = _rate_wheels(robot, locked)
    n_pose = robot.n_base - len(wheel_coords) - len(caster_coords)
    return JointNames(coords, n_pose, mimic, enforced, locked, wheels, signs, caster_coords)


def _caster_joints(robot: Robot) -> tuple[str, ...]:
    """The kinematic casters' URDF joints in q order (β_1, ψ_1, β_2, …), or ()."""
    base = robot.base_model
    if not isinstance(base, DifferentialDriveCasters):
        return ()
    names = tuple(n for c in base.casters for n in (c.swivel_name, c.wheel_name))
    if names != tuple(base.coordinate_names[3:]):
        raise ModelError(f"the casters' joints {names} are not the base's caster coordinates "
                         f"{tuple(base.coordinate_names[3:])} (a DifferentialDriveCasters "
                         "built out of order)")
    return names


def _rate_wheels(robot: Robot, locked: tuple[str, ...]
                 ) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """(wheel joint names, signs) of the drive wheels whose rates follow from ν, or ((), ())."""
    base = robot.base_model
    if isinstance(base, DifferentialDriveWheels):
        return tuple(base.wheel_names), tuple(base.wheel_signs)
    if isinstance(base, DifferentialDrive):
        lefts = [(0.0, 1.0)] * 2  # axle along the base's +y: positive rate drives forward
    elif isinstance(base, Mecanum):
        lefts = [(-math.sin(w.heading), math.cos(w.heading)) for w in base.wheels]
    else:
        return (), ()
    names = tuple(base.wheel_names)
    if not all(w in locked for w in names):
        return (), ()
    axes = [(locked_axis(robot, w), (*left, 0.0)) for w, left in zip(names, lefts)]
    if any(axle_misalignment(a, left) > AXLE_TOLERANCE for a, left in axes):
        return (), ()  # a URDF axle that is not the model's: its rate is not known from ν
    return names, tuple(math.copysign(1.0, float(a @ left)) for a, left in axes)


def _rolling(robot: Robot, q: FloatArray) -> FloatArray:
    """A(q) (n_wheels, base_model.nu) [rad/m or rad/rad]: the drive wheels' forward rolling rates
    are A ν_b (the joint rates are wheel_signs ⊙ A ν_b)."""
    base = robot.base_model
    if isinstance(base, Mecanum):
        return base.wheel_rate_matrix(q[:3])
    assert isinstance(base, DifferentialDrive)
    return np.column_stack([base.wheel_rates(e) for e in np.eye(2)])


def locked_axis(robot: Robot, name: str) -> FloatArray:
    """The axis (3,) of a locked joint (a wheel) in the base frame: the URDF ``<axis>`` turned by
    the placement of the joint's Pinocchio frame. UnknownNameError if it is not locked."""
    if name not in robot.composed.locked_wheels:
        raise UnknownNameError("locked joint", name, robot.composed.locked_wheels)
    (joint,) = [j for j in robot.composed.robot.joints if j.name == name]
    axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, float)
    frame = robot.model.frames[robot.frame_id(name)]
    a = np.asarray(frame.placement.rotation) @ axis
    return np.asarray(a / np.linalg.norm(a))


# --------------------------------------------------------------------------------------------
# q, ν → names


def joint_positions(robot: Robot, q: Any) -> dict[str, float]:
    """``{joint name: position}`` [rad or m] of every coordinate joint at q (nq,), in q order
    (an enforced mimic follower from its leader)."""
    q = robot.check_q(q)
    names = joint_names(robot)
    out = {n: float(q[names.n_pose + i]) for i, n in enumerate(names.coordinates)}
    for f in names.enforced:
        out[f] = names.follower_value(f, out, rate=False)
    return out


def joint_velocities(robot: Robot, q: Any, nu: Any) -> dict[str, float]:
    """``{joint name: rate}`` [rad/s or m/s] from q̇ = S(q) ν: the coordinates in q order, then
    locked drive wheels (about their own axes) when they are known."""
    qd = robot.velocity(q, nu)
    names = joint_names(robot)
    out = {n: float(qd[names.n_pose + i]) for i, n in enumerate(names.coordinates)}
    if names.wheels and names.wheels[0] not in out:
        q = robot.check_q(q)
        rates = _rolling(robot, q) @ robot.check_nu(nu)[: robot.base_model.nu]
        for w, sign, rate in zip(names.wheels, names.wheel_signs, rates):
            out[w] = float(sign * rate)
    return out


# --------------------------------------------------------------------------------------------
# names → q, ν


def _values(what: str, mapping: Any, names: JointNames) -> dict[str, float]:
    """The mapping as {name: finite float}, refusing unknown names."""
    if not isinstance(mapping, Mapping):
        field = "position" if what == "joint positions" else "velocity"
        raise ConfigurationError(
            f"{what} must be a mapping {{joint name: value}} (for a ROS JointState: "
            f"dict(zip(msg.name, msg.{field}))), got {type(mapping).__name__}")
    out = {}
    accepted = set(names.accepted)
    for key, val in mapping.items():
        if key not in accepted:
            raise UnknownNameError("joint", str(key), names.accepted)
        try:
            x = float(val)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{what}[{key!r}] must be a number, got {val!r}") from None
        if not math.isfinite(x):
            raise ConfigurationError(f"{what}[{key!r}] must be finite, got {x}")
        out[key] = x
    return out


def _coordinates(what: str, values: dict[str, float], names: JointNames,
                 rates: bool) -> FloatArray:
    """The coordinate values in q order; missing mimic followers from their leaders (an
    enforced follower that is given must agree with its leader); with ``rates``, missing wheel
    and caster coordinates are NaN (their rates are optional: :func:`_wheel_nu`,
    :func:`_check_caster_rates`)."""
    optional = {n for n in names.mimic if names.mimic[n][0] in values}
    if rates:
        optional |= {*names.wheels, *names.casters}
    missing = [n for n in names.coordinates if n not in values and n not in optional]
    if missing:
        raise ConfigurationError(
            f"{what} missing for joints {missing}; give every one of {list(names.coordinates)} "
            "(mimic followers may be left out)")
    out = []
    for n in names.coordinates:
        if n in names.mimic and (n not in values or n in names.enforced):
            x = names.follower_value(n, values, rates)
            if n in values and abs(values[n] - x) > _AGREE * (1.0 + abs(x)):
                leader, mult, offset = names.mimic[n]
                rule = f"{mult:g} × {leader}" + ("" if rates else f" + {offset:g}")
                raise ConfigurationError(
                    f"{what}[{n!r}] = {values[n]!r} disagrees with its enforced mimic rule "
                    f"{n} = {rule} = {x!r} (by {values[n] - x:.3g}); leave the follower out or "
                    "load with mimic=False")
            out.append(x)
        else:
            out.append(values.get(n, math.nan))
    return np.array(out, dtype=float)


def q_from_joint_positions(robot: Robot, mapping: Mapping[str, float], *,
                           base_pose: Any = None) -> FloatArray:
    """q (nq,) from ``{joint name: position}`` and the base pose.

    Args:
        mapping: a position for every coordinate joint, wheel and caster coordinates included
            (mimic followers optional; locked wheels accepted and ignored).
        base_pose: ``(x, y, θ)`` [m, m, rad] in the world frame (car-like: ``(x, y, θ, φ)``),
            required (the wheel angles of ``wheels="coordinates"`` and the caster angles of
            ``casters="kinematic"`` come from ``mapping``).

    Raises:
        UnknownNameError: a name that is not a joint of the model (valid names listed).
        ConfigurationError: missing joints, a non-finite value, no base pose, an enforced mimic
            follower that disagrees with its leader.
        ShapeError: a base pose of the wrong length.
    """
    names = joint_names(robot)
    coords = _coordinates("joint positions", _values("joint positions", mapping, names), names,
                          rates=False)
    pose_names = tuple(robot.base_model.coordinate_names[: names.n_pose])
    if base_pose is None:
        raise ConfigurationError(f"base_pose is required: {pose_names} [m, rad]")
    pose = as_array("base_pose", base_pose, (names.n_pose,))
    return robot.check_q(np.concatenate((pose, coords)))


def _base_nu(robot: Robot, q: FloatArray, twist: Any, n_pose: int) -> FloatArray:
    """ν_b from a base twist given as ν_b (base_model.nu,) or as the rates of the base pose
    (n_pose,) or of all base coordinates (n_base,)."""
    base = robot.base_model
    shape = np.shape(twist)
    if shape == (base.nu,):
        return as_array("base_twist", twist, (base.nu,))
    coords = tuple(base.coordinate_names)
    if shape not in ((n_pose,), (robot.n_base,)):
        rates = f"{coords[:n_pose]} (shape ({n_pose},))" + (
            f" or of {coords} (shape ({robot.n_base},))" if robot.n_base != n_pose else "")
        raise ConfigurationError(
            f"base_twist must be {base.reduced_names} (shape ({base.nu},)) or the rates of "
            f"{rates}, received shape {shape}")
    n = shape[0]
    qd_b = as_array("base_twist", twist, (n,))
    S_b = robot.null_space(q)[:n, : base.nu]
    nu_b, *_ = np.linalg.lstsq(S_b, qd_b, rcond=None)
    resid = float(np.linalg.norm(S_b @ nu_b - qd_b))
    if resid > 1e-9 * (1.0 + float(np.linalg.norm(qd_b))):
        raise ConfigurationError(
            f"base_twist {qd_b.tolist()} as {coords[:n]} rates violates the base's "
            f"rolling constraint by {resid:.3g}; give {base.reduced_names} instead")
    return np.asarray(nu_b)


def _wheel_nu(robot: Robot, q: FloatArray, names: JointNames,
              values: dict[str, float]) -> FloatArray | None:
    """ν_b from all the drive wheels' rates (least squares), or None if they are not all given.
    ConfigurationError when they are no motion of the base (a mecanum base's four rates)."""
    if not names.wheels or not all(w in values for w in names.wheels):
        return None
    A = _rolling(robot, q)
    rolling = np.array([s * values[w] for w, s in zip(names.wheels, names.wheel_signs)])
    nu_b, *_ = np.linalg.lstsq(A, rolling, rcond=None)
    resid = float(np.linalg.norm(A @ nu_b - rolling))
    if resid > _AGREE * (1.0 + float(np.linalg.norm(rolling))):
        raise ConfigurationError(
            f"the wheel rates {dict((w, values[w]) for w in names.wheels)} [rad/s] are no "
            f"rigid motion of the base: the closest {robot.base_model.reduced_names} = "
            f"{nu_b.tolist()} misses them by {resid:.3g} rad/s")
    return np.asarray(nu_b)


def nu_from_joint_velocities(robot: Robot, q: Any, mapping: Mapping[str, float], *,
                             base_twist: Any = None) -> FloatArray:
    """ν (m,) from ``{joint name: rate}`` at q, and the base twist or the wheel rates.

    Args:
        q: (nq,) configuration (S(q) maps a world-frame twist to ν).
        mapping: a rate for every coordinate joint (mimic followers, wheel and caster
            coordinates optional; caster rates that are given must agree with S(q) ν); the
            drive wheels' joints may be given, other locked joints are ignored.
        base_twist: ν's base part (differential drive ``(v, ω)``, car-like ``(v, φ̇)``, holonomic
            ``(ẋ, ẏ, θ̇)``) or the base pose's rates (``(ẋ, ẏ, θ̇)``, car-like with φ̇; with
            ``wheels="coordinates"`` also all five base rates), which must satisfy the rolling
            constraint. Optional when every drive wheel's rate is given; when both are given
            they must agree.

    Raises:
        UnknownNameError: a name that is not a joint of the model (valid names listed).
        ConfigurationError: missing joints or twist, a twist of the wrong length, wheel rates
            that disagree with it or with each other, caster rates that disagree with S(q) ν,
            a twist violating the rolling constraint,
            an enforced mimic follower's rate that disagrees with its leader's, non-finite values.
    """
    q = robot.check_q(q)
    names = joint_names(robot)
    values = _values("joint velocities", mapping, names)
    rates = _coordinates("joint velocities", values, names, rates=True)
    from_wheels = _wheel_nu(robot, q, names, values)
    if base_twist is None and from_wheels is None:
        raise ConfigurationError(
            f"base_twist is required: {robot.base_model.reduced_names} or the rates of "
            f"{tuple(robot.base_model.coordinate_names[: names.n_pose])}"
            + (f" (or give all wheel rates {list(names.wheels)})" if names.wheels else ""))
    nu_b = from_wheels if base_twist is None else _base_nu(robot, q, base_twist, names.n_pose)
    assert nu_b is not None
    if from_wheels is not None:
        scale = 1.0 + float(np.linalg.norm(nu_b))
        if float(np.linalg.norm(from_wheels - nu_b)) > _AGREE * scale:
            raise ConfigurationError(
                f"the wheel rates imply {robot.base_model.reduced_names} = "
                f"{from_wheels.tolist()}, the base_twist gives {nu_b.tolist()}: they disagree")
    in_nu = set(robot.reduced_names)  # wheel/caster coordinates, enforced followers: not in ν
    rates = rates[[i for i, n in enumerate(names.coordinates) if n in in_nu]]
    nu = robot.check_nu(np.concatenate((nu_b, rates)))
    _check_caster_rates(robot, q, nu, names, values)
    return nu


def _check_caster_rates(robot: Robot, q: FloatArray, nu: FloatArray, names: JointNames,
                        values: dict[str, float]) -> None:
    """ConfigurationError when a given caster rate [rad/s] disagrees with q̇ = S(q) ν."""
    given = [n for n in names.casters if n in values]
    if not given:
        return
    qd = robot.velocity(q, nu)
    for n in given:
        want = float(qd[names.n_pose + names.coordinates.index(n)])
        if abs(values[n] - want) > _AGREE * (1.0 + abs(want)):
            raise ConfigurationError(
                f"joint velocities[{n!r}] = {values[n]!r} rad/s disagrees with the caster's "
                f"rolling rate {want!r} from S(q) ν (by {values[n] - want:.3g}); the caster rates "
                "follow from ν: leave them out (or give them at the same q)")
