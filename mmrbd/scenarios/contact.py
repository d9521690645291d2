"""Scenarios on slipping wheels (``wheels="contact"``, :mod:`mmrbd.contact`): the paper
controllers, designed on the ideal (rolling, locked-wheel) model, run on the slipping plant.

* ``dongxu-slip``: the ``dongxu`` scenario (Dong–Xu robust law, 15–20 % mass errors, digital
  1 kHz) with the plant replaced by the same robot, same mass errors, on slipping wheels
  (``mu``, ``epsilon`` options). The wheels' spin inertia (0.005 kg m² each, the URDF's) is in
  the plant, not in the controller's locked model.
* ``gpi-slip``: the ``gpi`` scenario (GPI-observer flat-output law) on the GPI robot with
  slipping wheels. The paper's wheels are massless (their mass is in m0); a plant needs a spin
  inertia, so each wheel gets I_w = 1e-4 kg m² about its axle (5e-5 about the others) and no
  mass (I_w/R² = 0.01 kg against the 12 kg robot).
* ``slip-turn``: the Dong–Xu base alone (16 kg), open-loop wheel torques (1, 1) N m for 2 s,
  then (1, −1) N m: a spin turn at ≈ 2.3 m/s that slides visibly at low μ.
  ``result.meta["slip_check"]`` compares the reported slip, integrated, with the wheel centres'
  displacement from forward kinematics; ``meta["rolling_pose"]`` is the final pose of the
  rolling plant (wheels="coordinates") on the same torques.
* Rigatos: not applicable. Its plant is a holonomic base driven by the generalized forces
  F_X, F_Y, T_Z (a four-wheel steered vehicle abstracted away); it has no wheels to slip.

The controller sees the plant's state through :func:`mmrbd.contact.rolling_state`: the true
pose and arm, the base's forward speed v = ẋ cθ + ẏ sθ and ω = θ̇ (the lateral slip velocity
is invisible to it, as to a unicycle model). Its inputs (wheel and arm torques) are the
plant's. ``result.logs`` gets the per-wheel ``slip_longitudinal``, ``slip_lateral`` [m/s],
``force_longitudinal``, ``force_lateral`` [N], each (N, 2), columns (right, left); ``meta``
the maxima and the friction parameters. Run :func:`slip_table` for tracking error vs μ.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..contact import contact_base, contact_report, rolling_state, with_friction
from ..load import load_robot
from ..paper_robots import urdf_path
from ..result import SimulationResult
from ..robot import Robot
from .registry import ScenarioSetup, register, scenario

__all__ = ["RollingView", "gpi_contact_base", "slip_check", "slip_row", "slip_table",
           "turn_torques"]

PAPER = "mmrbd issue #14 (slipping wheels); controllers from the papers"
#: the GPI wheels' spin inertia about the axle [kg m²] (the paper's wheels are massless)
GPI_WHEEL_INERTIA = 1e-4


class RollingView:
    """A controller designed on the ideal (locked-wheel) model, driving a wheels="contact"
    plant: it is called with :func:`~mmrbd.contact.rolling_state` of the plant's (q, ν)."""

    def __init__(self, controller: Any, plant: Robot) -> None:
        self.controller, self.plant = controller, plant
        if hasattr(controller, "log"):
            self.log = controller.log

    def __call__(self, t: float, q: np.ndarray, nu: np.ndarray) -> Any:
        return self.controller(t, *rolling_state(self.plant, q, nu))

    def reset(self) -> None:
        if hasattr(self.controller, "reset"):
            self.controller.reset()


def _on_contact(setup: ScenarioSetup, plant: Robot, extra: dict[str, Any]) -> ScenarioSetup:
    """``setup`` (an ideal-plant scenario) with ``plant`` (wheels="contact") in its place."""
    if setup.friction is not None or setup.disturbance is not None or setup.continuous:
        raise AssertionError("the slip scenarios wrap frictionless, digital scenarios only")
    outputs = setup.outputs
    q0 = np.concatenate((setup.q0[:3], np.zeros(2), setup.q0[3:]))
    c, s = math.cos(q0[2]), math.sin(q0[2])
    nu_i = np.asarray(setup.nu0, dtype=float)
    v, w = nu_i[0], nu_i[1]
    drive = contact_base(plant)
    b, r = drive.half_track, drive.wheel_radius
    sr, sl = drive.wheel_signs
    nu0 = np.concatenate(([v * c, v * s, w, sr * (v + b * w) / r, sl * (v - b * w) / r],
                          nu_i[2:]))  # rolling at the start

    def out(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return outputs(t, *rolling_state(plant, q, nu))

    inner_post = setup.post

    def post(res: SimulationResult) -> None:
        if inner_post is not None:
            inner_post(res)
        rep = contact_report(plant, res)
        res.logs.update(rep)
        res.meta["max_slip_lateral"] = float(np.max(np.abs(rep["slip_lateral"])))
        res.meta["max_slip_longitudinal"] = float(np.max(np.abs(rep["slip_longitudinal"])))

    p = drive.params
    meta = {**setup.meta, **extra, "mu": p.mu, "epsilon": p.epsilon,
            "normal_loads": list(drive.normal_loads),
            "implicit_horizon": p.implicit_horizon}
    return ScenarioSetup(plant, RollingView(setup.controller, plant), q0, nu0, setup.duration,
                         setup.dt, out, setup.y_names, control_period=setup.control_period,
                         record_every=setup.record_every, meta=meta, post=post,
                         robot=setup.robot)


def _dongxu_contact_plant(mu: float, epsilon: float, masses: dict[str, float]) -> Robot:
    plant = load_robot(base=urdf_path("dongxu_base.urdf"), arm=urdf_path("dongxu_arm.urdf"),
                       mount="arm_mount", name="dongxu", wheels="contact", geometry=False)
    return with_friction(plant.with_parameters(masses=masses), mu=mu, epsilon=epsilon)


@register("dongxu-slip", "Dong–Xu robust law (designed on the rolling model) on slipping "
          "wheels, friction coefficient mu, same mass errors as 'dongxu'", PAPER)
def dongxu_slip(mu: float = 0.5, epsilon: float = 0.01, duration: float = 30.0,
                dt: float = 1e-3) -> ScenarioSetup:
    setup = scenario("dongxu").build(duration=duration, dt=dt)
    plant = _dongxu_contact_plant(mu, epsilon, setup.meta["plant_mass_factors"])
    return _on_contact(setup, plant, {"ideal_scenario": "dongxu"})


def gpi_contact_base() -> str:
    """The GPI base URDF text with each (massless) wheel given the spin inertia
    GPI_WHEEL_INERTIA about its axle and no mass (module docstring)."""
    xml = urdf_path("gpi_base.urdf").read_text()
    i, half = GPI_WHEEL_INERTIA, GPI_WHEEL_INERTIA / 2
    inertial = (f'<inertial><mass value="0.0"/><inertia ixx="{half}" ixy="0" ixz="0" '
                f'iyy="{i}" iyz="0" izz="{half}"/></inertial>')
    for link in ("wheel_right_link", "wheel_left_link"):
        tag = f'<link name="{link}">'
        assert xml.count(tag) == 1
        xml = xml.replace(tag, tag + inertial)
    return xml


@register("gpi-slip", "GPI-observer flat-output law (designed on the rolling model) on "
          "slipping wheels, friction coefficient mu", PAPER)
def gpi_slip(mu: float = 0.5, epsilon: float = 0.01, duration: float = 100.0,
             dt: float = 1e-3) -> ScenarioSetup:
    setup = scenario("gpi").build(duration=duration, dt=dt)
    plant = load_robot(base=gpi_contact_base(), arm=urdf_path("gpi_arm.urdf"),
                       mount="arm_mount", name="gpi", wheels="contact", geometry=False,
                       passive={"theta2": setup.plant.passive["theta2"]},
                       contact={"mu": mu, "epsilon": epsilon})
    return _on_contact(setup, plant, {"ideal_scenario": "gpi",
                                      "wheel_spin_inertia": GPI_WHEEL_INERTIA})


def turn_torques(t: float, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """The slip-turn's open-loop wheel torques [N m]: (1, 1) for 2 s (to ≈ 2.3 m/s), then
    (1, −1), a spin turn at speed."""
    return np.array([1.0, 1.0]) if t < 2.0 else np.array([1.0, -1.0])


@register("slip-turn", "Dong–Xu base on slipping wheels, open-loop tight turn: visible slip "
          "at low mu, reported slip checked against the trajectory", PAPER)
def slip_turn(mu: float = 0.1, epsilon: float = 0.01, duration: float = 4.0,
              dt: float = 1e-3) -> ScenarioSetup:
    plant = load_robot(base=urdf_path("dongxu_base.urdf"), wheels="contact", name="dongxu-base",
                       contact={"mu": mu, "epsilon": epsilon})

    def outputs(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q[:3].copy(), np.full(3, np.nan)

    def post(res: SimulationResult) -> None:
        from ..simulate import simulate

        rep = contact_report(plant, res)
        res.logs.update(rep)
        res.meta["slip_check"] = slip_check(plant, res, rep)
        rolling = load_robot(base=urdf_path("dongxu_base.urdf"), wheels="coordinates",
                             geometry=False)
        ideal = simulate(rolling, turn_torques, rolling.neutral(), np.zeros(2), duration, dt)
        res.meta["rolling_pose"] = ideal.q[-1, :3].tolist()
        res.meta["pose"] = res.q[-1, :3].tolist()

    return ScenarioSetup(plant, turn_torques, plant.neutral(), np.zeros(5), duration, dt,
                         outputs, ("x", "y", "theta"), control_period=dt, post=post,
                         meta={"mu": mu, "epsilon": epsilon,
                               "torques": "(1, 1) N m for 2 s, then (1, -1) N m"})


def slip_check(plant: Robot, res: SimulationResult, rep: dict[str, np.ndarray]
               ) -> dict[str, list[float]]:
    """Per wheel (right, left): the reported slips integrated over the run (trapezoid) and
    the same displacements from the trajectory: the wheel centre's displacement from forward
    kinematics along the normal (lateral) and along the heading minus R s Δφ (longitudinal)
    [m]."""
    import pinocchio as pin

    model, data = plant.model, plant.model.createData()
    dt = np.diff(res.t)
    th = 0.5 * (res.q[1:, 2] + res.q[:-1, 2])
    t_dir, n_dir = np.c_[np.cos(th), np.sin(th)], np.c_[-np.sin(th), np.cos(th)]
    out: dict[str, list[float]] = {k: [] for k in (
        "lateral_slip_integral", "lateral_displacement", "longitudinal_slip_integral",
        "longitudinal_displacement")}
    base = contact_base(plant)
    for i, name in enumerate(base.wheel_names):
        fid = plant.frame_id(name)  # the wheel joint's frame: at the wheel centre
        centres = []
        for q in res.q:
            pin.framesForwardKinematics(model, data, q)
            centres.append(data.oMf[fid].translation[:2].copy())
        dp = np.diff(np.array(centres), axis=0)
        rolled = base.wheel_radius * base.wheel_signs[i] * (res.q[-1, 3 + i] - res.q[0, 3 + i])
        s_lat, s_long = rep["slip_lateral"][:, i], rep["slip_longitudinal"][:, i]
        out["lateral_slip_integral"].append(float(np.sum(0.5 * (s_lat[1:] + s_lat[:-1]) * dt)))
        out["lateral_displacement"].append(float(np.sum(dp * n_dir)))
        out["longitudinal_slip_integral"].append(
            float(np.sum(0.5 * (s_long[1:] + s_long[:-1]) * dt)))
        out["longitudinal_displacement"].append(float(np.sum(dp * t_dir) - rolled))
    return out


def slip_table(name: str = "dongxu-slip", mus: tuple[float, ...] = (1.0, 0.5, 0.2, 0.1),
               **overrides: Any) -> list[dict[str, Any]]:
    """Tracking error of scenario ``name`` ("dongxu-slip" or "gpi-slip") for each μ: rows
    ``{"mu", "rms_position", "max_position", "final_position", "rms_last_third",
    "max_last_third"}`` [m] (the base's (x, y) error against the reference, over the run and
    over its last third), ``"max_slip_lateral"`` [m/s], and ``"failed"``: None, or the
    error that stopped the run (a controller refusing a state, a diverging plant) with its
    time. μ = inf is the ideal scenario on its own (locked-wheel) plant."""
    return [slip_row(name, mu, **overrides) for mu in mus]


def slip_row(name: str, mu: float, **overrides: Any) -> dict[str, Any]:
    """One row of :func:`slip_table`."""
    from ..errors import ControllerError, SimulationError
    from .runner import run_scenario

    try:
        if math.isinf(mu):
            res = run_scenario(name.removesuffix("-slip"), **overrides)
        else:
            res = run_scenario(name, mu=mu, **overrides)
    except (ControllerError, SimulationError) as exc:
        return {"mu": mu, "failed": str(exc)[:200]}
    e = np.hypot(res.y[:, 0] - res.y_ref[:, 0], res.y[:, 1] - res.y_ref[:, 1])
    tail = e[2 * len(e) // 3:]
    return {"mu": mu, "rms_position": float(np.sqrt(np.mean(e ** 2))),
            "max_position": float(e.max()), "final_position": float(e[-1]),
            "rms_last_third": float(np.sqrt(np.mean(tail ** 2))),
            "max_last_third": float(tail.max()),
            "max_slip_lateral": float(res.meta.get("max_slip_lateral", 0.0)), "failed": None}
