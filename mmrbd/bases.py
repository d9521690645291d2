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
DD…Wheels          [x, y, θ, φ_r, φ_l]    [v, ω]              [τ_right, τ_left]     3 (+rolling)
DD…Casters         [x, y, θ, β_i, ψ_i…]   [v, ω]              [τ_right, τ_left]     1 + 2 n_c
CarLike            [x, y, θ, φ] (rear)    [v, φ̇]              [τ_drive, τ_steer]    2
Holonomic          [x, y, θ]              [ẋ, ẏ, θ̇]           [F_X, F_Y, T_Z]       0
Mecanum            [x, y, θ]              [ẋ, ẏ, θ̇]           wheel torques τ_i     0
=================  =====================  ==================  ====================  ============
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ._checks import FloatArray, as_positive
from .errors import ConfigurationError, ModelError

__all__ = [
    "BaseModel",
    "CarLike",
    "DifferentialDrive",
    "DifferentialDriveCasters",
    "DifferentialDriveWheels",
    "Holonomic",
    "Mecanum",
    "OmniWheel",
    "SwivelCaster",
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
    Inputs [τ_right, τ_left] (N m), wheel torques about each wheel's axle, positive driving forward:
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
        """Wheel angular rates [φ̇_right, φ̇_left] (rad/s) for ν_b = [v, ω]: (v ± b ω)/R."""
        v, w = float(nub[0]), float(nub[1])
        return np.array([v + self.half_track * w, v - self.half_track * w]) / self.wheel_radius


@dataclass(frozen=True)
class DifferentialDriveWheels(DifferentialDrive):
    """A :class:`DifferentialDrive` whose wheel angles are coordinates (``wheels="coordinates"``).

    q_b = [x, y, θ, φ_r, φ_l]  (φ: the URDF wheel joints' angles [rad]),  ν_b = [v, ω] as for the
    locked drive. Constraints (Yamamoto–Yun form, k = 3; s_i = ±1 the sign of wheel i's joint axis
    along the base's +y, so s_i φ̇_i is the wheel's forward rolling rate):

        ẋ sin θ − ẏ cos θ = 0                            (no lateral slip at O)
        ẋ cos θ + ẏ sin θ + b θ̇ − R s_r φ̇_r = 0          (right wheel rolls, at y = −b)
        ẋ cos θ + ẏ sin θ − b θ̇ − R s_l φ̇_l = 0          (left wheel rolls, at y = +b)

    S_b = [[cθ, 0], [sθ, 0], [0, 1], [s_r/R, s_r b/R], [s_l/R, −s_l b/R]]  (the unicycle's rows
    plus φ̇ = s (v ± b ω)/R), so J_b S_b = 0; Ṡ_b's wheel rows are zero.
    Inputs [τ_right, τ_left] (N m) (positive driving forward) act on the wheel coordinates:
    B_b[3, 0] = s_r, B_b[4, 1] = s_l, zero elsewhere; S_bᵀ B_b is the locked drive's S_bᵀ B_b
    = [[1/R, 1/R], [b/R, −b/R]]. The wheels' spin inertia (and any ``model.armature`` on their
    coordinates) enters M through the Pinocchio model.

    Args (besides :class:`DifferentialDrive`'s):
        wheel_signs: (s_r, s_l), each +1 or −1 (recognised from the URDF wheel axes).
    """

    wheel_signs: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        signs = tuple(float(s) for s in self.wheel_signs)
        if len(signs) != 2 or any(s not in (1.0, -1.0) for s in signs):
            raise ModelError(f"wheel_signs must be two of +1.0 / -1.0, got {self.wheel_signs}")
        object.__setattr__(self, "wheel_signs", signs)
        # instance attribute: the wheel coordinates are named by their URDF joints
        object.__setattr__(self, "coordinate_names", ("x", "y", "theta", *self.wheel_names))

    def constraint_jacobian(self, qb: FloatArray) -> FloatArray:
        c, s = math.cos(qb[2]), math.sin(qb[2])
        r, b = self.wheel_radius, self.half_track
        sr, sl = self.wheel_signs
        return np.array([[s, -c, 0.0, 0.0, 0.0],
                         [c, s, b, -r * sr, 0.0],
                         [c, s, -b, 0.0, -r * sl]])

    def fill_null_space(self, qb: FloatArray, nub: FloatArray, S: FloatArray,
                        Sd: FloatArray) -> None:
        fill_unicycle(qb, nub, S, Sd)
        r, b = self.wheel_radius, self.half_track
        sr, sl = self.wheel_signs
        S[3, 0], S[3, 1] = sr / r, sr * b / r
        S[4, 0], S[4, 1] = sl / r, -sl * b / r

    def fill_input_matrix(self, qb: FloatArray, B: FloatArray) -> None:
        B[3, 0], B[4, 1] = self.wheel_signs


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
    [F_X, F_Y, T_Z] (N, N, N m) along the world x, y axes and about the vertical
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


@dataclass(frozen=True)
class OmniWheel:
    """One mecanum or omni wheel of a :class:`Mecanum` base, in the base's root-link frame.

    Args:
        position: (x_i, y_i) of the wheel centre [m], body frame (x forward, y left).
        roller_angle: γ_i [rad], Modern Robotics' sliding angle, |γ_i| < π/2: the rollers let the
            contact slide freely along (−sin γ_i, cos γ_i) in the wheel frame; γ = 0 an omni
            wheel, γ = ±π/4 a mecanum wheel.
        heading: β_i [rad], the wheel's driving direction from the body x axis (0 for
            mecanum wheels; e.g. the three wheels of a kiwi drive differ).
        name: the input's name (the URDF joint's name, which gives its effort limit).
    """

    position: tuple[float, float]
    roller_angle: float
    heading: float = 0.0
    name: str = "wheel"


#: limit on |γ| [rad]: the wheel rate 1/cos γ grows without bound at γ = ±π/2
_MAX_ROLLER_ANGLE = math.radians(85.0)


@dataclass(frozen=True)
class Mecanum(Holonomic):
    """Mecanum (or omni) wheeled base, driven through its wheel torques.

    Kinematically a :class:`Holonomic` base (the rollers leave the chassis free in the plane):
    q_b = [x, y, θ] (the root-link origin, world frame; m, m, rad), ν_b = q̇_b = [ẋ, ẏ, θ̇]
    (m/s, m/s, rad/s), no constraint (k = 0, S_b = I). The wheels are locked into the chassis
    (their mass merged, their spin inertia not modelled); the inputs are the wheel torques
    τ = [τ_1 … τ_n] (N m; n ≥ 3 wheels, positive driving the wheel forward along its heading).

    Wheel rates (Lynch & Park, Modern Robotics §13.2.1, (13.5)), for wheel i of radius R at
    (x_i, y_i) with heading β_i and roller angle γ_i, body twist (ω, v_x, v_y):

        a_i = (cos β_i − tan γ_i sin β_i,  sin β_i + tan γ_i cos β_i) / R      [1/m]
        φ̇_i = a_i · (v_x − ω y_i,  v_y + ω x_i)                               [rad/s]

    and with (v_x, v_y) = Rot(θ)ᵀ (ẋ, ẏ), in world rates φ̇ = W(θ) q̇_b, W (n, 3):

        W_i = [a_ix cθ − a_iy sθ,  a_ix sθ + a_iy cθ,  x_i a_iy − y_i a_ix]

    Input map by virtual work (power τ·φ̇ = (Wᵀ τ)·q̇_b):  B_b(θ) = W(θ)ᵀ, shape (3, n),
    [N or N m per N m]. For the standard four wheels (β = 0, |γ| = γ0 = 45°) W(0) is
    Modern Robotics (13.10) with its columns reordered to (v_x, v_y, ω).

    Args:
        wheel_radius: R [m].
        half_length: a [m], the wheel centres at x = ±a (standard layout).
        half_width: b [m], the wheel centres at y = ±b (standard layout).
        roller_angle: γ0 [rad], 0 < γ0 < 85°: wheels in the order ``wheel_names`` at
            (a, b), (a, −b), (−a, −b), (−a, b) with γ = −γ0, +γ0, −γ0, +γ0 (Modern Robotics
            Fig. 13.5: moving sideways to the left spins the front-left and rear-right wheels
            backwards, the other two forwards).
        wheel_names: the four inputs' names (front-left, front-right, rear-right, rear-left).
        wheels: any other layout (≥ 3 :class:`OmniWheel`), replacing the standard one (then
            half_length, half_width, roller_angle and wheel_names are not used).

    Raises:
        ConfigurationError: a non-positive length, |γ| ≥ 85°, or wheels that do not span the
            three planar motions (rank W < 3).
    """

    wheel_radius: float
    half_length: float = 0.0
    half_width: float = 0.0
    roller_angle: float = math.pi / 4
    wheel_names: tuple[str, ...] = (
        "wheel_front_left", "wheel_front_right", "wheel_rear_right", "wheel_rear_left")
    wheels: tuple[OmniWheel, ...] = ()

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "wheel_radius", as_positive("wheel_radius", self.wheel_radius))
        if not self.wheels:
            a = as_positive("half_length", self.half_length)
            b = as_positive("half_width", self.half_width)
            g = as_positive("roller_angle", self.roller_angle)
            names = tuple(self.wheel_names)
            if len(names) != 4 or len(set(names)) != 4:
                raise ConfigurationError(f"wheel_names must be 4 distinct names, got {names!r}")
            s(self, "half_length", a)
            s(self, "half_width", b)
            s(self, "roller_angle", g)
            s(self, "wheel_names", names)
            s(self, "wheels", tuple(OmniWheel(p, sg * g, 0.0, n) for p, sg, n in zip(
                ((a, b), (a, -b), (-a, -b), (-a, b)), (-1.0, 1.0, -1.0, 1.0), names)))
        else:
            s(self, "wheels", tuple(self.wheels))
            s(self, "wheel_names", tuple(w.name for w in self.wheels))
        self._check_wheels()

    def _check_wheels(self) -> None:
        ws = self.wheels
        if len(ws) < 3 or not all(isinstance(w, OmniWheel) for w in ws):
            raise ConfigurationError(f"wheels must be ≥ 3 OmniWheel, got {ws!r}")
        if len(set(self.wheel_names)) != len(ws):
            raise ConfigurationError(f"wheel names must be distinct, got {self.wheel_names!r}")
        for w in ws:
            vals = (*w.position, w.roller_angle, w.heading)
            if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
                raise ConfigurationError(f"wheel {w.name!r}: position, roller_angle and heading "
                                         f"must be finite numbers, got {w!r}")
            if abs(w.roller_angle) >= _MAX_ROLLER_ANGLE:
                raise ConfigurationError(
                    f"wheel {w.name!r}: roller_angle must lie within ±85° (±1.4835 rad), got "
                    f"{w.roller_angle} rad")
        rank = int(np.linalg.matrix_rank(self.wheel_rate_matrix(np.zeros(3))))
        if rank < 3:
            raise ConfigurationError(
                f"the wheels span {rank} of the 3 planar motions (rank W = {rank} < 3): the base "
                "cannot move in every direction; check positions, roller angles and headings")

    @property
    def input_names(self) -> tuple[str, ...]:
        return self.wheel_names

    def fill_input_matrix(self, qb: FloatArray, B: FloatArray) -> None:
        # B_b = W(θ)ᵀ: column i is wheel i's row of W (class docstring)
        c, s = math.cos(qb[2]), math.sin(qb[2])
        r = self.wheel_radius
        for i, w in enumerate(self.wheels):
            cb, sb, tg = math.cos(w.heading), math.sin(w.heading), math.tan(w.roller_angle)
            ax, ay = (cb - tg * sb) / r, (sb + tg * cb) / r
            B[0, i] = ax * c - ay * s
            B[1, i] = ax * s + ay * c
            B[2, i] = w.position[0] * ay - w.position[1] * ax

    def wheel_rate_matrix(self, qb: FloatArray) -> FloatArray:
        """W(θ), shape (n_wheels, 3) [rad/m, rad/m, rad/rad]: φ̇ = W(θ) q̇_b (= B_bᵀ)."""
        return self.input_matrix(qb).T

    def wheel_rates(self, qb: FloatArray, nub: FloatArray) -> FloatArray:
        """Wheel angular rates φ̇ (n_wheels,) [rad/s] for ν_b = q̇_b = [ẋ, ẏ, θ̇]."""
        return self.wheel_rate_matrix(qb) @ np.asarray(nub, dtype=float)[:3]


@dataclass(frozen=True)
class SwivelCaster:
    """One off-centred swivel caster of a :class:`DifferentialDriveCasters` base (base frame).

    Args:
        pivot: (c_x, c_y) [m], the swivel axis (vertical) in the base frame, relative to the
            axle midpoint O (x forward, y left).
        trail: d > 0 [m], the horizontal distance from the swivel axis to the wheel's contact
            point; at swivel angle β = 0 the wheel trails behind the pivot, at
            c − d (cos β, sin β).
        wheel_radius: r [m], the caster wheel's radius.
        swivel_name, wheel_name: the URDF joints (swivel about the base's +z, wheel spin).
        wheel_sign: +1 or −1, the sign of the wheel joint's axis along the swivel frame's +y
            (so wheel_sign × ψ̇ is the forward rolling rate along (cos β, sin β)).
    """

    pivot: tuple[float, float]
    trail: float
    wheel_radius: float
    swivel_name: str = "caster_swivel"
    wheel_name: str = "caster_wheel"
    wheel_sign: float = 1.0


@dataclass(frozen=True)
class DifferentialDriveCasters(DifferentialDrive):
    """A :class:`DifferentialDrive` whose swivel casters move (``casters="kinematic"``).

    q_b = [x, y, θ, β_1, ψ_1, β_2, ψ_2, …] (β_i swivel angle about the base's +z, ψ_i the caster
    wheel's joint angle [rad]), ν_b = [v, ω] as for the locked drive. The casters are passive
    and kinematic: each rolls without slipping (Campion–Bastin–d'Andréa-Novel 1996, the
    off-centred orientable wheel). Caster i at pivot c = (c_x, c_y), trail d, radius r, wheel
    sign s, rolling direction e = (cos β, sin β) and lateral n = (−sin β, cos β) in the base
    frame; the pivot moves at v_P = (v_x − θ̇ c_y, v_y + θ̇ c_x) (v_x, v_y: O's velocity in the
    base frame), and the contact point at v_C = v_P − (θ̇ + β̇) d n − r s ψ̇ e = 0:

        lateral:  −sin(θ+β) ẋ + cos(θ+β) ẏ + (c_x cβ + c_y sβ − d) θ̇ − d β̇ = 0
        rolling:   cos(θ+β) ẋ + sin(θ+β) ẏ + (c_x sβ − c_y cβ) θ̇ − r s ψ̇ = 0

    (β is relative to the base, hence the −d θ̇ that a world-frame steering angle lacks). With
    the drive's no-slip row, k = 1 + 2 n_casters. Along q̇_b = S_b ν_b (unicycle rows, then)

        β̇ = [−v sβ + ω (c_x cβ + c_y sβ)]/d − ω
        ψ̇ = s [v cβ + ω (c_x sβ − c_y cβ)]/r

    and Ṡ_b's caster rows are ∂S/∂β · β̇. The inputs are the drive's (:class:`DifferentialDrive`;
    zero rows on the caster coordinates); the casters' masses and inertias stay on their bodies
    in the Pinocchio model, so M includes their swivel and spin. Singular never (d > 0); the
    caster turns fast when the pivot's lateral velocity is large compared to d.

    Args (besides :class:`DifferentialDrive`'s):
        casters: one or more :class:`SwivelCaster` (recognised from the URDF when loading).
    """

    casters: tuple[SwivelCaster, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        casters = tuple(self.casters)
        if not casters or not all(isinstance(c, SwivelCaster) for c in casters):
            raise ConfigurationError(f"casters must be one or more SwivelCaster, got {casters!r}")
        for c in casters:
            as_positive(f"caster {c.swivel_name!r} trail", c.trail)
            as_positive(f"caster {c.swivel_name!r} wheel_radius", c.wheel_radius)
            if c.wheel_sign not in (1.0, -1.0):
                raise ConfigurationError(
                    f"caster {c.swivel_name!r}: wheel_sign must be +1.0 or -1.0, got "
                    f"{c.wheel_sign}")
        object.__setattr__(self, "casters", casters)
        names = tuple(n for c in casters for n in (c.swivel_name, c.wheel_name))
        object.__setattr__(self, "coordinate_names", ("x", "y", "theta", *names))

    def constraint_jacobian(self, qb: FloatArray) -> FloatArray:
        J = np.zeros((1 + 2 * len(self.casters), self.nq))
        J[0, :3] = super().constraint_jacobian(qb)[0]
        th = qb[2]
        for i, c in enumerate(self.casters):
            k = 3 + 2 * i
            cx, cy = c.pivot
            cb, sb = math.cos(qb[k]), math.sin(qb[k])
            ca, sa = math.cos(th + qb[k]), math.sin(th + qb[k])
            J[1 + 2 * i, [0, 1, 2, k]] = -sa, ca, cx * cb + cy * sb - c.trail, -c.trail
            J[2 + 2 * i, [0, 1, 2, k + 1]] = (ca, sa, cx * sb - cy * cb,
                                              -c.wheel_radius * c.wheel_sign)
        return J

    def fill_null_space(self, qb: FloatArray, nub: FloatArray, S: FloatArray,
                        Sd: FloatArray) -> None:
        fill_unicycle(qb, nub, S, Sd)
        v, w = nub[0], nub[1]
        for i, c in enumerate(self.casters):
            k = 3 + 2 * i
            cx, cy = c.pivot
            d, g = c.trail, c.wheel_sign / c.wheel_radius
            cb, sb = math.cos(qb[k]), math.sin(qb[k])
            S[k, 0], S[k, 1] = -sb / d, (cx * cb + cy * sb) / d - 1.0
            S[k + 1, 0], S[k + 1, 1] = g * cb, g * (cx * sb - cy * cb)
            bd = S[k, 0] * v + S[k, 1] * w  # β̇
            Sd[k, 0], Sd[k, 1] = -cb / d * bd, (cy * cb - cx * sb) / d * bd
            Sd[k + 1, 0], Sd[k + 1, 1] = -g * sb * bd, g * (cx * cb + cy * sb) * bd
