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

from ._checks import FloatArray
from .errors import ConfigurationError, UnknownNameError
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
    "parse_fault",
    "simulate_with_faults",
]


@dataclass(frozen=True)
class Stuck:
    """Input ``input`` holds the value it had at time ``at`` [s] from then on."""

    input: str
    at: float


@dataclass(frozen=True)
class Weakened:
    """Input ``input`` delivers ``factor`` × the commanded value from ``at`` [s] on."""

    input: str
    at: float
    factor: float = 0.5


@dataclass(frozen=True)
class Impulse:
    """A generalized-force pulse ``force`` (nv,) [N | N m] on [at, at + duration)."""

    at: float
    duration: float
    force: tuple[float, ...]


@dataclass(frozen=True)
class Payload:
    """A point mass ``mass`` [kg] added to link ``link`` (default: the last link) at ``at``."""

    at: float
    mass: float
    link: str | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Noise:
    """White measurement noise, std ``q_std`` on q [m | rad] and ``nu_std`` on ν."""

    q_std: float
    nu_std: float = 0.0
    seed: int = 0


class ActuatorFault:
    """Wrap a controller so that stuck/weakened faults alter what reaches the plant."""

    def __init__(self, controller: Any, robot: Robot, faults: Sequence[Stuck | Weakened]):
        self.controller = controller
        self.faults = []
        for f in faults:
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
    """A disturbance function adding the pulses to ``base`` (if any)."""
    forces = []
    for p in pulses:
        f = np.asarray(p.force, dtype=float)
        if f.shape != (nv,):
            raise ConfigurationError(f"Impulse.force must have {nv} entries, got {f.shape}")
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
    ``payload:MASS@T[:LINK]``, ``impulse:COORD=FORCE@T[+DURATION]``, ``noise:STD``."""
    kind, _, rest = text.partition(":")
    try:
        if kind == "stuck":
            name, at = rest.split("@")
            return Stuck(name, float(at))
        if kind == "weak":
            name, at = rest.split("@")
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
    except ValueError:
        pass
    raise ConfigurationError(
        f"cannot parse fault {text!r}; forms: stuck:INPUT@T, weak:INPUT@T*FACTOR, "
        "payload:MASS@T[:LINK], impulse:COORD=FORCE@T+DURATION, noise:STD"
    )


def simulate_with_faults(setup: Any, faults: Sequence[Any] = (), progress: bool | None = None,
                         meta: dict[str, Any] | None = None) -> SimulationResult:
    """Run a :class:`~mmrbd.scenarios.ScenarioSetup`, with faults applied if any (see module
    doc). The one place that turns a setup into a :func:`mmrbd.simulate` call."""
    from .simulate import simulate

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
    plant, q, nu, t0 = setup.plant, setup.q0, setup.nu0, 0.0
    parts: list[SimulationResult] = []
    for k, f in enumerate([*payloads, None]):
        t1 = setup.duration if f is None else min(f.at, setup.duration)
        if t1 > t0 + setup.dt / 2:
            res = simulate(plant, controller, q, nu, t1 - t0, setup.dt, t0=t0,
                           disturbance=disturbance, meta=info, reset=(k == 0), **kw)
            parts.append(res)
            q, nu, t0 = res.q[-1], res.nu[-1], res.t[-1]
        if f is not None:
            plant = with_payload(plant, f)
    return _concatenate(parts)


def _concatenate(parts: list[SimulationResult]) -> SimulationResult:
    first = parts[0]
    cat = [first] + [p for p in parts[1:]]

    def join(name: str) -> FloatArray:
        arrays = [getattr(p, name) for p in cat]
        return np.concatenate([arrays[0]] + [a[1:] for a in arrays[1:]])

    logs = {k: np.concatenate([first.logs[k]] + [p.logs[k][1:] for p in cat[1:]])
            for k in first.logs}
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
