"""mmrbd: rigid-body dynamics and control of wheeled mobile manipulators, on Pinocchio."""

from importlib.metadata import PackageNotFoundError, version

from .angles import wrap_angle
from .bases import (
    BaseModel,
    CarLike,
    DifferentialDrive,
    DifferentialDriveCasters,
    DifferentialDriveWheels,
    Holonomic,
    Mecanum,
    OmniWheel,
    SwivelCaster,
)
from .check import CheckReport, CheckResult, check_robot
from .compose import mecanum_from_urdf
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
from .mcap_export import export_mcap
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

try:
    __version__ = version("mmrbd")  # one place: pyproject.toml
except PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "BaseModel",
    "CarLike",
    "CheckReport",
    "CheckResult",
    "ConfigurationError",
    "Controller",
    "ControllerError",
    "DifferentialDrive",
    "DifferentialDriveCasters",
    "DifferentialDriveWheels",
    "Holonomic",
    "Mecanum",
    "MmrbdError",
    "ModelError",
    "OmniWheel",
    "PassiveJoint",
    "Perturbation",
    "ReducedDynamics",
    "Robot",
    "ScenarioSetup",
    "ShapeError",
    "SimulationError",
    "SimulationResult",
    "SwivelCaster",
    "URDFError",
    "UnknownNameError",
    "Workspace",
    "__version__",
    "check_robot",
    "compute_metrics",
    "constraint_force",
    "export_mcap",
    "inertial_bodies",
    "list_scenarios",
    "load_paper_robot",
    "load_robot",
    "load_scenario",
    "mecanum_from_urdf",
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
