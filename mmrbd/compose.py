"""URDF(s) → one validated, composed Pinocchio model of a mobile manipulator.

Composition (all at the URDF level, then one Pinocchio build)::

    mmrbd_world ─x (prismatic, world x)─ ─y (prismatic, world y)─ ─θ (revolute, world z)─
        └─ fixed, offset −O ─ base root link ─ … base links …
                                 ├─ (car-like: φ steering body at (L, 0))
                                 └─ mount link ─ fixed (mount_pose) ─ arm root ─ … arm …

* q = [x, y, θ, (φ,) other joints in Pinocchio's depth-first order]; nq == nv always.
* Wheels are **locked** by default (``wheels="locked"``): every ``continuous`` joint on the base
  URDF's root body (the root link and links fixed to it) is made fixed, its link's mass merging
  into the base; the wheels' spin inertia is not modelled and the rolling constraint is imposed
  on (x, y, θ) instead. So is every ``continuous`` joint on a body such a joint carries: a
  caster's wheel below its (continuous) swivel is locked with it, not left an actuated joint.
* With ``wheels="coordinates"`` (differential drive only) the two drive wheels stay joints:
  q = [x, y, θ, φ_right, φ_left, arm…]. Each wheel joint is re-attached (same world pose) to a
  massless carrier link fixed to the θ link, so Pinocchio puts the wheels right after θ; the
  base model becomes a :class:`~mmrbd.bases.DifferentialDriveWheels` (rolling constraints of
  both wheels). Other continuous joints on the root body (casters) stay locked.
  ``wheels="contact"`` composes the same way (:func:`mmrbd.load_robot` then makes the base
  :mod:`mmrbd.contact`'s), its errors naming ``wheels='contact'``.
* With ``casters="kinematic"`` (differential drive, locked drive wheels) each swivel caster (a
  continuous joint about the base's +z on the root body, carrying one continuous wheel joint)
  stays two joints: q = [x, y, θ, β_1, ψ_1, …, arm…], the swivel re-attached to a carrier link
  fixed to the θ link as the wheels are; the base model becomes a
  :class:`~mmrbd.bases.DifferentialDriveCasters` (each caster wheel rolls without slipping).
* Other ``continuous`` joints become unbounded revolute joints (one angle coordinate, not
  Pinocchio's (cos, sin) pair), so q and ν index the same joints. URDF ``mimic`` tags are not
  enforced by default: a mimic joint is an independent coordinate (Pinocchio's default). With
  ``mimic=True`` they are (``ComposedUrdf.mimic``): the follower stays a coordinate of q, but the
  Robot's S ties its rate to its leader's (see :class:`mmrbd.Robot`).
* Arm link/joint names that clash with the base's are prefixed with ``arm_``.
"""

from __future__ import annotations

import copy
import math
import os
import warnings
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yourdfpy

from .bases import (
    BaseModel,
    CarLike,
    DifferentialDrive,
    DifferentialDriveCasters,
    DifferentialDriveWheels,
    Mecanum,
    OmniWheel,
    SwivelCaster,
)
from .errors import ModelError, UnknownNameError, URDFError
from .urdf_io import UrdfSource, read_urdf, root_link

__all__ = ["AXLE_EXACT", "AXLE_TOLERANCE", "BASE_JOINTS", "CASTER_MODES", "MECANUM_HINT",
           "WHEEL_MODES", "ComposedUrdf", "axle_misalignment", "check_wheels_mode", "compose",
           "mecanum_from_urdf", "recognise_base", "recognise_mecanum", "urdf_wheel_radius"]

#: Names of the joints mmrbd adds for the planar base pose, in q order.
BASE_JOINTS = ("mmrbd_base_x", "mmrbd_base_y", "mmrbd_base_theta")
STEERING_JOINT = "mmrbd_base_phi"
_WORLD = "mmrbd_world"
#: valid values of ``wheels=`` ("contact" composes as "coordinates": :func:`mmrbd.load_robot`
#: then turns the wheel-coordinate base into the contact one)
WHEEL_MODES = ("locked", "coordinates", "contact")
#: the largest angle [rad] between a drive wheel's URDF axle and the model's axle (the base's
#: ±y) that is taken as that axle. URDFs write π/2 as 1.5708 (3.7e-6 rad off) or 1.57
#: (8e-4 rad off, e.g. TurtleBot3): those load, modelled with the axle exactly along ±y, with a
#: warning above AXLE_EXACT (check_robot's wheel check, limit 1e-9, then measures ≈ the angle
#: and says so); a wheel visibly tilted (0.11° or more) is refused by name
AXLE_TOLERANCE = 2e-3
#: below this angle [rad] the URDF's axle is the model's to round-off (π/2 to 11 digits, as in
#: TIAGo's URDF, is 5e-12 rad off): no warning
AXLE_EXACT = 1e-10
#: valid values of ``casters=``
CASTER_MODES = ("locked", "kinematic")
_UNBOUNDED = 1e6  # written into the URDF for unbounded joints, replaced by ±inf in the model
#: a URDF whose robot name, wheel joint names or wheel link names contain this (any case) is
#: recognised as a mecanum base when it has no differential drive (``base_model=None``)
MECANUM_HINT = "mecanum"


class ComposedUrdf:
    """The composed URDF (yourdfpy model), the base model and bookkeeping for the Robot.

    ``base_joints``: the joints of q's base block in q order (mmrbd's x, y, θ (, φ) joints,
    then the wheel joints with ``wheels="coordinates"``)."""

    def __init__(
        self,
        robot: yourdfpy.Robot,
        base_model: BaseModel,
        unbounded_joints: tuple[str, ...],
        locked_wheels: tuple[str, ...],
        renamed: dict[str, str],
        sources: tuple[str, ...],
        base_joints: tuple[str, ...] = BASE_JOINTS,
        mimic: tuple[tuple[str, str, float, float], ...] = (),
    ) -> None:
        self.robot = robot
        self.base_model = base_model
        self.unbounded_joints = unbounded_joints
        self.locked_wheels = locked_wheels
        self.renamed = renamed
        self.sources = sources
        #: the Pinocchio joints of the base block of q, in q order
        self.base_joints = base_joints
        #: enforced mimic joints: (follower, leader, multiplier, offset), q_f = m q_l + offset
        self.mimic = mimic

    def xml(self) -> str:
        urdf = yourdfpy.URDF(robot=self.robot, build_scene_graph=False, load_meshes=False,
                             filename_handler=_identity)
        out = urdf.write_xml_string()
        return out.decode("utf-8") if isinstance(out, bytes) else str(out)


# --------------------------------------------------------------------------------------------
# helpers on yourdfpy models


def _identity(fname: str) -> str:
    """yourdfpy calls a filename handler when writing meshes; mmrbd resolves paths itself."""
    return fname


def _origin(joint: yourdfpy.Joint) -> np.ndarray:
    return np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)


def _axis(joint: yourdfpy.Joint) -> np.ndarray:
    a = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, dtype=float)
    return a / np.linalg.norm(a)


def axle_misalignment(axis: Any, direction: Any = (0.0, 1.0, 0.0)) -> float:
    """The angle [rad] in [0, π/2] between the lines of ``axis`` (3,) and ``direction`` (3,) (the
    sign of either does not count): ≤ :data:`AXLE_TOLERANCE` is "along ±direction"."""
    a, d = np.asarray(axis, float), np.asarray(direction, float)
    return float(math.atan2(np.linalg.norm(np.cross(a, d)), abs(float(a @ d))))


def _check_axle(label: str, joint: str, axis: np.ndarray, frame: str, what: str) -> None:
    """ModelError unless ``axis`` (in ``frame``, the base's) is along ±y within
    :data:`AXLE_TOLERANCE`; the message names the joint, the axle and its angle off ±y."""
    off = axle_misalignment(axis)
    where = (f"{label}: wheel joint {joint!r} has axle direction {axis.round(3)} in the frame "
             f"of {frame!r}, {off:.3g} rad ({math.degrees(off):.3g}°) off ±y")
    if off > AXLE_TOLERANCE:
        raise ModelError(f"{where}; {what} needs the axle along the base's y axis (x forward) "
                         f"within {AXLE_TOLERANCE:g} rad")
    if off > AXLE_EXACT:
        warnings.warn(f"{where}: modelled as exactly along ±y (write π/2 to 11 digits in the "
                      f"URDF to make the two agree; check_robot's wheel check measures the "
                      f"difference)", stacklevel=3)


def _rigid_group(robot: yourdfpy.Robot, link: str) -> dict[str, np.ndarray]:
    """Links rigidly attached (by fixed joints) to ``link``, with their pose in its frame."""
    out = {link: np.eye(4)}
    stack = [link]
    while stack:
        parent = stack.pop()
        for j in robot.joints:
            if j.parent == parent and j.type == "fixed":
                out[j.child] = out[parent] @ _origin(j)
                stack.append(j.child)
    return out


def _subtree_links(robot: yourdfpy.Robot, link: str) -> set[str]:
    out, stack = set(), [link]
    while stack:
        n = stack.pop()
        out.add(n)
        stack.extend(j.child for j in robot.joints if j.parent == n)
    return out


def _link_mass(link: yourdfpy.Link) -> float:
    if link.inertial is None or link.inertial.mass is None:
        return 0.0
    return float(link.inertial.mass)


def _wheel_radius(link: yourdfpy.Link) -> float | None:
    for geom_list in (link.collisions, link.visuals):
        for item in geom_list:
            g = item.geometry
            if g is None:
                continue
            if g.cylinder is not None:
                return float(g.cylinder.radius)
            if g.sphere is not None:
                return float(g.sphere.radius)
    return None


# --------------------------------------------------------------------------------------------
# base recognition


def recognise_base(robot: yourdfpy.Robot, label: str) -> tuple[DifferentialDrive, tuple[str, str]]:
    """Find two coaxial ``continuous`` wheel joints on the base's root body.

    Returns the :class:`DifferentialDrive` (R from the wheel links' cylinder or sphere geometry,
    b from the joint origins, O their midpoint) and the names of the (right, left) wheel joints.

    Raises:
        ModelError: no unique pair of coaxial wheels, an axle not along the base's y axis, or
            no primitive geometry to read the wheel radius from. The message says to pass
            ``base_model=``.
    """
    root = root_link(robot)
    links = {link.name: link for link in robot.links}
    cands = _root_wheels(robot)
    hint = (
        "pass base_model=mmrbd.DifferentialDrive(wheel_radius=..., half_track=...), "
        "mmrbd.CarLike(...), mmrbd.Holonomic() or, for four mecanum wheels, "
        "mmrbd.mecanum_from_urdf(urdf)"
    )
    pairs = []
    for i in range(len(cands)):
        for k in range(i + 1, len(cands)):
            (_, p1, a1), (_, p2, a2) = cands[i], cands[k]
            d = p2 - p1
            dist = float(np.linalg.norm(d))
            off_axis = float(np.linalg.norm(np.cross(d, a1)))
            if abs(abs(float(a1 @ a2)) - 1.0) < 1e-6 and off_axis < 1e-6 * max(1.0, dist):
                pairs.append((cands[i], cands[k]))
    if len(pairs) != 1:
        names = [c[0].name for c in cands]
        raise ModelError(
            f"{label}: cannot recognise the base: found {len(pairs)} pairs of coaxial continuous "
            f"joints on the root body {root!r} (continuous joints there: {names}); {hint}"
        )
    (j1, p1, a1), (j2, p2, a2) = pairs[0]
    try:
        for j, a in ((j1, a1), (j2, a2)):
            _check_axle(label, j.name, a, root, "a differential drive")
    except ModelError as exc:
        raise ModelError(f"{exc}; {hint}") from None
    if p1[1] > p2[1]:
        (j1, p1), (j2, p2) = (j2, p2), (j1, p1)
    r1, r2 = _wheel_radius(links[j1.child]), _wheel_radius(links[j2.child])
    if r1 is None or r2 is None:
        raise ModelError(
            f"{label}: wheel links {j1.child!r}/{j2.child!r} have no cylinder or sphere geometry "
            f"to read the wheel radius from; {hint}"
        )
    if abs(r1 - r2) > 1e-6 * max(r1, r2):
        raise ModelError(f"{label}: the two wheels have different radii {r1} and {r2}; {hint}")
    mid = 0.5 * (p1 + p2)
    dd = DifferentialDrive(
        wheel_radius=r1,
        half_track=0.5 * float(np.linalg.norm(p2 - p1)),
        axle_midpoint=(float(mid[0]), float(mid[1])),
        wheel_names=(j1.name, j2.name),
    )
    return dd, (j1.name, j2.name)


def urdf_wheel_radius(robot: yourdfpy.Robot, joint: str) -> float | None:
    """The radius [m] of the cylinder or sphere (collision first, then visual) of the child link
    of ``joint``, or None when it has none."""
    by_name = {j.name: j for j in robot.joints}
    if joint not in by_name:
        raise UnknownNameError("joint", joint, by_name)
    links = {link.name: link for link in robot.links}
    return _wheel_radius(links[by_name[joint].child])


def _root_wheels(robot: yourdfpy.Robot) -> list[tuple[yourdfpy.Joint, np.ndarray, np.ndarray]]:
    """(joint, position, axis) of each ``continuous`` joint on the root body, in its frame."""
    group = _rigid_group(robot, root_link(robot))
    out = []
    for j in robot.joints:
        if j.type == "continuous" and j.parent in group:
            T = group[j.parent] @ _origin(j)
            out.append((j, T[:3, 3].copy(), T[:3, :3] @ _axis(j)))
    return out


def _mecanum_hinted(robot: yourdfpy.Robot) -> bool:
    """True when the robot's name or a root-body wheel joint's or link's name says mecanum."""
    names = [robot.name or ""] + [n for j, _, _ in _root_wheels(robot) for n in (j.name, j.child)]
    return any(MECANUM_HINT in n.lower() for n in names)


def recognise_mecanum(robot: yourdfpy.Robot, label: str,
                      roller_angle: float = math.pi / 4) -> Mecanum:
    """A :class:`~mmrbd.bases.Mecanum` base from four ``continuous`` wheel joints on the root body.

    A URDF has no rollers, so the roller angle γ0 is an argument (default 45°) and the rollers
    are taken to be in the standard arrangement of :class:`~mmrbd.bases.Mecanum` (front-left and
    rear-right γ = −γ0, the other two +γ0: moving left spins front-left and rear-right backwards).
    The URDF gives the rest: the wheel centres (±a, ±b) (a rectangle centred on the root link's
    origin, which is q's (x, y)), R from the wheel links' cylinder or sphere, and each wheel's
    sense from its joint axis (±y: a wheel whose axis is −y gets heading π, so a positive joint
    rate still is the model's rate). With every axis +y the result is the standard
    ``Mecanum(R, a, b, γ0, wheel_names)``; otherwise the same wheels as ``OmniWheel`` s.

    Raises:
        ModelError: not four wheel joints, an axle not along the base's y axis, centres that
            are not (±a, ±b) about the root link's origin, no primitive geometry to read R from,
            or different radii; the message names what was found.
    """
    root = root_link(robot)
    found = _root_wheels(robot)
    hint = ("pass base_model=mmrbd.Mecanum(wheel_radius=..., wheels=(mmrbd.OmniWheel(...), ...)) "
            "for another layout")
    if len(found) != 4:
        raise ModelError(f"{label}: a mecanum base needs 4 continuous wheel joints on the root "
                         f"body {root!r}, found {len(found)}: {[j.name for j, _, _ in found]}; "
                         f"{hint}")
    try:
        for j, _, a in found:
            _check_axle(label, j.name, a, root, "a mecanum wheel")
        order, a_half, b_half = _mecanum_quadrants(found, label, root)
        r = _common_radius(robot, [j for j, _, _ in order], label)
    except ModelError as exc:
        raise ModelError(f"{exc}; {hint}") from None
    names = tuple(j.name for j, _, _ in order)
    if all(a[1] > 0 for _, _, a in order):
        return Mecanum(wheel_radius=r, half_length=a_half, half_width=b_half,
                       roller_angle=roller_angle, wheel_names=names)
    corners = ((a_half, b_half), (a_half, -b_half), (-a_half, -b_half), (-a_half, b_half))
    return Mecanum(wheel_radius=r, wheels=tuple(
        OmniWheel(c, sg * roller_angle, 0.0 if a[1] > 0 else math.pi, j.name)
        for c, sg, (j, _, a) in zip(corners, (-1.0, 1.0, -1.0, 1.0), order)))


_Wheel = tuple[yourdfpy.Joint, np.ndarray, np.ndarray]


def _mecanum_quadrants(found: list[_Wheel], label: str, root: str
                       ) -> tuple[list[_Wheel], float, float]:
    """The four (joint, centre, axis) in the order front-left, front-right, rear-right,
    rear-left (the quadrants of (±a, ±b)), and a, b [m]; ModelError unless the centres are a
    rectangle (±a, ±b) centred on the root link's origin, one wheel in each quadrant."""
    a_half, b_half = (float(np.mean([abs(p[k]) for _, p, _ in found])) for k in (0, 1))
    quadrant = {(1.0, 1.0): 0, (1.0, -1.0): 1, (-1.0, -1.0): 2, (-1.0, 1.0): 3}
    order: list[_Wheel | None] = [None] * 4
    for w in found:
        k = quadrant.get((float(np.sign(w[1][0])), float(np.sign(w[1][1]))))
        if k is not None and order[k] is None:
            order[k] = w
    tol = 1e-6 * max(1.0, a_half, b_half)
    placed = [w for w in order if w is not None]
    if len(placed) != 4 or any(
            abs(abs(p[0]) - a_half) > tol or abs(abs(p[1]) - b_half) > tol for _, p, _ in found):
        centres = {j.name: (round(float(p[0]), 6), round(float(p[1]), 6)) for j, p, _ in found}
        raise ModelError(f"{label}: the wheel centres {centres} (m, frame of {root!r}) are not "
                         f"a rectangle (±a, ±b) centred on its origin, one wheel in each "
                         f"quadrant")
    return placed, a_half, b_half


def _common_radius(robot: yourdfpy.Robot, joints: list[yourdfpy.Joint], label: str) -> float:
    """R [m] of the wheel links' cylinders or spheres; ModelError if one has none or the radii
    differ (relative 1e-6)."""
    found_r = [urdf_wheel_radius(robot, j.name) for j in joints]
    radii = [x for x in found_r if x is not None]
    if len(radii) != len(joints):
        raise ModelError(f"{label}: the wheel links {[j.child for j in joints]} need "
                         f"cylinder or sphere geometry to read the wheel radius from")
    r = radii[0]
    if any(abs(x - r) > 1e-6 * r for x in radii):
        raise ModelError(f"{label}: the mecanum wheels have different radii {radii} m")
    return r


def mecanum_from_urdf(urdf: Any, roller_angle: float = math.pi / 4, *,
                      package_dirs: Any = None,
                      xacro_args: Any = None) -> Mecanum:
    """:func:`recognise_mecanum` on a URDF given as a path, XML text or xacro (the base's URDF,
    or one combined URDF): ``load_robot(base=urdf, base_model=mmrbd.mecanum_from_urdf(urdf))``.

    Args:
        urdf: the URDF (read and validated by :func:`mmrbd.urdf_io.read_urdf`).
        roller_angle: γ0 [rad], the rollers' angle to the wheel axle's normal, 0 < γ0 < 85°
            (not in a URDF: 45° for the usual mecanum wheel).
        package_dirs, xacro_args: as for :func:`mmrbd.load_robot` (a xacro's ``$(find pkg)``).
    """
    src = read_urdf(urdf, "base", xacro_args=xacro_args,
                    package_dirs=package_search_dirs(package_dirs))
    return recognise_mecanum(src.robot, src.label, roller_angle)


def _recognise(robot: yourdfpy.Robot, label: str) -> BaseModel:
    """``base_model=None``: a differential drive; failing that a mecanum base when the names
    say so (:data:`MECANUM_HINT`); otherwise the differential drive's error."""
    try:
        dd, _ = recognise_base(robot, label)
    except ModelError:
        if _mecanum_hinted(robot):
            return recognise_mecanum(robot, label)
        raise
    return dd


# --------------------------------------------------------------------------------------------
# mesh paths


def _inside(path: Path, root: Path) -> bool:
    try:
        path.resolve().relative_to(root.resolve())
    except ValueError:
        return False
    return True


def _resolve_mesh(
    filename: str, src: UrdfSource, package_dirs: Sequence[Path]
) -> str:
    """Absolute path of a mesh; refuses paths that escape their package (or the URDF's folder's
    parent, for relative paths)."""
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        pkg, _, rel = rest.partition("/")
        searched: list[str] = []
        roots = list(package_dirs)
        if src.path is not None:
            roots += [p for p in src.path.parents if p.name == pkg]
        for d in roots:
            for cand, pkg_root in ((d / pkg / rel, d / pkg),
                                   (d / rel, d) if d.name == pkg else (None, None)):
                if cand is None or pkg_root is None:
                    continue
                if not _inside(cand, pkg_root):
                    raise URDFError(
                        f"mesh {filename!r} escapes its package directory {str(pkg_root)!r}",
                        src.label,
                    )
                searched.append(str(cand))
                if cand.is_file():
                    return str(cand.resolve())
        raise URDFError(
            f"mesh {filename!r} not found (searched {searched or 'nothing'}); "
            "pass package_dirs=[folder containing the package]",
            src.label,
        )
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    p = Path(filename)
    if not p.is_absolute():
        if src.directory is None:
            raise URDFError(
                f"relative mesh path {filename!r} in a URDF given as a string; "
                "use absolute or package:// paths",
                src.label,
            )
        if not _inside(src.directory / p, src.directory.parent):
            raise URDFError(
                f"relative mesh path {filename!r} escapes the URDF's folder "
                f"{str(src.directory)!r} (one level up, as in ../meshes, is allowed)",
                src.label,
            )
        p = src.directory / p
    if not p.is_file():
        raise URDFError(f"mesh file {str(p)!r} not found", src.label)
    return str(p.resolve())


def _absolutise_meshes(robot: yourdfpy.Robot, src: UrdfSource, package_dirs: Sequence[Path]):
    for link in robot.links:
        for item in (*link.visuals, *link.collisions):
            if item.geometry is not None and item.geometry.mesh is not None:
                item.geometry.mesh.filename = _resolve_mesh(
                    item.geometry.mesh.filename, src, package_dirs
                )


def package_search_dirs(package_dirs: str | os.PathLike[str] | Iterable[Any] | None) -> list[Path]:
    """The folders searched for ``package://`` URIs: the given ones, then $ROS_PACKAGE_PATH."""
    if package_dirs is None:
        dirs: list[Any] = []
    elif isinstance(package_dirs, (str, os.PathLike)):
        dirs = [package_dirs]
    else:
        dirs = list(package_dirs)
    dirs += [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return [Path(d).expanduser() for d in dirs]


# --------------------------------------------------------------------------------------------
# composition


def _limit(lower: float, upper: float) -> yourdfpy.Limit:
    return yourdfpy.Limit(effort=0.0, velocity=0.0, lower=lower, upper=upper)


def _tf(xyz: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def _mount_pose_matrix(mount_pose: Any) -> np.ndarray:
    if mount_pose is None:
        return np.eye(4)
    if isinstance(mount_pose, pin.SE3):
        return np.asarray(mount_pose.homogeneous, dtype=float)
    T = np.asarray(mount_pose, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ModelError(f"mount_pose must be a finite 4×4 matrix or pin.SE3, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ModelError("mount_pose's rotation block is not a rotation matrix")
    return T


def _prefix_clashes(
    arm: yourdfpy.Robot, taken_links: set[str], taken_joints: set[str], prefix: str = "arm_"
) -> dict[str, str]:
    renamed: dict[str, str] = {}
    link_map: dict[str, str] = {}
    for link in arm.links:
        if link.name in taken_links:
            new = prefix + link.name
            while new in taken_links:
                new = prefix + new
            link_map[link.name] = new
            renamed[link.name] = new
            link.name = new
    for j in arm.joints:
        j.parent = link_map.get(j.parent, j.parent)
        j.child = link_map.get(j.child, j.child)
        if j.name in taken_joints:
            new = prefix + j.name
            while new in taken_joints:
                new = prefix + new
            renamed[j.name] = new
            j.name = new
    return renamed


def check_wheels_mode(wheels: Any) -> str:
    """``wheels`` if it is one of :data:`WHEEL_MODES`: a ModelError for a non-string, an
    UnknownNameError listing the modes for an unknown one."""
    if not isinstance(wheels, str):
        raise ModelError(f"wheels must be one of {list(WHEEL_MODES)} (a string), got {wheels!r}")
    if wheels not in WHEEL_MODES:
        raise UnknownNameError("wheels mode", wheels, WHEEL_MODES)
    return wheels


def compose(
    urdf: Any = None,
    *,
    base: Any = None,
    arm: Any = None,
    mount: str | None = None,
    mount_pose: Any = None,
    base_model: BaseModel | None = None,
    package_dirs: Sequence[Path] = (),
    geometry: bool = True,
    lock: Sequence[str] = (),
    wheels: str = "locked",
    mimic: bool = False,
    casters: str = "locked",
) -> ComposedUrdf:
    """Read, validate and compose the URDF(s); see the module docstring for the layout."""
    check_wheels_mode(wheels)
    if casters not in CASTER_MODES:
        raise UnknownNameError("casters mode", str(casters), CASTER_MODES)
    if (urdf is None) == (base is None):
        raise ModelError("give either urdf= (one combined URDF) or base= (plus optionally arm=)")
    if urdf is not None and arm is not None:
        raise ModelError("arm= goes with base=, not with a combined urdf=")
    main = read_urdf(urdf if urdf is not None else base, "urdf" if urdf is not None else "base")
    base_robot = copy.deepcopy(main.robot)
    sources = [main.label]
    if geometry:
        _absolutise_meshes(base_robot, main, package_dirs)

    if base_model is None:
        base_model = _recognise(base_robot, main.label)
    elif not isinstance(base_model, BaseModel):
        raise ModelError(
            f"base_model must be a DifferentialDrive, CarLike or Holonomic, "
            f"got {type(base_model).__name__}"
        )
    locked = _base_wheels(base_robot)
    carriers: tuple[list[yourdfpy.Link], list[yourdfpy.Joint]] = ([], [])
    base_joints: tuple[str, ...] = BASE_JOINTS
    if wheels != "locked":  # "coordinates", or "contact" (the same layout)
        base_model = _wheel_coordinates(base_robot, base_model, locked, main.label, wheels)
        assert isinstance(base_model, DifferentialDriveWheels)
        locked = tuple(n for n in locked if n not in base_model.wheel_names)
        carriers = _attach_wheels_to_carriers(base_robot, base_model)
        base_joints = (*BASE_JOINTS, *base_model.wheel_names)
    if isinstance(base_model, DifferentialDriveCasters) and casters != "kinematic":
        raise ModelError(f"{main.label}: base_model DifferentialDriveCasters needs "
                         "casters='kinematic'")
    if casters == "kinematic":
        if wheels != "locked":
            raise ModelError(f"{main.label}: casters='kinematic' needs wheels='locked' (moving "
                             "casters with wheel coordinates are not supported)")
        base_model = _caster_model(base_robot, base_model, main.label)
        moving = base_model.coordinate_names[3:]
        locked = tuple(n for n in locked if n not in moving)
        carriers = _attach_casters_to_carriers(base_robot, base_model)
        base_joints = (*BASE_JOINTS, *moving)

    root = root_link(base_robot)
    links = list(base_robot.links)
    joints = list(base_robot.joints)
    renamed: dict[str, str] = {}

    if arm is not None:
        arm_src = read_urdf(arm, "arm")
        sources.append(arm_src.label)
        arm_robot = copy.deepcopy(arm_src.robot)
        if geometry:
            _absolutise_meshes(arm_robot, arm_src, package_dirs)
        base_links = {link.name for link in links}
        mount_link = root if mount is None else mount
        if mount_link not in base_links:
            raise UnknownNameError("mount frame", mount_link, base_links)
        reserved_links = base_links | {_WORLD, "mmrbd_x_link", "mmrbd_y_link", "mmrbd_theta_link"}
        reserved_joints = {j.name for j in joints} | set(BASE_JOINTS) | {"mmrbd_mount"}
        renamed = _prefix_clashes(arm_robot, reserved_links, reserved_joints)
        arm_root = root_link(arm_robot)
        links += arm_robot.links
        joints += arm_robot.joints
        joints.append(
            yourdfpy.Joint(
                name="mmrbd_mount", type="fixed", parent=mount_link, child=arm_root,
                origin=_mount_pose_matrix(mount_pose),
            )
        )
    elif mount is not None or mount_pose is not None:
        raise ModelError("mount= and mount_pose= need an arm= URDF")

    if lock:
        movable = [j.name for j in joints if j.type != "fixed"]
        for name in lock:
            if name not in movable:
                raise UnknownNameError("joint to lock", name, movable)
            if name in base_joints:
                raise ModelError(f"cannot lock {name!r}: it is a base coordinate ("
                                 + (f"wheels={wheels!r}); use wheels='locked'" if wheels !=
                                    "locked" else "casters='kinematic'); use casters='locked'"))
        locked = (*locked, *(n for n in lock if n not in locked))
    unbounded: list[str] = []
    for j in joints:
        if j.name in locked:
            j.type = "fixed"
        elif j.type == "continuous":
            j.type = "revolute"
            lim = j.limit or yourdfpy.Limit()
            j.limit = yourdfpy.Limit(
                effort=lim.effort or 0.0, velocity=lim.velocity or 0.0,
                lower=-_UNBOUNDED, upper=_UNBOUNDED,
            )
            unbounded.append(j.name)

    ox, oy = base_model.axle_midpoint if hasattr(base_model, "axle_midpoint") else (0.0, 0.0)
    new_links = [
        yourdfpy.Link(name=_WORLD),
        yourdfpy.Link(name="mmrbd_x_link"),
        yourdfpy.Link(name="mmrbd_y_link"),
        yourdfpy.Link(name="mmrbd_theta_link"),
    ]
    new_joints = [
        yourdfpy.Joint(name=BASE_JOINTS[0], type="prismatic", parent=_WORLD, child="mmrbd_x_link",
                       axis=np.array([1.0, 0.0, 0.0]), limit=_limit(-_UNBOUNDED, _UNBOUNDED)),
        yourdfpy.Joint(name=BASE_JOINTS[1], type="prismatic", parent="mmrbd_x_link",
                       child="mmrbd_y_link", axis=np.array([0.0, 1.0, 0.0]),
                       limit=_limit(-_UNBOUNDED, _UNBOUNDED)),
        yourdfpy.Joint(name=BASE_JOINTS[2], type="revolute", parent="mmrbd_y_link",
                       child="mmrbd_theta_link", axis=np.array([0.0, 0.0, 1.0]),
                       limit=_limit(-_UNBOUNDED, _UNBOUNDED)),
        yourdfpy.Joint(name="mmrbd_base_root", type="fixed", parent="mmrbd_theta_link",
                       child=root, origin=_tf((-ox, -oy, 0.0))),
    ]
    new_links += carriers[0]
    new_joints += carriers[1]
    unbounded += list(BASE_JOINTS)
    if isinstance(base_model, CarLike):
        base_joints = (*BASE_JOINTS, STEERING_JOINT)
        inertia = base_model.steering_inertia
        new_links.append(
            yourdfpy.Link(
                name="mmrbd_steering_link",
                inertial=yourdfpy.Inertial(
                    origin=np.eye(4), mass=0.0,
                    inertia=np.diag([0.5 * inertia, 0.5 * inertia, inertia]),
                ),
            )
        )
        # named so that it sorts before mmrbd_base_root: Pinocchio visits children in name
        # order, which puts φ right after θ in q
        new_joints.append(
            yourdfpy.Joint(name=STEERING_JOINT, type="revolute", parent="mmrbd_theta_link",
                           child="mmrbd_steering_link", axis=np.array([0.0, 0.0, 1.0]),
                           origin=_tf((base_model.wheelbase, 0.0, 0.0)),
                           limit=_limit(-np.pi / 2, np.pi / 2))
        )
    materials = {m.name: m for m in base_robot.materials if m.name}
    if arm is not None:
        for m in arm_robot.materials:
            if m.name and m.name not in materials:
                materials[m.name] = m
    name = base_robot.name or "mmrbd_robot"
    if arm is not None:
        name = f"{name}+{arm_robot.name or 'arm'}"
    robot = yourdfpy.Robot(
        name=name,
        links=new_links + links,
        joints=new_joints + joints,
        materials=list(materials.values()),
    )
    _check_moving_links(robot, sources[0], exclude=BASE_JOINTS)
    enforced = _mimic_joints(joints, locked, sources[0]) if mimic else ()
    return ComposedUrdf(robot, base_model, tuple(unbounded), tuple(locked), renamed,
                        tuple(sources), base_joints, enforced)


def _base_wheels(robot: yourdfpy.Robot) -> tuple[str, ...]:
    """The joints locked as wheels (module docstring), in URDF order: every ``continuous`` joint
    on the base's root body and, repeatedly, on the bodies those carry (a caster's wheel below
    its swivel), so that no part of a caster becomes an actuated coordinate."""
    body = set(_rigid_group(robot, root_link(robot)))
    found: set[str] = set()
    grew = True
    while grew:
        new = [j for j in robot.joints
               if j.type == "continuous" and j.parent in body and j.name not in found]
        for j in new:
            found.add(j.name)
            body |= set(_rigid_group(robot, j.child))
        grew = bool(new)
    return tuple(j.name for j in robot.joints if j.name in found)


def _mimic_joints(joints: list[yourdfpy.Joint], locked: Sequence[str],
                  label: str) -> tuple[tuple[str, str, float, float], ...]:
    """(follower, leader, multiplier, offset) of each moving joint with a ``<mimic>`` tag
    (a locked follower is skipped). Raises ModelError for a leader that is locked, missing, or
    itself a follower."""
    moving = {j.name: j for j in joints if j.type != "fixed" and j.name not in locked}
    out = []
    for j in moving.values():
        m = j.mimic
        if m is None:
            continue
        if m.joint not in moving:
            raise ModelError(f"{label}: mimic joint {j.name!r} follows {m.joint!r}, which is "
                             "locked or not a moving joint; lock both or neither")
        if moving[m.joint].mimic is not None:
            raise ModelError(f"{label}: mimic joint {j.name!r} follows {m.joint!r}, itself a "
                             "mimic joint (chains are not supported)")
        out.append((j.name, m.joint, 1.0 if m.multiplier is None else float(m.multiplier),
                    0.0 if m.offset is None else float(m.offset)))
    return tuple(out)


def _wheel_coordinates(robot: yourdfpy.Robot, base_model: BaseModel,
                       candidates: tuple[str, ...], label: str,
                       mode: str = "coordinates") -> DifferentialDriveWheels:
    """The :class:`DifferentialDriveWheels` for ``wheels="coordinates"`` (and ``"contact"``,
    ``mode``, named in the errors): the (recognised or given) differential drive, whose wheel
    names must be continuous joints on the root body; each wheel's sign is that of its joint
    axis along the base's y (forward rolling > 0)."""
    if not isinstance(base_model, DifferentialDrive):
        raise ModelError(f"{label}: wheels={mode!r} needs a differential drive base, "
                         f"got {type(base_model).__name__}; use wheels='locked'")
    group = _rigid_group(robot, root_link(robot))
    by_name = {j.name: j for j in robot.joints}
    signs = []
    for name in base_model.wheel_names:
        if name not in candidates:
            raise UnknownNameError("wheel joint (continuous, on the base's root body)", name,
                                   candidates)
        j = by_name[name]
        a = (group[j.parent] @ _origin(j))[:3, :3] @ _axis(j)
        _check_axle(label, name, a, root_link(robot), f"wheels={mode!r}")
        signs.append(1.0 if a[1] > 0 else -1.0)
    return DifferentialDriveWheels(
        wheel_radius=base_model.wheel_radius, half_track=base_model.half_track,
        axle_midpoint=base_model.axle_midpoint, wheel_names=base_model.wheel_names,
        wheel_signs=(signs[0], signs[1]),
    )


def _attach_to_carriers(
    robot: yourdfpy.Robot, axle_midpoint: tuple[float, float], joint_names: Sequence[str],
    carrier: Callable[[int], tuple[str, str]],
) -> tuple[list[yourdfpy.Link], list[yourdfpy.Joint]]:
    """Re-attach each joint of ``joint_names`` (same pose) to a massless carrier link fixed to
    the θ link; ``carrier(k)`` names the k-th carrier (link, fixed joint). Pinocchio visits a
    link's children in joint-name order: the carrier joints, ``mmrbd_base_0wheel_carrier``,
    ``mmrbd_base_1wheel_carrier`` (a differential drive's two wheels) and
    ``mmrbd_base_caster000_carrier``… (zero-padded, so up to 1000 sort in order), all sort
    before ``mmrbd_base_phi``/``mmrbd_base_root``: their joints come right after θ in q.
    Returns the carrier links and fixed joints to add."""
    group = _rigid_group(robot, root_link(robot))
    ox, oy = axle_midpoint
    by_name = {j.name: j for j in robot.joints}
    links, joints = [], []
    for k, name in enumerate(joint_names):
        link_name, joint_name = carrier(k)
        links.append(yourdfpy.Link(name=link_name))
        joints.append(yourdfpy.Joint(name=joint_name, type="fixed", parent="mmrbd_theta_link",
                                     child=link_name))
        j = by_name[name]
        j.origin = _tf((-ox, -oy, 0.0)) @ group[j.parent] @ _origin(j)
        j.parent = link_name
    return links, joints


def _attach_wheels_to_carriers(
    robot: yourdfpy.Robot, dd: DifferentialDriveWheels
) -> tuple[list[yourdfpy.Link], list[yourdfpy.Joint]]:
    """The wheel joints on carriers: q = [x, y, θ, φ_right, φ_left, …]."""
    return _attach_to_carriers(robot, dd.axle_midpoint, dd.wheel_names, lambda k: (
        f"mmrbd_wheel_carrier_{k}", f"mmrbd_base_{k}wheel_carrier"))


def _caster_model(robot: yourdfpy.Robot, base_model: BaseModel,
                  label: str) -> DifferentialDriveCasters:
    """The :class:`DifferentialDriveCasters` for ``casters="kinematic"``: the (recognised or
    given) differential drive plus each swivel caster found on the root body
    (:func:`_swivel_caster`); a given ``DifferentialDriveCasters`` is used as it is."""
    if isinstance(base_model, DifferentialDriveCasters):
        moving = {j.name for j in robot.joints if j.type == "continuous"}
        for name in base_model.coordinate_names[3:]:
            if name not in moving:
                raise UnknownNameError("caster joint (continuous, in the base URDF)", name,
                                       moving)
        return base_model
    if type(base_model) is not DifferentialDrive:
        raise ModelError(f"{label}: casters='kinematic' needs a differential drive base, got "
                         f"{type(base_model).__name__}; use casters='locked'")
    group = _rigid_group(robot, root_link(robot))
    found = []
    for j in robot.joints:
        if j.type != "continuous" or j.parent not in group or j.name in base_model.wheel_names:
            continue
        T = group[j.parent] @ _origin(j)
        if abs(float((T[:3, :3] @ _axis(j))[2])) >= 0.99:  # a vertical axis: a swivel
            found.append(_swivel_caster(robot, j, T, base_model.axle_midpoint, label))
    if not found:
        raise ModelError(f"{label}: casters='kinematic' found no swivel caster (a continuous "
                         "joint about the base's z axis on the root body); use casters='locked'")
    return DifferentialDriveCasters(
        wheel_radius=base_model.wheel_radius, half_track=base_model.half_track,
        axle_midpoint=base_model.axle_midpoint, wheel_names=base_model.wheel_names,
        casters=tuple(found))


def _swivel_caster(robot: yourdfpy.Robot, swivel: yourdfpy.Joint, T: np.ndarray,
                   origin: tuple[float, float], label: str) -> SwivelCaster:
    """The :class:`SwivelCaster` of ``swivel`` (pose T in the root link's frame): its one
    continuous wheel joint below, axle along the swivel frame's ±y, centre trailing behind the
    pivot (−x) at β = 0, radius from the wheel link's cylinder or sphere."""
    where = f"{label}: caster swivel {swivel.name!r}"
    if float((T[:3, :3] @ _axis(swivel))[2]) < 0:
        raise ModelError(f"{where} turns about the base's −z; casters='kinematic' needs +z "
                         "(flip the joint's axis) or casters='locked'")
    below = _rigid_group(robot, swivel.child)
    wheels = [w for w in robot.joints if w.type == "continuous" and w.parent in below]
    if len(wheels) != 1:
        raise ModelError(f"{where} carries {len(wheels)} continuous joints "
                         f"({[w.name for w in wheels]}); a caster needs exactly one, its wheel")
    w = wheels[0]
    Tw = T @ below[w.parent] @ _origin(w)
    delta, axle = Tw[:3, 3] - T[:3, 3], Tw[:3, :3] @ _axis(w)
    if delta[0] >= 0 or abs(delta[1]) > 1e-6 * max(1.0, abs(delta[0])) or abs(axle[1]) < 0.99:
        raise ModelError(f"{where}: its wheel {w.name!r} is at {delta.round(4)} m from the "
                         f"pivot with axle {axle.round(3)} (base frame, β = 0); "
                         "casters='kinematic' needs it trailing behind the pivot (−x, y = 0) "
                         "with its axle along ±y")
    radius = _wheel_radius({link.name: link for link in robot.links}[w.child])
    if radius is None:
        raise ModelError(f"{where}: its wheel link {w.child!r} has no cylinder or sphere "
                         "geometry to read the radius from")
    return SwivelCaster(pivot=(float(T[0, 3] - origin[0]), float(T[1, 3] - origin[1])),
                        trail=float(-delta[0]), wheel_radius=radius, swivel_name=swivel.name,
                        wheel_name=w.name, wheel_sign=1.0 if axle[1] > 0 else -1.0)


def _attach_casters_to_carriers(
    robot: yourdfpy.Robot, base: DifferentialDriveCasters
) -> tuple[list[yourdfpy.Link], list[yourdfpy.Joint]]:
    """Each caster's swivel joint on a carrier: q = [x, y, θ, β_1, ψ_1, …]."""
    swivels = [c.swivel_name for c in base.casters]
    return _attach_to_carriers(robot, base.axle_midpoint, swivels, lambda k: (
        f"mmrbd_caster_carrier_{k}", f"mmrbd_base_caster{k:03d}_carrier"))


def _check_moving_links(robot: yourdfpy.Robot, label: str, exclude: Iterable[str]) -> None:
    """A joint that moves nothing (no mass in its child's subtree) makes M(q) singular."""
    links = {link.name: link for link in robot.links}
    skip = set(exclude)
    for j in robot.joints:
        if j.type == "fixed" or j.name in skip:
            continue
        sub = _subtree_links(robot, j.child)
        mass = sum(_link_mass(links[n]) for n in sub)
        has_inertia = any(
            links[n].inertial is not None and links[n].inertial.inertia is not None
            and np.any(np.asarray(links[n].inertial.inertia) != 0.0)
            for n in sub
        )
        if mass <= 0.0 and not has_inertia:
            raise URDFError(
                f"moving link {j.child!r} (child of {j.type} joint {j.name!r}) has no inertia, "
                "and nothing with mass is attached to it: the mass matrix would be singular. "
                "Give the link an <inertial> or make the joint fixed",
                label,
            )


def build_pinocchio(composed: ComposedUrdf, geometry: bool = True):
    """Build the Pinocchio model (and visual/collision geometry) from the composed URDF."""
    xml = composed.xml()
    try:
        model = pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError) as exc:
        raise URDFError(f"Pinocchio cannot build the model: {exc}", composed.sources[0]) from None
    for name in composed.unbounded_joints:
        jid = model.getJointId(name)
        iq = model.joints[jid].idx_q
        model.lowerPositionLimit[iq] = -np.inf
        model.upperPositionLimit[iq] = np.inf
    visual = collision = None
    if geometry:
        try:
            visual = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.VISUAL)
            collision = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.COLLISION)
        except (RuntimeError, ValueError) as exc:
            raise URDFError(f"cannot load the geometry: {exc}", composed.sources[0]) from None
    return model, visual, collision, xml
