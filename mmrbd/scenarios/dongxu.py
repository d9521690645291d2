"""Dong and Xu: the robust tracking controller on mmrbd's Dong–Xu robot (differential drive +
3-link arm under gravity), and on a Panda mounted on the same base.

Reference (feasible, C∞, ω* = 0.3 rad/s ≠ 0 for the z1 = θ chain): the axle midpoint on a circle
of radius 1.5 m through the origin (centre (0, 1.5) m, v* = 0.45 m/s), arm joints
q1* = 0.4 sin(0.5 t), q2* = −0.5 + 0.3 sin(0.4 t), q3* = 0.8 + 0.3 sin(0.6 t).
Start off the reference: Δq0 = [−0.2 m, 0.2 m, 0.15, 0.2, 0.1, −0.1] rad, at rest.
30 s, plant RK4 at dt = 1 ms.

Plant mass errors (within 15–20 %): chassis (base_link) +20 %, link1 −15 %, link2 +15 %,
link3 +20 % (mass and rotational inertia scaled together). Friction (the ``-friction``
scenarios): viscous 0.5 N s/m | N m s/rad and Coulomb 0.3 N | N m (smoothed by tanh(q̇/0.01)) on
every coordinate, plus a bounded disturbance 0.5 sin(t + i) on coordinate i.

Controller (option ``form``):
* "split" (default): one ρ-term per body, ρ_k = 1.1 ‖a_k − a0_k‖, and one χ-term per axis with
  c1_j = 0.3 + 0.5 (Coulomb + disturbance), c2_j = 0.5 (viscous).
* "paper": the printed law, ρ = 1.1 ‖a − a0‖, c1 = √nv (0.3 + 0.5) ≥ ‖F_c + D‖, c2 = 0.5.
Comparison options (issue #15, :mod:`mmrbd.compare`): ``saturate=True`` clips the applied
torques at the URDF effort limits (:class:`~mmrbd.controllers.saturation.Saturated`;
``result.meta["saturation"]`` gives the time each input spent clipped); ``kp_scale`` multiplies
Kp (the cascade's inner gain: its poles −K_II and ≈ −Kp_i/M2_ii stay real, no Kd to re-match);
``bounds="a-priori"`` (implied by giving ``rho_fraction``) sets ρ_k = ``rho_fraction`` × ‖a0_k‖
of each link's NOMINAL parameters (:func:`~mmrbd.controllers.gains.rho_bodies`) and c1, c2 from
the STATED nominal friction (``FRICTION_NOMINAL``) enlarged by the same fraction, instead of the
default ``"truth"`` (1.1 × the plant's true error); ``plant_masses`` (a factor for every body or
{link: factor}) replaces the plant's mass errors, e.g. 1.4 to put the truth outside a 20 % ball.
The z1 = θ chain is taken about the world origin, the circle's start point (option
``chain_origin``: "start", "centre" = the circle's centre (0, 1.5) m, or (x0, y0) [m]).

Gains (per axis; options ``kp``, ``k_ii``, ``mu`` = (μ1, μ2, μ3, k1)): Kp_i = min(25,
100/s × M2_ii(q0)) (:func:`mmrbd.controllers.gains.bandwidth_kp`; Dong–Xu: [25, 25, 25, 25,
6.2]), K_II = 5,
μ1 = μ2 = 4 (the (e1, p) loop s² + μ2 s + μ1: double root −2), μ3 = 2, k1 = 10 (the (e2, e3)
loop s² + μ3 s + k1 ω*²: roots −0.68, −1.32 at ω* = 0.3). δ(t) = e^{−t/2}, floor 5e-4, and each
δ ≥ 2 δ_c (the sampling guard, ERRATA; δ_c from the generalised eigenvalue) with T the control
period (digital, ``control_rate``) or the integration step (``continuous=True``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigurationError
from ..paper_robots import load_paper_robot, urdf_path
from ..regressor import inertial_bodies, link_bodies, parameter_vector
from ..robot import Robot
from .registry import ScenarioSetup, register

PAPER = "Dong and Xu: robust control of mobile manipulators"
MASSES = {"base_link": 1.2, "link1": 0.85, "link2": 1.15, "link3": 1.2}
C_VISCOUS, C_COULOMB, D_AMP = 0.5, 0.3, 0.5
#: the friction a designer states a priori (viscous, Coulomb, disturbance amplitude), bounds
#: of ``bounds="a-priori"`` (here equal to the plant's; the mass bounds are the a-priori test)
FRICTION_NOMINAL = (0.5, 0.3, 0.5)


RADIUS, RATE = 1.5, 0.3


def _reference(n2: int, offsets: np.ndarray, amps: np.ndarray, freqs: np.ndarray) -> Any:
    from mmrbd.controllers.references import CirclePath, SinusoidJoints, UnicycleReference

    return UnicycleReference(CirclePath(radius=RADIUS, rate=RATE),
                             SinusoidJoints(offsets[:n2], amps[:n2], freqs[:n2]))


def _chain(chain_origin: str | tuple[float, float]) -> Any:
    """The z1 = θ chain about the world origin, the circle's start point ("start"), the
    circle's centre (0, R) ("centre"), or any (x0, y0) [m]."""
    from mmrbd.controllers.chained import ThetaChain

    if chain_origin == "centre":
        return ThetaChain(origin=(0.0, RADIUS))
    if chain_origin == "start":
        return ThetaChain()
    try:
        x0, y0 = (float(v) for v in chain_origin)
    except (TypeError, ValueError):
        raise ConfigurationError(f"chain_origin must be 'centre', 'start' or (x0, y0) [m], got "
                                 f"{chain_origin!r}") from None
    return ThetaChain(origin=(x0, y0))


def _body_link_names(robot: Robot, bodies: tuple[int, ...]) -> list[str]:
    """The URDF link that names each Pinocchio body (the first link carried by it)."""
    carried = link_bodies(robot)
    return [next(name for name, j in carried.items() if j == b) for b in bodies]


def _setup(nominal: Robot, plant: Robot, robust: bool, friction: bool, duration: float,
           dt: float, control_rate: float, continuous: bool, delta_floor: float,
           dq0: np.ndarray, ref: Any, extra: dict[str, Any],
           kp: float | np.ndarray | None = None,
           k_ii: float = 5.0, mu: tuple[float, float, float, float] = (4.0, 4.0, 2.0, 10.0),
           form: str = "split", chain_origin: str | tuple[float, float] = "start",
           cmp: dict[str, Any] | None = None) -> ScenarioSetup:
    from mmrbd.controllers.dongxu import DongXuGains, DongXuRobust, RobustnessBound
    from mmrbd.controllers.gains import bandwidth_kp

    cmp = _comparison_options(**(cmp or {}))

    bodies = inertial_bodies(nominal)
    da = parameter_vector(plant, bodies) - parameter_vector(nominal, bodies)
    a_err = float(np.linalg.norm(da))
    nv = nominal.nv
    # digital: the control period; continuous: the integration step (DongXuRobust.step_guard)
    T = dt if continuous else 1.0 / control_rate
    chain = _chain(chain_origin)
    if kp is None:
        kp = bandwidth_kp(nominal, chain, ref(0.0).q + dq0)
    kp = np.asarray(kp, dtype=float) * cmp["kp_scale"]
    common: dict[str, Any] = dict(
        delta=RobustnessBound(delta0=1.0, alpha=0.5, kind="exp", floor=delta_floor),
        gains=DongXuGains(mu1=mu[0], mu2=mu[1], mu3=mu[2], k1=mu[3], K_II=k_ii, Kp=kp),
        chain=chain)
    if not robust:
        rho, c1, c2 = 0.0, 0.0, 0.0
        ctrl = DongXuRobust(nominal, ref, T, **common)
    elif form not in ("paper", "split"):
        raise ConfigurationError(f"form must be 'paper' or 'split', got {form!r}")
    elif form == "paper":
        if cmp["bounds"] == "a-priori":
            raise ConfigurationError("bounds='a-priori' is per body: use form='split'")
        rho = 1.1 * a_err
        c1 = math.sqrt(nv) * (C_COULOMB + D_AMP) if friction else 0.0
        c2 = C_VISCOUS if friction else 0.0
        ctrl = DongXuRobust(nominal, ref, T, rho=rho, c1=c1, c2=c2, **common)
    else:
        if cmp["bounds"] == "a-priori":
            rho_bodies, c1, c2 = _a_priori_bounds(nominal, cmp["rho_fraction"], friction)
        else:
            names = _body_link_names(nominal, bodies)
            rho_bodies = {n: 1.1 * float(np.linalg.norm(da[10 * k:10 * k + 10]))
                          for k, n in enumerate(names)}
            c1 = (C_COULOMB + D_AMP) if friction else 0.0
            c2 = C_VISCOUS if friction else 0.0
        ctrl = DongXuRobust(nominal, ref, T, form="split", rho_bodies=rho_bodies, c1=c1, c2=c2,
                            **common)
        rho = ctrl.rho
    s0 = ref(0.0)
    q0 = s0.q + dq0
    nu0 = np.zeros(nominal.n_reduced)

    def outputs(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q, ref(t).q

    fric = dist = None
    if friction:
        def fric(q: np.ndarray, v: np.ndarray) -> np.ndarray:
            return -C_VISCOUS * v - C_COULOMB * np.tanh(v / 0.01)

        phase = np.arange(nv, dtype=float)

        def dist(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
            return D_AMP * np.sin(t + phase)

    meta = {"rho": rho, "param_error_norm": a_err, "bounds": cmp["bounds"] if robust else None,
            "rho_fraction": cmp["rho_fraction"] if cmp["bounds"] == "a-priori" else None,
            "parameter_bound_ratio": ctrl.parameter_bound_ratio(
                parameter_vector(plant, bodies)) if robust and form == "split" else None,
            "kp": np.asarray(ctrl.Kp).tolist(), "kp_scale": cmp["kp_scale"],
            "saturate": cmp["saturate"], "c1": c1, "c2": c2,
            "control_rate_hz": None if continuous else control_rate,
            "mode": "continuous" if continuous else "digital", "delta_floor": delta_floor,
            "plant_mass_factors": extra.get("masses", MASSES), "robust": robust,
            "form": form if robust else None, "chain_origin": list(ctrl.chain.origin)}
    from mmrbd.controllers.saturation import saturated

    law, post = saturated(ctrl, plant) if cmp["saturate"] else (ctrl, None)
    return ScenarioSetup(plant, law, q0, nu0, duration, dt, outputs, nominal.velocity_names,
                         control_period=None if continuous else T, friction=fric,
                         disturbance=dist, meta=meta, continuous=continuous, record_every=1,
                         robot=nominal, post=post)


def _comparison_options(saturate: bool = False, kp_scale: float = 1.0,
                        bounds: str | None = None, rho_fraction: float | None = None
                        ) -> dict[str, Any]:
    """The checked comparison options of the module docstring. ``bounds`` defaults to
    "a-priori" when ``rho_fraction`` is given, else "truth"; ``rho_fraction`` to 0.2."""
    if bounds is None:
        bounds = "truth" if rho_fraction is None else "a-priori"
    if rho_fraction is None:
        rho_fraction = 0.2
    if bounds not in ("truth", "a-priori"):
        raise ConfigurationError(f"bounds must be 'truth' or 'a-priori', got {bounds!r}")
    for key, v in (("kp_scale", kp_scale), ("rho_fraction", rho_fraction)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigurationError(f"{key} must be a finite number > 0, got {v!r}")
    return {"saturate": bool(saturate), "kp_scale": float(kp_scale), "bounds": bounds,
            "rho_fraction": float(rho_fraction)}


def _a_priori_bounds(nominal: Robot, fraction: float, friction: bool
                     ) -> tuple[dict[str, float], float, float]:
    """ρ_l = f ‖a0_l‖ per link (nominal parameters only); c1, c2 = (1 + f) × FRICTION_NOMINAL."""
    from mmrbd.controllers.gains import rho_bodies

    visc, coul, dist = FRICTION_NOMINAL
    if not friction:
        return rho_bodies(nominal, fraction), 0.0, 0.0
    return rho_bodies(nominal, fraction), (1 + fraction) * (coul + dist), (1 + fraction) * visc


def _dongxu(robust: bool, friction: bool, duration: float, dt: float, control_rate: float,
            continuous: bool, delta_floor: float, kp: float | np.ndarray | None, k_ii: float,
            mu: tuple[float, float, float, float], form: str,
            chain_origin: str | tuple[float, float], cmp: dict[str, Any],
            plant_masses: float | dict[str, float] | None) -> ScenarioSetup:
    nominal = load_paper_robot("dongxu")
    masses = _plant_masses(plant_masses)
    plant = nominal.with_parameters(masses=masses)
    ref = _reference(3, np.array([0.0, -0.5, 0.8]), np.array([0.4, 0.3, 0.3]),
                     np.array([0.5, 0.4, 0.6]))
    dq0 = np.array([-0.2, 0.2, 0.15, 0.2, 0.1, -0.1])
    return _setup(nominal, plant, robust, friction, duration, dt, control_rate, continuous,
                  delta_floor, dq0, ref, {"masses": masses}, kp, k_ii, mu, form, chain_origin,
                  cmp)


def _plant_masses(plant_masses: float | dict[str, float] | None) -> dict[str, float]:
    """{link: mass factor} of the plant: MASSES, one factor for all of MASSES' links, or a map."""
    if plant_masses is None:
        return dict(MASSES)
    if isinstance(plant_masses, dict):
        return {str(k): float(v) for k, v in plant_masses.items()}
    try:
        f = float(plant_masses)
    except (TypeError, ValueError):
        raise ConfigurationError(f"plant_masses must be a factor or {{link: factor}}, got "
                                 f"{plant_masses!r}") from None
    return dict.fromkeys(MASSES, f)


def _register(name: str, robust: bool, friction: bool, what: str) -> None:
    def build(duration: float = 30.0, dt: float = 1e-3, control_rate: float = 1000.0,
              continuous: bool = False, delta_floor: float = 5e-4,
              kp: float | np.ndarray | None = None,
              k_ii: float = 5.0, mu: tuple[float, float, float, float] = (4.0, 4.0, 2.0, 10.0),
              form: str = "split", chain_origin: str | tuple[float, float] = "start",
              saturate: bool = False, kp_scale: float = 1.0, bounds: str | None = None,
              rho_fraction: float | None = None,
              plant_masses: float | dict[str, float] | None = None) -> ScenarioSetup:
        cmp = {"saturate": saturate, "kp_scale": kp_scale, "bounds": bounds,
               "rho_fraction": rho_fraction}
        return _dongxu(robust, friction, duration, dt, control_rate, continuous, delta_floor,
                       kp, k_ii, mu, form, chain_origin, cmp, plant_masses)

    register(name, what, PAPER)(build)


_register("dongxu", True, False, "Dong–Xu robust law, 15–20 % mass errors, digital 1 kHz")
_register("dongxu-ct", False, False,
          "computed torque (same law, ρ = χ1 = 0) on the same plant")
_register("dongxu-friction", True, True,
          "Dong–Xu robust law with viscous + Coulomb friction and a bounded disturbance")
_register("dongxu-friction-ct", False, True, "computed torque with the same friction")


def panda_urdf() -> str:
    """Path of example-robot-data's Panda URDF (a dev dependency)."""
    from importlib import metadata

    from ..errors import ModelError

    try:
        files = metadata.files("example-robot-data") or []
    except metadata.PackageNotFoundError:
        files = []
    for f in files:
        if str(f).endswith("panda_description/urdf/panda.urdf"):
            return str(f.locate())
    raise ModelError("dongxu-panda needs example-robot-data: pip install example-robot-data")


@register("dongxu-panda",
          "Dong–Xu robust law on a Panda (example-robot-data, fingers locked) mounted on the "
          "Dong–Xu base, with ±15 % link-mass errors", PAPER)
def dongxu_panda(duration: float = 30.0, dt: float = 1e-3, control_rate: float = 1000.0,
                 continuous: bool = False, delta_floor: float = 5e-4, form: str = "split",
                 chain_origin: str | tuple[float, float] = "start") -> ScenarioSetup:
    from ..load import load_robot

    nominal = load_robot(base=urdf_path("dongxu_base.urdf"), arm=panda_urdf(), mount="arm_mount",
                         name="dongxu+panda",
                         lock=("panda_finger_joint1", "panda_finger_joint2"))
    masses = {f"panda_link{i}": (1.15 if i % 2 else 0.85) for i in range(1, 8)}
    masses["base_link"] = 1.2
    plant = nominal.with_parameters(masses=masses)
    n2 = nominal.nv - 3
    offsets = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    amps = np.array([0.3, 0.2, 0.3, 0.2, 0.3, 0.2, 0.3])
    freqs = np.array([0.5, 0.4, 0.6, 0.3, 0.5, 0.4, 0.6])
    ref = _reference(n2, offsets, amps, freqs)
    dq0 = np.zeros(nominal.nq)
    dq0[:3] = [-0.2, 0.2, 0.15]
    dq0[3:10] = 0.1
    return _setup(nominal, plant, True, False, duration, dt, control_rate, continuous,
                  delta_floor, dq0, ref, {"masses": masses}, form=form,
                  chain_origin=chain_origin)
