"""Closed-loop simulation of the reduced dynamics in (q, ν).

State (q, ν) with q̇ = S(q) ν, so the constraint J(q) q̇ = 0 holds by construction; ν̇ from
:mod:`mmrbd.reduced`. Fixed-step classical RK4; the controller's input is held (zero-order hold)
over each control period (by default one step). All coordinates are Euclidean (revolute joints
are plain angles), so q is integrated by addition.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv as _dposv

from ._checks import FloatArray, as_array, as_positive
from .errors import ConfigurationError, ControllerError, ShapeError, SimulationError
from .result import SimulationResult
from .robot import Robot

__all__ = ["Controller", "simulate"]

Friction = Callable[[FloatArray, FloatArray], FloatArray]
Disturbance = Callable[[float, FloatArray, FloatArray], FloatArray]
Outputs = Callable[[float, FloatArray, FloatArray], tuple[FloatArray, FloatArray]]


@runtime_checkable
class Controller(Protocol):
    """What :func:`simulate` needs: ``__call__(t, q, nu) -> tau``; ``reset()`` and ``log()`` are
    optional. ``log()`` returns a dict of arrays for the current step, recorded with the state."""

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> Any: ...


class _Plant:
    """Right-hand side ẋ = f(t, x, τ) of the closed loop for x = [q, ν] (the hot path).

    Preallocated S, Ṡ, B whose arm blocks are constant; only the base blocks are refreshed.
    """

    def __init__(self, robot: Robot, friction: Friction | None, disturbance: Disturbance | None):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.base = robot.base_model
        self.nq = robot.nq
        self.nb, self.mb = robot.n_base, robot.base_model.nu
        self.S = robot.null_space(robot.neutral())
        self.Sd = np.zeros_like(self.S)
        self.B = robot.input_matrix(robot.neutral())
        nb0 = np.zeros(self.mb)
        self.base.fill_blocks(robot.neutral()[: self.nb], nb0, self.S, self.Sd, self.B)
        self.springs = [(int(i), float(robot._K[i]), float(robot._rest[i]), float(robot._D[i]))
                        for i in np.flatnonzero((robot._K != 0) | (robot._D != 0))]
        self.friction = friction
        self.disturbance = disturbance

    def __call__(self, t: float, x: FloatArray, tau: FloatArray) -> FloatArray:
        nq, nb, mb = self.nq, self.nb, self.mb
        q, nu = x[:nq], x[nq:]
        S, Sd, B = self.S, self.Sd, self.B
        self.base.fill_blocks(q[:nb], nu[:mb], S, Sd, B)
        # ndarray.dot is about twice as fast as @ on these tiny operands
        v = S.dot(nu)
        gen = B.dot(tau)
        for i, k, rest, d in self.springs:
            gen[i] -= k * (q[i] - rest) + d * v[i]
        if self.friction is not None:
            gen += self.friction(q, v)
        if self.disturbance is not None:
            gen += self.disturbance(t, q, v)
        gen -= pin.rnea(self.model, self.data, q, v, Sd.dot(nu))
        St = S.T
        _, nud, info = _dposv(St.dot(pin.crba(self.model, self.data, q)).dot(S), St.dot(gen))
        if info != 0:
            raise SimulationError(
                f"reduced mass matrix SᵀMS is not positive definite (LAPACK dposv info {info})",
                t, "M",
            )
        return np.concatenate((v, nud))


def _first_bad(name: str, x: FloatArray, names: tuple[str, ...]) -> str:
    idx = int(np.flatnonzero(~np.isfinite(x))[0])
    label = names[idx] if idx < len(names) else str(idx)
    return f"{name}[{idx}] ({label}) = {x[idx]}"


def simulate(
    robot: Robot,
    controller: Controller | Callable[[float, FloatArray, FloatArray], Any],
    q0: Any,
    nu0: Any,
    duration: float,
    dt: float = 1e-3,
    *,
    control_period: float | None = None,
    friction: Friction | None = None,
    disturbance: Disturbance | None = None,
    outputs: Outputs | None = None,
    y_names: tuple[str, ...] = (),
    record_every: int = 1,
    progress: bool | None = None,
    t0: float = 0.0,
    meta: dict[str, Any] | None = None,
    continuous: bool = False,
    reset: bool = True,
) -> SimulationResult:
    """Simulate ``robot`` (the plant) in closed loop with ``controller``.

    Args:
        robot: the plant. A controller may hold a different model (parameter uncertainty:
            pass ``robot.with_parameters(...)`` here and the nominal robot to the controller).
        controller: ``(t, q, nu) -> tau`` (n_inputs,), or an object with ``__call__`` and
            optionally ``reset()`` (called once at the start) and ``log() -> dict``.
        q0: (nq,) initial configuration. nu0: (m,) initial reduced velocity.
        duration: simulated time [s]. dt: integration step [s] (RK4).
        control_period: controller sample time [s], a multiple of dt (default dt): τ is
            computed at t0 + k·control_period and held in between.
        friction: ``(q, q̇) -> f`` (nv,), an applied generalized force (e.g. −c q̇ − F_c sign q̇).
        disturbance: ``(t, q, q̇) -> d`` (nv,), an applied generalized force.
        outputs: ``(t, q, nu) -> (y, y_ref)``, recorded as ``result.y`` / ``result.y_ref``.
        record_every: keep every k-th step (decimation for long runs).
        progress: show a progress bar (default: on a terminal, when the run has ≥ 20 000 steps).
        continuous: evaluate the control law inside the integrator, at every RK4 stage, as a
            continuous-time analysis assumes. The controller must then provide
            ``initial_state(t, q, nu) -> xc`` and ``evaluate(t, q, nu, xc) -> (tau, xc_dot)``;
            its internal state xc is integrated with the plant. ``control_period`` must be None.
        reset: call ``controller.reset()`` first (False continues a run, keeping its state).

    Returns:
        :class:`SimulationResult` with ``N = steps // record_every + 1`` rows.

    Raises:
        SimulationError: non-finite state or input (naming the time and the quantity), or a
            singular reduced mass matrix. ControllerError from the controller gets the time.
    """
    duration = as_positive("duration", duration)
    dt = as_positive("dt", dt)
    q = robot.check_q(q0, "q0").copy()
    nu = robot.check_nu(nu0, "nu0").copy()
    steps = round(duration / dt)
    if steps < 1:
        raise ConfigurationError(f"duration {duration} s is shorter than one step dt = {dt} s")
    hold = 1 if control_period is None else round(
        as_positive("control_period", control_period) / dt)
    if hold < 1 or abs(hold * dt - (control_period or dt)) > 1e-9 * max(1.0, hold):
        raise ConfigurationError(
            f"control_period {control_period} s must be a positive multiple of dt = {dt} s"
        )
    if int(record_every) < 1:
        raise ConfigurationError(f"record_every must be ≥ 1, got {record_every}")
    record_every = int(record_every)

    if continuous and (control_period is not None or not hasattr(controller, "evaluate")):
        raise ConfigurationError(
            "continuous=True needs a controller with initial_state() and evaluate(), "
            "and no control_period"
        )
    plant = _Plant(robot, friction, disturbance)
    if reset and hasattr(controller, "reset"):
        controller.reset()
    log_fn = getattr(controller, "log", None)
    n_rec = steps // record_every + 1
    T = np.empty(n_rec)
    Q = np.empty((n_rec, robot.nq))
    NU = np.empty((n_rec, robot.n_reduced))
    TAU = np.empty((n_rec, robot.n_inputs))
    Y: list[FloatArray] = []
    YR: list[FloatArray] = []
    logs: dict[str, list[Any]] = {}

    show = (steps >= 20000 and sys.stderr.isatty()) if progress is None else bool(progress)
    bar = None
    if show:
        from tqdm.auto import tqdm

        bar = tqdm(total=steps, unit="step", desc=f"simulate {robot.name}", leave=False,
                   mininterval=0.5)
    chunk = max(1, steps // 200)

    def control(t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        raw = controller(t, q.copy(), nu.copy())  # a ControllerError gets its time below
        try:
            return as_array("tau", raw, (robot.n_inputs,), finite=False)
        except (ConfigurationError, ShapeError) as exc:
            raise SimulationError(f"controller returned a bad input: {exc}", t, "tau") from None

    def record(k: int, t: float, q: FloatArray, nu: FloatArray, tau: FloatArray) -> None:
        T[k], Q[k], NU[k], TAU[k] = t, q, nu, tau
        if outputs is not None:
            y, yr = outputs(t, q, nu)
            Y.append(np.asarray(y, float))
            YR.append(np.asarray(yr, float))
        if log_fn is not None:
            for key, val in log_fn().items():
                logs.setdefault(key, []).append(np.array(val, dtype=float))

    wall0 = time.perf_counter()
    nq = robot.nq
    t = float(t0)
    x = np.concatenate((q, nu))
    tau = np.zeros(robot.n_inputs)
    h, h2, h6 = dt, 0.5 * dt, dt / 6.0

    def check_state(x: FloatArray, t: float) -> None:
        if math.isfinite(x.dot(x)):  # cheap test; exact one below
            return
        q, nu = x[:nq], x[nq : nq + robot.n_reduced]
        if np.all(np.isfinite(x)):
            raise SimulationError(f"state diverged (max |x| = {np.max(np.abs(x)):.3g})", t, "x")
        bad_q = not np.all(np.isfinite(q))
        bad = (_first_bad("q", q, robot.velocity_names) if bad_q
               else _first_bad("nu", nu, robot.reduced_names) if not np.all(np.isfinite(nu))
               else "the controller's internal state")
        raise SimulationError(f"state became non-finite: {bad}", t, "q" if bad_q else "nu")

    def check_tau(tau: FloatArray, t: float) -> None:
        if not math.isfinite(tau.dot(tau)) and not np.all(np.isfinite(tau)):
            raise SimulationError(
                "controller returned " + _first_bad("tau", tau, robot.input_names), t, "tau")

    try:
        if not continuous:
            for i in range(steps):
                if i % hold == 0:
                    tau = control(t, x[:nq], x[nq:])
                    check_tau(tau, t)
                if i % record_every == 0:
                    record(i // record_every, t, x[:nq], x[nq:], tau)
                k1 = plant(t, x, tau)
                k2 = plant(t + h2, x + h2 * k1, tau)
                k3 = plant(t + h2, x + h2 * k2, tau)
                k4 = plant(t + h, x + h * k3, tau)
                x = x + h6 * (k1 + k4 + 2.0 * (k2 + k3))
                t = t0 + (i + 1) * dt
                check_state(x, t)
                if bar is not None and (i + 1) % chunk == 0:
                    bar.update(chunk)
        else:
            nx = x.size
            ctrl: Any = controller
            X = np.concatenate((x, np.asarray(ctrl.initial_state(t, q, nu), dtype=float)))

            def f(t: float, X: FloatArray) -> tuple[FloatArray, FloatArray]:
                tau, xcd = ctrl.evaluate(t, X[:nq].copy(), X[nq:nx].copy(), X[nx:].copy())
                tau = np.asarray(tau, dtype=float)
                check_tau(tau, t)
                return np.concatenate((plant(t, X[:nx], tau), np.asarray(xcd, float))), tau

            for i in range(steps):
                k1, tau = f(t, X)
                if i % record_every == 0:
                    record(i // record_every, t, X[:nq], X[nq:nx], tau)
                k2, _ = f(t + h2, X + h2 * k1)
                k3, _ = f(t + h2, X + h2 * k2)
                k4, _ = f(t + h, X + h * k3)
                X = X + h6 * (k1 + k4 + 2.0 * (k2 + k3))
                t = t0 + (i + 1) * dt
                check_state(X, t)
                if bar is not None and (i + 1) % chunk == 0:
                    bar.update(chunk)
            x = X[:nx]
            if steps % record_every == 0:
                tau, _ = ctrl.evaluate(t, X[:nq].copy(), X[nq:nx].copy(), X[nx:].copy())
    except ControllerError as exc:
        if exc.time is None:
            exc.time = t
            exc.args = (f"at t = {t:.6g} s: " + str(exc.args[0]),)
        raise
    finally:
        if bar is not None:
            bar.close()
    q, nu = x[:nq], x[nq:]
    if steps % record_every == 0:
        record(n_rec - 1, t, q, nu, tau)
    wall = time.perf_counter() - wall0

    def stack(rows: list[FloatArray]) -> FloatArray:
        return np.array(rows) if rows else np.zeros((len(T), 0))

    from .metrics import saturation_report

    sat = saturation_report(T[:n_rec], TAU[:n_rec], robot.input_names, robot.input_limits)
    over = [k for k, v in sat.items() if v["fraction_over_limit"] > 0]
    info = {
        "robot": robot.name,
        "input_saturation": sat,
        "inputs_over_limit": over, "dt": dt, "control_period": hold * dt, "duration": steps * dt,
        "steps": steps, "record_every": record_every, "wall_time": wall,
        "real_time_factor": (steps * dt) / wall if wall > 0 else float("inf"),
        **(meta or {}),
    }
    return SimulationResult(
        t=T[:n_rec], q=Q[:n_rec], nu=NU[:n_rec], tau=TAU[:n_rec],
        velocity_names=robot.velocity_names, reduced_names=robot.reduced_names,
        input_names=robot.input_names, y=stack(Y), y_ref=stack(YR), y_names=tuple(y_names),
        logs={k: np.array(v) for k, v in logs.items()}, meta=info,
    )
