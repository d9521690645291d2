"""Named scenarios (see :mod:`mmrbd.scenarios.registry`)."""

from .registry import (
    Scenario,
    ScenarioSetup,
    list_scenarios,
    register,
    run_scenario,
    scenario,
    scenario_robot,
)

__all__ = ["Scenario", "ScenarioSetup", "list_scenarios", "register", "run_scenario", "scenario",
           "scenario_robot"]
