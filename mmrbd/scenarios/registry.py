"""Named, reproducible runs: robot, plant differences, controller, reference, initial state.

A scenario is a function ``build(**overrides) -> ScenarioSetup``, or a scenario file (TOML, see
:mod:`mmrbd.scenarios.files`); :func:`mmrbd.scenarios.runner.run_scenario` simulates either
(or a ready :class:`ScenarioSetup`) and returns a :class:`~mmrbd.SimulationResult` whose ``y`` /
``y_ref`` are the tracked outputs and their references (shape (N, k), names in ``y_names``).
Each setup carries its own robot (``setup.robot``, with visual geometry) for viewing and inspecting.

The paper modules register their scenarios with :func:`register` when the package
``mmrbd.scenarios`` imports them; this module imports none of them.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..errors import UnknownNameError
from ..result import SimulationResult
from ..robot import Robot
from ..simulate import Disturbance, Friction, Outputs

__all__ = ["Scenario", "ScenarioSetup", "list_scenarios", "register", "scenario"]


@dataclass
class ScenarioSetup:
    """Everything :func:`mmrbd.simulate` needs for one scenario run, and the robot it shows.

    ``plant`` is the simulated robot; ``robot`` the nominal robot with its visual geometry (for
    ``mmrbd inspect``/``view`` and the animation; default: the plant). ``faults`` are
    :mod:`mmrbd.faults` objects applied by :func:`run_scenario`.
    """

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
    robot: Robot | None = None
    faults: tuple[Any, ...] = ()

    def __post_init__(self) -> None:
        if self.robot is None:
            self.robot = self.plant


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


def list_scenarios() -> list[Scenario]:
    """All registered scenarios, by name."""
    return [_REGISTRY[k] for k in sorted(_REGISTRY)]


def scenario(name: str) -> Scenario:
    """The registered scenario ``name``; UnknownNameError lists the valid names."""
    if name not in _REGISTRY:
        raise UnknownNameError("scenario", name, _REGISTRY)
    return _REGISTRY[name]
