"""mmrbd: rigid-body dynamics and control of wheeled mobile manipulators, on Pinocchio."""

from .bases import BaseModel, CarLike, DifferentialDrive, Holonomic
from .errors import (
    ConfigurationError,
    ControllerError,
    MmrbdError,
    ModelError,
    ShapeError,
    SimulationError,
    UnknownNameError,
    URDFError,
)
from .angles import wrap_angle
from .load import load_robot
from .metrics import compute_metrics
from .reduced import (
    ReducedDynamics,
    constraint_force,
    reduced_acceleration,
    reduced_dynamics,
    reduced_inverse_dynamics,
)
from .paper_robots import load_paper_robot
from .result import SimulationResult
from .robot import PassiveJoint, Robot, Workspace
from .scenarios import list_scenarios, run_scenario
from .simulate import Controller, simulate

__version__ = "0.1.0"

__all__ = [
    "BaseModel",
    "CarLike",
    "ConfigurationError",
    "Controller",
    "ControllerError",
    "DifferentialDrive",
    "Holonomic",
    "MmrbdError",
    "ModelError",
    "PassiveJoint",
    "ReducedDynamics",
    "Robot",
    "SimulationResult",
    "ShapeError",
    "SimulationError",
    "URDFError",
    "UnknownNameError",
    "Workspace",
    "__version__",
    "compute_metrics",
    "constraint_force",
    "load_paper_robot",
    "list_scenarios",
    "load_robot",
    "reduced_acceleration",
    "reduced_dynamics",
    "reduced_inverse_dynamics",
    "run_scenario",
    "simulate",
    "wrap_angle",
]
