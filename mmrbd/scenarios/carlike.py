"""Dong–Xu's robust law on a car-like base: the s = 4 chain (ERRATA "Dong and Xu", general
chains; :mod:`mmrbd.controllers.chain_tracking`).

Robot: the Dong–Xu chassis and 3-link arm (``urdf/dongxu_base.urdf`` + ``dongxu_arm.urdf``, as
``dongxu``) on a :class:`mmrbd.CarLike` base model (wheelbase L = 0.5 m, R = 0.1 m, steering
inertia 0.05 kg m²): q = [x, y, θ, φ, q1, q2, q3], ν = [v, φ̇, q̇1, q̇2, q̇3],
τ = [τ_drive, τ_steer, τ1, τ2, τ3]. Chain :class:`~mmrbd.controllers.chained.CarLikeChain`:
z = [x, y, tan θ, tan φ / (L cos³θ)], u1 = v cos θ.

Reference :class:`ChainedReference` of the flat output y*(x) = A sin(2π x/λ) (a sinusoidal
lane weave, A = 0.5 m, λ = 10 m) at ẋ* = u1* = 0.4 m/s: z* = [x*, y*, y*', y*''] (′ = d/dx),
u2* = y*''' u1*, u̇* = [0, y*'''' u1*²]. It keeps the chain regular: |θ*| ≤ atan(2π A/λ) = 17°,
|φ*| ≤ atan(L (2π/λ)² A) = 5.6°, u1* = 0.4 m/s constant. Arm: q1* = 0.4 sin(0.5 t),
q2* = −0.5 + 0.3 sin(0.4 t), q3* = 0.8 + 0.3 sin(0.6 t). Start Δq0 = [−0.2 m, 0.15 m, 0.1,
0.05, 0.2, 0.1, −0.1] rad off the reference, at rest. 30 s, RK4 at dt = 1 ms, control 1 kHz.

Plant: the arm links 15 % heavier (link1..3 mass and inertia ×1.15). Controller bounds a
priori: ρ_l = 0.2 ‖a0_l‖ per link of the NOMINAL parameters
(:func:`~mmrbd.controllers.gains.rho_bodies`), split form; no friction.

Gains: Kp by :func:`~mmrbd.controllers.gains.bandwidth_kp` (as ``dongxu``), K_II = 5,
μ1 = μ2 = 4 (the (e1, p) loop: double root −2). The chain's linearisation about the reference
(u1* = V constant) in x = z − z*: x2‴ + μ3 x2″ + (k1 + k2) V² x2′ + μ3 k1 V² x2 = 0; a triple
root at −a (option ``base_rate`` a = 1/s) gives μ3 = 3a, k1 = a²/(3V²), k2 = 8a²/(3V²).
δ(t) = e^{−t/2}, floor 5e-4, and the sampling guard (as ``dongxu``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..bases import CarLike
from ..controllers.chained import ChainedForm
from ..controllers.references import RefSample
from ..errors import ConfigurationError
from ..load import load_robot
from ..paper_robots import urdf_path
from ..regressor import inertial_bodies, parameter_vector
from .registry import ScenarioSetup, register

__all__ = ["ChainedReference", "sine_lane"]

PAPER = "Dong and Xu: robust control of mobile manipulators"
WHEELBASE, WHEEL_RADIUS = 0.5, 0.1
AMPLITUDE, WAVELENGTH, SPEED = 0.5, 10.0, 0.4
ARM_MASSES = {"link1": 1.15, "link2": 1.15, "link3": 1.15}

#: t -> (z* (s,), u* (2,), u̇* (2,)) of a chained form
ChainPath = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


def sine_lane(amplitude: float, wavelength: float, speed: float) -> ChainPath:
    """The s = 4 chain path of y*(x) = A sin(κ x), κ = 2π/λ, at ẋ* = u1* = ``speed`` [m/s]:
    z* = [x, y, y′, y″], u* = [V, y‴ V], u̇* = [0, y⁗ V²] (x = V t, ′ = d/dx)."""
    if not (amplitude >= 0 and wavelength > 0 and speed != 0 and math.isfinite(
            amplitude * wavelength * speed)):
        raise ConfigurationError(f"sine_lane needs amplitude ≥ 0 m, wavelength > 0 m, speed ≠ 0 "
                                 f"m/s (finite); got {amplitude}, {wavelength}, {speed}")
    k, A, V = 2.0 * math.pi / wavelength, float(amplitude), float(speed)

    def path(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = V * t
        s, c = math.sin(k * x), math.cos(k * x)
        z = np.array([x, A * s, A * k * c, -A * k * k * s])
        return z, np.array([V, -A * k**3 * c * V]), np.array([0.0, A * k**4 * s * V * V])

    return path


@dataclass(frozen=True)
class ChainedReference:
    """A feasible reference ``ref(t) -> RefSample`` from a path of the chained form:
    q_I* = φ1⁻¹(z*), ν_I* = φ2(q_I*) u*, ν̇_I* = φ2 u̇* + φ̇2(q_I*, ν_I*) u* (u = φ2⁻¹ ν
    differentiated), plus the arm joints ``arm(t) -> (q, q̇, q̈)``."""

    chain: ChainedForm
    path: ChainPath
    arm: Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]

    def __call__(self, t: float) -> RefSample:
        z, u, ud = self.path(t)
        qI = self.chain.pose(z)
        P = self.chain.phi2(qI)
        nuI = P @ u
        nudI = P @ ud + self.chain.phi2_dot(qI, nuI) @ u
        qa, qad, qadd = self.arm(t)
        return RefSample.frozen(np.concatenate((qI, qa)), np.concatenate((nuI, qad)),
                                np.concatenate((nudI, qadd)))


@register("dongxu-carlike",
          "Dong–Xu robust law on a car-like base (chain s = 4): sinusoidal lane weave, arm "
          "sinusoids, arm links 15 % heavier, a-priori bounds (20 %), digital 1 kHz", PAPER)
def dongxu_carlike(duration: float = 30.0, dt: float = 1e-3, control_rate: float = 1000.0,
                   continuous: bool = False, base_rate: float = 1.0, robust: bool = True,
                   rho_fraction: float = 0.2, delta_floor: float = 5e-4) -> ScenarioSetup:
    from mmrbd.controllers.chained import CarLikeChain
    from mmrbd.controllers.dongxu import DongXuGains, DongXuRobust, RobustnessBound
    from mmrbd.controllers.gains import bandwidth_kp, rho_bodies
    from mmrbd.controllers.references import SinusoidJoints

    if not (base_rate > 0 and math.isfinite(base_rate)):
        raise ConfigurationError(f"base_rate must be a finite number > 0 [1/s], got {base_rate}")
    base = CarLike(wheelbase=WHEELBASE, wheel_radius=WHEEL_RADIUS)
    nominal = load_robot(base=urdf_path("dongxu_base.urdf"), arm=urdf_path("dongxu_arm.urdf"),
                         mount="arm_mount", base_model=base, name="dongxu-carlike")
    plant = nominal.with_parameters(masses=ARM_MASSES)
    chain = CarLikeChain(base)
    ref = ChainedReference(chain, sine_lane(AMPLITUDE, WAVELENGTH, SPEED),
                           SinusoidJoints([0.0, -0.5, 0.8], [0.4, 0.3, 0.3], [0.5, 0.4, 0.6]))
    q0 = ref(0.0).q + np.array([-0.2, 0.15, 0.1, 0.05, 0.2, 0.1, -0.1])
    T = dt if continuous else 1.0 / control_rate
    a, V = float(base_rate), SPEED
    gains = DongXuGains(mu1=4.0, mu2=4.0, mu3=3.0 * a, k=(a * a / (3 * V * V),
                                                         8 * a * a / (3 * V * V)),
                        K_II=5.0, Kp=bandwidth_kp(nominal, chain, q0))
    common: dict[str, Any] = dict(chain=chain, gains=gains, delta=RobustnessBound(
        delta0=1.0, alpha=0.5, kind="exp", floor=delta_floor))
    if robust:
        ctrl = DongXuRobust(nominal, ref, T, form="split",
                            rho_bodies=rho_bodies(nominal, rho_fraction), **common)
    else:
        ctrl = DongXuRobust(nominal, ref, T, **common)
    bodies = inertial_bodies(nominal)
    meta = {"reference": f"y* = {AMPLITUDE} sin(2π x/{WAVELENGTH}) m at ẋ* = {SPEED} m/s; arm "
                         "sinusoids as dongxu", "plant_mass_factors": dict(ARM_MASSES),
            "robust": robust, "rho_fraction": rho_fraction if robust else None,
            "parameter_bound_ratio": ctrl.parameter_bound_ratio(
                parameter_vector(plant, bodies)) if robust else None,
            "k": list(gains.k or ()), "mu3": gains.mu3, "kp": np.asarray(ctrl.Kp).tolist(),
            "control_rate_hz": None if continuous else control_rate,
            "mode": "continuous" if continuous else "digital"}

    def outputs(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q, ref(t).q

    return ScenarioSetup(plant, ctrl, q0, np.zeros(nominal.n_reduced), duration, dt, outputs,
                         nominal.velocity_names, control_period=None if continuous else T,
                         meta=meta, continuous=continuous, record_every=1, robot=nominal)
