"""Scenario of the mecanum base: a holonomic reference tracked through the four wheel torques.

Robot: ``examples/robots/mecanum_base.urdf`` (38 kg, R = 0.1 m, a = b = 0.25 m, wheels limited
to 20 N m) with the Dong–Xu arm (``urdf/dongxu_arm.urdf``) on its ``arm_mount``; base model
:class:`mmrbd.Mecanum` (inputs: the four wheel torques, B_b = W(θ)ᵀ). Plant: link 2 15 %
heavier than the controller's model. Controller: computed torque with the default gains of
:mod:`mmrbd.controllers.gains` (τ = least-norm solution of B̄ τ = w over the four wheels).
Reference :func:`translate_and_spin`: the base turns while it translates, which no unicycle can.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..bases import Mecanum
from ..errors import ConfigurationError
from ..load import load_robot
from ..paper_robots import urdf_path
from .registry import ScenarioSetup, register

__all__ = ["MECANUM_URDF", "mecanum_base_model", "translate_and_spin"]

#: the four-wheel base URDF of the examples (a source checkout's file, not packaged)
MECANUM_URDF = Path(__file__).resolve().parents[2] / "examples" / "robots" / "mecanum_base.urdf"


def mecanum_base_model() -> Mecanum:
    """The base model of ``mecanum_base.urdf``: R = 0.1 m, a = b = 0.25 m, rollers at 45°."""
    return Mecanum(wheel_radius=0.1, half_length=0.25, half_width=0.25)


def translate_and_spin(arm_offset: Any, rate: float = 0.5, spin: float = 0.4) -> Any:
    """Reference ``ref(t) -> RefSample`` for a holonomic base plus a 3-joint arm:
    x* = 0.5 sin(rate t), y* = 0.3 (1 − cos(rate t)) [m], θ* = spin t [rad] (rate [rad/s],
    spin [rad/s]); the arm holds ``arm_offset`` (3,) [rad] with 0.2 sin t [rad] on joint 1."""
    from mmrbd.controllers.references import RefSample

    qa0 = np.asarray(arm_offset, dtype=float)
    w = float(rate)

    def ref(t: float) -> RefSample:
        s, c = math.sin(w * t), math.cos(w * t)
        q = np.array([0.5 * s, 0.3 * (1 - c), spin * t, qa0[0] + 0.2 * math.sin(t), qa0[1],
                      qa0[2]])
        nu = np.array([0.5 * w * c, 0.3 * w * s, spin, 0.2 * math.cos(t), 0.0, 0.0])
        nud = np.array([-0.5 * w * w * s, 0.3 * w * w * c, 0.0, -0.2 * math.sin(t), 0.0, 0.0])
        return RefSample(q, nu, nud)

    return ref


@register("mecanum-ct",
          "computed torque through four mecanum wheel torques: translate while spinning, "
          "Dong–Xu arm on top, link 2 of the plant 15 % heavier",
          "mmrbd (Modern Robotics §13.2 base kinematics); baseline controller")
def mecanum_ct(duration: float = 10.0, dt: float = 1e-3) -> ScenarioSetup:
    from mmrbd.controllers import build_controller

    if not MECANUM_URDF.is_file():
        raise ConfigurationError(f"the mecanum-ct scenario reads {MECANUM_URDF}, the base URDF "
                                 "of a source checkout's examples/robots/, which is missing")
    robot = load_robot(base=MECANUM_URDF, arm=urdf_path("dongxu_arm.urdf"), mount="arm_mount",
                       base_model=mecanum_base_model())
    plant = robot.with_parameters(masses={"link2": 1.15})
    ref = translate_and_spin([0.0, -0.5, 0.8])
    q0 = ref(0.0).q + np.array([0.05, -0.05, 0.05, 0.0, 0.0, 0.0])
    ctrl = build_controller("computed-torque", robot, ref, control_period=dt, q0=q0)

    def outputs(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q, ref(t).q

    meta = {"reference": "x* = 0.5 sin(0.5 t), y* = 0.3 (1 − cos 0.5 t) m, θ* = 0.4 t rad; "
                         "arm joint 1 0.2 sin t rad", "plant_mass_factors": {"link2": 1.15}}
    return ScenarioSetup(plant, ctrl, q0, np.zeros(robot.n_reduced), duration, dt, outputs,
                         robot.velocity_names, control_period=dt, meta=meta, robot=robot)
