"""Scenario files: one run as data (TOML) → :class:`~mmrbd.scenarios.ScenarioSetup`.

``mmrbd.load_scenario(path)`` reads the file, ``mmrbd.run_scenario(path)`` runs it, and
``mmrbd run FILE.toml --out DIR`` writes the same outputs as a named scenario. Paths in the file
are relative to the file. Every key below is checked: an unknown key raises
:class:`~mmrbd.UnknownNameError` listing the valid keys of its table, a wrong type or value a
:class:`~mmrbd.ConfigurationError` naming the key. SI units throughout.

Per-axis values ("axes") are a number (every axis), a list (one per axis, in order) or a table
``{name = value}`` (unnamed axes 0). The axes are: for friction, disturbance and the initial
offset, the coordinates ``robot.velocity_names`` (``x``, ``y``, ``theta``, the arm's joints);
for the arm reference, the arm's joints; for effort limits, ``robot.input_names``.

``[robot]`` — exactly one of ``base`` (with optional ``arm``), ``urdf`` or ``paper``:
    base          base URDF file (the arm is mounted on it); a file name is relative to the
                  scenario file, or ``package://NAME/path`` (searched in package_dirs,
                  $ROS_PACKAGE_PATH, then an installed distribution NAME, e.g.
                  "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
    arm           arm URDF file (same forms), mounted at ``mount``
    mount         link of the base to mount the arm on (default: the base's root link)
    urdf          one URDF holding base and arm
    paper         a paper robot: "gpi", "rigatos" or "dongxu"
    package_dirs  list of folders to resolve ``package://`` URIs in
    lock          list of joint names made rigid at 0 (e.g. a gripper's fingers)
    name          the robot's name (default: the URDF's)
    wheels        "locked" (default: wheel joints rigid with the base) | "coordinates" (a
                  differential drive's two wheel angles are coordinates of q, named by their
                  URDF joints, rolling constraints in S) | any other mode ``load_robot(wheels=)``
                  takes; the value goes to load_robot, which refuses an unknown one listing the
                  valid ones. The reference and the outputs keep the pose and arm layout: the
                  wheel angles start at 0 (plus any ``[initial] offset``) and are no outputs
    mimic         true | false (default false): enforce the URDF's ``<mimic>`` joints (the
                  follower's rate = multiplier × its leader's, through S)
    casters       "locked" (default: swivel casters rigid with the base) | "kinematic" (a
                  differential drive's swivel casters move: each one's swivel and wheel angles
                  are coordinates of q after x, y, θ, rolling without slipping, their rates
                  follow from ν = [v, ω, arm…]: :class:`mmrbd.DifferentialDriveCasters`); the
                  value goes to load_robot, which refuses an unknown one. As with wheel
                  coordinates the reference and the outputs keep the pose and arm layout: the
                  caster angles start at 0 (trailing; plus any ``[initial] offset``) and are
                  no outputs
    base_model    { kind = "differential-drive", wheel_radius [m], half_track [m] }
                  | { kind = "car-like", wheelbase [m], wheel_radius [m] } | { kind = "holonomic" }
                  | { kind = "mecanum", wheel_radius [m], half_length [m], half_width [m],
                      roller_angle [rad] (default π/4) }: the three lengths all or none; none
                  recognises them from the base URDF's four wheel joints
                  (:func:`mmrbd.mecanum_from_urdf`; rollers in the standard arrangement)
                  (default: recognised from two coaxial continuous wheel joints, or a mecanum
                  base when the URDF's robot or wheel names contain "mecanum")

``[plant]`` — how the simulated robot differs from the controller's model:
    mass_scale    factor [-] on every arm link's mass and rotational inertia: with base + arm,
                  the arm URDF's links; otherwise the links the arm's joints carry (the base's
                  links keep theirs)
    masses        { link = factor [-] } on named links (any link; multiplies mass_scale)
    friction      { viscous = axes [N s/m | N m s/rad], coulomb = axes [N | N m],
                    smoothing = ε [m/s | rad/s] (default 0.01) }:
                  f = −viscous ⊙ q̇ − coulomb ⊙ tanh(q̇ / ε)
    disturbance   { amplitude = axes [N | N m], frequency = axes [rad/s], phase = axes [rad],
                    offset = axes [N | N m] }: d(t) = offset + amplitude ⊙ sin(frequency t + phase)

``[reference]`` — the base's path (a differential drive or a holonomic base; the heading
follows the path's tangent) and the arm's joints:
    base  { kind = "circle", radius [m], speed [m/s], start = [x, y] (m) } (counter-clockwise,
              from ``start`` heading along +x)
          | { kind = "line", speed [m/s], heading [rad], start [m], turn_after [m],
              turn_angle [rad, + left], turn_radius [m] } (optional single eased turn)
          | { kind = "figure-eight", length [m], width [m], period [s], start [m] }
          | { kind = "waypoints", points = [[x, y], …] (m), speed [m/s], closed = bool }
              (C² cubic spline through the points)
    arm   { kind = "sinusoid", amplitude = axes [rad], period = axes [s], phase = axes [rad],
              offset = axes [rad] }: q* = neutral + offset + amplitude sin(2π t / period + phase)
          | { kind = "hold", offset = axes [rad] } (default: hold the neutral pose)

``[controller]``:
    kind          "dongxu" (differential drive) | "computed-torque" (differential drive or
                  holonomic)
    …             every other key is an option of that controller, passed to
                  :func:`mmrbd.controllers.build_controller`; the list with units:
                  ``mmrbd.controllers.gains.describe_options(kind)``. All default from the
                  robot's own inertia and the control period, e.g. ``bandwidth`` [rad/s],
                  ``base_bandwidth`` [rad/s], ``kp``, ``kd``; Dong–Xu's robust bounds in
                  physical terms: ``rho_fraction`` (‖Δa_l‖ ≤ f ‖a0_l‖, one f or
                  { link = f, default = f }), ``c1`` [N | N m] and ``c2`` [N s/m | N m s/rad]
                  (one value or { coordinate = value }) bounding friction + disturbance

``[initial]``:
    offset        axes [m | rad]: q0 = q*(0) + offset (default 0)
    velocity      "rest" (ν0 = 0, default) | "reference" (ν0 = ν*(0))

``[actuators]``:
    effort        { input = limit [N m | N] }: replaces the URDF's effort limits (controller
                  model and plant); the run reports time at and over each limit
                  (``result.meta["input_saturation"]``)
    saturate      bool (default false): clip the inputs to ±limit before the plant

``[run]``:
    duration      simulated time [s] (default 10)
    dt            integration step [s] (default 0.001)
    control_rate  controller sample rate [Hz] (default 1/dt; 1/rate a multiple of dt)
    record_every  keep every k-th step [-] (default 1)
    faults        list of faults, as ``mmrbd run --fault``: "stuck:INPUT@T",
                  "weak:INPUT@T*FACTOR", "payload:MASS@T[:LINK]", "impulse:COORD=FORCE@T+DUR",
                  "noise:STD"

Outputs: ``y_names`` = ``x``, ``y``, ``theta`` and the arm's joint names; ``y`` the robot's
values, ``y_ref`` the reference's q* (the heading as the path defines it, not wrapped).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import FloatArray
from ..bases import BaseModel, CarLike, DifferentialDrive, Holonomic, Mecanum
from ..errors import ConfigurationError, UnknownNameError
from ..robot import Robot
from .registry import ScenarioSetup

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["TABLES", "base_model_from_spec", "load_scenario", "load_scenario_robot",
           "nominal_robot"]

#: the keys of each table (``[controller]`` also takes its controller's options)
TABLES: dict[str, tuple[str, ...]] = {
    "robot": ("base", "arm", "mount", "urdf", "paper", "package_dirs", "lock", "name",
              "base_model", "wheels", "mimic", "casters"),
    "plant": ("mass_scale", "masses", "friction", "disturbance"),
    "plant.friction": ("viscous", "coulomb", "smoothing"),
    "plant.disturbance": ("amplitude", "frequency", "phase", "offset"),
    "reference": ("base", "arm"),
    "controller": ("kind",),
    "initial": ("offset", "velocity"),
    "actuators": ("effort", "saturate"),
    "run": ("duration", "dt", "control_rate", "record_every", "faults"),
}
#: the file's tables
TOP = ("robot", "plant", "reference", "controller", "initial", "actuators", "run")
BASE_REFERENCES: dict[str, tuple[str, ...]] = {
    "circle": ("radius", "speed", "start"),
    "line": ("speed", "heading", "start", "turn_after", "turn_angle", "turn_radius"),
    "figure-eight": ("length", "width", "period", "start"),
    "waypoints": ("points", "speed", "closed"),
}
ARM_REFERENCES: dict[str, tuple[str, ...]] = {
    "sinusoid": ("amplitude", "period", "phase", "offset"),
    "hold": ("offset",),
}
BASE_MODELS: dict[str, tuple[str, ...]] = {
    "differential-drive": ("wheel_radius", "half_track"),
    "car-like": ("wheelbase", "wheel_radius"),
    "holonomic": (),
    "mecanum": ("wheel_radius", "half_length", "half_width"),
}
#: keys a base model kind may also take, beyond BASE_MODELS' (which the CLI's --base-model lists)
_OPTIONAL_KEYS: dict[str, tuple[str, ...]] = {"mecanum": ("roller_angle",)}
_ALIASES = {"diff-drive": "differential-drive", "carlike": "car-like"}
_REQUIRED = object()


# ------------------------------------------------------------------------------ value checks
def _table(doc: Mapping[str, Any], key: str, where: str) -> dict[str, Any]:
    """The sub-table ``doc[key]`` ({} when absent), its keys checked against TABLES."""
    value = doc.get(key, {})
    name = f"{where}.{key}" if where else key
    if not isinstance(value, Mapping):
        raise ConfigurationError(f"[{name}] must be a table, got {value!r}")
    _known(value, TABLES[name] if name != "controller" else None, name)
    return dict(value)


def _known(table: Mapping[str, Any], valid: Sequence[str] | None, where: str) -> None:
    if valid is None:
        return
    for k in table:
        if k not in valid:
            raise UnknownNameError(f"[{where}] key", k, valid)


def _number(table: Mapping[str, Any], key: str, where: str, default: Any = _REQUIRED, *,
            positive: bool = False, unit: str = "") -> float:
    if key not in table:
        if default is _REQUIRED:
            raise ConfigurationError(f"[{where}] needs the key {key!r} ({unit or 'a number'})")
        return float(default)
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (
            positive and v <= 0):
        what = "a finite number" + (" > 0" if positive else "")
        raise ConfigurationError(f"[{where}] {key} must be {what}{f' [{unit}]' if unit else ''}"
                                 f", got {v!r}")
    return float(v)


def _string(table: Mapping[str, Any], key: str, where: str, default: Any = _REQUIRED) -> Any:
    if key not in table:
        if default is _REQUIRED:
            raise ConfigurationError(f"[{where}] needs the key {key!r} (a string)")
        return default
    v = table[key]
    if not isinstance(v, str):
        raise ConfigurationError(f"[{where}] {key} must be a string, got {v!r}")
    return v


def _bool(table: Mapping[str, Any], key: str, where: str, default: bool) -> bool:
    v = table.get(key, default)
    if not isinstance(v, bool):
        raise ConfigurationError(f"[{where}] {key} must be true or false, got {v!r}")
    return v


def _strings(table: Mapping[str, Any], key: str, where: str) -> list[str]:
    v = table.get(key, [])
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise ConfigurationError(f"[{where}] {key} must be a list of strings, got {v!r}")
    return list(v)


def _point(table: Mapping[str, Any], key: str, where: str) -> tuple[float, float]:
    v = table.get(key, [0.0, 0.0])
    ok = isinstance(v, list) and len(v) == 2 and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)
    if not ok:
        raise ConfigurationError(f"[{where}] {key} must be [x, y] in m, got {v!r}")
    return float(v[0]), float(v[1])


def _axes(value: Any, names: Sequence[str], key: str, where: str, default: float = 0.0
          ) -> FloatArray:
    """A per-axis value (number, list in order, or {name = value}) → (len(names),)."""
    n = len(names)
    if isinstance(value, Mapping):
        out = np.full(n, default)
        for k in value:
            if k not in names:
                raise UnknownNameError(f"[{where}] {key} axis", k, names)
            out[list(names).index(k)] = _number(value, k, f"{where}.{key}")
        return out
    if isinstance(value, list):
        if len(value) != n:
            raise ConfigurationError(f"[{where}] {key} must have {n} values ({list(names)}), "
                                     f"got {len(value)}")
        return np.array([_number({key: x}, key, where) for x in value])
    return np.full(n, _number({key: value}, key, where))


def _kind(table: Mapping[str, Any], kinds: Mapping[str, tuple[str, ...]], where: str) -> str:
    if not isinstance(table, Mapping):
        raise ConfigurationError(f"[{where}] must be a table {{ kind = ... }}, got {table!r}")
    kind = _string(table, "kind", where)
    kind = _ALIASES.get(kind, kind)
    if kind not in kinds:
        raise UnknownNameError(f"[{where}] kind", kind, kinds)
    _known(table, ("kind", *kinds[kind]), f"{where} ({kind})")
    return kind


# ------------------------------------------------------------------------------ robot
def base_model_from_spec(spec: Mapping[str, Any], where: str = "robot.base_model",
                         urdf: Any = None, package_dirs: Sequence[str] = ()) -> BaseModel:
    """A base model from ``{kind = "differential-drive" | "car-like" | "holonomic" |
    "mecanum", …}`` (mecanum: the standard four wheels, rollers at ``roller_angle``, default
    45°; without its three lengths, recognised from ``urdf``, the base's URDF, with
    ``package_dirs`` for a xacro's ``$(find pkg)``)."""
    kind = _kind(spec, {k: (*v, *_OPTIONAL_KEYS.get(k, ())) for k, v in BASE_MODELS.items()},
                 where)
    if kind == "mecanum":
        return _mecanum(spec, where, urdf, package_dirs)
    if kind == "holonomic":
        return Holonomic()
    if kind == "car-like":
        return CarLike(wheelbase=_number(spec, "wheelbase", where, positive=True, unit="m"),
                       wheel_radius=_number(spec, "wheel_radius", where, positive=True, unit="m"))
    return DifferentialDrive(
        wheel_radius=_number(spec, "wheel_radius", where, positive=True, unit="m"),
        half_track=_number(spec, "half_track", where, positive=True, unit="m"))


def _mecanum(spec: Mapping[str, Any], where: str, urdf: Any,
             package_dirs: Sequence[str]) -> Mecanum:
    from ..compose import mecanum_from_urdf

    gamma = _number(spec, "roller_angle", where, math.pi / 4, positive=True, unit="rad")
    lengths = BASE_MODELS["mecanum"]
    given = [k for k in lengths if k in spec]
    if not given and urdf is not None:
        return mecanum_from_urdf(urdf, roller_angle=gamma, package_dirs=list(package_dirs))
    if not given:
        raise ConfigurationError(
            f"[{where}] mecanum without {list(lengths)} is recognised from the base URDF's four "
            f"wheel joints, but there is no base URDF to recognise it from here: give all "
            f"three [m]")
    if len(given) != len(lengths):
        raise ConfigurationError(
            f"[{where}] mecanum takes all of {list(lengths)} [m] or none (then recognised from "
            f"the base URDF's four wheel joints), got {given}")
    r, a, b = (_number(spec, k, where, positive=True, unit="m") for k in lengths)
    return Mecanum(wheel_radius=r, half_length=a, half_width=b, roller_angle=gamma)


def _path(value: Any, key: str, folder: Path, package_dirs: Sequence[str] = ()) -> str:
    """A file named in ``[robot]``: relative to the scenario file's folder, absolute, or
    ``package://NAME/rest`` (searched in ``package_dirs``, $ROS_PACKAGE_PATH, then in the
    installed Python distribution NAME, e.g. example-robot-data)."""
    if not isinstance(value, str):
        raise ConfigurationError(f"[robot] {key} must be a file name (string), got {value!r}")
    if value.startswith("package://"):
        return _package_file(value, key, package_dirs)
    p = Path(os.path.expanduser(value))
    return str(p if p.is_absolute() else folder / p)


def _package_file(uri: str, key: str, package_dirs: Sequence[str]) -> str:
    from importlib import metadata

    from ..compose import package_search_dirs

    rest = uri[len("package://"):]
    for d in package_search_dirs(list(package_dirs)):
        if (d / rest).is_file():
            return str(d / rest)
    name = rest.split("/", 1)[0]
    try:
        files = metadata.files(name) or []
    except metadata.PackageNotFoundError:
        files = []
    for f in files:
        if str(f).endswith(rest):
            return str(f.locate())
    raise ConfigurationError(f"[robot] {key} = {uri!r}: not found in package_dirs, "
                             f"$ROS_PACKAGE_PATH or an installed distribution {name!r}")


def nominal_robot(spec: Mapping[str, Any], folder: Path, geometry: bool = True) -> Robot:
    """The robot of a ``[robot]`` table (paths relative to ``folder``), with its visual
    geometry when ``geometry``."""
    from ..load import load_robot
    from ..paper_robots import load_paper_robot

    _known(spec, TABLES["robot"], "robot")
    sources = [k for k in ("base", "urdf", "paper") if k in spec]
    if len(sources) != 1:
        raise ConfigurationError(f"[robot] needs exactly one of 'base' (+ 'arm'), 'urdf' or "
                                 f"'paper'; got {sources or 'none'}")
    if sources[0] == "paper":
        others = [k for k in spec if k != "paper"]
        if others:
            raise ConfigurationError(f"[robot] paper takes no other key, got {others}")
        return load_paper_robot(_string(spec, "paper", "robot"), geometry=geometry)
    if "arm" in spec and "base" not in spec:
        raise ConfigurationError("[robot] arm needs a base (or use urdf = one combined file)")
    bm = spec.get("base_model")
    dirs = [_path(d, "package_dirs", folder) for d in _strings(spec, "package_dirs", "robot")]
    main = _path(spec["urdf" if "urdf" in spec else "base"], "urdf" if "urdf" in spec else "base",
                 folder, dirs)
    kw: dict[str, Any] = dict(
        package_dirs=dirs,
        lock=_strings(spec, "lock", "robot"), name=_string(spec, "name", "robot", None),
        base_model=None if bm is None else base_model_from_spec(bm, urdf=main, package_dirs=dirs),
        geometry=geometry,
        wheels=_string(spec, "wheels", "robot", "locked"),
        mimic=_bool(spec, "mimic", "robot", False),
        casters=_string(spec, "casters", "robot", "locked"))
    if "urdf" in spec:
        return load_robot(main, **kw)
    return load_robot(base=main,
                      arm=_path(spec["arm"], "arm", folder, dirs) if "arm" in spec else None,
                      mount=_string(spec, "mount", "robot", None), **kw)


def _arm_links(robot: Robot, spec: Mapping[str, Any], folder: Path) -> list[str]:
    """The arm's links: with ``base`` + ``arm``, every link that is not the base URDF's (the
    arm URDF's links, renamed ``arm_…`` on a clash); otherwise the links carried by the arm's
    joints."""
    from ..regressor import link_bodies
    from ..urdf_io import read_urdf

    if "base" in spec and "arm" in spec:
        dirs = _strings(spec, "package_dirs", "robot")
        base = read_urdf(_path(spec["base"], "base", folder, dirs), "base").robot
        base_links = {link.name for link in base.links}
        return [n for n in robot.link_masses() if n not in base_links]
    arm_joints = {robot.model.getJointId(n) for n in robot.arm_joint_names}
    return [name for name, j in link_bodies(robot).items() if j in arm_joints]


def _with_effort_limits(robot: Robot, limits: Mapping[str, float]) -> Robot:
    """A copy whose ``input_limits`` are ``limits`` (by input name) and the URDF's elsewhere."""
    import copy

    import yourdfpy

    model = robot.model.copy()
    composed = copy.deepcopy(robot.composed)
    joints = {j.name: j for j in composed.robot.joints}
    for name, value in limits.items():
        if name in robot.arm_joint_names:
            model.effortLimit[robot.model.joints[robot.model.getJointId(name)].idx_v] = value
        elif name in joints:
            j = joints[name]
            if j.limit is None:
                j.limit = yourdfpy.Limit(effort=value)
            else:
                j.limit.effort = value
        else:
            raise ConfigurationError(f"[actuators] effort: input {name!r} has no URDF joint to "
                                     "carry its limit")
    return Robot(model, robot.base_model, composed, robot.visual_model, robot.collision_model,
                 robot.passive, robot.params, robot.name)


# ------------------------------------------------------------------------------ plant
def _plant(nominal: Robot, spec: Mapping[str, Any], arm_links: Sequence[str]) -> Robot:
    factors = {n: 1.0 for n in nominal.link_masses()}
    if "mass_scale" in spec:
        s = _number(spec, "mass_scale", "plant", positive=True, unit="-")
        for n in arm_links:
            factors[n] = s
    masses = spec.get("masses", {})
    if not isinstance(masses, Mapping):
        raise ConfigurationError(f"[plant] masses must be a table {{ link = factor }}, got "
                                 f"{masses!r}")
    for link in masses:
        if link not in factors:
            raise UnknownNameError("[plant] masses link", link, factors)
        factors[link] *= _number(masses, link, "plant.masses", positive=True, unit="-")
    changed = {k: v for k, v in factors.items() if v != 1.0}
    return nominal.with_parameters(masses=changed) if changed else nominal


def _friction(robot: Robot, spec: Mapping[str, Any]) -> Callable[..., FloatArray] | None:
    names, where = robot.velocity_names, "plant.friction"
    if not spec:
        return None
    cv = _axes(spec.get("viscous", 0.0), names, "viscous", where)
    cc = _axes(spec.get("coulomb", 0.0), names, "coulomb", where)
    eps = _number(spec, "smoothing", where, 0.01, positive=True, unit="m/s | rad/s")

    def friction(q: FloatArray, v: FloatArray) -> FloatArray:
        return np.asarray(-cv * v - cc * np.tanh(v / eps))

    return friction


def _disturbance(robot: Robot, spec: Mapping[str, Any]) -> Callable[..., FloatArray] | None:
    names, where = robot.velocity_names, "plant.disturbance"
    if not spec:
        return None
    amp, w, ph, off = (_axes(spec.get(k, 0.0), names, k, where)
                       for k in ("amplitude", "frequency", "phase", "offset"))

    def disturbance(t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        return np.asarray(off + amp * np.sin(w * t + ph))

    return disturbance


# ------------------------------------------------------------------------------ reference
def _base_path(spec: Mapping[str, Any]) -> Any:
    from ..controllers.references import CirclePath, FigureEightPath, LinePath, WaypointsPath

    where = "reference.base"
    kind = _kind(spec, BASE_REFERENCES, where)
    w = f"{where} ({kind})"
    if kind == "circle":
        r = _number(spec, "radius", w, positive=True, unit="m")
        return CirclePath(radius=r, rate=_number(spec, "speed", w, positive=True, unit="m/s") / r,
                          start=_point(spec, "start", w))
    if kind == "line":
        return LinePath(speed=_number(spec, "speed", w, positive=True, unit="m/s"),
                        heading=_number(spec, "heading", w, 0.0, unit="rad"),
                        start=_point(spec, "start", w),
                        turn_after=_number(spec, "turn_after", w, 0.0, unit="m"),
                        turn_angle=_number(spec, "turn_angle", w, 0.0, unit="rad"),
                        turn_radius=_number(spec, "turn_radius", w, 1.0, positive=True,
                                            unit="m"))
    if kind == "figure-eight":
        return FigureEightPath(length=_number(spec, "length", w, positive=True, unit="m"),
                               width=_number(spec, "width", w, positive=True, unit="m"),
                               period=_number(spec, "period", w, positive=True, unit="s"),
                               start=_point(spec, "start", w))
    return WaypointsPath(points=spec.get("points", []),
                         speed=_number(spec, "speed", w, positive=True, unit="m/s"),
                         closed=_bool(spec, "closed", w, False))


def _arm_reference(robot: Robot, spec: Mapping[str, Any]) -> Any:
    from ..controllers.references import SinusoidJoints

    names = robot.arm_joint_names
    neutral = robot.neutral()[robot.n_base:]
    if not spec:
        spec = {"kind": "hold"}
    kind = _kind(spec, ARM_REFERENCES, "reference.arm")
    w = f"reference.arm ({kind})"
    offset = neutral + _axes(spec.get("offset", 0.0), names, "offset", w)
    if kind == "hold":
        zero = np.zeros(len(names))
        return SinusoidJoints(offset, zero, zero)
    amp = _axes(spec.get("amplitude", 0.0), names, "amplitude", w)
    period = _axes(spec.get("period", 1.0), names, "period", w, default=1.0)
    if np.any(period <= 0):
        raise ConfigurationError(f"[{w}] period must be > 0 s on every joint, got {period}")
    return SinusoidJoints(offset, amp, 2.0 * np.pi / period,
                          _axes(spec.get("phase", 0.0), names, "phase", w))


def _reference(robot: Robot, spec: Mapping[str, Any]) -> Any:
    from ..controllers.references import HolonomicReference, UnicycleReference

    if "base" not in spec:
        raise ConfigurationError("[reference] needs base = { kind = ... } (kinds: "
                                 f"{', '.join(BASE_REFERENCES)})")
    path, arm = _base_path(spec["base"]), _arm_reference(robot, spec.get("arm", {}))
    if isinstance(robot.base_model, DifferentialDrive):
        return UnicycleReference(path, arm)
    if isinstance(robot.base_model, Holonomic):
        return HolonomicReference(path, arm)
    raise ConfigurationError(f"scenario-file references support differential-drive and "
                             f"holonomic bases, not {robot.base_model!r}")


# ------------------------------------------------------------------------------ controller
def _controller(kind: str, robot: Robot, reference: Any, control_period: float,
                q0: FloatArray, options: Mapping[str, Any]) -> Any:
    from ..controllers.gains import build_controller

    return build_controller(kind, robot, reference, control_period=control_period, q0=q0,
                            options=options)


# ------------------------------------------------------------------------------ the file
def _read(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigurationError(f"cannot read scenario file {str(path)!r}: "
                                 f"{exc.strerror or exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError(f"scenario file {str(path)!r} is not valid TOML: {exc}"
                                 ) from None


def _run_settings(run: Mapping[str, Any]) -> tuple[float, float, float, int]:
    duration = _number(run, "duration", "run", 10.0, positive=True, unit="s")
    dt = _number(run, "dt", "run", 1e-3, positive=True, unit="s")
    rate = _number(run, "control_rate", "run", 1.0 / dt, positive=True, unit="Hz")
    every = run.get("record_every", 1)
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ConfigurationError(f"[run] record_every must be an integer ≥ 1, got {every!r}")
    return duration, dt, 1.0 / rate, every


def _tables(path: Path, run: Mapping[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    doc = _read(path)
    _known(doc, TOP, "top level")
    tables = {k: _table(doc, k, "") for k in TOP}
    tables["run"].update(run or {})
    _known(tables["run"], TABLES["run"], "run")
    if not tables["robot"]:
        raise ConfigurationError(f"scenario file {str(path)!r} needs a [robot] table")
    return tables


def _nominal(tables: Mapping[str, dict[str, Any]], path: Path, geometry: bool) -> Robot:
    """The controller's model: the ``[robot]``, with the ``[actuators]`` effort limits."""
    nominal = nominal_robot(tables["robot"], path.resolve().parent, geometry)
    effort = tables["actuators"].get("effort", {})
    if not isinstance(effort, Mapping):
        raise ConfigurationError(f"[actuators] effort must be a table {{ input = N m }}, got "
                                 f"{effort!r}")
    for k in effort:
        if k not in nominal.input_names:
            raise UnknownNameError("[actuators] effort input", k, nominal.input_names)
    if not effort:
        return nominal
    return _with_effort_limits(nominal, {
        k: _number(effort, k, "actuators.effort", positive=True, unit="N m | N") for k in effort})


def _robot_layout(robot: Robot, q_ref: FloatArray) -> FloatArray:
    """A reference's q (pose + arm) in the robot's layout (nq,): wheel-coordinate and caster
    angles 0."""
    extra = robot.nq - len(q_ref)
    if extra == 0:
        return np.asarray(q_ref)
    n_pose = robot.n_base - extra
    return np.concatenate((q_ref[:n_pose], np.zeros(extra), q_ref[n_pose:]))


def _initial_state(robot: Robot, ref: Any, init: Mapping[str, Any]
                   ) -> tuple[FloatArray, FloatArray]:
    """q0 = q*(0) + offset; ν0 = 0 ("rest") or ν*(0) ("reference")."""
    s0 = ref(0.0)
    q0 = _robot_layout(robot, s0.q) + _axes(init.get("offset", 0.0), robot.velocity_names,
                                            "offset", "initial")
    velocity = _string(init, "velocity", "initial", "rest")
    if velocity not in ("rest", "reference"):
        raise UnknownNameError("[initial] velocity", velocity, ("rest", "reference"))
    return q0, (np.zeros(robot.n_reduced) if velocity == "rest" else np.array(s0.nu))


def _built_controller(tables: Mapping[str, dict[str, Any]], robot: Robot, ref: Any,
                      period: float, q0: FloatArray) -> Any:
    options = dict(tables["controller"])
    kind = _string(options, "kind", "controller")
    options.pop("kind")
    return _controller(kind, robot, ref, period, q0, options)


def load_scenario_robot(path: str | os.PathLike[str], geometry: bool = True) -> Robot:
    """The robot of a scenario file (its ``[robot]`` and ``[actuators]``), without building the
    run: what ``mmrbd inspect|view|check FILE.toml`` show."""
    path = Path(path)
    return _nominal(_tables(path), path, geometry)


def load_scenario(path: str | os.PathLike[str], run: Mapping[str, Any] | None = None
                  ) -> ScenarioSetup:
    """The :class:`ScenarioSetup` a scenario file describes (keys: module docstring).

    Args:
        path: the TOML file; relative paths inside it are relative to its folder.
        run: keys replacing the file's ``[run]`` entries (e.g. ``{"duration": 2.0}``).

    Returns:
        the setup: ``plant`` (simulated), ``robot`` (the controller's nominal model, with
        visual geometry), controller, q0, ν0, outputs (x, y, θ, arm joints) and run settings.

    Raises:
        ConfigurationError: unreadable file, invalid TOML, a wrong type or value (the key named).
        UnknownNameError: an unknown key, kind, link, joint or input (the valid ones listed).
    """
    from ..faults import parse_fault

    path = Path(path)
    tables = _tables(path, run)
    nominal = _nominal(tables, path, geometry=True)
    plant_spec = tables["plant"]
    plant = _plant(nominal, plant_spec,
                   _arm_links(nominal, tables["robot"], path.resolve().parent))
    ref = _reference(nominal, tables["reference"])
    duration, dt, period, every = _run_settings(tables["run"])
    q0, nu0 = _initial_state(nominal, ref, tables["initial"])
    controller = _built_controller(tables, nominal, ref, period, q0)
    if _bool(tables["actuators"], "saturate", "actuators", False):
        from mmrbd.controllers.saturation import Saturated

        controller = Saturated(controller, plant.input_limits, plant.input_names)
    faults = tuple(parse_fault(f, plant) for f in _strings(tables["run"], "faults", "run"))
    idx = [0, 1, 2, *range(nominal.n_base, nominal.nq)]
    y_names = ("x", "y", "theta", *nominal.arm_joint_names)

    def outputs(t: float, q: FloatArray, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
        return q[idx], _robot_layout(nominal, ref(t).q)[idx]

    meta = {"scenario": path.stem, "scenario_file": str(path),
            "controller": tables["controller"]["kind"],
            "robot": nominal.name, **_plain({"reference": tables["reference"],
                                             "plant": plant_spec})}
    return ScenarioSetup(plant, controller, q0, nu0, duration, dt, outputs, y_names,
                         control_period=period, friction=_friction(
                             nominal, _table(plant_spec, "friction", "plant")),
                         disturbance=_disturbance(nominal, _table(plant_spec, "disturbance",
                                                                  "plant")),
                         record_every=every, meta=meta, robot=nominal, faults=faults)


def _plain(value: dict[str, Any]) -> dict[str, Any]:
    """``value`` with JSON types only (TOML dates become strings), for ``result.meta``."""
    import json

    out: dict[str, Any] = json.loads(json.dumps(value, default=str))
    return out
