"""Rigatos et al., Section 6 (Tests 1-4): flatness-based control + DKF disturbance observer on
mmrbd's consistent Pinocchio model of the four-wheel mobile manipulator (holonomic planar base
driven by F_X, F_Y, T_Z; 2-link arm under gravity), which keeps the base-arm couplings that the
paper's model neglects. The controller and the filter use the paper's model.

Disturbances (smooth, time-varying generalized forces on the plant, in addition to the model
mismatch): F_X += 20 sin(0.5 t) N, F_Y += 15 cos(0.4 t + 1) N, T_Z += 2 sin(0.3 t) N m,
T1 += 3 sin(0.7 t) N m, T2 += 1.5 cos(0.6 t) N m. Measured: the five flat outputs, with white
noise of 0.5 mm (X, Y) and 0.5 mrad (ψ, θ1, θ2). The effective disturbance d_i is what the
controller's model does not explain: d = ÿ − v, computed from the plant's true acceleration.

Tests (the paper does not define them; ours):
  1  set-points: base from (0, 0, 0) to (1.0 m, 0.5 m, π/4), arm from (0, 0) to (0.6, −0.4) rad
  2  base on a circle (R = 2 m, 0.2 rad/s, heading along the tangent), arm held at (0.4, 0.3)
  3  base at a set-point (0.5, −0.5, −0.3), arm sinusoids θ1 = 0.3 + 0.5 sin(0.6 t),
     θ2 = −0.2 + 0.4 sin(0.9 t)
  4  base on a figure-eight (2 m × 1 m, 0.15 rad/s) with ψ* = 0.5 sin(0.3 t), arm sinusoids

``rigatos-N-vehicle``: the same test on the four-wheel vehicle of :mod:`mmrbd.vehicle` (each wheel
steered and driven, tyre force inside μ N_i and the motor limit): the plant's base inputs are the
eight tyre-force components; the controller's (F_X, F_Y, T_Z) is allocated to them by QP each
control step (:class:`mmrbd.vehicle.WheelAllocation`), so only realisable wrenches reach the
plant. Option ``mu`` (default 0.8, dry concrete) is the tyres' friction coefficient. Option
``mass_factor`` (default 1) scales the controller's M, m1, m2, Iz, I1, I2 (its
model's masses and inertias) against the plant's; ``rigatos-N-vehicle-uncertain`` uses 0.85
(the controller believes every body 15 % lighter than it is).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .._jit import jit
from ..errors import ConfigurationError
from ..load import load_robot
from ..paper_robots import PAPER_ROBOTS, load_paper_robot, urdf_path
from ..reduced import reduced_acceleration
from ..result import SimulationResult
from ..robot import Robot
from ..sensors import MeasurementNoise
from ..vehicle import FourWheelSteered, VehicleConfig, WheelAllocation
from .registry import ScenarioSetup, register

PAPER = "Rigatos et al.: flatness-based control of a mobile manipulator (Tests 1-4)"
_AMP = np.array([20.0, 15.0, 2.0, 3.0, 1.5])
_W = np.array([0.5, 0.4, 0.3, 0.7, 0.6])
_PH = np.array([0.0, 1.0 + math.pi / 2, 0.0, 0.0, math.pi / 2])
for _const in (_AMP, _W, _PH):  # frozen into _disturbance at compile: an edit would be ignored
    _const.setflags(write=False)
del _const
NOISE = np.array([5e-4, 5e-4, 5e-4, 5e-4, 5e-4])


@jit
def _disturbance(t: float, out: np.ndarray) -> None:
    """out = _AMP sin(_W t + _PH) (5,) (the module's arrays, frozen into the kernel)."""
    for i in range(5):
        out[i] = _AMP[i] * math.sin(_W[i] * t + _PH[i])


def disturbance_force(t: float) -> np.ndarray:
    """The generalized forces added to the plant's inputs [N, N, N m, N m, N m] (a new array
    per call; a compiled kernel: the simulator calls it four times per RK4 step)."""
    out = np.empty(5)
    _disturbance(float(t), out)
    return out


def _sin(off: float, amp: float, w: float, t: float) -> tuple[float, float, float]:
    return off + amp * math.sin(w * t), amp * w * math.cos(w * t), -amp * w * w * math.sin(w * t)


def reference(test: int) -> Callable[[float], object]:
    from mmrbd.controllers.rigatos import FlatSample

    def const(y: list[float]) -> Callable[[float], FlatSample]:
        arr, zero = np.array(y, float), np.zeros(5)  # shared, read-only by the controller
        arr.flags.writeable = zero.flags.writeable = False
        return lambda t: FlatSample(arr, zero, zero)

    if test == 1:
        return const([1.0, 0.5, math.pi / 4, 0.6, -0.4])
    if test == 2:
        R, w = 2.0, 0.2

        def ref2(t: float) -> FlatSample:
            s, c = math.sin(w * t), math.cos(w * t)
            return FlatSample(np.array([R * s, R * (1 - c), w * t, 0.4, 0.3]),
                              np.array([R * w * c, R * w * s, w, 0, 0]),
                              np.array([-R * w * w * s, R * w * w * c, 0, 0, 0]))
        return ref2
    if test == 3:
        def ref3(t: float) -> FlatSample:
            a, b = _sin(0.3, 0.5, 0.6, t), _sin(-0.2, 0.4, 0.9, t)
            return FlatSample(np.array([0.5, -0.5, -0.3, a[0], b[0]]),
                              np.array([0, 0, 0, a[1], b[1]]), np.array([0, 0, 0, a[2], b[2]]))
        return ref3
    if test == 4:
        w = 0.15

        def ref4(t: float) -> FlatSample:
            x, y = _sin(0.0, 2.0, w, t), _sin(0.0, 1.0, 2 * w, t)
            p, a, b = _sin(0.0, 0.5, 0.3, t), _sin(0.3, 0.5, 0.6, t), _sin(-0.2, 0.4, 0.9, t)
            return FlatSample(np.array([x[0], y[0], p[0], a[0], b[0]]),
                              np.array([x[1], y[1], p[1], a[1], b[1]]),
                              np.array([x[2], y[2], p[2], a[2], b[2]]))
        return ref4
    raise ValueError(f"test must be 1-4, got {test}")


def _start_and_hooks(test: int, ref: Callable[[float], Any]) -> tuple[np.ndarray, Any, Any]:
    """Test ``test``'s initial q, the outputs hook (q against the flat reference y*) and the
    disturbance hook (:func:`disturbance_force`), shared by the paper and vehicle plants."""
    q0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0]) if test != 2 else np.array([0.3, -0.3, 0.2, 0, 0])

    def outputs(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q.copy(), ref(t).y

    def disturbance(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return disturbance_force(t)

    return q0, outputs, disturbance


def _setup(test: int, compensate: bool, duration: float, dt: float,
           noise: bool) -> ScenarioSetup:
    from mmrbd.controllers.rigatos import RigatosFlatController, recover_vehicle_inputs

    plant = load_paper_robot("rigatos")
    ref = reference(test)
    ctrl = RigatosFlatController(plant.params, ref, dt, compensate=compensate, meas_std=NOISE)
    controller = MeasurementNoise(ctrl, q_std=NOISE if noise else 0.0, seed=test)
    q0, outputs, disturbance = _start_and_hooks(test, ref)

    def post(res: SimulationResult) -> None:
        ws = plant.workspace()
        acc = np.array([reduced_acceleration(plant, q, nu, tau, disturbance_force(t), ws)
                        for t, q, nu, tau in zip(res.t, res.q, res.nu, res.tau)])
        res.logs["d"] = acc - res.logs["v"]
        rec = [recover_vehicle_inputs(u[0], u[1], u[2], q[2], plant.params["L_bar"])
               for u, q in zip(res.tau, res.q)]
        for key in ("F", "steer", "brake", "feasible", "singular", "residual"):
            res.logs[f"vehicle_{key}"] = np.array([r[key] for r in rec])
        # the end effector ("tool" frame) and its reference, for the paper's Fig. 3b-style path
        res.logs["ee"] = np.array([plant.frame_position(q, "tool", ws) for q in res.q])
        res.logs["ee_ref"] = np.array([plant.frame_position(r, "tool", ws) for r in res.y_ref])
        res.meta["vehicle_inputs_feasible_fraction"] = float(np.mean(res.logs["vehicle_feasible"]))
        res.meta["vehicle_inputs_singular_fraction"] = float(np.mean(res.logs["vehicle_singular"]))

    meta = {"test": test, "compensation": compensate, "poles": ctrl.channel_poles.tolist(),
            "measurement_noise_std": NOISE.tolist() if noise else 0.0,
            "disturbance": "F_X 20 sin(0.5t), F_Y 15 cos(0.4t+1), T_Z 2 sin(0.3t), "
                           "T1 3 sin(0.7t), T2 1.5 cos(0.6t)"}
    return ScenarioSetup(plant, controller, q0, np.zeros(5), duration, dt, outputs,
                         ("X", "Y", "psi", "theta1", "theta2"), control_period=dt,
                         disturbance=disturbance, meta=meta, post=post, record_every=1,
                         robot=plant)


def _register(test: int, compensate: bool) -> None:
    name = f"rigatos-{test}" + ("" if compensate else "-open")
    what = "with DKF compensation" if compensate else "without compensation (36)-(39)"

    def build(duration: float = 30.0, dt: float = 1e-3, noise: bool = True) -> ScenarioSetup:
        return _setup(test, compensate, duration, dt, noise)

    register(name, f"Rigatos test {test}, {what}", PAPER)(build)


for _test in (1, 2, 3, 4):
    for _comp in (True, False):
        _register(_test, _comp)


#: ζ of :class:`mmrbd.vehicle.WheelAllocation` (keep the wheel lines unless the demand needs a
#: turn); 0.1 chosen over 0.01 on rigatos-4-vehicle (15 s): p95 steering rate 0.3 vs 1.6 rad/s
TURN_WEIGHT = 0.1
#: the controller-model symbols that ``mass_factor`` scales (masses and inertias)
MASS_SYMBOLS = ("M", "Iz", "m1", "I1", "m2", "I2")
#: ``rigatos-N-vehicle-uncertain``: the controller's masses and inertias × 0.85
UNCERTAIN_MASS_FACTOR = 0.85


def load_vehicle_plant(geometry: bool = False) -> Robot:
    """Rigatos' robot on the four-wheel steered vehicle: q = [X, Y, ψ, θ1, θ2], inputs
    [f_x, f_y of each wheel (front-left, front-right, rear-right, rear-left) [N], T1, T2 [N m]]."""
    base_file, arm_file, paper, params = PAPER_ROBOTS["rigatos"]
    return load_robot(base=urdf_path(base_file), arm=urdf_path(arm_file), mount="arm_mount",
                      base_model=FourWheelSteered(), geometry=geometry, name="rigatos-vehicle",
                      params={**params, "paper": paper})


def vehicle_config(plant: Robot, mu: float = 0.8) -> VehicleConfig:
    """The vehicle's limits from the plant's total mass and μ (module :mod:`mmrbd.vehicle`
    defaults: r_w = 0.12 m (the URDF's tyres), T_w = 10 N m, K = 16, δ̇_max = 5 rad/s)."""
    return VehicleConfig(mass=float(sum(plant.link_masses().values())), mu=mu,
                         g=plant.params["g"])


def _vehicle_setup(test: int, duration: float, dt: float, noise: bool,
                   mass_factor: float, mu: float) -> ScenarioSetup:
    from mmrbd.controllers.rigatos import RigatosFlatController

    plant = load_vehicle_plant()
    ref = reference(test)
    cparams = {k: (v * mass_factor if k in MASS_SYMBOLS else v) for k, v in plant.params.items()
               if k != "paper"}
    ctrl = RigatosFlatController(cparams, ref, dt, meas_std=NOISE)
    vehicle = vehicle_config(plant, mu)
    alloc = WheelAllocation(ctrl, vehicle, dt, turn_weight=TURN_WEIGHT)
    controller = MeasurementNoise(alloc, q_std=NOISE if noise else 0.0, seed=test)
    q0, outputs, disturbance = _start_and_hooks(test, ref)

    meta = {"test": test, "compensation": True, "poles": ctrl.channel_poles.tolist(),
            "measurement_noise_std": NOISE.tolist() if noise else 0.0,
            "mass_factor": mass_factor,
            "wheel_force_limit_N": vehicle.force_limits().tolist(),
            "disturbance": "F_X 20 sin(0.5t), F_Y 15 cos(0.4t+1), T_Z 2 sin(0.3t), "
                           "T1 3 sin(0.7t), T2 1.5 cos(0.6t)"}
    return ScenarioSetup(plant, controller, q0, np.zeros(5), duration, dt, outputs,
                         ("X", "Y", "psi", "theta1", "theta2"), control_period=dt,
                         disturbance=disturbance, meta=meta, post=vehicle_summary,
                         record_every=1, robot=load_vehicle_plant(geometry=True))


def vehicle_summary(res: SimulationResult, settle: float = 5.0) -> None:
    """Add to ``res.meta``: RMS tracking error for t ≥ ``settle`` [m | rad] (``rms_after_5s``),
    the fraction of steps with a wheel on its friction polygon (all and after ``settle``), the
    allocation residual ‖B_b w − τ_d‖ (median; max and RMS after) [mixed N, N m], the fraction
    after ``settle`` with a wheel at its steering-rate limit, the 95th percentile of |δ̇_i| and
    the peak |F_i| after ``settle``. NaN where the run ends before ``settle``."""
    logs, after = res.logs, res.t >= settle

    def late(x: np.ndarray, fn: Callable[[np.ndarray], float]) -> float:
        return float(fn(x[after[-len(x):]])) if np.any(after) else math.nan

    sat = np.any(logs["alloc_saturated"] > 0, axis=1)
    resid = np.linalg.norm(logs["alloc_residual"], axis=1)
    rate = np.abs(np.diff(logs["wheel_steer"], axis=0)) / np.diff(res.t)[:, None]
    m = res.meta
    m["alloc_saturated_fraction"] = float(np.mean(sat))
    m["alloc_saturated_fraction_after_5s"] = late(sat, np.mean)
    m["alloc_residual_median"] = float(np.median(resid))
    m["alloc_residual_max_after_5s"] = late(resid, np.max)
    m["alloc_residual_rms_after_5s"] = late(resid, lambda r: np.sqrt(np.mean(r**2)))
    m["steer_limited_fraction_after_5s"] = late(np.any(logs["steer_limited"] > 0, axis=1),
                                                np.mean)
    m["steer_rate_p95_after_5s"] = late(rate, lambda r: np.percentile(r, 95))
    m["wheel_force_max_after_5s"] = late(np.abs(logs["wheel_force"]), np.max)
    e = res.error
    m["rms_after_5s"] = {n: late(e[:, i], lambda x: np.sqrt(np.mean(x**2)))
                         for i, n in enumerate(("X", "Y", "psi", "theta1", "theta2"))}


def _register_vehicle(test: int, uncertain: bool) -> None:
    name = f"rigatos-{test}-vehicle" + ("-uncertain" if uncertain else "")
    default = UNCERTAIN_MASS_FACTOR if uncertain else 1.0
    what = (f", controller's masses × {default}" if uncertain else "")

    def build(duration: float = 30.0, dt: float = 1e-3, noise: bool = True,
              mass_factor: float = default, mu: float = 0.8) -> ScenarioSetup:
        if isinstance(mass_factor, bool) or not (isinstance(mass_factor, (int, float))
                                                 and 0.2 <= mass_factor <= 5.0):
            raise ConfigurationError(f"mass_factor must be a number in [0.2, 5], got "
                                     f"{mass_factor!r}")
        if isinstance(mu, bool) or not (isinstance(mu, (int, float)) and 0.05 <= mu <= 2.0):
            raise ConfigurationError(f"mu must be a friction coefficient in [0.05, 2], got "
                                     f"{mu!r}")
        return _vehicle_setup(test, duration, dt, noise, float(mass_factor), float(mu))

    register(name, f"Rigatos test {test} on the four-wheel steered vehicle (QP wheel "
                   f"allocation){what}", PAPER)(build)


for _test in (1, 2, 3, 4):
    for _unc in (False, True):
        _register_vehicle(_test, _unc)
