"""Wheeled bases: the nonholonomic constraint J(q), its null-space basis S(q), Ṡ, and the input map.

A base model acts on the base block of the configuration, ``q_b`` (the first ``nq`` entries of a
robot's q, world frame, SI units, angles in rad), and of the reduced velocity ``nu_b`` (the first
``nu`` entries of ν). The robot assembles the full matrices block-diagonally with the arm:

    J(q) = [J_b(q_b), 0]                          (k, nv)
    S(q) = blkdiag(S_b(q_b), I)                   (nv, nv - k)
    B(q) = blkdiag(B_b(q_b), B_arm)               (nv, n_inputs)

so that J S = 0 and q̇ = S(q) ν satisfies the constraint J(q) q̇ = 0 for every ν.

=================  =====================  ==================  ====================  ============
base               q_b                    nu_b                inputs                constraints
=================  =====================  ==================  ====================  ============
DifferentialDrive  [x, y, θ]  (axle mid)  [v, ω]              [τ_right, τ_left]     1 (no slip)
CarLike            [x, y, θ, φ] (rear)    [v, φ̇]              [τ_drive, τ_steer]    2
Holonomic          [x, y, θ]              [ẋ, ẏ, θ̇]           [F_X, F_Y, T_Z]       0
=================  =====================  ==================  ====================  ============
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ._checks import FloatArray, as_positive

__all__ = [
    "BaseModel",
    "CarLike",
    "DifferentialDrive",
    "Holonomic",
    "fill_unicycle",
    "unicycle_null_space",
    "unicycle_null_space_dot",
]


class BaseModel(ABC):
    """Interface of a planar base. Subclasses are frozen dataclasses (immutable, hashable).

    A subclass writes each formula once: S_b and Ṡ_b in :meth:`fill_null_space`, B_b in
    :meth:`fill_input_matrix`, J_b in :meth:`constraint_jacobian`. The allocating accessors
    (:meth:`null_space`, :meth:`null_space_dot`, :meth:`input_matrix`, :meth:`blocks`) are built
    on the fills here, so the evaluator's hot path and the accessors share one formula.
    """

    #: names of the base coordinates in q (world frame)
    coordinate_names: tuple[str, ...] = ("x", "y", "theta")
    #: names of the base entries of the reduced velocity ν
    reduced_names: tuple[str, ...] = ()

    @property
    def nq(self) -> int:
        """Number of base coordinates (3, or 4 with a steering angle)."""
        return len(self.coordinate_names)

    @property
    def nu(self) -> int:
        """Number of base entries of ν (nq minus the number of constraints)."""
        return len(self.reduced_names)

    @property
    def n_constraints(self) -> int:
        """k, the number of velocity constraints."""
        return self.nq - self.nu

    @property
    @abstractmethod
    def input_names(self) -> tuple[str, ...]:
        """Names of the base's inputs (wheel torques or generalized forces)."""

    @abstractmethod
    def constraint_jacobian(self, qb: FloatArray) -> FloatArray:
        """J_b(q_b), shape (k, nq): the constraint is J_b q̇_b = 0."""

    @abstractmethod
    def fill_null_space(self, qb: FloatArray, nub: FloatArray, S: FloatArray,
                        Sd: FloatArray) -> None:
        """Write S_b(q_b) and Ṡ_b(q_b, ν_b) (= dS_b/dt along q̇_b = S_b ν_b) into the top-left
        (nq, nu) blocks of S and Sd, every entry that can be non-zero; the entries that are
        always zero are left as they are (pass zeroed arrays). Only the first nq entries of
        ``qb`` and nu of ``nub`` are read: a robot's whole q and ν may be passed."""

    @abstractmethod
    def fill_input_matrix(self, qb: FloatArray, B: FloatArray) -> None:
        """Write B_b(q_b) (generalized forces on q_b per unit input) into the top-left
        (nq, n_inputs) block of B, every entry that can be non-zero (only the first nq entries
        of ``qb`` are read)."""

    def null_space(self, qb: FloatArray) -> FloatArray:
        """S_b(q_b), shape (nq, nu), with J_b S_b = 0 and full column rank."""
        return self._null_space_pair(qb, np.zeros(self.nu))[0]

    def null_space_dot(self, qb: FloatArray, nub: FloatArray) -> FloatArray:
        """Ṡ_b(q_b, ν_b) = dS_b/dt along q̇_b = S_b ν_b, shape (nq, nu)."""
        return self._null_space_pair(qb, nub)[1]

    def _null_space_pair(self, qb: FloatArray, nub: FloatArray) -> tuple[FloatArray, FloatArray]:
        S, Sd = np.zeros((self.nq, self.nu)), np.zeros((self.nq, self.nu))
        self.fill_null_space(qb, nub, S, Sd)
        return S, Sd

    def input_matrix(self, qb: FloatArray) -> FloatArray:
        """B_b(q_b), shape (nq, n_inputs): generalized forces on q_b per unit input."""
        B = np.zeros((self.nq, len(self.input_names)))
        self.fill_input_matrix(qb, B)
        return B

    def blocks(self, qb: FloatArray, nub: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(S_b, Ṡ_b, B_b) in one call, freshly allocated."""
        return (*self._null_space_pair(qb, nub), self.input_matrix(qb))

    def fill_blocks(
        self, qb: FloatArray, nub: FloatArray, S: FloatArray, Sd: FloatArray, B: FloatArray
    ) -> None:
        """Write S_b, Ṡ_b, B_b into the base blocks of preallocated S (nv, m), Ṡ, B (nv, n_in)."""
        self.fill_null_space(qb, nub, S, Sd)
        self.fill_input_matrix(qb, B)


def fill_unicycle(qb: FloatArray, nub: FloatArray, S: FloatArray, Sd: FloatArray) -> None:
    """S_b, Ṡ_b of the unicycle kinematics q̇_b = [v cθ, v sθ, ω] (q_b = [x, y, θ, …],
    ν_b = [v, ω]) into the top-left (3, 2) blocks of S, Sd; independent of wheel radius and
    track:  S_b = [[cθ, 0], [sθ, 0], [0, 1]],  Ṡ_b = ω [[−sθ, 0], [cθ, 0], [0, 0]]."""
    c, s = math.cos(qb[2]), math.sin(qb[2])
    w = nub[1]
    S[0, 0] = c
    S[1, 0] = s
    S[2, 1] = 1.0
    Sd[0, 0] = -s * w
    Sd[1, 0] = c * w


def unicycle_null_space(qb: FloatArray) -> FloatArray:
    """S_b of :func:`fill_unicycle`, shape (3, 2)."""
    S = np.zeros((3, 2))
    fill_unicycle(qb, np.zeros(2), S, np.zeros((3, 2)))
    return S


def unicycle_null_space_dot(qb: FloatArray, nub: FloatArray) -> FloatArray:
    """Ṡ_b of :func:`fill_unicycle` along the motion, shape (3, 2)."""
    Sd = np.zeros((3, 2))
    fill_unicycle(qb, nub, np.zeros((3, 2)), Sd)
    return Sd


@dataclass(frozen=True)
class DifferentialDrive(BaseModel):
    """Two coaxial driven wheels; x, y are the axle midpoint O (the no-slip point), θ the heading.

    Constraint (no lateral slip at O):   ẋ sin θ − ẏ cos θ = 0.
    Null space:  q̇_b = S_b ν_b,  S_b = [[cos θ, 0], [sin θ, 0], [0, 1]],
    ν_b = [v, ω]  [m/s, rad/s].
    Inputs [τ_right, τ_left] [N m], wheel torques about each wheel's axle, positive driving forward:
    B_b = (1/R) [[cos θ, cos θ], [sin θ, sin θ], [b, −b]]   (Morales et al. (5), Dong–Xu B11).

    The wheels themselves are rigid with the base (their spin inertia is not modelled; a URDF's
    wheel joints are locked and their mass merged into the base).

    Args:
        wheel_radius: R [m].
        half_track: b [m], half the distance between the wheels.
        axle_midpoint: (x, y) of O in the base URDF's root-link frame [m]; the loader places the
            root link so that q's (x, y) is O. Recognised from the wheel joints when loading.
        wheel_names: names of the two inputs (the wheel joints' names when recognised).
    """

    wheel_radius: float
    half_track: float
    axle_midpoint: tuple[float, float] = (0.0, 0.0)
    wheel_names: tuple[str, str] = ("wheel_right", "wheel_left")

    reduced_names = ("v", "omega")

    def __post_init__(self) -> None:
        object.__setattr__(self, "wheel_radius", as_positive("wheel_radius", self.wheel_radius))
        object.__setattr__(self, "half_track", as_positive("half_track", self.half_track))
        ax, ay = (float(c) for c in self.axle_midpoint)
        object.__setattr__(self, "axle_midpoint", (ax, ay))
        object.__setattr__(self, "wheel_names", tuple(self.wheel_names))

    @property
    def input_names(self) -> tuple[str, ...]:
        return self.wheel_names

    def constraint_jacobian(self, qb: FloatArray) -> FloatArray:
        th = qb[2]
        return np.array([[math.sin(th), -math.cos(th), 0.0]])

    # S_b, Ṡ_b: the unicycle's (the method is the module function itself: one call less)
    fill_null_space = staticmethod(fill_unicycle)

    def fill_input_matrix(self, qb: FloatArray, B: FloatArray) -> None:
        c, s = math.cos(qb[2]), math.sin(qb[2])
        r, b = self.wheel_radius, self.half_track
        B[0, 0] = B[0, 1] = c / r
        B[1, 0] = B[1, 1] = s / r
        B[2, 0] = b / r
        B[2, 1] = -b / r

    def wheel_rates(self, nub: FloatArray) -> FloatArray:
        """Wheel angular rates [φ̇_right, φ̇_left] [rad/s] for ν_b = [v, ω]: (v ± b ω)/R."""
        v, w = float(nub[0]), float(nub[1])
        return np.array([v + self.half_track * w, v - self.half_track * w]) / self.wheel_radius


@dataclass(frozen=True)
class CarLike(BaseModel):
    """Rear-axle rolling plus front steering (kinematic bicycle); x, y are the rear-axle midpoint.

    q_b = [x, y, θ, φ] with φ the steering angle. Constraints (no lateral slip at both axles):
        ẋ sin θ − ẏ cos θ = 0,     ẋ sin(θ+φ) − ẏ cos(θ+φ) − L θ̇ cos φ = 0.
    ν_b = [v, φ̇]:  ẋ = v cos θ, ẏ = v sin θ, θ̇ = v tan φ / L.  Singular at φ = ±π/2.
    Inputs [τ_drive, τ_steer]: the rear wheels' total torque [N m] (force τ/R along the heading)
    and the steering torque on φ [N m].

    The steering coordinate needs inertia: the loader adds a steering body of inertia
    ``steering_inertia`` [kg m²] about its vertical axis at (L, 0) in the base frame.
    """

    wheelbase: float
    wheel_radius: float
    steering_inertia: float = 0.05
    axle_midpoint: tuple[float, float] = (0.0, 0.0)

    coordinate_names = ("x", "y", "theta", "phi")
    reduced_names = ("v", "phidot")

    def __post_init__(self) -> None:
        object.__setattr__(self, "wheelbase", as_positive("wheelbase", self.wheelbase))
        object.__setattr__(self, "wheel_radius", as_positive("wheel_radius", self.wheel_radius))
        object.__setattr__(
            self, "steering_inertia", as_positive("steering_inertia", self.steering_inertia)
        )
        ax, ay = (float(c) for c in self.axle_midpoint)
        object.__setattr__(self, "axle_midpoint", (ax, ay))

    @property
    def input_names(self) -> tuple[str, ...]:
        return ("drive", "steering")

    def constraint_jacobian(self, qb: FloatArray) -> FloatArray:
        th, ph = qb[2], qb[3]
        L = self.wheelbase
        return np.array(
            [
                [math.sin(th), -math.cos(th), 0.0, 0.0],
                [math.sin(th + ph), -math.cos(th + ph), -L * math.cos(ph), 0.0],
            ]
        )

    def fill_null_space(self, qb: FloatArray, nub: FloatArray, S: FloatArray,
                        Sd: FloatArray) -> None:
        th, ph = qb[2], qb[3]
        v, phd = nub[0], nub[1]
        L = self.wheelbase
        c, s, tp = math.cos(th), math.sin(th), math.tan(ph)
        thd = v * tp / L
        S[0, 0], S[1, 0], S[2, 0], S[3, 1] = c, s, tp / L, 1.0
        Sd[0, 0], Sd[1, 0], Sd[2, 0] = -s * thd, c * thd, phd / (L * math.cos(ph) ** 2)

    def fill_input_matrix(self, qb: FloatArray, B: FloatArray) -> None:
        r = self.wheel_radius
        B[0, 0], B[1, 0], B[3, 1] = math.cos(qb[2]) / r, math.sin(qb[2]) / r, 1.0


@dataclass(frozen=True)
class Holonomic(BaseModel):
    """Unconstrained planar base (omnidirectional, or Rigatos' four-wheel steered vehicle).

    q_b = [x, y, θ], ν_b = q̇_b, no constraint (k = 0, S_b = I). Inputs are the generalized forces
    [F_X, F_Y, T_Z] [N, N, N m] along the world x, y axes and about the vertical
    (Rigatos (22)-(24)).
    """

    reduced_names = ("xdot", "ydot", "thetadot")

    @property
    def input_names(self) -> tuple[str, ...]:
        return ("F_X", "F_Y", "T_Z")

    def constraint_jacobian(self, qb: FloatArray) -> FloatArray:
        return np.zeros((0, 3))

    def fill_null_space(self, qb: FloatArray, nub: FloatArray, S: FloatArray,
                        Sd: FloatArray) -> None:
        S[0, 0] = S[1, 1] = S[2, 2] = 1.0

    def fill_input_matrix(self, qb: FloatArray, B: FloatArray) -> None:
        B[0, 0] = B[1, 1] = B[2, 2] = 1.0
