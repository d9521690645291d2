"""A four-wheel vehicle with independently steered and driven wheels (4WIS/4WID): the plant for
Rigatos' mobile manipulator that can realise only what its wheels can push.

Rigatos (55) gives the vehicle one propulsion force F at one steering angle θ and one brake force
F_b; in the rotation-invariant form (ERRATA.md) that map (F, θ, F_b) → (F_X, F_Y, T_Z) has rank 2,
so the paper's controller commands generalised forces the paper's vehicle cannot produce. Here
each wheel i (body frame: x forward, y left, centre at r_i = (x_i, y_i) [m]) has its own steering
angle δ_i and drive/brake force F_i along its heading, so its tyre force in the body frame is

    f_i = (f_xi, f_yi) = F_i (cos δ_i, sin δ_i)                                 [N]

and, with δ_i ∈ (−π/2, π/2] and F_i signed (F_i < 0: braking or reverse drive), any f_i in the
plane is reachable: the inputs are the Cartesian components, w = [f_x1, f_y1, …, f_x4, f_y4] (8,)
[N], and δ_i, F_i are recovered by :func:`wheel_commands` (δ_i = atan2 folded, F_i = ±‖f_i‖).

What the wheel can physically do (the limits, set a priori from the vehicle, not the task):
    ‖f_i‖ ≤ f_max,i = min(μ N_i, T_w / r_w)                                    [N]
the friction circle (μ [-], normal load N_i [N]) and the motor's torque T_w [N m] at wheel radius
r_w [m]. N_i = m g / 4 (static, equal split: the base's centre of mass is at the wheels' centre and
the arm mounts there; load transfer under acceleration is not modelled). The QP needs linear
limits: the circle is replaced by the inscribed regular K-gon (its facets' normals at angles
(2k + 1)π/K, offsets f_max cos(π/K)), which lies inside the circle (at most 1 − cos(π/K) of the
radius is lost: 1.9 % for K = 16). The steering servos turn at most δ̇_max [rad/s]: per control
period T the force of wheel i must stay in the wedge |∠f_i − δ_i| ≤ Δ = δ̇_max T around its
current line (forward or backward along it: the drive force may change sign at once, the wheel
line may not jump), two more linear rows per wheel (:meth:`WheelAllocation.constraints`); the
steering is continuous (swerve modules: δ_i is not confined to ±π/2). Not modelled: steering and
motor dynamics beyond that (F_i and δ_i follow their commands within a period), tyre slip dynamics
(the tyre force is taken as commanded when inside the circle), rolling resistance.

Net wrench on the base (virtual work of the contact forces; body frame, B_w (3, 8)):

    f_x = Σ f_xi,  f_y = Σ f_yi,  T_Z = Σ (x_i f_yi − y_i f_xi)                  [N, N, N m]

and on the generalised coordinates q_b = [X, Y, ψ] (world frame, as the controller's F_X, F_Y,
T_Z): B_b(ψ) = blkdiag(R(ψ), 1) B_w, R(ψ) the planar rotation. The plant
(:class:`FourWheelSteered`, a :class:`mmrbd.bases.BaseModel`) takes w as its base inputs, so only
wrenches in the range of the limited wheels reach it.

Allocation (:class:`WheelAllocation`, each control step): the controller's demand τ_d = (F_X, F_Y,
T_Z) (world) is turned into the body frame, τ_b = (R(ψ)ᵀ (F_X, F_Y), T_Z), and

    min_w ‖Λ (B_w w − τ_b)‖² + ζ Σ (u_i⊥ · f_i)² + ε ‖w‖²
    s.t.  G w ≤ h  (the four K-gons, the steering wedges)

with Λ = diag(1, 1, 1/ρ), ρ = √(mean ‖r_i‖²) [m] (the torque residual weighed as a force at the
wheels), u_i⊥ = (−sin δ_i, cos δ_i) (force across wheel i's current line, which needs a turn),
by :func:`mmrbd.allocation.allocate`. With ζ = 0 and no limit active w is the regularised
minimum-norm solution (B_w w = τ_b up to ε). The residual B_b w − τ_d, which wheels sit on their
polygon and which at their steering-rate limit are logged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ._checks import (
    FloatArray,
    as_array,
    as_callable,
    as_matrix,
    as_nonnegative,
    as_positive,
    as_positive_int,
    as_scalar,
)
from .allocation import allocate
from .bases import Holonomic
from .errors import ConfigurationError, ShapeError

__all__ = [
    "FourWheelSteered",
    "VehicleConfig",
    "WheelAllocation",
    "WheelStep",
    "friction_polygon",
    "wheel_commands",
]

_WHEELS = ("front_left", "front_right", "rear_right", "rear_left")


@dataclass(frozen=True)
class FourWheelSteered(Holonomic):
    """Planar base driven by the body-frame tyre forces of steered, driven wheels.

    q_b = [X, Y, ψ] (m, m, rad), ν_b = q̇_b, no constraint (the wheels' steering makes the chassis
    free in the plane; the rolling constraints are not imposed, see the module docstring). Inputs
    w = [f_x1, f_y1, …] [N] in the order of ``wheel_names``; B_b(ψ) = blkdiag(R(ψ), 1) B_w.

    Args:
        positions: wheel centres (x_i, y_i) [m], body frame; ≥ 2 wheels, not all on one point.
        wheel_names: one name per wheel (the inputs are ``<name>_fx``, ``<name>_fy``).
    """

    positions: tuple[tuple[float, float], ...] = ((0.3, 0.3), (0.3, -0.3), (-0.3, -0.3),
                                                  (-0.3, 0.3))
    wheel_names: tuple[str, ...] = _WHEELS
    _Bw: FloatArray = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        pos = as_matrix("positions (wheel centres (x_i, y_i) [m])", self.positions, cols=2)
        names = tuple(self.wheel_names)
        if len(pos) < 2 or len(names) != len(pos) or len(set(names)) != len(names):
            raise ConfigurationError(f"need ≥ 2 wheels and one distinct name each; got "
                                     f"{len(pos)} positions and names {names!r}")
        Bw = np.zeros((3, 2 * len(pos)))
        for i, (x, y) in enumerate(pos):
            Bw[0, 2 * i] = Bw[1, 2 * i + 1] = 1.0
            Bw[2, 2 * i], Bw[2, 2 * i + 1] = -y, x   # T_Z = x_i f_yi − y_i f_xi
        if np.linalg.matrix_rank(Bw) < 3:
            raise ConfigurationError(f"wheels at {pos.tolist()} cannot produce a yaw torque "
                                     "independently of the force (rank B_w < 3)")
        s = object.__setattr__
        s(self, "positions", tuple((float(x), float(y)) for x, y in pos))
        s(self, "wheel_names", names)
        s(self, "_Bw", Bw)

    @property
    def n_wheels(self) -> int:
        return len(self.positions)

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(f"{n}_{c}" for n in self.wheel_names for c in ("fx", "fy"))

    def body_wrench_matrix(self) -> FloatArray:
        """B_w (3, 2 n_wheels): body-frame net (f_x, f_y, T_Z) [N, N, N m] per unit tyre force."""
        return self._Bw.copy()

    def fill_input_matrix(self, qb: FloatArray, B: FloatArray) -> None:
        c, s = math.cos(qb[2]), math.sin(qb[2])
        Bw = self._Bw
        B[0, : Bw.shape[1]] = c * Bw[0] - s * Bw[1]
        B[1, : Bw.shape[1]] = s * Bw[0] + c * Bw[1]
        B[2, : Bw.shape[1]] = Bw[2]

    @property
    def gyration_radius(self) -> float:
        """ρ = √(mean ‖r_i‖²) [m]."""
        return float(np.sqrt(np.mean(np.sum(np.square(self.positions), axis=1))))


@dataclass(frozen=True)
class VehicleConfig:
    """The vehicle's physical parameters, from which the wheel limits follow.

    Args:
        mass: total mass m carried by the wheels [kg] (chassis + arm).
        mu: tyre-ground friction coefficient μ [-] (0.8: rubber on dry concrete).
        wheel_radius: r_w [m].
        motor_torque: peak wheel torque T_w [N m].
        g: gravity [m/s²].
        sides: K, sides of the polygon inscribed in each friction circle (≥ 4).
        steer_rate: δ̇_max, the steering servos' top rate [rad/s] (math.inf: none).
        base: the wheel layout.
    """

    mass: float
    mu: float = 0.8
    wheel_radius: float = 0.12
    motor_torque: float = 10.0
    g: float = 9.81
    sides: int = 16
    steer_rate: float = 5.0
    base: FourWheelSteered = field(default_factory=FourWheelSteered)

    def __post_init__(self) -> None:
        rate = as_scalar("steer_rate", self.steer_rate, finite=False) if not isinstance(
            self.steer_rate, (bool, np.bool_, str, bytes)) else math.nan
        if not rate > 0:   # also NaN and the refused kinds
            raise ConfigurationError(f"steer_rate must be a number > 0 [rad/s] (math.inf for no "
                                     f"limit), got {self.steer_rate!r}")
        for name in ("mass", "mu", "wheel_radius", "motor_torque", "g"):
            as_positive(name, getattr(self, name))
        if as_positive_int("sides", self.sides) < 4:
            raise ConfigurationError(f"sides must be ≥ 4 (a polygon inside the friction "
                                     f"circle), got {self.sides}")
        if not isinstance(self.base, FourWheelSteered):
            raise ConfigurationError(f"base must be a FourWheelSteered, got {self.base!r:.80}")

    def normal_loads(self) -> FloatArray:
        """N_i = m g / n_wheels [N] (static, equal split)."""
        n = self.base.n_wheels
        return np.full(n, self.mass * self.g / n)

    def force_limits(self) -> FloatArray:
        """f_max,i = min(μ N_i, T_w / r_w) [N] per wheel."""
        return np.minimum(self.mu * self.normal_loads(), self.motor_torque / self.wheel_radius)

    def polygon(self) -> tuple[FloatArray, FloatArray]:
        """G, h of the wheels' K-gons (:func:`friction_polygon` with :meth:`force_limits`)."""
        return friction_polygon(self.force_limits(), self.sides)


def friction_polygon(f_max: Sequence[float] | FloatArray, sides: int = 16
                     ) -> tuple[FloatArray, FloatArray]:
    """Linear limits G w ≤ h for the regular ``sides``-gon inscribed in each circle ‖f_i‖ ≤ f_max,i.

    Returns G (n K, 2 n), h (n K,) [N]: row (i, k) is n_k · f_i ≤ f_max,i cos(π/K) with
    n_k = (cos φ_k, sin φ_k), φ_k = (2k + 1) π / K (the facets between vertices at 2πk/K).
    """
    fm = np.asarray(f_max, dtype=float)
    if fm.ndim != 1 or not np.all(np.isfinite(fm)) or np.any(fm <= 0):
        raise ConfigurationError(f"f_max must be finite forces > 0 [N], got {f_max!r}")
    K = as_positive_int("sides", sides)
    if K < 3:
        raise ConfigurationError(f"sides must be ≥ 3, got {sides}")
    phi = (2 * np.arange(K) + 1) * math.pi / K
    normals = np.column_stack([np.cos(phi), np.sin(phi)])
    n = len(fm)
    G = np.zeros((n * K, 2 * n))
    for i in range(n):
        G[i * K:(i + 1) * K, 2 * i:2 * i + 2] = normals
    return G, np.repeat(fm * math.cos(math.pi / K), K)


def wheel_commands(w: Any) -> tuple[FloatArray, FloatArray]:
    """Drive force F_i [N] (signed) and steering angle δ_i ∈ (−π/2, π/2] [rad] of each wheel from
    the tyre forces w = [f_x1, f_y1, …]: f_i = F_i (cos δ_i, sin δ_i). δ_i = 0 where f_i = 0.
    A force pointing backwards (atan2 outside (−π/2, π/2]) is folded: δ_i ± π and F_i < 0, so
    F_i (cos δ_i, sin δ_i) rebuilds f_i exactly (up to rounding), also next to δ = −π/2."""
    try:
        shape = np.shape(w)
    except ValueError:   # ragged: as_array reports it
        shape = (-1,)
    arr = as_array("w (tyre forces [f_x1, f_y1, …] [N])", w, shape)
    if arr.ndim != 1 or arr.size % 2:
        raise ShapeError("w (tyre forces [f_x1, f_y1, …] [N], an even length)",
                         (2 * max(arr.size // 2, 1),), arr.shape)
    f = arr.reshape(-1, 2)
    delta = np.arctan2(f[:, 1], f[:, 0])
    back = (delta > math.pi / 2) | (delta <= -math.pi / 2)
    delta = np.where(back, delta - np.sign(delta) * math.pi, delta)
    F = np.hypot(f[:, 0], f[:, 1]) * np.where(back, -1.0, 1.0)
    return F, delta


class WheelStep(NamedTuple):
    """One allocation: tyre forces ``w`` (2 n,) [N], the realised world wrench (3,) [N, N, N m],
    per wheel: on its friction polygon ``saturated`` (n,) bool, at its steering-rate limit
    ``steer_limited`` (n,) bool, drive force ``force`` F_i [N] and steering angle ``steer`` δ_i
    [rad] (continuous: δ_i and δ_i ± π are the same wheel line with F_i of opposite sign)."""

    w: FloatArray
    realised: FloatArray
    saturated: np.ndarray
    steer_limited: np.ndarray
    force: FloatArray
    steer: FloatArray


class WheelAllocation:
    """Wrap a generalised-force controller for a :class:`FourWheelSteered` plant.

    The wrapped controller returns [F_X, F_Y, T_Z, arm torques…] (world frame, [N, N, N m, N m…]);
    this returns [w (2 n_wheels) [N], arm torques…]: the demand allocated to the wheels under
    their limits (module docstring), the arm torques passed through. ψ is read from q[2] (the
    measured heading, when wrapped by :class:`mmrbd.sensors.MeasurementNoise`). Stateful: the
    steering angles δ_i (start 0, wheels straight; :meth:`reset` restores that). A wrapped
    controller with a method ``input_applied(u_applied)`` is told, after each call, the inputs
    the plant really gets ([realised F_X, F_Y, T_Z, arm torques]): its observer then does not wind
    up while the wheels saturate (:meth:`RigatosFlatController.input_applied`).

    ``log()`` adds, to the wrapped controller's: ``u_demand`` (3,) the demanded (F_X, F_Y, T_Z),
    ``u_realised`` (3,) the world wrench B_b(ψ) w, ``alloc_residual`` (3,) their difference,
    ``alloc_saturated`` (n_wheels,) 1 where a wheel is on its polygon, ``steer_limited``
    (n_wheels,) 1 where it is at its steering-rate limit, ``wheel_force`` (F_i), ``wheel_steer``
    (δ_i).

    Args:
        controller: ``(t, q, nu) -> u`` (3 + n_arm,).
        vehicle: the vehicle (layout and limits).
        period: the control period T [s] (the steering turns at most δ̇_max T per call).
        eps: regularisation ε ≥ 0 of the QP (dimensionless: both terms are in N²).
        turn_weight: ζ ≥ 0, weight of ζ Σ (u_i⊥ · f_i)² in the QP, u_i⊥ = (−sin δ_i, cos δ_i):
            the tyre force across the current wheel line, which the wheel can only give by
            turning. With ζ > 0 the wheels keep their lines while the demand can be met by the
            drive forces alone (four lines not all parallel span the planar wrenches) and turn
            when it cannot; ζ = 0 leaves the steering to the minimum-norm term.
        solver: a qpsolvers back end.
    """

    def __init__(self, controller: Any, vehicle: VehicleConfig, period: float,
                 eps: float = 1e-6, turn_weight: float = 0.0, solver: str = "daqp") -> None:
        self.controller = as_callable("controller", controller, "(t, q, nu) -> u")
        if not isinstance(vehicle, VehicleConfig):
            raise ConfigurationError(f"vehicle must be a VehicleConfig, got {vehicle!r:.80}")
        self.vehicle = vehicle
        self.period = as_positive("period", period)
        self.eps = as_nonnegative("eps", eps)
        self.turn_weight = as_nonnegative("turn_weight", turn_weight)
        self.solver = solver
        base = vehicle.base
        self.Lam = np.diag([1.0, 1.0, 1.0 / base.gyration_radius])
        self.Bw = base.body_wrench_matrix()
        self.G_poly, self.h_poly = vehicle.polygon()
        #: Δ = δ̇_max T [rad], the steering turn allowed per call (≥ π/2: no limit)
        self.max_turn = vehicle.steer_rate * self.period
        self.reset()

    def reset(self) -> None:
        self._log: dict[str, FloatArray] = {}
        self.steer = np.zeros(self.vehicle.base.n_wheels)
        if hasattr(self.controller, "reset"):
            self.controller.reset()

    def constraints(self, body_demand: FloatArray) -> tuple[FloatArray, FloatArray]:
        """G, h for this step: the friction polygons, then (if δ̇_max T < π/2) per wheel the wedge
        |∠f_i − δ_i| ≤ Δ around its current line, on the side (forward or backward along δ_i)
        where the unlimited allocation puts f_i: n_± · f_i ≤ 0 with n_+ = (−sin(δ_i + Δ),
        cos(δ_i + Δ)) and n_− = (sin(δ_i − Δ), −cos(δ_i − Δ)), both × that side's sign."""
        D = self.max_turn
        if D >= math.pi / 2:
            return self.G_poly, self.h_poly
        n = self.vehicle.base.n_wheels
        A, b = self.least_squares(body_demand)
        free = np.linalg.solve(A.T @ A + self.eps * np.eye(2 * n), A.T @ b).reshape(n, 2)
        Gw = np.zeros((2 * n, 2 * n))
        for i, d in enumerate(self.steer):
            side = 1.0 if free[i] @ (math.cos(d), math.sin(d)) >= 0.0 else -1.0
            Gw[2 * i, 2 * i:2 * i + 2] = side * np.array([-math.sin(d + D), math.cos(d + D)])
            Gw[2 * i + 1, 2 * i:2 * i + 2] = side * np.array([math.sin(d - D), -math.cos(d - D)])
        return np.vstack([self.G_poly, Gw]), np.r_[self.h_poly, np.zeros(2 * n)]

    def least_squares(self, body_demand: FloatArray) -> tuple[FloatArray, FloatArray]:
        """A, b of the QP's ‖A w − b‖²: [Λ B_w; √ζ U⊥] and [Λ τ_b; 0] (U⊥ (n, 2n): row i holds
        u_i⊥ at wheel i's columns)."""
        A, b = self.Lam @ self.Bw, self.Lam @ np.asarray(body_demand, dtype=float)
        if self.turn_weight == 0.0:
            return A, b
        n = self.vehicle.base.n_wheels
        U = np.zeros((n, 2 * n))
        for i, d in enumerate(self.steer):
            U[i, 2 * i:2 * i + 2] = (-math.sin(d), math.cos(d))
        return np.vstack([A, math.sqrt(self.turn_weight) * U]), np.r_[b, np.zeros(n)]

    def step(self, psi: float, demand: FloatArray) -> WheelStep:
        """Allocate the world demand (F_X, F_Y, T_Z) at heading ψ [rad]; advances δ_i."""
        psi = as_scalar("psi (heading [rad])", psi)
        demand = as_array("demand (F_X, F_Y, T_Z) [N, N, N m]", demand, (3,))
        c, s = math.cos(psi), math.sin(psi)
        Rt = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # blkdiag(R(ψ)ᵀ, 1)
        tb = Rt @ demand
        G, h = self.constraints(tb)
        A, b = self.least_squares(tb)
        a = allocate(A, b, np.full(A.shape[1], np.inf), self.eps, self.solver, G=G, h=h)
        n, K = self.vehicle.base.n_wheels, self.vehicle.sides
        f = a.tau.reshape(n, 2)
        # the wheel line follows the force (the nearest of ±f_i's directions); kept at f_i = 0
        ang = np.arctan2(f[:, 1], f[:, 0])
        turn = (ang - self.steer + math.pi / 2) % math.pi - math.pi / 2
        moving = np.hypot(f[:, 0], f[:, 1]) > 1e-9 * self.vehicle.force_limits()
        self.steer = self.steer + np.where(moving, turn, 0.0)
        force = f[:, 0] * np.cos(self.steer) + f[:, 1] * np.sin(self.steer)
        sat = np.asarray(np.any(a.active[: n * K].reshape(n, K), axis=1), dtype=bool)
        lim = np.asarray(np.any(a.active[n * K:].reshape(-1, 2), axis=1), dtype=bool)
        if len(lim) == 0:
            lim = np.zeros(n, dtype=bool)
        realised = np.asarray(Rt.T @ (self.Bw @ a.tau), dtype=float)
        return WheelStep(a.tau, realised, sat, lim & moving, force, self.steer.copy())

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        u = self.controller_output(self.controller(t, q, nu))
        demand = u[:3]
        st = self.step(as_scalar("q[2] (heading ψ [rad])", q[2]), demand)
        told = getattr(self.controller, "input_applied", None)
        if told is not None:
            told(np.concatenate((st.realised, u[3:])))
        inner = getattr(self.controller, "log", None)
        self._log = {**(inner() if inner is not None else {}), "u_demand": demand.copy(),
                     "u_realised": st.realised, "alloc_residual": st.realised - demand,
                     "alloc_saturated": st.saturated.astype(float),
                     "steer_limited": st.steer_limited.astype(float),
                     "wheel_force": st.force, "wheel_steer": st.steer}
        return np.concatenate((st.w, u[3:]))

    @staticmethod
    def controller_output(u: Any) -> FloatArray:
        """The wrapped controller's return as a finite (3 + n_arm,) array, or an mmrbd error
        naming it (a wrong length would otherwise fail deep inside the allocation)."""
        name = "controller(t, q, nu) (the wrapped controller's [F_X, F_Y, T_Z, arm torques…])"
        try:
            shape = np.shape(u)
        except ValueError:   # ragged: as_array reports it
            shape = (-1,)
        arr = as_array(name, u, shape)
        if arr.ndim != 1 or arr.size < 3:
            raise ShapeError(name, (3,), arr.shape)
        return arr

    def log(self) -> dict[str, FloatArray]:
        return dict(self._log)
