"""Joint names both ways: q, ν ↔ ``{URDF joint name: value}`` as in ROS ``sensor_msgs/JointState``.

A ROS message converts with ``dict(zip(msg.name, msg.position))`` (``msg.velocity`` likewise).
Which names appear:

* **Coordinates**: ``robot.arm_joint_names``, every moving URDF joint after the base coordinates,
  in q order, under the composed model's names (an arm name that clashed with the base's carries
  the ``arm_`` prefix: ``robot.composed.renamed``). A continuous joint is one unwrapped angle
  [rad], as ROS reports it; prismatic joints in m.
* **Mimic joints** (URDF ``<mimic>``): mmrbd does not enforce them, so a follower is an independent
  coordinate of q and is reported from q. On input a follower may be left out: it then gets
  ``multiplier × leader + offset`` (velocities: ``multiplier × leader rate``); a follower that is
  given is used as given, so that q round-trips exactly even when it differs from its leader.
* **Locked wheels** (``robot.composed.locked_wheels``): their angles are not coordinates (the base
  pose is, and ROS keeps it in ``odom``/``tf``), so positions do not report them and accept and
  ignore them. Their rates follow from ν for a differential drive whose wheel joints are known
  (``base_model.wheel_names`` among the locked joints): ``joint_velocities`` reports them, about
  each joint's own axis (so a wheel whose axis points along −y turns negative when driving forward),
  and ``nu_from_joint_velocities`` derives (v, ω) from them when no ``base_twist`` is given, or
  requires them to agree with it. Other locked joints' rates are accepted and ignored.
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
from .bases import DifferentialDrive
from .errors import ConfigurationError, UnknownNameError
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

_AGREE = 1e-9  # relative tolerance between a base twist and the wheel rates that imply it


@dataclass(frozen=True)
class JointNames:
    """The name bookkeeping of one robot (see the module docstring).

    Attributes:
        coordinates: the URDF joints that are coordinates, in q order (q[n_base:]).
        mimic: follower → (leader, multiplier, offset), for followers that are coordinates and
            whose leader is one.
        locked: URDF joints that are not coordinates (locked wheels, ``lock=``): accepted, ignored.
        wheels: (right, left) wheel joint names of a differential drive, or () if not known.
        wheel_signs: +1 where the wheel joint's axis is the base's +y (a positive rate drives
            forward), −1 where it is −y.
    """

    coordinates: tuple[str, ...]
    mimic: Mapping[str, tuple[str, float, float]]
    locked: tuple[str, ...]
    wheels: tuple[str, ...]
    wheel_signs: tuple[float, ...]

    @property
    def accepted(self) -> tuple[str, ...]:
        """Every name an input mapping may contain."""
        return (*self.coordinates, *self.locked)


_CACHE: weakref.WeakKeyDictionary[Robot, JointNames] = weakref.WeakKeyDictionary()


def joint_names(robot: Robot) -> JointNames:
    """The :class:`JointNames` of ``robot`` (computed once per robot)."""
    names = _CACHE.get(robot)
    if names is None:
        names = _build(robot)
        _CACHE[robot] = names
    return names


def _build(robot: Robot) -> JointNames:
    coords = tuple(robot.arm_joint_names)
    joints = {j.name: j for j in robot.composed.robot.joints}
    mimic = {}
    for name in coords:
        m = joints[name].mimic
        if m is not None and m.joint in coords:
            mult = 1.0 if m.multiplier is None else float(m.multiplier)
            mimic[name] = (m.joint, mult, 0.0 if m.offset is None else float(m.offset))
    locked = tuple(robot.composed.locked_wheels)
    wheels: tuple[str, ...] = ()
    signs: tuple[float, ...] = ()
    base = robot.base_model
    if isinstance(base, DifferentialDrive) and all(w in locked for w in base.wheel_names):
        axes = [locked_axis(robot, w) for w in base.wheel_names]
        if all(abs(a[1]) > 0.99 for a in axes):
            wheels, signs = tuple(base.wheel_names), tuple(math.copysign(1.0, a[1]) for a in axes)
    return JointNames(coords, mimic, locked, wheels, signs)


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
    """``{joint name: position}`` [rad or m] of every coordinate joint at q (nq,), in q order."""
    q = robot.check_q(q)
    nb = robot.n_base
    return {n: float(q[nb + i]) for i, n in enumerate(joint_names(robot).coordinates)}


def joint_velocities(robot: Robot, q: Any, nu: Any) -> dict[str, float]:
    """``{joint name: rate}`` [rad/s or m/s] from q̇ = S(q) ν: the coordinates in q order, then a
    differential drive's wheel joints (about their own axes) when they are known."""
    qd = robot.velocity(q, nu)
    names = joint_names(robot)
    nb = robot.n_base
    out = {n: float(qd[nb + i]) for i, n in enumerate(names.coordinates)}
    if names.wheels:
        base = robot.base_model
        assert isinstance(base, DifferentialDrive)
        rates = base.wheel_rates(robot.check_nu(nu)[: base.nu])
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
    """The coordinate values in q order; missing mimic followers from their leaders."""
    missing = [n for n in names.coordinates if n not in values
               and (n not in names.mimic or names.mimic[n][0] not in values)]
    if missing:
        raise ConfigurationError(
            f"{what} missing for joints {missing}; give every one of {list(names.coordinates)} "
            "(mimic followers may be left out)")
    out = []
    for n in names.coordinates:
        if n in values:
            out.append(values[n])
        else:
            leader, mult, offset = names.mimic[n]
            out.append(mult * values[leader] + (0.0 if rates else offset))
    return np.array(out, dtype=float)


def q_from_joint_positions(robot: Robot, mapping: Mapping[str, float], *,
                           base_pose: Any = None) -> FloatArray:
    """q (nq,) from ``{joint name: position}`` and the base pose.

    Args:
        mapping: a position for every coordinate joint (mimic followers optional; locked wheels
            accepted and ignored).
        base_pose: ``(x, y, θ)`` [m, m, rad] in the world frame (car-like: ``(x, y, θ, φ)``),
            required.

    Raises:
        UnknownNameError: a name that is not a joint of the model (valid names listed).
        ConfigurationError: missing joints, a non-finite value, no base pose.
        ShapeError: a base pose of the wrong length.
    """
    names = joint_names(robot)
    coords = _coordinates("joint positions", _values("joint positions", mapping, names), names,
                          rates=False)
    if base_pose is None:
        raise ConfigurationError(
            f"base_pose is required: {tuple(robot.base_model.coordinate_names)} [m, rad]")
    pose = as_array("base_pose", base_pose, (robot.n_base,))
    return robot.check_q(np.concatenate((pose, coords)))


def _base_nu(robot: Robot, q: FloatArray, twist: Any) -> FloatArray:
    """ν_b from a base twist given as ν_b (base_model.nu,) or as q̇_b (n_base,)."""
    base = robot.base_model
    shape = np.shape(twist)
    if shape == (base.nu,):
        return as_array("base_twist", twist, (base.nu,))
    if shape != (robot.n_base,):
        raise ConfigurationError(
            f"base_twist must be {base.reduced_names} (shape ({base.nu},)) or the rates of "
            f"{base.coordinate_names} (shape ({robot.n_base},)), received shape {shape}")
    qd_b = as_array("base_twist", twist, (robot.n_base,))
    S_b = robot.null_space(q)[: robot.n_base, : base.nu]
    nu_b, *_ = np.linalg.lstsq(S_b, qd_b, rcond=None)
    resid = float(np.linalg.norm(S_b @ nu_b - qd_b))
    if resid > 1e-9 * (1.0 + float(np.linalg.norm(qd_b))):
        raise ConfigurationError(
            f"base_twist {qd_b.tolist()} as {base.coordinate_names} rates violates the base's "
            f"rolling constraint by {resid:.3g}; give {base.reduced_names} instead")
    return np.asarray(nu_b)


def _wheel_nu(robot: Robot, names: JointNames, values: dict[str, float]) -> FloatArray | None:
    """(v, ω) of a differential drive from both wheel rates, or None if they are not given."""
    if not names.wheels or not all(w in values for w in names.wheels):
        return None
    base = robot.base_model
    assert isinstance(base, DifferentialDrive)
    r, b = base.wheel_radius, base.half_track
    right, left = (s * values[w] for w, s in zip(names.wheels, names.wheel_signs))
    return np.array([r * (right + left) / 2.0, r * (right - left) / (2.0 * b)])


def nu_from_joint_velocities(robot: Robot, q: Any, mapping: Mapping[str, float], *,
                             base_twist: Any = None) -> FloatArray:
    """ν (m,) from ``{joint name: rate}`` at q, and the base twist or the wheel rates.

    Args:
        q: (nq,) configuration (S(q) maps a world-frame twist to ν).
        mapping: a rate for every coordinate joint (mimic followers optional); a differential
            drive's wheel joints may be given, other locked joints are ignored.
        base_twist: ν's base part (differential drive ``(v, ω)``, car-like ``(v, φ̇)``, holonomic
            ``(ẋ, ẏ, θ̇)``) or the base coordinates' rates q̇_b (``(ẋ, ẏ, θ̇)``, car-like with
            φ̇), which must satisfy the rolling constraint. Optional when both wheel rates
            are given; when both are given they must agree.

    Raises:
        UnknownNameError: a name that is not a joint of the model (valid names listed).
        ConfigurationError: missing joints or twist, a twist of the wrong length, wheel rates
            that disagree with it, a twist violating the rolling constraint, non-finite values.
    """
    q = robot.check_q(q)
    names = joint_names(robot)
    values = _values("joint velocities", mapping, names)
    rates = _coordinates("joint velocities", values, names, rates=True)
    from_wheels = _wheel_nu(robot, names, values)
    if base_twist is None and from_wheels is None:
        raise ConfigurationError(
            f"base_twist is required: {robot.base_model.reduced_names} or the rates of "
            f"{robot.base_model.coordinate_names}"
            + (f" (or give both wheel rates {list(names.wheels)})" if names.wheels else ""))
    nu_b = from_wheels if base_twist is None else _base_nu(robot, q, base_twist)
    assert nu_b is not None
    if from_wheels is not None:
        scale = 1.0 + float(np.linalg.norm(nu_b))
        if float(np.linalg.norm(from_wheels - nu_b)) > _AGREE * scale:
            raise ConfigurationError(
                f"the wheel rates imply (v, omega) = {from_wheels.tolist()}, the base_twist "
                f"gives {nu_b.tolist()}: they disagree")
    in_nu = set(robot.reduced_names)  # enforced mimic followers (mimic=True) are not in ν
    rates = rates[[i for i, n in enumerate(names.coordinates) if n in in_nu]]
    return robot.check_nu(np.concatenate((nu_b, rates)))
