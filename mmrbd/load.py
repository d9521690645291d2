"""Public entry point: :func:`load_robot`."""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .bases import BaseModel, DifferentialDrive
from .compose import (
    build_pinocchio,
    check_wheels_mode,
    compose,
    package_search_dirs,
    recognise_base,
)
from .contact import ContactParameters, contact_drive
from .errors import ModelError, UnknownNameError
from .robot import PassiveJoint, Robot
from .urdf_io import UrdfSource, read_urdf

__all__ = ["load_robot", "warn_if_base_disagrees"]

PathLike = str | os.PathLike[str]


def load_robot(
    urdf: PathLike | None = None,
    *,
    base: PathLike | None = None,
    arm: PathLike | None = None,
    mount: str | None = None,
    mount_pose: Any = None,
    base_model: BaseModel | None = None,
    package_dirs: PathLike | Iterable[PathLike] | None = None,
    passive: Mapping[str, PassiveJoint | Mapping[str, float]] | None = None,
    geometry: bool = True,
    lock: Iterable[str] = (),
    name: str | None = None,
    params: Mapping[str, Any] | None = None,
    xacro_args: Mapping[str, Any] | None = None,
    wheels: str = "locked",
    mimic: bool = False,
    contact: ContactParameters | Mapping[str, float] | None = None,
    casters: str = "locked",
) -> Robot:
    """Load a mobile manipulator from one combined URDF, or from a base URDF plus an arm URDF.

    mmrbd adds the planar base pose (x, y, θ) in front of the URDF's joints, so
    ``q = [x, y, θ, joints…]`` (see :class:`mmrbd.Robot` for the conventions).

    Each of ``urdf``, ``base`` and ``arm`` is a path to a URDF file, a URDF XML string (e.g. a
    ROS ``robot_description``), or a xacro file (``*.xacro``) or xacro text, expanded without
    ROS (see :mod:`mmrbd.urdf_io`); the expanded XML passes the same safety checks as a URDF.

    Args:
        urdf: one URDF holding base and arm. Exclusive with ``base``.
        base: the base's URDF.
        arm: the arm's URDF, mounted on the base at ``mount`` (default: the base's root link).
        mount: name of a link of the base URDF to mount the arm on.
        mount_pose: fixed pose of the arm's root in the mount frame, 4×4 matrix or ``pin.SE3``.
        base_model: the base's kinematics; ``None`` recognises a differential drive from two
            coaxial ``continuous`` wheel joints on the base's root body (R from the wheel
            geometry, b and the axle midpoint from the joint origins). Those wheel joints are
            locked (see :mod:`mmrbd.compose`).
        package_dirs: folders to resolve ``package://`` mesh URIs in (also searched:
            ``$ROS_PACKAGE_PATH`` and the URDF file's ancestors named like the package).
        passive: ``{joint name: PassiveJoint(stiffness, rest, damping)}`` for unactuated joints.
        geometry: load visual/collision geometry (needed for Meshcat, not for dynamics).
        lock: joint names (after any ``arm_`` prefixing) to make rigid at their zero position,
            e.g. a gripper's fingers.
        name: a name for the robot (default: the URDF's robot name).
        params: physical parameters to keep with the robot (``robot.params``).
        wheels: ``"locked"`` (default: the wheel joints are fixed, q = [x, y, θ, arm…]) or
            ``"coordinates"`` (differential drive: the two wheel angles stay coordinates,
            q = [x, y, θ, φ_right, φ_left, arm…] named by their URDF joints, ν = [v, ω, arm…]
            unchanged, the rolling constraints added and the wheel torques acting on the wheel
            coordinates, so their spin inertia enters M; see
            :class:`mmrbd.DifferentialDriveWheels`), or ``"contact"`` (slipping wheels: the
            same q, but no constraint, ν = q̇ = [ẋ, ẏ, θ̇, φ̇_right, φ̇_left, arm…], the ground
            acting through regularised Coulomb friction at each wheel's contact point; see
            :mod:`mmrbd.contact`).
        contact: with ``wheels="contact"``, the friction parameters: a
            :class:`mmrbd.contact.ContactParameters` or a dict of its fields (``mu``,
            ``epsilon``, ``drive_load``, ``implicit_horizon``); default μ = 1, ε = 0.01 m/s.
        mimic: enforce URDF ``<mimic>`` tags: each follower stays a coordinate of q but leaves ν
            and the inputs (q̇_f = multiplier × q̇_leader through S; q_f = multiplier × q_leader
            + offset holds when the initial q satisfies it: :meth:`mmrbd.Robot.with_mimic`).
            Default False: followers are independent coordinates.
        casters: ``"locked"`` (default: swivel casters rigid with the base) or ``"kinematic"``
            (their swivel and wheel angles are coordinates after θ, rolling without slipping;
            see :class:`mmrbd.DifferentialDriveCasters`).
        xacro_args: ``<xacro:arg>`` values for the xacro files, ``{name: value}`` (the same for
            each file; a file that is not xacro is expanded as xacro when this is given).

    Raises:
        URDFError: missing/malformed file, invalid inertia, a moving link without inertia, ...
        UnknownNameError: ``mount`` is not a link of the base, or a ``xacro_args`` name is
            not declared by any of the xacro files (the message lists the valid ones).
        ModelError: the base could not be recognised (pass ``base_model``), bad arguments.

    Warns:
        UserWarning: an explicit ``DifferentialDrive`` whose wheel radius, half track or axle
            midpoint differs from the URDF's wheels (see :func:`warn_if_base_disagrees`).
    """
    lock = _check_arguments(lock, passive, mount, name, params, geometry)
    contact_params = _contact_parameters(wheels, contact)
    if contact_params is not None and base_model is not None and not isinstance(
            base_model, DifferentialDrive):
        raise ModelError(f"wheels='contact' needs a differential drive base, got "
                         f"{type(base_model).__name__}; use wheels='locked'")
    dirs = package_search_dirs(package_dirs)
    whole, base_src, arm_src = _read_sources((urdf, base, arm), xacro_args, dirs)
    composed = compose(
        whole, base=base_src, arm=arm_src, mount=mount, mount_pose=mount_pose,
        base_model=base_model, package_dirs=dirs, geometry=geometry, lock=lock,
        wheels=wheels, mimic=mimic,
        casters=casters,
    )
    if isinstance(base_model, DifferentialDrive):
        warn_if_base_disagrees(base_model, whole if whole is not None else base_src)
    model, visual, collision, _ = build_pinocchio(composed, geometry=geometry)
    if contact_params is not None:
        composed.base_model = contact_drive(model, composed.base_model, contact_params)
    return Robot(
        model=model,
        base_model=composed.base_model,
        composed=composed,
        visual_model=visual,
        collision_model=collision,
        passive={k: _passive_joint(k, v) for k, v in (passive or {}).items()},
        params=dict(params or {}),
        name=name or composed.robot.name,
    )


def _contact_parameters(wheels: Any, contact: Any) -> ContactParameters | None:
    """The checked ``contact=`` for ``wheels="contact"`` (None for the other modes)."""
    from dataclasses import fields

    if check_wheels_mode(wheels) != "contact":
        if contact is not None:
            raise ModelError(f"contact= goes with wheels='contact', not wheels={wheels!r}")
        return None
    if contact is None or isinstance(contact, ContactParameters):
        return contact or ContactParameters()
    names = [f.name for f in fields(ContactParameters)]
    if not isinstance(contact, Mapping) or any(k not in names for k in contact):
        raise ModelError(f"contact must be a ContactParameters or a dict with keys {names}, "
                         f"received {contact!r}")
    return ContactParameters(**contact)


def _read_sources(
    sources: tuple[Any, Any, Any], xacro_args: Mapping[str, Any] | None, dirs: list[Path]
) -> list[UrdfSource | None]:
    """Read (urdf, base, arm), expanding xacro; refuse ``xacro_args`` no file declares."""
    read = [None if src is None else read_urdf(src, what, xacro_args=xacro_args,
                                                package_dirs=dirs)
            for src, what in zip(sources, ("urdf", "base", "arm"))]
    declared = {a for s in read if s is not None for a in s.xacro_args}
    unknown = sorted(set(xacro_args or {}) - declared)
    if unknown:
        raise UnknownNameError("xacro arg", unknown[0], declared)
    return read


def warn_if_base_disagrees(dd: DifferentialDrive, source: Any, tol: float = 1e-6) -> None:
    """Warn when an explicit differential drive disagrees with the URDF's own wheels.

    mmrbd uses the explicit model as given: its ``axle_midpoint`` is where the no-slip point O
    (q's x, y) sits in the base's root-link frame, so a model built as
    ``DifferentialDrive(R, b)`` for a base whose wheel axle is not at the root link's origin
    puts O at that origin: the constraint acts at another point and M(q) changes. The warning
    names both geometries and the ``axle_midpoint`` to pass for the URDF's axle. Nothing is
    said when the URDF has no recognisable pair of wheels (nothing to compare with).
    """
    from .errors import MmrbdError

    try:
        urdf_dd, wheels = recognise_base(read_urdf(source, "base").robot, "base")
    except MmrbdError:
        return
    mine = (dd.wheel_radius, dd.half_track, *dd.axle_midpoint)
    theirs = (urdf_dd.wheel_radius, urdf_dd.half_track, *urdf_dd.axle_midpoint)
    if all(abs(a - b) <= tol * max(1.0, abs(b)) for a, b in zip(mine, theirs)):
        return

    def show(g: DifferentialDrive) -> str:
        ax, ay = g.axle_midpoint
        return (f"wheel_radius={g.wheel_radius:.6g} m, half_track={g.half_track:.6g} m, "
                f"axle_midpoint=({ax:.6g}, {ay:.6g}) m")

    ax, ay = urdf_dd.axle_midpoint
    warnings.warn(
        f"explicit base_model DifferentialDrive({show(dd)}) differs from the URDF's wheels "
        f"{wheels[0]!r}/{wheels[1]!r}: {show(urdf_dd)}. mmrbd uses the explicit model (the "
        f"no-slip point O, q's x and y, at its axle_midpoint in the root link's frame; M(q) "
        f"and the constraint follow from it); for the URDF's axle pass "
        f"axle_midpoint=({ax:.6g}, {ay:.6g})",
        UserWarning, stacklevel=3,
    )


def _passive_joint(name: str, spec: Any) -> PassiveJoint:
    """``passive[name]`` as a PassiveJoint: one already, or a dict of its fields."""
    from dataclasses import fields

    from .errors import ModelError

    if isinstance(spec, PassiveJoint):
        return spec
    valid = [f.name for f in fields(PassiveJoint)]
    if not isinstance(spec, Mapping) or any(k not in valid for k in spec):
        raise ModelError(f"passive[{name!r}] must be a PassiveJoint or a dict with keys "
                         f"{valid}, received {spec!r}")
    return PassiveJoint(**spec)


def _check_arguments(lock: Any, passive: Any, mount: Any, name: Any, params: Any,
                     geometry: Any) -> tuple[str, ...]:
    """Types of :func:`load_robot`'s plain arguments (ModelError naming the argument);
    returns ``lock`` as a tuple of names (a single name is one joint, not its letters)."""
    from .errors import ModelError

    if isinstance(lock, str):
        lock = (lock,)
    if not isinstance(lock, (tuple, list, set, frozenset)) or not all(
            isinstance(j, str) for j in lock):
        raise ModelError(f"lock must be a list of joint names, received {lock!r}")
    for arg, val, kind in (("passive", passive, Mapping), ("params", params, Mapping),
                           ("mount", mount, str), ("name", name, str)):
        if val is not None and not isinstance(val, kind):
            what = "a dict" if kind is Mapping else "a str"
            raise ModelError(f"{arg} must be {what} or None, received {val!r}")
    if not isinstance(geometry, (bool, np.bool_)):
        raise ModelError(f"geometry must be True or False, received {geometry!r}")
    return tuple(lock)
