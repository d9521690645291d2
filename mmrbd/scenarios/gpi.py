"""Morales, Sira-Ramírez, Somolinos, Section 4: the GPI-observer flat-output controller on
mmrbd's full Pinocchio model of the GPI robot (spring on joint 2, nonholonomic constraint).

Reference (69): x* = 15 cos(0.1 t), y* = 15 sin(0.1 t), F* = (π/2) cos(0.06 t); dt = 1 ms, 100 s.
Start: 1 m behind and 0.5 m to the right of the reference point (x0 = 14, y0 = −0.5), heading
0.2 rad off the reference's (π/2), F 0.5 rad off (θ1 = 0.3), already moving at v0 = 1 m/s (the
reference moves at 1.5 m/s; the flat parameterisation is singular at v = 0).
"""

from __future__ import annotations

import math

import numpy as np

from ..paper_robots import load_paper_robot
from ..sensors import MeasurementNoise
from .registry import ScenarioSetup, register

PAPER = "Morales, Sira-Ramírez, Somolinos: GPI observers for underactuated WMMs"


def _setup(duration: float, dt: float, noise: float, masses: dict[str, float] | None,
           record_every: int) -> ScenarioSetup:
    from mmrbd.controllers.gpi_wmm import GPIFlatController, circle_and_sinusoid

    nominal = load_paper_robot("gpi")
    plant = nominal.with_parameters(masses=masses) if masses else nominal
    ref = circle_and_sinusoid(radius=15.0, w1=0.1, amplitude=math.pi / 2, w2=0.06)
    ctrl = GPIFlatController(nominal, ref, dt)
    controller = ctrl if noise <= 0 else MeasurementNoise(
        ctrl, q_std=[noise, noise, noise, noise, noise], nu_std=0.0, seed=1)
    q0 = np.array([14.0, -0.5, math.pi / 2 + 0.2, 0.3, 0.0])
    nu0 = np.array([1.0, 0.0, 0.0, 0.0])

    def outputs(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = ref(t)
        return np.array([q[0], q[1], q[2] + q[3] + q[4]]), np.array([r.x[0], r.y[0], r.F[0]])

    meta = {"reference": "(69) R1 = 15 m, ω1 = 0.1 rad/s, A = π/2, ω2 = 0.06 rad/s",
            "observer_poles": "(s + 15)^8, (s + 15)^8, (s + 15)^9",
            "tracking_poles": "(s + 0.5)^3, (s + 0.5)^3, (s + 0.5)^4",
            "plant_mass_factors": masses or {}, "measurement_noise_std": noise}
    return ScenarioSetup(plant, controller, q0, nu0, duration, dt, outputs, ("x", "y", "F"),
                         control_period=dt, record_every=record_every, meta=meta, robot=nominal)


@register("gpi", "GPI-observer flat-output control of the underactuated WMM, exact masses",
          PAPER)
def gpi(duration: float = 100.0, dt: float = 1e-3, noise: float = 0.0,
        record_every: int = 10) -> ScenarioSetup:
    """``noise``: standard deviation [m, rad] of white noise on every measured coordinate."""
    return _setup(duration, dt, noise, None, record_every)


@register("gpi-mass-error",
          "GPI control with 5 % link-mass errors in the plant (link 1 +5 %, link 2 −5 %)", PAPER)
def gpi_mass_error(duration: float = 100.0, dt: float = 1e-3, noise: float = 0.0,
                   record_every: int = 10) -> ScenarioSetup:
    """Plant link 1 heavier and link 2 lighter by 5 %: the arm is no longer counterbalanced
    (m1 lc1 + m2 l1 = 1.05·(−0.3) + 0.95·0.3 = −0.03 kg m ≠ 0), which a common scale factor
    would not achieve."""
    return _setup(duration, dt, noise, {"link1": 1.05, "link2": 0.95}, record_every)
