"""Closed-loop simulation of the reduced dynamics in (q, ν).

State x = [q, ν, x_c] with q̇ = S(q) ν, so the constraint J(q) q̇ = 0 holds by construction;
ν̇ from the one evaluator :class:`mmrbd.reduced.ProjectedDynamics`; x_c the controller's own
state (continuous mode only). Fixed-step classical RK4 (:func:`rk4_step`). All coordinates are
Euclidean (revolute joints are plain angles), so q is integrated by addition.

Controllers: one interface, :class:`ControlLaw`, drives both modes. In the sampled mode (the
default) τ is computed at t0 + k·control_period and held (zero-order hold); in the continuous
mode the law is evaluated at every RK4 stage and its state x_c is integrated with the plant.
``ControlLaw.wrap`` adapts a plain callable ``(t, q, nu) -> tau``, an object with ``__call__``
(and optional ``reset()``, ``log()``), or a continuous controller (``initial_state``,
``evaluate``). A controller in ten lines::

    class Damping:
        def __init__(self, robot, k):
            self.robot, self.k = robot, k
        def __call__(self, t, q, nu):                     # τ = −k B̄ᵀ ν
            return -self.k * self.robot.reduced(q, nu).B.T @ nu

    mmrbd.simulate(robot, Damping(robot, 2.0), q0, nu0, duration=2.0)

Durations are honoured exactly: when ``duration`` is not a multiple of ``dt`` (to 1e-9 dt),
the last step is shortened so that the run ends at t0 + duration.

Every callback (controller, friction, disturbance, outputs) has its return checked on its first
call: a wrong shape stops the run with a :class:`SimulationError` naming the callback, the
expected and received shapes, and the time. Later force-hook returns are trusted; the
controller's τ is checked at every sample (shape, and for non-finite values). What is recorded
goes into buffers preallocated for the run's rows at the first recorded row: every later row of
the outputs and of the controller's ``log()`` must have that row's keys and shapes, else a
SimulationError names the key (or y / y_ref), the shapes and the time.

The hot path (the plant's right-hand side and the RK4 combinations) runs in compiled kernels
(:mod:`mmrbd._jit`) between the Pinocchio calls; each call still returns new arrays, so a
callback may keep what it is given.
"""

from __future__ import annotations

import inspect
import math
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ._checks import FloatArray, as_array, as_callable, as_positive, as_scalar
from ._jit import jit
from .errors import ConfigurationError, ControllerError, MmrbdError, SimulationError
from .metrics import saturation_report
from .reduced import ProjectedDynamics
from .result import SimulationResult
from .robot import Robot

__all__ = ["ControlLaw", "Controller", "PlantRHS", "SimulationOptions", "rk4_step", "simulate"]

Friction = Callable[[FloatArray, FloatArray], FloatArray]
Disturbance = Callable[[float, FloatArray, FloatArray], FloatArray]
Outputs = Callable[[float, FloatArray, FloatArray], tuple[FloatArray, FloatArray]]
_EMPTY = np.zeros(0)
_NO_MASS = np.zeros((0, 0))
_F64 = np.dtype(np.float64)
#: the most steps one run may take: 10⁹ RK4 steps are hours of computation and, recorded,
#: tens of GB; more is a unit slip (duration in ms, dt in s) and would fail in numpy's allocator
MAX_STEPS = 10**9


@runtime_checkable
class Controller(Protocol):
    """A sampled controller: ``__call__(t, q, nu) -> tau``; ``reset()`` and ``log()`` are
    optional. ``log()`` returns a dict of arrays for the current step, recorded with the state.
    A continuous one instead provides ``initial_state(t, q, nu) -> xc`` and
    ``evaluate(t, q, nu, xc) -> (tau, xc_dot)``."""

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> Any: ...


@jit
def _stage(x: FloatArray, a: float, k: FloatArray, out: FloatArray) -> None:
    """out = x + a k (one RK4 stage's state)."""
    for i in range(x.shape[0]):
        out[i] = x[i] + a * k[i]


@jit
def _combine(x: FloatArray, h: float, k1: FloatArray, k2: FloatArray, k3: FloatArray,
             k4: FloatArray, out: FloatArray) -> None:
    """out = x + h/6 (k1 + k4 + 2 (k2 + k3)) (the RK4 update, in numpy's order of operations)."""
    c = h / 6.0
    for i in range(x.shape[0]):
        out[i] = x[i] + c * ((k1[i] + k4[i]) + 2.0 * (k2[i] + k3[i]))


def rk4_step(f: Callable[[float, FloatArray], FloatArray], t: float, x: Any, h: float,
             k1: Any = None) -> FloatArray:
    """One classical Runge–Kutta step of ẋ = f(t, x) from (t, x) over h [s]: x (n,) → a new
    float64 (n,) array; ``k1`` = f(t, x) (n,) if already known. x, k1 and the values of f may
    be any array-likes of n numbers (converted to float64; f is given new float64 arrays).

    Raises:
        ShapeError: x is not 1-D, or k1 not of x's shape.
        SimulationError: f returned something that is not n numbers (names the stage time).
        ConfigurationError: t or h not a finite number, x or k1 not numbers.
    """
    t, h = as_scalar("t", t), as_scalar("h", h)
    try:
        n = len(x)
    except TypeError:
        n = -1  # a scalar: a ShapeError below
    x = _plain(as_array("x (the state)", x, (n,), finite=False))

    def checked(ts: float, xs: FloatArray) -> FloatArray:
        return _plain(_first_return("f", "f(t, x)", f(ts, xs), (n,), ts))

    k1 = None if k1 is None else _plain(as_array("k1 (f(t, x))", k1, (n,), finite=False))
    return _rk4_step(checked, t, x, h, k1)


def _plain(a: FloatArray) -> FloatArray:
    """``a`` (float64) as a C-contiguous writable array: itself when it is one (a flag test),
    else a copy (so that the kernels see one array type and compile once)."""
    return a if a.flags.carray else a.copy()


def _rk4_step(f: Callable[[float, FloatArray], FloatArray], t: float, x: FloatArray, h: float,
              k1: FloatArray | None = None) -> FloatArray:
    """:func:`rk4_step` unchecked (the simulator's hot path): x and the values of f
    C-contiguous float64 (n,) arrays (the stages are combined by compiled kernels, each stage
    state a new array)."""
    h2 = 0.5 * h
    k1 = f(t, x) if k1 is None else k1
    n = x.shape[0]
    xs = np.empty(n)
    _stage(x, h2, k1, xs)
    k2 = f(t + h2, xs)
    xs = np.empty(n)
    _stage(x, h2, k2, xs)
    k3 = f(t + h2, xs)
    xs = np.empty(n)
    _stage(x, h, k3, xs)
    k4 = f(t + h, xs)
    out = np.empty(n)
    _combine(x, h, k1, k2, k3, k4, out)
    return out


def _first_return(who: str, what: str, value: Any, shape: tuple[int, ...], t: float,
                  finite: bool = False) -> FloatArray:
    """A callback's return as a float array of ``shape``, or a SimulationError naming the
    callback, the expected and received shapes, and the time."""
    try:
        return as_array(what, value, shape, finite=finite)
    except MmrbdError as exc:
        raise SimulationError(f"{who} returned a bad {what}: {exc}", t, what) from None


def _fast(value: Any, shape: tuple[int, ...]) -> bool:
    """``value`` is a C-contiguous writable float64 ndarray of ``shape`` (what the plant's
    kernels are compiled for: any other array would compile them again for its type)."""
    return value.__class__ is np.ndarray and value.shape == shape and value.dtype is _F64 \
        and value.flags.carray


def _tau(who: str, raw: Any, shape: tuple[int, ...], t: float) -> FloatArray:
    """A τ that is not :func:`_fast`: checked, as a C-contiguous writable float64 array."""
    return _plain(_first_return(who, "tau", raw, shape, t))


def _check_arity(who: str, fn: Any, signature: str) -> None:
    """A ConfigurationError naming ``who`` and its expected ``signature`` (e.g. ``"(t, q, nu)
    -> tau"``) when ``fn`` cannot be called with that many positional arguments. A callable
    without an introspectable signature (some builtins) is accepted as is."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return
    n = signature.split(")")[0].count(",") + 1
    try:
        sig.bind(*range(n))
    except TypeError as exc:
        raise ConfigurationError(f"{who} must be callable as {signature}: {exc}") from None


class ControlLaw:
    """The one controller interface :func:`simulate` drives, for both modes.

    ``evaluate(t, q, nu, xc) -> (tau, xc_dot)``; ``initial_state(t, q, nu) -> xc`` (empty for
    a sampled law); ``reset()``; ``log`` (None or ``() -> dict``). Build one with :meth:`wrap`.
    τ is checked at every evaluation (shape; a fast path for a C-contiguous writable float64
    array, anything else is converted to one), ẋ_c on the first.
    """

    def __init__(self, controller: Any, continuous: bool, input_names: tuple[str, ...]) -> None:
        self.controller, self.continuous = controller, continuous
        self.input_names, self.shape = input_names, (len(input_names),)
        self._reset = getattr(controller, "reset", None)
        self.log: Callable[[], dict[str, Any]] | None = getattr(controller, "log", None)
        self._xc_unchecked: tuple[int, ...] | None = None  # ẋ_c's shape, until checked once

    @classmethod
    def wrap(cls, controller: Any, robot: Robot, continuous: bool = False) -> ControlLaw:
        """Adapt a plain callable or a controller object (see the module docstring)."""
        if isinstance(controller, ControlLaw):
            if controller.continuous != continuous:
                raise ConfigurationError(f"the ControlLaw is continuous={controller.continuous}"
                                         f" but simulate() was given continuous={continuous}")
            return controller
        if continuous and not (hasattr(controller, "evaluate")
                               and hasattr(controller, "initial_state")):
            raise ConfigurationError("continuous=True needs a controller with initial_state() "
                                     "and evaluate(), and no control_period")
        if not continuous and not callable(controller):
            raise ConfigurationError(f"controller must be callable (t, q, nu) -> tau, got "
                                     f"{type(controller).__name__}")
        if continuous:
            _check_arity("the controller's initial_state", controller.initial_state,
                         "(t, q, nu) -> xc")
            _check_arity("the controller's evaluate", controller.evaluate,
                         "(t, q, nu, xc) -> (tau, xc_dot)")
        else:
            _check_arity("the controller", controller, "(t, q, nu) -> tau")
        return cls(controller, continuous, robot.input_names)

    def reset(self) -> None:
        if self._reset is not None:
            self._reset()

    def initial_state(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        if not self.continuous:
            return _EMPTY
        xc = np.asarray(self.controller.initial_state(t, q, nu), dtype=float)
        self._xc_unchecked = xc.shape  # evaluate()'s first ẋ_c is checked against it
        return xc.ravel()

    def evaluate(self, t: float, q: FloatArray, nu: FloatArray, xc: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
        """(τ (n_inputs,), ẋ_c); a ControllerError from the controller propagates."""
        if not self.continuous:
            raw = self.controller(t, q.copy(), nu.copy())
            return (raw if _fast(raw, self.shape) else
                    _tau("the controller", raw, self.shape, t)), _EMPTY
        raw, xcd = self.controller.evaluate(t, q.copy(), nu.copy(), xc.copy())
        tau = raw if _fast(raw, self.shape) else _tau(
            "the controller's evaluate()", raw, self.shape, t)
        if self._xc_unchecked is not None:
            xcd = _first_return("the controller's evaluate()", "xc_dot", xcd,
                                self._xc_unchecked, t)
            self._xc_unchecked = None
        return tau, np.asarray(xcd, dtype=float).ravel()


class PlantRHS:
    """ẋ = f(t, x) of the closed loop for x = [q, ν, x_c] (the hot path), with the applied
    generalized-force hooks ``(t, q, q̇) -> f`` (nv,) added to B τ. In the sampled mode the
    held input is ``self.tau``."""

    def __init__(self, robot: Robot, law: ControlLaw | None = None,
                 forces: tuple[tuple[str, Callable[..., Any]], ...] = ()) -> None:
        self.ev = ProjectedDynamics(robot)
        self.nq, self.nx, self.nv = robot.nq, robot.nq + robot.n_reduced, robot.nv
        self.law = law
        self.continuous = law is not None and law.continuous
        self.tau = np.zeros(robot.n_inputs)
        self.forces = [self._checking(k, name, fn) for k, (name, fn) in enumerate(forces)]
        #: the ground's friction on slipping wheels (wheels="contact", mmrbd.contact)
        ground = getattr(robot.base_model, "ground_forces", None)
        self.ground = None if ground is None else self._checking_ground(ground)

    def _checking(self, k: int, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def first(t: float, q: FloatArray, v: FloatArray) -> FloatArray:
            out = _first_return(f"the {name} callback", name, fn(t, q, v), (self.nv,), t)
            self.forces[k] = fn  # checked once: later calls go straight to the callback
            return out
        return first

    def _checking_ground(self, fn: Callable[..., FloatArray]) -> Callable[..., FloatArray]:
        def first(q: FloatArray, v: FloatArray, gen: FloatArray) -> FloatArray:
            out = self.ev.check_extra_mass(fn(q, v, gen), "the ground's extra mass")
            self.ground = fn  # checked once: its shape is fixed by the robot
            return out
        return first

    def __call__(self, t: float, x: FloatArray) -> FloatArray:
        nq, nx = self.nq, self.nx
        q, nu = x[:nq], x[nq:nx]
        xcd = None
        if self.continuous:
            assert self.law is not None
            tau, xcd = self.law.evaluate(t, q, nu, x[nx:])
            if not math.isfinite(tau.dot(tau)):
                _check_tau(tau, t, self.law)
            self.tau = tau
        ev = self.ev
        v, gen = ev.motion(q, nu, self.tau)
        for hook in self.forces:
            gen += hook(t, q, v)
        extra = _NO_MASS if self.ground is None else self.ground(q, v, gen)
        out = np.empty(x.shape[0])
        ev.solve(q, v, gen, t, extra, out, v)  # out = [q̇, ν̇, ·]
        if xcd is not None:
            out[nx:] = xcd
        return out


def _first_bad(name: str, x: FloatArray, names: tuple[str, ...]) -> str:
    idx = int(np.flatnonzero(~np.isfinite(x))[0])
    label = names[idx] if idx < len(names) else str(idx)
    return f"{name}[{idx}] ({label}) = {x[idx]}"


def _check_tau(tau: FloatArray, t: float, law: ControlLaw) -> None:
    """The exact test behind the loop's cheap one (τ·τ not finite): a SimulationError naming
    the first non-finite input, or nothing when τ is finite (only τ·τ overflowed)."""
    if not np.all(np.isfinite(tau)):
        raise SimulationError("controller returned " + _first_bad("tau", tau, law.input_names),
                              t, "tau")


def _check_state(x: FloatArray, t: float, robot: Robot) -> None:
    """The report behind the loop's cheap test (x·x not finite): the state diverged (finite
    but x·x overflowed) or its first non-finite entry, as a SimulationError."""
    nq = robot.nq
    q, nu = x[:nq], x[nq : nq + robot.n_reduced]
    if np.all(np.isfinite(x)):
        raise SimulationError(f"state diverged (max |x| = {np.max(np.abs(x)):.3g})", t, "x")
    bad_q = not np.all(np.isfinite(q))
    bad = (_first_bad("q", q, robot.velocity_names) if bad_q
           else _first_bad("nu", nu, robot.reduced_names) if not np.all(np.isfinite(nu))
           else "the controller's internal state")
    raise SimulationError(f"state became non-finite: {bad}", t, "q" if bad_q else "nu")


@dataclass(frozen=True)
class SimulationOptions:
    """:func:`simulate`'s options other than the plant, controller, initial state and times
    (see :func:`simulate` for their meaning)."""

    control_period: float | None = None
    friction: Friction | None = None
    disturbance: Disturbance | None = None
    outputs: Outputs | None = None
    y_names: tuple[str, ...] = ()
    record_every: int = 1
    progress: bool | None = None
    t0: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)
    continuous: bool = False
    reset: bool = True


@dataclass(frozen=True)
class _Schedule:
    """The time grid: ``steps`` steps of dt from t0, the last one ``h_last`` (≤ dt) long."""

    t0: float
    dt: float
    steps: int
    h_last: float
    hold: int
    record_every: int

    @classmethod
    def make(cls, duration: Any, dt: Any, opts: SimulationOptions) -> _Schedule:
        duration, dt = as_positive("duration", duration), as_positive("dt", dt)
        if not duration / dt <= MAX_STEPS:
            raise ConfigurationError(
                f"duration {duration} s with dt = {dt} s is {duration / dt:.3g} steps, more than "
                f"the {MAX_STEPS:.0e} one run may take (check the units of duration and dt)")
        n = round(duration / dt)
        if n >= 1 and abs(n * dt - duration) <= 1e-9 * max(1, n) * dt:
            steps, h_last = n, dt  # a multiple of dt
        else:
            full = math.floor(duration / dt)
            steps, h_last = full + 1, duration - full * dt  # a shortened last step
        cp = opts.control_period
        hold = 1 if cp is None else round(as_positive("control_period", cp) / dt)
        if hold < 1 or abs(hold * dt - (cp or dt)) > 1e-9 * max(1.0, hold):
            raise ConfigurationError(
                f"control_period {cp} s must be a positive multiple of dt = {dt} s")
        every = opts.record_every
        if isinstance(every, bool) or not isinstance(every, (int, float, np.integer,
                                                             np.floating)) \
                or not math.isfinite(every) or every != int(every) or every < 1:
            raise ConfigurationError(f"record_every must be an integer ≥ 1, got {every!r}")
        if opts.continuous and cp is not None:
            raise ConfigurationError("continuous=True needs a controller with initial_state() "
                                     "and evaluate(), and no control_period")
        t0 = opts.t0
        if not isinstance(t0, (int, float, np.number)) or not math.isfinite(t0):
            raise ConfigurationError(f"t0 must be a finite number, got {t0!r}")
        _check_callbacks(opts)
        return cls(float(t0), dt, steps, h_last, hold, int(every))

    def time(self, i: int) -> float:
        """t after i steps (the last one possibly shortened)."""
        if i < self.steps or self.h_last == self.dt:
            return self.t0 + i * self.dt
        return self.t0 + ((self.steps - 1) * self.dt + self.h_last)

    @property
    def duration(self) -> float:
        return self.steps * self.dt if self.h_last == self.dt else \
            (self.steps - 1) * self.dt + self.h_last


_CALLBACKS = (("friction", "(q, qdot) -> f"), ("disturbance", "(t, q, qdot) -> d"),
              ("outputs", "(t, q, nu) -> (y, y_ref)"))


def _check_callbacks(opts: SimulationOptions) -> None:
    """Friction, disturbance and outputs: callable with their signatures, or None."""
    for name, signature in _CALLBACKS:
        fn = getattr(opts, name)
        if fn is not None:
            _check_arity(f"the {name} callback", as_callable(name, fn, signature), signature)


class _LogColumns:
    """The controller's ``log()`` rows, one preallocated (N, *shape) float64 buffer per key.

    The first row fixes the keys and each value's shape (``np.array(value, dtype=float)``);
    every later row must have the same keys and shapes, else a SimulationError names the key.
    A value is copied into its buffer (the controller may reuse its arrays)."""

    WHO = "the controller's log()"

    def __init__(self, rows: int) -> None:
        self.rows = rows
        self.keys: list[Any] = []
        self.bufs: list[FloatArray] = []
        self.scalars: list[tuple[Any, FloatArray]] = []  # the keys of shape ()
        self.arrays: list[tuple[Any, FloatArray, tuple[int, ...]]] = []  # the others

    def first(self, row: Any, t: float) -> None:
        self._mapping(row, t)
        for key, val in row.items():
            arr = self._numbers(key, val, t)
            buf = np.empty((self.rows, *arr.shape))
            buf[0] = arr
            self.keys.append(key)
            self.bufs.append(buf)
            if arr.shape:
                self.arrays.append((key, buf, arr.shape))
            else:
                self.scalars.append((key, buf))

    def add(self, k: int, row: Any, t: float) -> None:
        """Row ``k`` (≥ 1) of the log (fast paths: a float for a scalar key, a float64 array
        of the first row's shape for the others; anything else is converted and checked)."""
        if row.__class__ is not dict or len(row) != len(self.keys):
            self._keys_differ(row, t)
        try:
            for key, buf in self.scalars:
                val = row[key]
                if val.__class__ is float or val.__class__ is np.float64:
                    buf[k] = val
                else:
                    buf[k] = self._checked(key, val, (), t)
            for key, buf, shape in self.arrays:
                val = row[key]
                if val.__class__ is np.ndarray and val.shape == shape and val.dtype is _F64:
                    buf[k] = val
                else:
                    buf[k] = self._checked(key, val, shape, t)
        except KeyError:
            self._keys_differ(row, t)
            raise

    def _checked(self, key: Any, val: Any, shape: tuple[int, ...], t: float) -> FloatArray:
        arr = self._numbers(key, val, t)
        if arr.shape != shape:
            raise SimulationError(
                f"{self.WHO} returned {key!r} of shape {arr.shape}, but of shape {shape} in "
                f"its first row (a logged value keeps its shape for the whole run)", t, str(key))
        return arr

    def _numbers(self, key: Any, val: Any, t: float) -> FloatArray:
        try:
            return np.array(val, dtype=float)
        except (TypeError, ValueError, OverflowError) as exc:
            raise SimulationError(f"{self.WHO} returned {key!r} that is not numbers: {exc}",
                                  t, str(key)) from None

    def _keys_differ(self, row: Any, t: float) -> None:
        """A SimulationError if ``row`` is no mapping of the first row's keys (else return:
        a dict subclass or another mapping with the same keys is recorded as a dict)."""
        self._mapping(row, t)
        keys = self.keys
        if len(row) == len(keys) and all(key in row for key in keys):
            return
        new = [key for key in row if key not in keys]
        if new:
            raise SimulationError(f"{self.WHO} returned {new[0]!r}, not in its first row "
                                  f"(every row has the first row's keys: {keys})", t,
                                  str(new[0]))
        gone = next(key for key in keys if key not in row)
        raise SimulationError(f"{self.WHO} did not return {gone!r}, which its first row had "
                              f"(every row has the first row's keys: {keys})", t, str(gone))

    def _mapping(self, row: Any, t: float) -> None:
        if not isinstance(row, Mapping):
            raise SimulationError(f"{self.WHO} must return a dict of arrays, got "
                                  f"{type(row).__name__}", t, "log")

    def result(self) -> dict[Any, FloatArray]:
        return dict(zip(self.keys, self.bufs))


class _Recorder:
    """Rows t, x = [q, ν, x_c], τ, outputs and the controller's log at every
    ``record_every``-th step, into buffers preallocated for the run's N rows."""

    def __init__(self, robot: Robot, sched: _Schedule, law: ControlLaw,
                 opts: SimulationOptions, n_state: int) -> None:
        self.robot, self.law, self.opts = robot, law, opts
        self.every = sched.record_every
        self.n = n = sched.steps // self.every + 1
        self.T, self.X = np.empty(n), np.empty((n, n_state))
        self.TAU = np.empty((n, robot.n_inputs))
        self.nq, self.nx = robot.nq, robot.nq + robot.n_reduced
        self.Y: FloatArray | None = None  # (N, k) outputs, allocated at the first row
        self.YR: FloatArray | None = None
        self.y_shape: tuple[int, ...] = ()
        self.logs = _LogColumns(n)
        self.outputs, self.log = opts.outputs, law.log

    def __call__(self, k: int, t: float, x: FloatArray, tau: FloatArray) -> None:
        """Row k (the step k·record_every) at time t."""
        self.T[k], self.X[k], self.TAU[k] = t, x, tau
        if self.outputs is not None:
            self._outputs(k, t, x[:self.nq], x[self.nq:self.nx])
        if self.log is not None:
            if k:
                self.logs.add(k, self.log(), t)
            else:
                self.logs.first(self.log(), t)

    def _outputs(self, k: int, t: float, q: FloatArray, nu: FloatArray) -> None:
        assert self.outputs is not None
        pair = self.outputs(t, q, nu)
        Y, YR = self.Y, self.YR
        if Y is not None and YR is not None and pair.__class__ is tuple and len(pair) == 2:
            y, yr = pair
            if y.__class__ is np.ndarray and yr.__class__ is np.ndarray and \
                    y.shape == self.y_shape and yr.shape == self.y_shape:
                Y[k], YR[k] = y, yr
                return
        who = "the outputs callback"
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise SimulationError(f"{who} must return a pair (y, y_ref), got "
                                  f"{type(pair).__name__}", t, "y")
        names = self.opts.y_names
        n = Y.shape[1] if Y is not None else len(names) if names else int(np.size(pair[0]))
        y = _first_return(who, "y", pair[0], (n,), t, finite=False)
        yr = _first_return(who, "y_ref", pair[1], (n,), t, finite=False)
        if self.Y is None:
            self.Y, self.YR, self.y_shape = np.empty((self.n, n)), np.empty((self.n, n)), (n,)
        assert self.YR is not None
        self.Y[k], self.YR[k] = y, yr

    def result(self, sched: _Schedule, wall: float) -> SimulationResult:
        robot, n = self.robot, len(self.T)
        sat = saturation_report(self.T, self.TAU, robot.input_names, robot.input_limits)
        duration = sched.duration
        info = {
            "robot": robot.name, "input_saturation": sat,
            "inputs_over_limit": [k for k, v in sat.items() if v["fraction_over_limit"] > 0],
            "dt": sched.dt, "control_period": sched.hold * sched.dt, "duration": duration,
            "steps": sched.steps, "record_every": self.every, "wall_time": wall,
            "real_time_factor": duration / wall if wall > 0 else float("inf"),
            **self.opts.meta,
        }
        empty = np.zeros((n, 0))
        return SimulationResult(
            t=self.T, q=self.X[:, :self.nq].copy(), nu=self.X[:, self.nq:self.nx].copy(),
            tau=self.TAU, velocity_names=robot.velocity_names,
            reduced_names=robot.reduced_names, input_names=robot.input_names,
            y=empty if self.Y is None else self.Y, y_ref=empty if self.YR is None else self.YR,
            y_names=tuple(self.opts.y_names), logs=self.logs.result(), meta=info)


class _Progress:
    """A tqdm bar (on a terminal for ≥ 20 000 steps by default), updated every 1/200 run."""

    def __init__(self, steps: int, name: str, progress: bool | None) -> None:
        show = (steps >= 20000 and sys.stderr.isatty()) if progress is None else bool(progress)
        self.chunk, self.bar = max(1, steps // 200), None
        if show:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=steps, unit="step", desc=f"simulate {name}", leave=False,
                            mininterval=0.5)

    def update(self, done: int) -> None:
        if self.bar is not None and done % self.chunk == 0:
            self.bar.update(self.chunk)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _integrate(robot: Robot, law: ControlLaw, x: FloatArray, sched: _Schedule,
               opts: SimulationOptions, record: _Recorder) -> None:
    """The loop: sample the law (sampled mode), record, one RK4 step, check the state."""
    friction, dist = opts.friction, opts.disturbance
    forces = ((("friction", lambda t, q, v: friction(q, v)),) if friction else ()) + \
        ((("disturbance", dist),) if dist else ())
    rhs = PlantRHS(robot, law, forces)
    nq, nx = robot.nq, robot.nq + robot.n_reduced
    bar = _Progress(sched.steps, robot.name, opts.progress)
    steps, hold, every, chunk = sched.steps, sched.hold, sched.record_every, bar.chunk
    t0, dt, continuous, evaluate = sched.t0, sched.dt, law.continuous, law.evaluate
    t = t0
    try:
        for i in range(steps):
            k1 = None
            if continuous:
                k1 = rhs(t, x)
            elif i % hold == 0:
                tau, _ = evaluate(t, x[:nq], x[nq:nx], _EMPTY)
                if not math.isfinite(tau.dot(tau)):
                    _check_tau(tau, t, law)
                rhs.tau = tau
            if i % every == 0:
                record(i // every, t, x, rhs.tau)
            if i + 1 < steps:
                x, t = _rk4_step(rhs, t, x, dt, k1), t0 + (i + 1) * dt  # = sched.time(i + 1)
            else:
                x, t = _rk4_step(rhs, t, x, sched.h_last, k1), sched.time(steps)
            if not math.isfinite(x.dot(x)):
                _check_state(x, t, robot)
            if (i + 1) % chunk == 0:
                bar.update(i + 1)
        if steps % every == 0:
            if continuous:
                rhs.tau, _ = evaluate(t, x[:nq], x[nq:nx], x[nx:])
            record(steps // every, t, x, rhs.tau)
    except ControllerError as exc:
        if exc.time is None:
            exc.time = t
            exc.args = (f"at t = {t:.6g} s: " + str(exc.args[0]),)
        raise
    finally:
        bar.close()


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
        controller: ``(t, q, nu) -> tau`` (n_inputs,), an object with ``__call__`` and
            optionally ``reset()`` and ``log() -> dict``, or a :class:`ControlLaw`.
        q0: (nq,) initial configuration. nu0: (m,) initial reduced velocity.
        duration: simulated time [s], honoured exactly (a shortened last step if it is not a
            multiple of dt). dt: integration step [s] (RK4).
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
        SimulationError: non-finite state or input (naming the time and the quantity), a
            callback's return of the wrong shape (naming the callback, the shapes, the time),
            or a singular reduced mass matrix. ControllerError from the controller gets the time.
    """
    opts = SimulationOptions(control_period, friction, disturbance, outputs, tuple(y_names),
                             record_every, progress, t0, dict(meta or {}), continuous, reset)
    sched = _Schedule.make(duration, dt, opts)
    q, nu = robot.check_q(q0, "q0").copy(), robot.check_nu(nu0, "nu0").copy()
    law = ControlLaw.wrap(controller, robot, continuous)
    if reset:
        law.reset()
    x = np.concatenate((q, nu, law.initial_state(sched.t0, q, nu)))
    record = _Recorder(robot, sched, law, opts, x.shape[0])
    wall0 = time.perf_counter()
    _integrate(robot, law, x, sched, opts, record)
    return record.result(sched, time.perf_counter() - wall0)
