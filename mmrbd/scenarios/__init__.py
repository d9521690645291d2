"""Scenarios: the registry, the paper scenarios (registered on import), scenario files and the
runner."""

from . import (  # noqa: F401  (each registers its scenarios)
    carlike,
    contact,
    core,
    dongxu,
    gpi,
    mecanum,
    rigatos,
)
from .files import load_scenario
from .registry import Scenario, ScenarioSetup, list_scenarios, register, scenario
from .runner import build_setup, is_scenario_file, run_scenario

__all__ = ["Scenario", "ScenarioSetup", "build_setup", "is_scenario_file", "list_scenarios",
           "load_scenario", "register", "run_scenario", "scenario"]
