"""Setup → faults → simulate → result: run a registered scenario, a scenario file or a setup."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from ..errors import ConfigurationError
from ..result import SimulationResult
from .files import load_scenario
from .registry import ScenarioSetup, scenario

__all__ = ["build_setup", "is_scenario_file", "run_scenario"]


def is_scenario_file(source: Any) -> bool:
    """A path (``os.PathLike``, or a string ending in ``.toml`` or holding a ``/``)."""
    return isinstance(source, os.PathLike) or (isinstance(source, str) and (
        source.endswith(".toml") or os.sep in source or "/" in source))


def build_setup(source: str | Any, **overrides: Any) -> ScenarioSetup:
    """The :class:`ScenarioSetup` of a registered scenario name or a scenario file (a path,
    ending in ``.toml`` or holding a ``/``). ``overrides`` go to the builder (a name: see
    ``scenario(name).options``) or replace keys of the file's ``[run]`` table (a file)."""
    if is_scenario_file(source):
        return load_scenario(source, run=overrides)
    sc = scenario(str(source))
    bad = [k for k in overrides if k not in sc.options]
    if bad:
        raise ConfigurationError(
            f"scenario {source!r} has no option {bad[0]!r}; its options are {list(sc.options)}"
        )
    setup = _build(sc, overrides)
    setup.meta = {"scenario": sc.name, "paper": sc.paper, **setup.meta}
    return setup


def _build(sc: Any, overrides: dict[str, Any]) -> ScenarioSetup:
    """``sc.build(**overrides)``; a builder's raw Python error on overridden options (e.g. a
    ZeroDivisionError from ``control_rate=0``) becomes a ConfigurationError naming them."""
    from ..errors import MmrbdError

    try:
        return sc.build(**overrides)
    except MmrbdError:
        raise
    except Exception as exc:
        if not overrides:
            raise
        shown = ", ".join(f"{k}={v!r:.40}" for k, v in overrides.items())
        raise ConfigurationError(
            f"scenario {sc.name!r} cannot be built with {shown} ({type(exc).__name__}: {exc}); "
            f"check these options' values (its options are {list(sc.options)})") from exc


def run_scenario(source: str | Any, *, progress: bool | None = None,
                 faults: Sequence[Any] = (), **overrides: Any) -> SimulationResult:
    """Build and simulate a scenario: a registered name, a scenario file's path, or a
    :class:`ScenarioSetup`. ``overrides`` go to :func:`build_setup` (e.g. ``duration=5.0``,
    ``dt=1e-3``; none with a setup). ``faults``: :mod:`mmrbd.faults` objects (stuck/weakened
    actuator, impulse, payload, noise), added to the setup's own."""
    if isinstance(source, ScenarioSetup):
        if overrides:
            raise ConfigurationError(
                f"run_scenario(setup) takes no overrides, got {sorted(overrides)}; change the "
                "setup's fields instead")
        setup = source
    else:
        setup = build_setup(source, **overrides)
    from ..faults import check_faults, simulate_with_faults

    faults = check_faults(faults)

    result = simulate_with_faults(setup, (*setup.faults, *faults), progress=progress,
                                  meta=dict(setup.meta))
    if setup.post is not None:
        setup.post(result)
    return result
