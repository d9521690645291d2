"""Slipping wheels (``load_robot(..., wheels="contact")``): a differential drive whose two wheels
touch the ground at contact points with regularised Coulomb friction instead of rolling
constraints.

Configuration, velocity and inputs (SI units; as with ``wheels="coordinates"`` but free)::

    q_b = [x, y, θ, φ_r, φ_l]     (x, y) the axle midpoint O [m], θ [rad], φ the URDF wheel angles
    ν_b = q̇_b = [ẋ, ẏ, θ̇, φ̇_r, φ̇_l]   no constraint: k = 0, S_b = I₅, Ṡ_b = 0
    τ_b = [τ_r, τ_l] [N m] on the wheel coordinates: B_b[3, 0] = s_r, B_b[4, 1] = s_l

(s_i = ±1 the sign of wheel i's joint axis along the base's +y, so s_i φ̇_i is its forward
rolling rate.) The wheels' spin inertia enters M through the Pinocchio model, exactly as for
``wheels="coordinates"``; the base's planar pose is free, the ground acts only through friction.

Slip of wheel i (lateral position y_r = −b, y_l = +b in the base frame; heading t = (cθ, sθ),
normal n = (−sθ, cθ); the velocity of the wheel's material point at its contact point)::

    s_i = J_i q̇_b,   J_i = [[cθ, sθ, −y_i, −R s_i e_i],  [−sθ, cθ, 0, 0]]        (2, 5)
    s_long,i = ẋ cθ + ẏ sθ − y_i θ̇ − R s_i φ̇_i     [m/s]  along t (> 0: the contact skids forward)
    s_lat,i  = −ẋ sθ + ẏ cθ                          [m/s]  along n (> 0: sliding to the left)

(e_i the unit row on wheel i's angle). J_i's rows are the rolling constraints of
:class:`mmrbd.DifferentialDriveWheels` (the lateral row with the opposite sign).

Friction: isotropic regularised Coulomb on the slip vector (the friction circle)::

    F_i = −μ N_i s_i / ρ_i,   ρ_i = √(|s_i|² + ε²)        [N], |F_i| < μ N_i

applied as the generalized force Σ_i J_iᵀ F_i on q_b. Power Σ F_i·s_i = −Σ μ N_i |s_i|²/ρ_i ≤ 0:
friction only dissipates. For |F_i| ≪ μ N_i, F_i ≈ −(μ N_i/ε) s_i: a viscous penalty of
stiffness c_i = μ N_i / ε [N s/m] on the rolling constraints, so the slip needed to carry a
force is ≈ ε |F_i| / (μ N_i) and the plant tends to the rolling plant of
``wheels="coordinates"`` as μ/ε → ∞ (tested; table in the README's "Slipping wheels").

Normal loads (no vertical dynamics): static, W = ``drive_load`` · m g on the two drive wheels
(m the robot's total mass, g = 9.81 m/s²), split by the lever rule with the lateral offset y_G
of the centre of mass from O at the neutral configuration::

    N_r = W (b − y_G) / (2b),   N_l = W (b + y_G) / (2b)

Casters (other continuous joints on the base's root body, locked as with "coordinates") are
frictionless supports carrying (1 − drive_load) m g; default drive_load = 1 (all the weight on
the drive wheels). No load transfer with acceleration or arm motion.

Integrator (the stiff contact): K_i = −∂F_i/∂s_i = (μ N_i/ρ_i)(I − s_i s_iᵀ/ρ_i²) (symmetric,
≥ 0) reaches c_i = μ N_i/ε at zero slip; on the wheel's spin inertia (I_w/R² ≈ 0.5 kg on the
Dong–Xu base, N ≈ 190 N, μ = 1, ε = 0.01 m/s) the slip mode's rate is ≈ 4·10⁴ s⁻¹, far beyond
explicit RK4's limit |h λ| < 2.79 at h = 1 ms. The simulator therefore solves each RK4 stage's
acceleration from the linearly implicit (Rosenbrock–Euler) mass

    (M̄ + h_c H) ν̇ = B̄ τ − C̄ ν − Ḡ + Sᵀ Σ J_iᵀ F_i,    H = Σ_i J_iᵀ K_i J_i   (5, 5)

(h_c = ``implicit_horizon``)

and the force F_i − h_c K_i J̇_i q̇ (:meth:`ContactDrive.ground_forces`): the friction is taken
at the slip predicted h_c ahead, F(s + h_c ṡ) ≈ F(s) − h_c K (J q̈ + J̇ q̇), linearised (without
the J̇ q̇ term a turning base would keep a lateral slip h_c v ω however large μ). On a linear
slip mode ν̇ = −λ ν this is ν̇ = −λ ν/(1 + h_c λ):
RK4 is stable for every λ when h ≤ 2.79 h_c (default h_c = 1 ms: any dt ≤ 2.79 ms; measured:
stable at 2.5 ms, diverging at 3 ms, μ = 1 … 10⁴), and with h = h_c a stiff mode (h_c λ ≫ 1)
decays by RK4's factor at z = −1, 0.375, per step. The zero set of the right-hand side is
unchanged, so the quasi-static slip (the rolling limit) and a saturated sliding contact
(H ≈ 0 along the slip) are integrated as they are; the price is an O(h_c) error while a contact
passes between rolling and sliding (first order there). ``implicit_horizon = 0`` is plain RK4.

Reported per wheel (:func:`contact_report`, :func:`contact_state`): the slip velocities
s_long, s_lat [m/s] and the friction forces F_long, F_lat [N] (on the wheel, along t and n).

Only :func:`mmrbd.simulate` applies the ground friction. The model functions on the robot
(``robot.reduced``, :func:`mmrbd.reduced_acceleration`, :func:`mmrbd.constraint_force`) see a
frictionless base, and :func:`mmrbd.check_robot` says so in its KKT check and skips its
energy-conservation check (the friction dissipates by design).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ._checks import FloatArray, as_array, as_nonnegative, as_positive
from .bases import BaseModel
from .errors import ConfigurationError, ModelError

__all__ = ["ContactDrive", "ContactParameters", "contact_base", "contact_drive", "contact_report",
           "contact_state", "rolling_state", "static_normal_loads", "with_friction"]

GRAVITY = 9.81


@dataclass(frozen=True)
class ContactParameters:
    """The friction model's parameters for ``load_robot(..., wheels="contact", contact=...)``.

    Args:
        mu: Coulomb friction coefficient μ > 0 (dry rubber on concrete ≈ 0.8, wet ≈ 0.5,
            snow ≈ 0.2, ice ≈ 0.1).
        epsilon: regularisation ε > 0 [m/s], the slip speed at which the force reaches
            μN/√2; smaller is closer to Coulomb and stiffer.
        drive_load: fraction of the robot's weight on the two drive wheels, 0 < f ≤ 1 (the
            rest on frictionless casters).
        implicit_horizon: h_c ≥ 0 [s] of the linearly implicit mass (module docstring);
            stable for simulation steps dt ≤ 2.79 h_c; 0 for plain RK4.
    """

    mu: float = 1.0
    epsilon: float = 0.01
    drive_load: float = 1.0
    implicit_horizon: float = 1e-3

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "mu", as_positive("contact mu", self.mu))
        s(self, "epsilon", as_positive("contact epsilon", self.epsilon))
        f = as_positive("contact drive_load", self.drive_load)
        if f > 1.0:
            raise ConfigurationError(f"contact drive_load must be in (0, 1], received {f}")
        s(self, "drive_load", f)
        s(self, "implicit_horizon",
          as_nonnegative("contact implicit_horizon [s]", self.implicit_horizon))


@dataclass(frozen=True)
class ContactDrive(BaseModel):
    """Differential drive with slipping wheels: free planar pose, wheel angles as coordinates,
    regularised Coulomb friction at the two contact points (module docstring).

    Built by ``load_robot(..., wheels="contact")``; :func:`with_friction` changes μ, ε, ….

    Args:
        wheel_radius: R [m]. half_track: b [m]. axle_midpoint: O in the root link's frame [m].
        wheel_names: the two wheel joints (right, left). wheel_signs: (s_r, s_l), ±1.
        normal_loads: (N_r, N_l) [N], > 0.
        params: the :class:`ContactParameters`.
    """

    wheel_radius: float
    half_track: float
    normal_loads: tuple[float, float]
    params: ContactParameters = ContactParameters()
    axle_midpoint: tuple[float, float] = (0.0, 0.0)
    wheel_names: tuple[str, str] = ("wheel_right", "wheel_left")
    wheel_signs: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "wheel_radius", as_positive("wheel_radius", self.wheel_radius))
        s(self, "half_track", as_positive("half_track", self.half_track))
        loads = tuple(float(n) for n in as_array(
            "normal_loads (N_r, N_l) [N]", self.normal_loads, (2,)))
        signs = tuple(float(x) for x in as_array(
            "wheel_signs (s_r, s_l), each ±1", self.wheel_signs, (2,)))
        names = self.wheel_names
        if isinstance(names, str) or len(tuple(names)) != 2 or not all(
                isinstance(n, str) for n in names):
            raise ModelError(f"ContactDrive needs two wheel_names (right, left), got {names!r}")
        if any(n <= 0 for n in loads) or any(x not in (1.0, -1.0) for x in signs):
            raise ModelError(f"ContactDrive needs two normal loads > 0 and two wheel signs ±1, "
                             f"got {self.normal_loads} and {self.wheel_signs}")
        if not isinstance(self.params, ContactParameters):
            raise ConfigurationError(f"params must be a ContactParameters, got "
                                     f"{type(self.params).__name__}")
        s(self, "normal_loads", loads)
        s(self, "wheel_signs", signs)
        s(self, "wheel_names", tuple(self.wheel_names))
        s(self, "axle_midpoint", tuple(float(c) for c in self.axle_midpoint))
        s(self, "coordinate_names", ("x", "y", "theta", *self.wheel_names))
        s(self, "reduced_names", ("xdot", "ydot", "thetadot",
                                  *(f"{n}_rate" for n in self.wheel_names)))

    @property
    def input_names(self) -> tuple[str, ...]:
        return self.wheel_names

    def constraint_jacobian(self, qb: FloatArray) -> FloatArray:
        return np.zeros((0, 5))

    def fill_null_space(self, qb: FloatArray, nub: FloatArray, S: FloatArray,
                        Sd: FloatArray) -> None:
        for i in range(5):
            S[i, i] = 1.0

    def fill_input_matrix(self, qb: FloatArray, B: FloatArray) -> None:
        B[3, 0], B[4, 1] = self.wheel_signs

    # ------------------------------------------------------------------ contact
    def slip_jacobians(self, qb: FloatArray) -> FloatArray:
        """(J_r, J_l) stacked, shape (4, 5): rows (long_r, lat_r, long_l, lat_l), s = J q̇_b
        (module docstring)."""
        c, s = math.cos(qb[2]), math.sin(qb[2])
        r, b = self.wheel_radius, self.half_track
        sr, sl = self.wheel_signs
        return np.array([[c, s, b, -r * sr, 0.0], [-s, c, 0.0, 0.0, 0.0],
                         [c, s, -b, 0.0, -r * sl], [-s, c, 0.0, 0.0, 0.0]])

    def contact(self, qb: FloatArray, vb: FloatArray) -> tuple[FloatArray, FloatArray,
                                                                FloatArray]:
        """(J (4, 5), slips (2, 2) [m/s], forces (2, 2) [N]); rows wheel (right, left),
        columns (longitudinal, lateral). The friction law (the simulator's hook
        :meth:`ground_forces` writes it in scalars, tested against this)."""
        J = self.slip_jacobians(qb)
        slip = J.dot(vb[:5]).reshape(2, 2)
        p = self.params
        rho = np.sqrt((slip * slip).sum(axis=1) + p.epsilon ** 2)
        force = -(p.mu * np.asarray(self.normal_loads) / rho)[:, None] * slip
        return J, slip, force

    def ground_forces(self, q: FloatArray, v: FloatArray, gen: FloatArray) -> FloatArray:
        """Add Σ J_iᵀ (F_i − h_c K_i J̇_i q̇) into ``gen[:5]`` (in place) and return h_c H
        (5, 5), the linearly implicit mass term (module docstring). The simulator's hook:
        the formulas of :meth:`contact` in scalars (it is called at every RK4 stage)."""
        p = self.params
        h, eps2 = p.implicit_horizon, p.epsilon * p.epsilon
        c, s = math.cos(q[2]), math.sin(q[2])
        r, b = self.wheel_radius, self.half_track
        vt, lat, w = c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]
        jl, jn = w * lat, -w * vt  # J̇_i q̇ (the same for both wheels: J_i depends on θ only)
        K = np.zeros((4, 4))
        for i, (y, sign) in enumerate(((-b, self.wheel_signs[0]), (b, self.wheel_signs[1]))):
            sl = vt - y * w - r * sign * v[3 + i]
            rho2 = sl * sl + lat * lat + eps2
            a = p.mu * self.normal_loads[i] / math.sqrt(rho2)
            # K_i = a (I − s sᵀ/ρ²); the force F_i = −a s, minus h K_i J̇_i q̇
            k11 = a * (1 - sl * sl / rho2)
            k12 = -a * sl * lat / rho2
            k22 = a * (1 - lat * lat / rho2)
            fl = -a * sl - h * (k11 * jl + k12 * jn)
            fn = -a * lat - h * (k12 * jl + k22 * jn)
            gen[0] += c * fl - s * fn
            gen[1] += s * fl + c * fn
            gen[2] -= y * fl
            gen[3 + i] -= r * sign * fl
            K[2 * i, 2 * i], K[2 * i, 2 * i + 1] = k11, k12
            K[2 * i + 1, 2 * i], K[2 * i + 1, 2 * i + 1] = k12, k22
        if h == 0.0:
            return np.zeros((5, 5))
        J = self.slip_jacobians(q)
        return h * J.T.dot(K).dot(J)


def contact_base(robot: Any) -> ContactDrive:
    """The :class:`ContactDrive` of a wheels="contact" robot, or a ModelError."""
    base = getattr(robot, "base_model", None)
    if not isinstance(base, ContactDrive):
        raise ModelError(f"this needs a robot loaded with wheels='contact' (a ContactDrive "
                         f"base), got base {type(base).__name__}")
    return base


def contact_state(robot: Any, q: Any, nu: Any) -> dict[str, FloatArray]:
    """Slip velocities and friction forces at (q, ν) of a wheels="contact" robot.

    Returns ``{"slip_longitudinal", "slip_lateral"}`` [m/s] and ``{"force_longitudinal",
    "force_lateral"}`` [N], each (2,) in the order (right, left) = ``robot.input_names[:2]``.
    """
    base = contact_base(robot)
    q, nu = robot.check_q(q), robot.check_nu(nu)
    _, slip, force = base.contact(q, nu)
    return {"slip_longitudinal": slip[:, 0], "slip_lateral": slip[:, 1],
            "force_longitudinal": force[:, 0], "force_lateral": force[:, 1]}


def rolling_state(robot: Any, q: Any, nu: Any) -> tuple[FloatArray, FloatArray]:
    """(q, ν) of a wheels="contact" robot in the locked-wheel layout of the ideal model:
    q = [x, y, θ, arm…] (the wheel angles dropped), ν = [v, ω, arm…] with v = ẋ cθ + ẏ sθ the
    velocity of O along the heading and ω = θ̇ (the lateral slip ẏ cθ − ẋ sθ is not in it)."""
    contact_base(robot)
    q, nu = robot.check_q(q), robot.check_nu(nu)
    c, s = math.cos(q[2]), math.sin(q[2])
    return (np.concatenate((q[:3], q[5:])),
            np.concatenate(([nu[0] * c + nu[1] * s, nu[2]], nu[5:])))


def contact_report(robot: Any, result: Any) -> dict[str, FloatArray]:
    """:func:`contact_state` along a simulation result: the same four keys, each (N, 2)
    (rows the result's samples, columns the wheels (right, left))."""
    rows = [contact_state(robot, q, nu) for q, nu in zip(result.q, result.nu)]
    return {k: np.array([r[k] for r in rows]) for k in rows[0]} if rows else {}


def with_friction(robot: Any, **changes: Any) -> Any:
    """A copy of a wheels="contact" robot with :class:`ContactParameters` fields changed
    (``mu``, ``epsilon``, ``drive_load``, ``implicit_horizon``); the normal loads are
    recomputed from the robot's masses (so also after :meth:`mmrbd.Robot.with_parameters`)."""
    from dataclasses import fields

    base = contact_base(robot)
    valid = [f.name for f in fields(ContactParameters)]
    bad = [k for k in changes if k not in valid]
    if bad:
        raise ConfigurationError(f"with_friction: unknown parameter {bad[0]!r}; valid: {valid}")
    new = contact_drive(robot.model, base, replace(base.params, **changes))
    return replace(robot, base_model=new)


def contact_drive(model: Any, dd: Any, params: ContactParameters) -> ContactDrive:
    """The :class:`ContactDrive` with the geometry of ``dd`` (a DifferentialDriveWheels or a
    ContactDrive) and the static normal loads of the Pinocchio ``model``: its total mass and
    its centre of mass at the neutral q (where the base frame at O is the world frame)."""
    import pinocchio as pin

    data = model.createData()
    com = pin.centerOfMass(model, data, pin.neutral(model))
    loads = static_normal_loads(float(data.mass[0]), float(com[1]), dd.half_track, params)
    return ContactDrive(dd.wheel_radius, dd.half_track, loads, params, dd.axle_midpoint,
                        dd.wheel_names, dd.wheel_signs)


def static_normal_loads(total_mass: float, y_com: float, half_track: float,
                        params: ContactParameters) -> tuple[float, float]:
    """(N_r, N_l) [N] by the lever rule (module docstring); ModelError when the centre of mass
    is not between the wheels (|y_G| ≥ b)."""
    if not abs(y_com) < half_track:
        raise ModelError(f"wheels='contact': the centre of mass is {y_com:.4g} m to the side of "
                         f"the axle midpoint, outside the wheels (half track {half_track:.4g} m)")
    w = params.drive_load * total_mass * GRAVITY
    b = half_track
    return w * (b - y_com) / (2 * b), w * (b + y_com) / (2 * b)
