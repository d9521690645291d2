"""Morales, Sira-Ramírez, Somolinos, Section 4: the GPI-observer flat-output controller on
mmrbd's full Pinocchio model of the GPI robot (spring on joint 2, nonholonomic constraint).

Reference (69): x* = 15 cos(0.1 t), y* = 15 sin(0.1 t), F* = (π/2) cos(0.06 t); dt = 1 ms, 100 s.
Start: 1 m behind and 0.5 m to the right of the reference point (x0 = 14, y0 = −0.5), heading
0.2 rad off the reference's (π/2), F 0.5 rad off (θ1 = 0.3), already moving at v0 = 1 m/s (the
reference moves at 1.5 m/s; the flat parameterisation is singular at v = 0).

Noise model (``noise=σ``, ``velocity_noise=σ_ν``): every quantity the controller reads is the
plant's plus independent Gaussian white noise, a new draw every control period, from one seeded
generator (``numpy.random.default_rng(1)``, restarted by ``reset()``): σ [m, rad] on each of
q = [x, y, θ, θ1, θ2] (so F = θ + θ1 + θ2 has σ√3) and σ_ν [m/s, rad/s] on each of
ν = [v, θ̇, θ̇1, θ̇2]; σ_ν = σ (numerically) unless given. Which of them reach the control law
depends on ``feedback``: "state" reads x, y, F, θ, v (and the torque map all of q, ν);
"output" reads x, y, F for the observers and Δ (the torque map still all of q, ν).
"""

from __future__ import annotations

import math

import numpy as np

from .._checks import as_nonnegative
from ..paper_robots import load_paper_robot
from ..sensors import MeasurementNoise
from .registry import ScenarioSetup, register

PAPER = "Morales, Sira-Ramírez, Somolinos: GPI observers for underactuated WMMs"
NOISE_SEED = 1


def _setup(duration: float, dt: float, noise: float, velocity_noise: float | None,
           masses: dict[str, float] | None, record_every: int,
           feedback: str = "state") -> ScenarioSetup:
    from mmrbd.controllers.gpi_wmm import GPIFlatController, circle_and_sinusoid

    nominal = load_paper_robot("gpi")
    plant = nominal.with_parameters(masses=masses) if masses else nominal
    ref = circle_and_sinusoid(radius=15.0, w1=0.1, amplitude=math.pi / 2, w2=0.06)
    ctrl = GPIFlatController(nominal, ref, dt, feedback=feedback)
    noise = as_nonnegative("noise (σ of the measured coordinates [m, rad])", noise)
    nu_std = noise if velocity_noise is None else as_nonnegative(
        "velocity_noise (σ of the measured velocities [m/s, rad/s])", velocity_noise)
    controller = ctrl if noise == 0 and nu_std == 0 else MeasurementNoise(
        ctrl, q_std=[noise] * 5, nu_std=[nu_std] * 4, seed=NOISE_SEED)
    q0 = np.array([14.0, -0.5, math.pi / 2 + 0.2, 0.3, 0.0])
    nu0 = np.array([1.0, 0.0, 0.0, 0.0])

    def outputs(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = ref(t)
        return np.array([q[0], q[1], q[2] + q[3] + q[4]]), np.array([r.x[0], r.y[0], r.F[0]])

    meta = {"reference": "(69) R1 = 15 m, ω1 = 0.1 rad/s, A = π/2, ω2 = 0.06 rad/s",
            "observer_poles": "(s + 15)^8, (s + 15)^8, (s + 15)^9",
            "tracking_poles": "(s + 0.5)^3, (s + 0.5)^3, (s + 0.5)^4",
            "feedback": feedback, "plant_mass_factors": masses or {},
            "measurement_noise_std": noise, "velocity_noise_std": nu_std,
            "noise_seed": NOISE_SEED}
    return ScenarioSetup(plant, controller, q0, nu0, duration, dt, outputs, ("x", "y", "F"),
                         control_period=dt, record_every=record_every, meta=meta, robot=nominal)


@register("gpi", "GPI-observer flat-output control of the underactuated WMM, exact masses",
          PAPER)
def gpi(duration: float = 100.0, dt: float = 1e-3, noise: float = 0.0,
        velocity_noise: float | None = None, record_every: int = 10) -> ScenarioSetup:
    """Δ from the measured θ, v. ``noise``: σ [m, rad] of white noise on every measured
    coordinate; ``velocity_noise``: σ [m/s, rad/s] on every measured velocity (default: σ)."""
    return _setup(duration, dt, noise, velocity_noise, None, record_every)


@register("gpi-output",
          "GPI control with θ, v of Δ rebuilt from the observers (59) (flat-output feedback)",
          PAPER)
def gpi_output(duration: float = 100.0, dt: float = 1e-3, noise: float = 0.0,
               velocity_noise: float | None = None, record_every: int = 10) -> ScenarioSetup:
    """As ``gpi`` with ``feedback="output"``: θ̂ = atan2(ẏ̂, ẋ̂), v̂ = √(ẋ̂² + ẏ̂²)."""
    return _setup(duration, dt, noise, velocity_noise, None, record_every, feedback="output")


@register("gpi-mass-error",
          "GPI control with 5 % link-mass errors in the plant (link 1 +5 %, link 2 −5 %)", PAPER)
def gpi_mass_error(duration: float = 100.0, dt: float = 1e-3, noise: float = 0.0,
                   velocity_noise: float | None = None,
                   record_every: int = 10) -> ScenarioSetup:
    """Plant link 1 heavier and link 2 lighter by 5 %: the arm is no longer counterbalanced
    (m1 lc1 + m2 l1 = 1.05·(−0.3) + 0.95·0.3 = −0.03 kg m ≠ 0), which a common scale factor
    would not achieve."""
    return _setup(duration, dt, noise, velocity_noise, {"link1": 1.05, "link2": 0.95},
                  record_every)
