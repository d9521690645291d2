"""Named, reproducible runs: robot, plant differences, controller, reference, initial state.

A scenario is a function ``build(**overrides) -> ScenarioSetup``; :func:`run_scenario` simulates
it and returns a :class:`~mmrbd.SimulationResult` whose ``y`` / ``y_ref`` are the tracked
outputs and their references (shape (N, k), names in ``y_names``). Controller modules register
their scenarios with :func:`register`.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigurationError, UnknownNameError
from ..result import SimulationResult
from ..robot import Robot
from ..simulate import Disturbance, Friction, Outputs

__all__ = ["Scenario", "ScenarioSetup", "list_scenarios", "register", "run_scenario",
           "scenario", "scenario_robot"]


@dataclass
class ScenarioSetup:
    """Everything :func:`mmrbd.simulate` needs for one scenario run."""

    plant: Robot
    controller: Any
    q0: Any
    nu0: Any
    duration: float
    dt: float
    outputs: Outputs
    y_names: tuple[str, ...]
    control_period: float | None = None
    friction: Friction | None = None
    disturbance: Disturbance | None = None
    record_every: int = 1
    meta: dict[str, Any] = field(default_factory=dict)
    #: called with the finished result, to add derived arrays (``result.logs``) or ``meta``
    post: Callable[[SimulationResult], None] | None = None
    #: evaluate the control law inside the integrator (see ``mmrbd.simulate``)
    continuous: bool = False


@dataclass(frozen=True)
class Scenario:
    """A registered scenario: its name, a one-line description, the paper it follows, and
    its builder. ``options`` lists the keyword overrides the builder accepts."""

    name: str
    description: str
    paper: str
    build: Callable[..., ScenarioSetup]

    @property
    def options(self) -> tuple[str, ...]:
        return tuple(inspect.signature(self.build).parameters)


_REGISTRY: dict[str, Scenario] = {}


Builder = Callable[..., ScenarioSetup]


def register(name: str, description: str, paper: str = "") -> Callable[[Builder], Builder]:
    """Decorator: register ``build`` as scenario ``name``."""

    def deco(build: Builder) -> Builder:
        _REGISTRY[name] = Scenario(name, description, paper, build)
        return build

    return deco


def _load_builtin() -> None:
    from . import core, dongxu, gpi, rigatos  # noqa: F401  (register on import)


def list_scenarios() -> list[Scenario]:
    """All registered scenarios, by name."""
    _load_builtin()
    return [_REGISTRY[k] for k in sorted(_REGISTRY)]


def scenario(name: str) -> Scenario:
    """The registered scenario ``name``; UnknownNameError lists the valid names."""
    _load_builtin()
    if name not in _REGISTRY:
        raise UnknownNameError("scenario", name, _REGISTRY)
    return _REGISTRY[name]


def scenario_robot(name: str, result: SimulationResult | None = None) -> Robot:
    """The robot (with visual geometry) a scenario simulates, for viewing its result."""
    from ..paper_robots import PAPER_ROBOTS, load_paper_robot

    prefix = name.split("-")[0]
    if name == "dongxu-panda":
        from ..load import load_robot
        from ..paper_robots import urdf_path
        from .dongxu import panda_urdf

        return load_robot(base=urdf_path("dongxu_base.urdf"), arm=panda_urdf(),
                          mount="arm_mount", name="dongxu+panda",
                          lock=("panda_finger_joint1", "panda_finger_joint2"))
    if prefix in PAPER_ROBOTS:
        return load_paper_robot(prefix)
    robot_name = (result.meta.get("robot") if result is not None else None) or prefix
    raise UnknownNameError("scenario robot", str(robot_name), PAPER_ROBOTS)


def run_scenario(name: str, *, progress: bool | None = None, faults: Sequence[Any] = (),
                 **overrides: Any) -> SimulationResult:
    """Build and simulate scenario ``name``; ``overrides`` go to its builder (e.g.
    ``duration=5.0``, ``dt=1e-3``; see ``scenario(name).options``). ``faults``: a list of
    :mod:`mmrbd.faults` objects (stuck/weakened actuator, impulse, payload, noise)."""
    sc = scenario(name)
    bad = [k for k in overrides if k not in sc.options]
    if bad:
        raise ConfigurationError(
            f"scenario {name!r} has no option {bad[0]!r}; its options are {list(sc.options)}"
        )
    setup = sc.build(**overrides)
    from ..faults import simulate_with_faults

    result = simulate_with_faults(setup, faults, progress=progress,
                                  meta={"scenario": name, "paper": sc.paper, **setup.meta})
    if setup.post is not None:
        setup.post(result)
    return result
