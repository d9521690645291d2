"""Shared fixtures: the paper robots, real URDFs from example-robot-data, random states."""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

import mmrbd


def erd_robots_dir() -> Path:
    """example-robot-data's robots/ folder (a dev dependency: its absence is a failure)."""
    try:
        files = metadata.files("example-robot-data") or []
    except metadata.PackageNotFoundError:
        pytest.fail("example-robot-data is not installed: run `make test` (it installs .[dev])")
    for f in files:
        s = str(f)
        if s.endswith("robots/panda_description/urdf/panda.urdf"):
            return Path(str(f.locate())).parents[2]
    pytest.fail("example-robot-data is installed but its URDFs were not found")


@pytest.fixture(scope="session")
def erd() -> Path:
    return erd_robots_dir()


@pytest.fixture(scope="session")
def gpi() -> mmrbd.Robot:
    return mmrbd.load_paper_robot("gpi", geometry=False)


@pytest.fixture(scope="session")
def rigatos() -> mmrbd.Robot:
    return mmrbd.load_paper_robot("rigatos", geometry=False)


@pytest.fixture(scope="session")
def dongxu() -> mmrbd.Robot:
    return mmrbd.load_paper_robot("dongxu", geometry=False)


@pytest.fixture(scope="session")
def tiago(erd: Path) -> mmrbd.Robot:
    return mmrbd.load_robot(erd / "tiago_description/robots/tiago.urdf", geometry=False)


@pytest.fixture(scope="session")
def panda_on_base(erd: Path) -> mmrbd.Robot:
    return mmrbd.load_robot(
        base=mmrbd.paper_robots.urdf_path("dongxu_base.urdf"),
        arm=erd / "panda_description/urdf/panda.urdf",
        mount="arm_mount", geometry=False,
    )


@pytest.fixture(scope="session")
def carlike() -> mmrbd.Robot:
    """The Dong–Xu arm on the Dong–Xu chassis treated as a car-like base (wheels locked)."""
    return mmrbd.load_robot(
        base=mmrbd.paper_robots.urdf_path("dongxu_base.urdf"),
        arm=mmrbd.paper_robots.urdf_path("dongxu_arm.urdf"), mount="arm_mount",
        base_model=mmrbd.CarLike(wheelbase=0.5, wheel_radius=0.1, steering_inertia=0.05),
        geometry=False,
    )


def random_state(robot: mmrbd.Robot, rng: np.random.Generator, scale: float = 1.0):
    """A random (q, ν) within joint limits (base pose anywhere in a few metres)."""
    q = np.empty(robot.nq)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for i in range(robot.nq):
        a, b = lo[i], hi[i]
        if np.isfinite(a) and np.isfinite(b):
            q[i] = rng.uniform(a, b)
        else:
            q[i] = rng.uniform(-3.0, 3.0)
    if robot.n_base == 4:  # keep the steering angle away from ±π/2
        q[3] = rng.uniform(-1.0, 1.0)
    nu = scale * rng.standard_normal(robot.n_reduced)
    return q, nu


ALL_ROBOTS = ["gpi", "rigatos", "dongxu", "tiago", "panda_on_base", "carlike"]
