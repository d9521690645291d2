"""Faults for robustness studies: a stuck or weakened actuator, a disturbance impulse, a sudden
payload on the last link, and measurement noise. The plant is never silently clamped or
patched: an actuator fault changes the input that reaches the plant (and ``result.tau`` records
the input actually applied); a payload is a real change of the plant's inertial parameters.

Use them through ``mmrbd.run_scenario(name, faults=[...])`` or directly:
``ActuatorFault`` wraps a controller, ``impulse`` builds a disturbance, ``Payload`` goes to
:func:`simulate_with_faults`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._checks import (
    FloatArray,
    as_array,
    as_callable,
    as_nonnegative,
    as_positive,
    as_positive_int,
    as_scalar,
)
from .errors import ConfigurationError, MmrbdError, UnknownNameError
from .result import SimulationResult
from .robot import Robot
from .sensors import MeasurementNoise

__all__ = [
    "ActuatorFault",
    "Impulse",
    "Noise",
    "Payload",
    "Stuck",
    "Weakened",
    "check_faults",
    "parse_fault",
    "simulate_with_faults",
]


@dataclass(frozen=True)
class Stuck:
    """Input ``input`` holds the value it had at time ``at`` [s] from then on."""

    input: str
    at: float

    def __post_init__(self) -> None:
        _check_input_name(type(self).__name__, self.input)
        object.__setattr__(self, "at", as_scalar(f"{type(self).__name__}.at", self.at))


def _check_input_name(kind: str, name: Any) -> None:
    if not isinstance(name, str):
        raise ConfigurationError(f"{kind}.input must be an input's name (a str, see "
                                 f"robot.input_names), received {name!r}")


@dataclass(frozen=True)
class Weakened:
    """Input ``input`` delivers ``factor`` × the commanded value from ``at`` [s] on."""

    input: str
    at: float
    factor: float = 0.5

    def __post_init__(self) -> None:
        _check_input_name("Weakened", self.input)
        object.__setattr__(self, "at", as_scalar("Weakened.at", self.at))
        object.__setattr__(self, "factor", as_nonnegative("Weakened.factor", self.factor))


@dataclass(frozen=True)
class Impulse:
    """A generalized-force pulse ``force`` (nv,) [N | N m] on [at, at + duration)."""

    at: float
    duration: float
    force: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "at", as_scalar("Impulse.at", self.at))
        object.__setattr__(self, "duration", as_positive("Impulse.duration", self.duration))
        f = as_array("Impulse.force", self.force, (np.size(self.force),))
        object.__setattr__(self, "force", tuple(float(x) for x in f))


@dataclass(frozen=True)
class Payload:
    """A point mass ``mass`` [kg] added to link ``link`` (default: the last link) at ``at``."""

    at: float
    mass: float
    link: str | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "at", as_scalar("Payload.at", self.at))
        object.__setattr__(self, "mass", as_positive("Payload.mass", self.mass))
        if self.link is not None and not isinstance(self.link, str):
            raise ConfigurationError(f"Payload.link must be a link name or None, received "
                                     f"{self.link!r}")
        off = as_array("Payload.offset", self.offset, (3,))
        object.__setattr__(self, "offset", tuple(float(x) for x in off))


@dataclass(frozen=True)
class Noise:
    """White measurement noise, std ``q_std`` on q [m | rad] and ``nu_std`` on ν."""

    q_std: float
    nu_std: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_std", as_nonnegative("Noise.q_std", self.q_std))
        object.__setattr__(self, "nu_std", as_nonnegative("Noise.nu_std", self.nu_std))
        object.__setattr__(self, "seed", as_positive_int("Noise.seed", self.seed, minimum=0))


class ActuatorFault:
    """Wrap a controller so that stuck/weakened faults alter what reaches the plant."""

    def __init__(self, controller: Any, robot: Robot, faults: Sequence[Stuck | Weakened]):
        self.controller = as_callable("controller", controller, "(t, q, nu) -> tau")
        self.faults = []
        for f in faults:
            if not isinstance(f, (Stuck, Weakened)):
                raise ConfigurationError(f"ActuatorFault takes Stuck and Weakened faults, "
                                         f"received {f!r}")
            if f.input not in robot.input_names:
                raise UnknownNameError("input", f.input, robot.input_names)
            self.faults.append((robot.input_names.index(f.input), f))
        self._held: dict[int, float] = {}

    def reset(self) -> None:
        self._held = {}
        if hasattr(self.controller, "reset"):
            self.controller.reset()

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        tau = np.array(self.controller(t, q, nu), dtype=float)
        for i, f in self.faults:
            if t < f.at:
                continue
            if isinstance(f, Stuck):
                tau[i] = self._held.setdefault(i, float(tau[i]))
            else:
                tau[i] *= f.factor
        return tau

    def log(self) -> dict[str, Any]:
        fn = getattr(self.controller, "log", None)
        return fn() if fn is not None else {}


def impulse(pulses: Sequence[Impulse], nv: int,
            base: Callable[[float, FloatArray, FloatArray], FloatArray] | None = None
            ) -> Callable[[float, FloatArray, FloatArray], FloatArray]:
    """A disturbance function adding the pulses to ``base`` (if any).

    Raises:
        ShapeError: a pulse's force does not have ``nv`` entries (one per velocity coordinate).
    """
    if base is not None:
        as_callable("disturbance", base, "(t, q, qdot) -> d")
    forces = []
    for p in pulses:
        if not isinstance(p, Impulse):
            raise ConfigurationError(f"impulse() takes Impulse objects, received {p!r}")
        f = as_array(f"Impulse.force (one entry per velocity coordinate, nv = {nv})", p.force,
                     (nv,))
        forces.append((p.at, p.at + p.duration, f))

    def dist(t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        out = np.zeros(nv) if base is None else np.array(base(t, q, v), dtype=float)
        for t0, t1, f in forces:
            if t0 <= t < t1:
                out = out + f
        return out

    return dist


def with_payload(robot: Robot, p: Payload) -> Robot:
    """The robot with a point mass added to a link (its centre of mass and inertia updated)."""
    import copy

    from .compose import build_pinocchio

    composed = copy.deepcopy(robot.composed)
    links = {link.name: link for link in composed.robot.links}
    name = p.link or _last_link(robot)
    if name not in links:
        raise UnknownNameError("link", name, links)
    link = links[name]
    import yourdfpy

    if link.inertial is None:
        link.inertial = yourdfpy.Inertial(origin=np.eye(4), mass=0.0, inertia=np.zeros((3, 3)))
    T = np.eye(4) if link.inertial.origin is None else np.asarray(link.inertial.origin, float)
    m0 = float(link.inertial.mass or 0.0)
    c0 = T[:3, 3]
    R = T[:3, :3]
    I0 = R @ np.asarray(link.inertial.inertia if link.inertial.inertia is not None
                        else np.zeros((3, 3)), float) @ R.T  # about c0, link axes
    cp = np.asarray(p.offset, dtype=float)
    m = m0 + p.mass
    c = (m0 * c0 + p.mass * cp) / m

    def shift(mass: float, r: FloatArray) -> FloatArray:
        return mass * (float(r @ r) * np.eye(3) - np.outer(r, r))

    Inew = I0 + shift(m0, c0 - c) + shift(p.mass, cp - c)
    Tn = np.eye(4)
    Tn[:3, 3] = c
    link.inertial = yourdfpy.Inertial(origin=Tn, mass=m, inertia=Inew)
    model, _, _, _ = build_pinocchio(composed, geometry=False)
    return Robot(model, robot.base_model, composed, robot.visual_model, robot.collision_model,
                 robot.passive, robot.params, robot.name)


def _last_link(robot: Robot) -> str:
    last = robot.model.njoints - 1
    for f in robot.model.frames:
        if f.parentJoint == last and f.name in {link.name for link in robot.composed.robot.links}:
            return str(f.name)
    return str(robot.end_effector)


def parse_fault(text: str, robot: Robot) -> Any:
    """Parse a command-line fault: ``stuck:INPUT@T``, ``weak:INPUT@T[*FACTOR]``,
    ``payload:MASS@T[:LINK]``, ``impulse:COORD=FORCE@T[+DURATION]``, ``noise:STD``.

    Raises:
        ConfigurationError: not one of these forms, or a value out of range (the fault's own
            check, e.g. a negative mass). UnknownNameError: an unknown input or coordinate.
    """
    if not isinstance(text, str):
        raise ConfigurationError(f"a fault to parse must be a str, received {text!r}")
    kind, _, rest = text.partition(":")
    try:
        if kind in ("stuck", "weak"):
            name, at = rest.split("@")
            if name not in robot.input_names:
                raise UnknownNameError("input", name, robot.input_names)
            if kind == "stuck":
                return Stuck(name, float(at))
            at, _, factor = at.partition("*")
            return Weakened(name, float(at), float(factor or 0.5))
        if kind == "payload":
            mass, at = rest.split("@")
            at, _, link = at.partition(":")
            return Payload(float(at), float(mass), link or None)
        if kind == "impulse":
            coord, rest2 = rest.split("=")
            force, at = rest2.split("@")
            at, _, dur = at.partition("+")
            f = np.zeros(robot.nv)
            if coord not in robot.velocity_names:
                raise UnknownNameError("coordinate", coord, robot.velocity_names)
            f[robot.velocity_names.index(coord)] = float(force)
            return Impulse(float(at), float(dur or 0.1), tuple(f))
        if kind == "noise":
            return Noise(float(rest))
    except MmrbdError:
        raise
    except ValueError:
        pass
    raise ConfigurationError(
        f"cannot parse fault {text!r}; forms: stuck:INPUT@T, weak:INPUT@T*FACTOR, "
        "payload:MASS@T[:LINK], impulse:COORD=FORCE@T+DURATION, noise:STD"
    )


FAULT_TYPES = (Stuck, Weakened, Impulse, Payload, Noise)


def check_faults(faults: Any) -> list[Any]:
    """``faults`` as a list, each one of :data:`FAULT_TYPES`; else :class:`ConfigurationError`
    (a fault of another type would otherwise be silently ignored)."""
    if isinstance(faults, FAULT_TYPES) or isinstance(faults, (str, bytes)):
        raise ConfigurationError(f"faults must be a list of faults, received the single "
                                 f"{faults!r}: pass [{faults!r}]")
    try:
        out = list(faults)
    except TypeError:
        raise ConfigurationError(f"faults must be a list of faults, received {faults!r}") from None
    valid = ", ".join(t.__name__ for t in FAULT_TYPES)
    for f in out:
        if not isinstance(f, FAULT_TYPES):
            raise ConfigurationError(f"unknown fault {f!r} (type {type(f).__name__}); faults "
                                     f"are mmrbd.faults {valid} (or parse_fault's text forms)")
    return out


def simulate_with_faults(setup: Any, faults: Sequence[Any] = (), progress: bool | None = None,
                         meta: dict[str, Any] | None = None) -> SimulationResult:
    """Run a :class:`~mmrbd.scenarios.ScenarioSetup`, with faults applied if any (see module
    doc). The one place that turns a setup into a :func:`mmrbd.simulate` call."""
    from .simulate import simulate

    faults = check_faults(faults)
    controller = setup.controller
    act = [f for f in faults if isinstance(f, (Stuck, Weakened))]
    if act:
        controller = ActuatorFault(controller, setup.plant, act)
    for f in faults:
        if isinstance(f, Noise):
            controller = MeasurementNoise(controller, f.q_std, f.nu_std, f.seed)
    pulses = [f for f in faults if isinstance(f, Impulse)]
    disturbance = impulse(pulses, setup.plant.nv, setup.disturbance) if pulses else \
        setup.disturbance
    payloads = sorted((f for f in faults if isinstance(f, Payload)), key=lambda f: f.at)
    if payloads and setup.continuous:
        raise ConfigurationError("payload faults need the digital (sampled) control mode")
    kw = dict(control_period=setup.control_period, friction=setup.friction,
              outputs=setup.outputs, y_names=setup.y_names, record_every=setup.record_every,
              progress=progress, continuous=setup.continuous)
    info = {**(meta or {}), **({"faults": [repr(f) for f in faults]} if faults else {})}
    if not payloads:
        return simulate(setup.plant, controller, setup.q0, setup.nu0, setup.duration, setup.dt,
                        disturbance=disturbance, meta=info, **kw)
    # piecewise: the plant changes at each payload time; the controller keeps its state
    duration, dt = as_positive("duration", setup.duration), as_positive("dt", setup.dt)
    if duration < dt / 2:
        raise ConfigurationError(f"duration {duration} s is shorter than one step dt = {dt} s")
    plant, q, nu, t0 = setup.plant, setup.q0, setup.nu0, 0.0
    parts: list[SimulationResult] = []
    for k, f in enumerate([*payloads, None]):
        t1 = duration if f is None else min(f.at, duration)
        if t1 > t0 + dt / 2:
            res = simulate(plant, controller, q, nu, t1 - t0, dt, t0=t0,
                           disturbance=disturbance, meta=info, reset=(k == 0), **kw)
            parts.append(res)
            q, nu, t0 = res.q[-1], res.nu[-1], res.t[-1]
        if f is not None:
            plant = with_payload(plant, f)
    return _concatenate(parts)


def _concatenate(parts: list[SimulationResult]) -> SimulationResult:
    """One result from consecutive runs. At each junction the row comes from the later run:
    the same state, but the input sampled there and applied from then on (an earlier run's
    closing row only repeats its last held input)."""
    first = parts[0]

    def cat(arrays: list[FloatArray]) -> FloatArray:
        return np.concatenate([a[:-1] for a in arrays[:-1]] + [arrays[-1]])

    def join(name: str) -> FloatArray:
        return cat([getattr(p, name) for p in parts])

    logs = {k: cat([p.logs[k] for p in parts]) for k in first.logs}
    meta = dict(parts[-1].meta)
    meta["wall_time"] = sum(p.meta["wall_time"] for p in parts)
    meta["duration"] = float(parts[-1].t[-1] - first.t[0])
    meta["real_time_factor"] = meta["duration"] / meta["wall_time"]
    return SimulationResult(
        t=join("t"), q=join("q"), nu=join("nu"), tau=join("tau"),
        velocity_names=first.velocity_names, reduced_names=first.reduced_names,
        input_names=first.input_names, y=join("y"), y_ref=join("y_ref"),
        y_names=first.y_names, logs=logs, meta=meta,
    )
