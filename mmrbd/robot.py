"""The immutable :class:`Robot`: a Pinocchio model of a wheeled mobile manipulator plus its base
model, passive joints and actuation.

Conventions (SI units, angles in rad, world frame z up, gravity (0, 0, −9.81) m/s²):

* ``q  = [x, y, θ, (φ,) q_arm…]``  (nq,)  base pose of the reference point (differential drive:
  the axle midpoint O) in the world frame, heading θ from the world x axis (counter-clockwise),
  then the remaining joints in Pinocchio's depth-first order (``velocity_names``). nq == nv.
  With ``load_robot(..., wheels="coordinates")`` the base block is ``[x, y, θ, φ_right, φ_left]``
  (the wheel angles, named by their URDF joints; ``n_base`` = 5; see
  :class:`mmrbd.DifferentialDriveWheels`), then the arm.
* ``v = q̇``                        (nv,)  generalized velocity, same layout.
* ``ν (nu)``                       (m,)   reduced velocity, ``q̇ = S(q) ν``; for a differential
  drive ``ν = [v, ω, q̇_arm…]`` (``reduced_names``). With ``load_robot(..., mimic=True)`` a mimic
  follower is not in ν (nor in τ): its row of S is multiplier × its leader's row, so
  q̇_f = m q̇_l, and J gets the row q̇_f − m q̇_l = 0; q_f = m q_l + offset holds along a motion
  that starts on it (:meth:`Robot.apply_mimic`).
* ``τ (tau)``                      (n_inputs,)  inputs in ``input_names`` order: the base's inputs
  (wheel torques [N m] or F_X, F_Y, T_Z), then the actuated (non-passive) arm joints.

Equations of motion of the unconstrained system (Pinocchio):

    M(q) q̈ + C(q, q̇) q̇ + G(q) + K (q − q_rest) = B(q) τ − D q̇ + f + J(q)ᵀ λ,   J(q) q̇ = 0

with C the Christoffel-symbol Coriolis matrix (so Ṁ − 2C is skew), K, D the passive joints'
stiffness and damping, and f any extra generalized force (friction, disturbance).
"""

from __future__ import annotations

import copy
import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ._checks import FloatArray, as_array
from .bases import BaseModel
from .compose import ComposedUrdf, build_pinocchio
from .errors import ConfigurationError, ModelError, UnknownNameError
from .reduced import ProjectedDynamics, ReducedDynamics

__all__ = ["PassiveJoint", "Robot", "Workspace"]

_F64 = np.dtype(np.float64)


def _checked(name: str, value: Any, shape: tuple[int]) -> FloatArray:
    """:func:`as_array` with a fast path for a finite float64 vector of the right shape
    (the common case in a control loop: one type test and one dot product)."""
    if (value.__class__ is np.ndarray and value.dtype is _F64 and value.shape == shape
            and math.isfinite(value.dot(value))):
        return value
    return as_array(name, value, shape)


@dataclass(frozen=True)
class PassiveJoint:
    """An unactuated joint with a linear spring and viscous damper.

    Generalized force on the joint: ``−stiffness (q − rest) − damping q̇``.

    Args:
        stiffness: [N m/rad] (revolute) or [N/m] (prismatic), ≥ 0.
        rest: spring rest position [rad] or [m].
        damping: [N m s/rad] or [N s/m], ≥ 0.
    """

    stiffness: float = 0.0
    rest: float = 0.0
    damping: float = 0.0

    def __post_init__(self) -> None:
        for name in ("stiffness", "rest", "damping"):
            val = float(getattr(self, name))
            if not np.isfinite(val):
                raise ModelError(f"PassiveJoint.{name} must be finite, got {val}")
            if name != "rest" and val < 0:
                raise ModelError(f"PassiveJoint.{name} must be ≥ 0, got {val}")
            object.__setattr__(self, name, val)


class Workspace:
    """Scratch space (a ``pin.Data``) for one :class:`Robot`; not shared across threads.

    Robot methods accept ``ws=`` to use a given one; without it they use the robot's own for
    the calling thread (:meth:`Robot.local_workspace`), so passing one is never needed.
    """

    __slots__ = ("data", "model")

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.data = model.createData()


@dataclass(frozen=True, eq=False)
class Robot:
    """A mobile manipulator: Pinocchio model + base model + passive joints + actuation.

    Build one with :func:`mmrbd.load_robot` or :func:`mmrbd.load_paper_robot`; treat it (and its
    ``model``) as read-only. Changes return new robots: :meth:`with_parameters`,
    :meth:`with_passive`. See the module docstring for the q / ν / τ layout and units.
    """

    model: pin.Model
    base_model: BaseModel
    composed: ComposedUrdf = field(repr=False)
    visual_model: pin.GeometryModel | None = field(default=None, repr=False)
    collision_model: pin.GeometryModel | None = field(default=None, repr=False)
    passive: Mapping[str, PassiveJoint] = field(default_factory=dict)
    params: Mapping[str, Any] = field(default_factory=dict)
    name: str = "robot"

    velocity_names: tuple[str, ...] = field(init=False)
    joint_names: tuple[str, ...] = field(init=False, repr=False)
    reduced_names: tuple[str, ...] = field(init=False, repr=False)
    input_names: tuple[str, ...] = field(init=False)
    input_limits: FloatArray = field(init=False, repr=False)
    _nb: int = field(init=False, repr=False)
    _K: FloatArray = field(init=False, repr=False)
    _rest: FloatArray = field(init=False, repr=False)
    _D: FloatArray = field(init=False, repr=False)
    _B_arm: FloatArray = field(init=False, repr=False)
    _E: FloatArray = field(init=False, repr=False)
    _mimic: tuple[tuple[int, int, float, float], ...] = field(init=False, repr=False)
    _passive_items: tuple[tuple[int, float, float, float], ...] = field(init=False, repr=False)
    _shapes: tuple[tuple[int], ...] = field(init=False, repr=False)
    _local: threading.local = field(init=False, repr=False)

    def __post_init__(self) -> None:
        model, base = self.model, self.base_model
        if model.nq != model.nv:
            raise ModelError(f"internal: nq ({model.nq}) != nv ({model.nv}) after composition")
        nb = base.nq
        expected = list(self.composed.base_joints)
        names = [""] * model.nv
        for jid in range(1, model.njoints):
            names[model.joints[jid].idx_v] = model.names[jid]
        if names[:nb] != expected:
            raise ModelError(f"internal: base joints are not first in q: {names[: nb + 1]}")
        joint_names = tuple(names)
        vel_names = (*base.coordinate_names, *joint_names[nb:])
        arm = joint_names[nb:]
        followers = {f: (lead, m, o) for f, lead, m, o in self.composed.mimic}
        free = [n for n in arm if n not in followers]  # the arm's entries of ν
        unknown = [n for n in self.passive if n not in free]
        if unknown:  # a mimic follower is no coordinate of ν: it cannot be passive
            raise UnknownNameError("passive joint", unknown[0], free)
        # S's arm block E (n_arm, n_free): identity on the free joints, m at (follower, leader)
        E = np.zeros((len(arm), len(free)))
        for col, n in enumerate(free):
            E[arm.index(n), col] = 1.0
        for f, (lead, m, _) in followers.items():
            E[arm.index(f), free.index(lead)] = m
        passive = {n: (p if isinstance(p, PassiveJoint) else PassiveJoint(**p))
                   for n, p in self.passive.items()}
        K = np.zeros(model.nv)
        rest = np.zeros(model.nv)
        D = np.zeros(model.nv)
        for n, p in passive.items():
            i = joint_names.index(n)
            K[i], rest[i], D[i] = p.stiffness, p.rest, p.damping
        actuated = [n for n in free if n not in passive]
        B_arm = np.zeros((len(arm), len(actuated)))
        for col, n in enumerate(actuated):
            B_arm[arm.index(n), col] = 1.0
        limits = self._base_limits()
        for n in actuated:
            e = float(model.effortLimit[joint_names.index(n)])
            limits.append(e if e > 0 else np.inf)
        s = object.__setattr__
        s(self, "passive", passive)
        s(self, "params", dict(self.params))
        s(self, "joint_names", joint_names)
        s(self, "velocity_names", vel_names)
        s(self, "reduced_names", (*base.reduced_names, *free))
        s(self, "input_names", (*base.input_names, *actuated))
        s(self, "input_limits", np.array(limits, dtype=float))
        s(self, "_nb", nb)
        s(self, "_K", K)
        s(self, "_rest", rest)
        s(self, "_D", D)
        s(self, "_B_arm", B_arm)
        s(self, "_E", E)
        s(self, "_mimic", tuple((joint_names.index(f), joint_names.index(lead), m, o)
                                for f, (lead, m, o) in followers.items()))
        s(self, "_passive_items", tuple((i, float(K[i]), float(rest[i]), float(D[i]))
                                         for i in np.flatnonzero((K != 0) | (D != 0))))
        s(self, "_shapes", ((model.nq,), (model.nv,),
                            (model.nv - base.n_constraints - len(followers),),
                            (len(self.input_names),)))
        s(self, "_local", threading.local())

    # Per-thread scratch (pin.Data, evaluator) is never pickled or copied: a Robot sent to a
    # Dask worker, or deep-copied, builds its own on first use.
    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        del state["_local"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        object.__setattr__(self, "_local", threading.local())

    def local_workspace(self) -> Workspace:
        """This thread's :class:`Workspace` for this robot: what methods use without ``ws=``."""
        try:
            return self._local.ws
        except AttributeError:
            ws = self._local.ws = Workspace(self.model)
            return ws

    def projected_dynamics(self) -> ProjectedDynamics:
        """This thread's evaluator of the reduced dynamics in the basis S (see
        :class:`mmrbd.reduced.ProjectedDynamics`); unchecked hot path, one per thread."""
        try:
            return self._local.ev
        except AttributeError:
            ev = self._local.ev = ProjectedDynamics(self)
            return ev

    def _base_limits(self) -> list[float]:
        by_name = {j.name: j for j in self.composed.robot.joints}
        out = []
        for n in self.base_model.input_names:
            j = by_name.get(n)
            e = j.limit.effort if j is not None and j.limit is not None else None
            out.append(float(e) if e else np.inf)
        return out

    # ---------------------------------------------------------------- sizes and names
    @property
    def nq(self) -> int:
        """Size of q."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of q̇ (== nq)."""
        return int(self.model.nv)

    @property
    def n_reduced(self) -> int:
        """m, the size of ν (nv minus the number of constraints, mimic ones included)."""
        return self._shapes[2][0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs τ."""
        return len(self.input_names)

    @property
    def n_base(self) -> int:
        """Number of base coordinates at the front of q (3, or 4 for a car-like base)."""
        return self._nb

    @property
    def arm_joint_names(self) -> tuple[str, ...]:
        """The URDF joints after the base coordinates, in q order."""
        return self.joint_names[self._nb:]

    @property
    def stiffness(self) -> FloatArray:
        """Diagonal of K, (nv,) [N m/rad or N/m]."""
        return self._K.copy()

    @property
    def damping(self) -> FloatArray:
        """Diagonal of D, (nv,) [N m s/rad or N s/m]."""
        return self._D.copy()

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Pinocchio frame names (URDF links and joints, plus mmrbd's base frames)."""
        return tuple(f.name for f in self.model.frames)

    def workspace(self) -> Workspace:
        """A fresh :class:`Workspace` (not needed: methods reuse :meth:`local_workspace`)."""
        return Workspace(self.model)

    def _ws(self, ws: Workspace | None) -> Workspace:
        return self.local_workspace() if ws is None else ws

    def _data(self, ws: Workspace | None) -> pin.Data:
        if ws is not None:
            return ws.data
        try:
            return self._local.ws.data
        except AttributeError:
            return self.local_workspace().data

    # The checks' fast path (a finite float64 vector of the right shape: one type test and one
    # dot product) is inlined: these run on every call of every method.
    def check_q(self, q: Any, name: str = "q") -> FloatArray:
        """q as a finite float array of shape (nq,), or a clear error."""
        if (q.__class__ is np.ndarray and q.dtype is _F64 and q.shape == self._shapes[0]
                and math.isfinite(q.dot(q))):
            return q
        return as_array(name, q, self._shapes[0])

    def check_v(self, v: Any, name: str = "v") -> FloatArray:
        """q̇ as a finite float array of shape (nv,)."""
        if (v.__class__ is np.ndarray and v.dtype is _F64 and v.shape == self._shapes[1]
                and math.isfinite(v.dot(v))):
            return v
        return as_array(name, v, self._shapes[1])

    def check_nu(self, nu: Any, name: str = "nu") -> FloatArray:
        """ν as a finite float array of shape (m,)."""
        return _checked(name, nu, self._shapes[2])

    def check_tau(self, tau: Any, name: str = "tau") -> FloatArray:
        """τ as a finite float array of shape (n_inputs,)."""
        return _checked(name, tau, self._shapes[3])

    def neutral(self) -> FloatArray:
        """The zero configuration, (nq,)."""
        return np.asarray(pin.neutral(self.model), dtype=float).copy()

    # ---------------------------------------------------------------- dynamics of the free system
    def mass_matrix(self, q: Any, ws: Workspace | None = None) -> FloatArray:
        """M(q), (nv, nv), symmetric positive definite [kg, kg m, kg m²] (CRBA)."""
        # pin's Python crba returns a new, fully symmetrised matrix
        return pin.crba(self.model, self._data(ws), self.check_q(q))

    def coriolis_matrix(self, q: Any, v: Any, ws: Workspace | None = None) -> FloatArray:
        """C(q, q̇), (nv, nv): Christoffel form, so C q̇ are the Coriolis/centrifugal forces and
        Ṁ − 2C is skew-symmetric."""
        q, v = self.check_q(q), self.check_v(v)
        return pin.computeCoriolisMatrix(self.model, self._data(ws), q, v)

    def gravity(self, q: Any, ws: Workspace | None = None) -> FloatArray:
        """G(q) = ∂V_gravity/∂q, (nv,) [N or N m].

        Springs are separate: :meth:`potential_forces`."""
        return pin.computeGeneralizedGravity(self.model, self._data(ws), self.check_q(q))

    def passive_forces(self, q: Any, v: Any, *, add_to: FloatArray | None = None) -> FloatArray:
        """−K (q − q_rest) − D q̇, (nv,): the passive joints' springs and dampers as an applied
        generalized force [N m or N]. The one place this formula is written.

        ``add_to``: an (nv,) array to add the force into, in place, and return (the
        evaluator's hot path: q, v are then taken as already checked)."""
        if add_to is None:
            q, v = self.check_q(q), self.check_v(v)
            add_to = np.zeros(self.nv)
        for i, k, rest, d in self._passive_items:
            add_to[i] -= k * (q[i] - rest) + d * v[i]
        return add_to

    def spring_forces(self, q: Any) -> FloatArray:
        """K (q − q_rest), (nv,): the springs' contribution to the potential-force term."""
        return -self.passive_forces(q, np.zeros(self.nv))

    def potential_forces(self, q: Any, ws: Workspace | None = None) -> FloatArray:
        """G(q) + K (q − q_rest), (nv,): gradient of the total potential energy."""
        q = self.check_q(q)
        G = pin.computeGeneralizedGravity(self.model, self._data(ws), q)
        zero = np.zeros(self.nv)
        return G - self.passive_forces(q, zero, add_to=zero.copy())

    def damping_forces(self, v: Any) -> FloatArray:
        """−D q̇, (nv,): the passive joints' damping, as an applied generalized force."""
        return self.passive_forces(self._rest, v)

    def nonlinear_effects(self, q: Any, v: Any, ws: Workspace | None = None) -> FloatArray:
        """C(q, q̇) q̇ + G(q), (nv,) (RNEA with zero acceleration; springs not included)."""
        q, v = self.check_q(q), self.check_v(v)
        return pin.nonLinearEffects(self.model, self._data(ws), q, v)

    def kinetic_energy(self, q: Any, v: Any, ws: Workspace | None = None) -> float:
        """½ q̇ᵀ M q̇ [J]."""
        q, v = self.check_q(q), self.check_v(v)
        return float(pin.computeKineticEnergy(self.model, self._data(ws), q, v))

    def potential_energy(self, q: Any, ws: Workspace | None = None) -> float:
        """Gravity plus spring potential energy [J] (gravity's zero at z = 0)."""
        return self._potential_energy(self.check_q(q), self._data(ws))

    def _potential_energy(self, q: FloatArray, data: pin.Data) -> float:
        grav = float(pin.computePotentialEnergy(self.model, data, q))
        dq = q - self._rest
        return grav + 0.5 * float(dq @ (self._K * dq))

    def energy(self, q: Any, v: Any, ws: Workspace | None = None) -> float:
        """Total mechanical energy [J]."""
        q, v = self.check_q(q), self.check_v(v)
        data = self._data(ws)
        kinetic = float(pin.computeKineticEnergy(self.model, data, q, v))
        return kinetic + self._potential_energy(q, data)

    # ---------------------------------------------------------------- constraint and projection
    def constraint_jacobian(self, q: Any) -> FloatArray:
        """J(q), (k, nv): the constraints J(q) q̇ = 0: the base's (nonholonomic) rows, then one
        row q̇_f − m q̇_l = 0 per enforced mimic joint."""
        q = self.check_q(q)
        kb = self.base_model.n_constraints
        J = np.zeros((kb + len(self._mimic), self.nv))
        J[:kb, : self._nb] = self.base_model.constraint_jacobian(q[: self._nb])
        for r, (f, lead, m, _) in enumerate(self._mimic):
            J[kb + r, f], J[kb + r, lead] = 1.0, -m
        return J

    def apply_mimic(self, q: Any) -> FloatArray:
        """A copy of q with each enforced mimic follower set to m q_leader + offset (nq,)."""
        q = self.check_q(q).copy()
        for f, lead, m, off in self._mimic:
            q[f] = m * q[lead] + off
        return q

    def _basis(self, q: FloatArray, nu: FloatArray | None) -> tuple[FloatArray, FloatArray]:
        nb, mb = self._nb, self.base_model.nu
        S = np.zeros((self.nv, self.n_reduced))
        Sd = np.zeros_like(S)
        S[nb:, mb:] = self._E
        self.base_model.fill_null_space(q[:nb], np.zeros(mb) if nu is None else nu[:mb], S, Sd)
        return S, Sd

    def null_space(self, q: Any) -> FloatArray:
        """S(q), (nv, m): q̇ = S(q) ν, with J S = 0 and rank m."""
        return self._basis(self.check_q(q), None)[0]

    def null_space_dot(self, q: Any, nu: Any) -> FloatArray:
        """Ṡ(q, ν), (nv, m): time derivative of S along q̇ = S ν."""
        return self._basis(self.check_q(q), self.check_nu(nu))[1]

    def velocity(self, q: Any, nu: Any) -> FloatArray:
        """q̇ = S(q) ν, (nv,)."""
        return self._basis(self.check_q(q), None)[0] @ self.check_nu(nu)

    def input_matrix(self, q: Any) -> FloatArray:
        """B(q), (nv, n_inputs): generalized forces per unit input (wheel and joint torques)."""
        q = self.check_q(q)
        nb = self._nb
        nbi = len(self.base_model.input_names)
        B = np.zeros((self.nv, self.n_inputs))
        self.base_model.fill_input_matrix(q[:nb], B)
        B[nb:, nbi:] = self._B_arm
        return B

    def reduced(self, q: Any, nu: Any, ws: Workspace | None = None) -> ReducedDynamics:
        """Reduced dynamics terms M̄, C̄, Ḡ, B̄, S, Ṡ at (q, ν): see :mod:`mmrbd.reduced`.
        (``ws`` is accepted for compatibility; the thread's evaluator has its own data.)"""
        return self.projected_dynamics().terms(self.check_q(q), self.check_nu(nu))

    # ---------------------------------------------------------------- kinematics
    def frame_id(self, frame: str) -> int:
        """Pinocchio frame index of ``frame``; UnknownNameError lists the frames that exist."""
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise UnknownNameError("frame", str(frame), self.frame_names)
        return int(self.model.getFrameId(frame))

    def frame_placement(self, q: Any, frame: str, ws: Workspace | None = None) -> pin.SE3:
        """World pose of ``frame`` at q."""
        fid = self.frame_id(frame)
        q = self.check_q(q)
        data = self._data(ws)
        pin.framesForwardKinematics(self.model, data, q)
        return data.oMf[fid].copy()

    def frame_position(self, q: Any, frame: str, ws: Workspace | None = None) -> FloatArray:
        """World position (3,) [m] of ``frame`` at q."""
        return np.array(self.frame_placement(q, frame, ws).translation)

    @property
    def end_effector(self) -> str:
        """Name of the frame of the last link in q order (the default end effector)."""
        last = self.model.njoints - 1
        for f in reversed(self.model.frames):
            if f.parentJoint == last and f.type == pin.FrameType.BODY:
                return str(f.name)
        return str(self.model.frames[-1].name)

    # ---------------------------------------------------------------- variants
    def with_passive(self, passive: Mapping[str, PassiveJoint | Mapping[str, float]]) -> Robot:
        """A copy with these joints passive (unactuated) with springs/dampers, by joint name."""
        merged = dict(self.passive)
        merged.update({k: v if isinstance(v, PassiveJoint) else PassiveJoint(**v)
                       for k, v in passive.items()})
        return Robot(self.model, self.base_model, self.composed, self.visual_model,
                     self.collision_model, merged, self.params, self.name)

    def with_parameters(
        self,
        masses: float | Mapping[str, float] | None = None,
        inertias: float | Mapping[str, float] | None = None,
        params: Mapping[str, Any] | None = None,
    ) -> Robot:
        """A copy with scaled link masses and rotational inertias, for uncertainty studies.

        Args:
            masses: a factor for every link, or ``{link name: factor}``. Each link keeps its
                centre of mass; its mass is multiplied by the factor.
            inertias: the same for the inertia tensor about the centre of mass; defaults to
                the mass factor of each link (uniform density change).
            params: entries to update in ``params``.

        Raises:
            UnknownNameError: a link name that does not exist (valid names listed).
            ConfigurationError: a factor that is not finite and > 0.
        """
        composed = copy.deepcopy(self.composed)
        link_names = [link.name for link in composed.robot.links]

        def factors(arg: Any, what: str) -> dict[str, float]:
            if arg is None:
                return {}
            if isinstance(arg, Mapping):
                for k in arg:
                    if k not in link_names:
                        raise UnknownNameError("link", k, link_names)
                out = {k: float(v) for k, v in arg.items()}
            else:
                out = {k: float(arg) for k in link_names}
            for k, f in out.items():
                if not np.isfinite(f) or f <= 0:
                    raise ConfigurationError(f"{what} factor for link {k!r} must be > 0, got {f}")
            return out

        fm, fi = factors(masses, "mass"), factors(inertias, "inertia")
        for link in composed.robot.links:
            if link.inertial is None:
                continue
            sm = fm.get(link.name, 1.0)
            si = fi.get(link.name, sm)
            if link.inertial.mass is not None:
                link.inertial.mass = float(link.inertial.mass) * sm
            if link.inertial.inertia is not None:
                link.inertial.inertia = np.asarray(link.inertial.inertia, dtype=float) * si
        model, _, _, _ = build_pinocchio(composed, geometry=False)
        new_params = dict(self.params)
        new_params.update(params or {})
        return Robot(model, self.base_model, composed, self.visual_model, self.collision_model,
                     self.passive, new_params, self.name)

    def link_masses(self) -> dict[str, float]:
        """Mass [kg] of every URDF link that has an ``<inertial>``."""
        return {
            link.name: float(link.inertial.mass or 0.0)
            for link in self.composed.robot.links
            if link.inertial is not None
        }

    def summary(self) -> str:
        """A human-readable description: DoFs, base, masses, actuated and passive joints."""
        lines = [
            f"robot {self.name!r}: nq = nv = {self.nv}, reduced m = {self.n_reduced}, "
            f"inputs = {self.n_inputs}",
            f"base: {self.base_model!r}",
            f"q: {list(self.velocity_names)}",
            f"nu: {list(self.reduced_names)}",
            f"inputs: {list(self.input_names)}",
            f"passive: {dict(self.passive) or 'none'}",
            f"total mass: {sum(self.link_masses().values()):.4g} kg",
        ]
        if self.composed.locked_wheels:
            lines.append(f"locked wheel joints: {list(self.composed.locked_wheels)}")
        if self.composed.mimic:
            lines.append("enforced mimic joints: " + ", ".join(
                f"{f} = {m:g} × {lead} + {o:g}" for f, lead, m, o in self.composed.mimic))
        return "\n".join(lines)

    # ---------------------------------------------------------------- ROS joint names
    # (thin delegates to mmrbd.joint_states, whose module docstring says which names appear)
    def joint_positions(self, q: Any) -> dict[str, float]:
        """``{URDF joint name: position}`` of the coordinate joints at q: see
        :func:`mmrbd.joint_states.joint_positions`."""
        from .joint_states import joint_positions

        return joint_positions(self, q)

    def q_from_joint_positions(self, mapping: Mapping[str, float], *,
                               base_pose: Any = None) -> FloatArray:
        """q (nq,) from ``{joint name: position}`` and ``base_pose=(x, y, θ)``: see
        :func:`mmrbd.joint_states.q_from_joint_positions`."""
        from .joint_states import q_from_joint_positions

        return q_from_joint_positions(self, mapping, base_pose=base_pose)

    def joint_velocities(self, q: Any, nu: Any) -> dict[str, float]:
        """``{joint name: rate}`` from q̇ = S(q) ν (wheels included when known): see
        :func:`mmrbd.joint_states.joint_velocities`."""
        from .joint_states import joint_velocities

        return joint_velocities(self, q, nu)

    def nu_from_joint_velocities(self, q: Any, mapping: Mapping[str, float], *,
                                 base_twist: Any = None) -> FloatArray:
        """ν (m,) from ``{joint name: rate}`` and ``base_twist`` (or the wheel rates): see
        :func:`mmrbd.joint_states.nu_from_joint_velocities`."""
        from .joint_states import nu_from_joint_velocities

        return nu_from_joint_velocities(self, q, mapping, base_twist=base_twist)
