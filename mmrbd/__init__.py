"""mmrbd: rigid-body dynamics and control of wheeled mobile manipulators, on Pinocchio."""

from .angles import wrap_angle
from .bases import BaseModel, CarLike, DifferentialDrive, Holonomic
from .check import CheckReport, CheckResult, check_robot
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
from .load import load_robot
from .metrics import compute_metrics
from .paper_robots import load_paper_robot
from .reduced import (
    ReducedDynamics,
    constraint_force,
    reduced_acceleration,
    reduced_dynamics,
    reduced_inverse_dynamics,
)
from .regressor import inertial_bodies, parameter_vector, slotine_li_regressor
from .result import SimulationResult
from .robot import PassiveJoint, Robot, Workspace
from .scenarios import ScenarioSetup, list_scenarios, load_scenario, run_scenario
from .simulate import Controller, simulate
from .sweep import Perturbation, sweep

__version__ = "0.1.0"

__all__ = [
    "BaseModel",
    "CarLike",
    "CheckReport",
    "CheckResult",
    "ConfigurationError",
    "Controller",
    "ControllerError",
    "DifferentialDrive",
    "Holonomic",
    "MmrbdError",
    "ModelError",
    "PassiveJoint",
    "Perturbation",
    "ReducedDynamics",
    "Robot",
    "ScenarioSetup",
    "ShapeError",
    "SimulationError",
    "SimulationResult",
    "URDFError",
    "UnknownNameError",
    "Workspace",
    "__version__",
    "check_robot",
    "compute_metrics",
    "constraint_force",
    "inertial_bodies",
    "list_scenarios",
    "load_paper_robot",
    "load_robot",
    "load_scenario",
    "parameter_vector",
    "reduced_acceleration",
    "reduced_dynamics",
    "reduced_inverse_dynamics",
    "run_scenario",
    "simulate",
    "slotine_li_regressor",
    "sweep",
    "wrap_angle",
]
