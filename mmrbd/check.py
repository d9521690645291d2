"""Physics self-checks on a robot: ``check_robot(robot)`` → a :class:`CheckReport`.

Each check compares one of mmrbd's model quantities with an independent reference, at random
states (q within the joint limits, random ν, random τ), and reports one number against a limit
set a priori (loose enough for rounding on real URDFs, tight enough to catch a wrong sign):

====================================  =====================================================  ======
check                                 value (max over the samples)                           limit
====================================  =====================================================  ======
M symmetric, = RNEA columns           max(‖M − Mᵀ‖, ‖M − M_rnea‖) / ‖M‖ (Frobenius), with    1e-10
                                      M_rnea e_i = RNEA(q, 0, e_i) − RNEA(q, 0, 0)
M positive definite                   condition number λmax(M)/λmin(M) (∞ when λmin ≤ 0)     1e12
Ṁ − 2C skew                           ‖(Ṁ − 2C) + (Ṁ − 2C)ᵀ‖ / (‖M‖ ‖q̇‖∞), Ṁ by central     1e-6
                                      differences of M along a random q̇
C q̇ = Coriolis force (RNEA)           ‖C q̇ − (RNEA(q, q̇, 0) − G)‖ / (‖M‖ ‖q̇‖∞²)              1e-9
J S = 0                               ‖J S‖ / (‖J‖ ‖S‖)                                      1e-12
S spans null(J)                       condition number of [S/‖S‖, Jᵀ/‖J‖] (nv × nv)          1e8
Ṡ = dS/dt                             ‖Ṡ − (S(q + h q̇) − S(q − h q̇))/2h‖ / (‖S‖ ‖q̇‖∞)        1e-6
reduced ν̇ = KKT solution              ‖q̈ − q̈_kkt‖_M / ‖q̈_kkt‖_M, q̈ = S ν̇ + Ṡ ν               1e-8
constraint force λ = KKT multiplier   ‖λ − λ_kkt‖ / ‖λ_kkt‖                                  1e-7
energy conserved, unforced            max_t |E(t) − E(0)| / max_t T(t) over a short run      1e-6
link inertias physical                worst violation of λ_i ≥ 0, triangle inequality [kg m²] 1e-6
====================================  =====================================================  ======

The KKT reference solves, with Pinocchio's M (CRBA) and h = nonLinearEffects + K(q − q_rest)
+ D q̇, and J̇ q̇ by central differences of J along q̇ (independent of S, Ṡ and mmrbd.reduced):

    [[M, Jᵀ], [J, 0]] [q̈; −λ] = [B τ − h; −J̇ q̇]

The energy run is :func:`mmrbd.simulate` with zero input, no friction and the passive joints'
**damping set to zero** (springs kept): the energy E = T + V (robot.energy) of the remaining
conservative system must stay constant; the ideal rolling constraint does no work.

Notes (not failures): total and per-link masses, inertias near the physical limits (triangle
inequality nearly tight, a tiny principal moment), inputs without an effort limit, unactuated
joints, locked wheels, mimic joints (not enforced), URDF joint damping/friction (not modelled).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from . import reduced as _reduced
from ._checks import FloatArray
from .errors import ConfigurationError
from .robot import PassiveJoint, Robot
from .simulate import simulate

__all__ = ["LIMITS", "CheckReport", "CheckResult", "check_robot", "conservative",
           "sample_configuration"]

_FD_STEP = 1e-5  # central-difference step [m or rad] along a unit-∞-norm direction


@dataclass(frozen=True)
class CheckResult:
    """One self-check: ``passed`` is ``value ≤ limit`` (and the check could be computed).

    Attributes:
        name: what is checked.
        value: the measured number (dimensionless unless ``detail`` says otherwise).
        limit: the a-priori bound the value must not exceed.
        passed: the verdict.
        detail: how the number was obtained, or why the check failed.
    """

    name: str
    value: float
    limit: float
    passed: bool
    detail: str


@dataclass(frozen=True)
class CheckReport:
    """The result of :func:`check_robot`: the checks with their verdicts, and notes."""

    robot_name: str
    checks: list[CheckResult] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    samples: int = 0
    seed: int = 0

    @property
    def ok(self) -> bool:
        """True when every check passed."""
        return all(c.passed for c in self.checks)

    @property
    def failed(self) -> list[CheckResult]:
        """The checks that failed."""
        return [c for c in self.checks if not c.passed]

    def format(self) -> str:
        """A human-readable report: one line per check, then the notes and the verdict."""
        width = max((len(c.name) for c in self.checks), default=10)
        lines = [f"mmrbd check: robot {self.robot_name!r}, {self.samples} random states, "
                 f"seed {self.seed}"]
        for c in self.checks:
            verdict = "PASS" if c.passed else "FAIL"
            lines.append(f"  [{verdict}] {c.name:<{width}}  {c.value:9.2e} ≤ {c.limit:7.1e}"
                         f"   {c.detail}")
        if self.notes:
            lines.append("notes:")
            lines += [f"  - {n}" for n in self.notes]
        n_bad = len(self.failed)
        lines.append(f"all {len(self.checks)} checks pass" if n_bad == 0
                     else f"{n_bad} of {len(self.checks)} checks FAILED: "
                          + ", ".join(c.name for c in self.failed))
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# sampling


@dataclass(frozen=True)
class _State:
    q: FloatArray
    nu: FloatArray
    v: FloatArray  # a random q̇ (not necessarily feasible), unit ∞-norm
    tau: FloatArray


def sample_configuration(robot: Robot, rng: np.random.Generator) -> FloatArray:
    """A random q (nq,) within the joint limits: uniform on finite limits, base x, y in
    [−3, 3] m, unbounded angles in [−π, π], a car-like steering angle in [−1, 1] rad."""
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    q = np.empty(robot.nq)
    for i in range(robot.nq):
        a, b = float(lo[i]), float(hi[i])
        if math.isfinite(a) and math.isfinite(b):
            q[i] = rng.uniform(a, b)
        else:
            q[i] = rng.uniform(-3.0, 3.0) if i < 2 else rng.uniform(-np.pi, np.pi)
    if robot.n_base == 4:
        q[3] = rng.uniform(-1.0, 1.0)
    return q


def _states(robot: Robot, samples: int, seed: int) -> list[_State]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(samples):
        q = sample_configuration(robot, rng)
        nu = 0.5 * rng.standard_normal(robot.n_reduced)
        v = rng.standard_normal(robot.nv)
        out.append(_State(q, nu, v / np.max(np.abs(v)), rng.standard_normal(robot.n_inputs)))
    return out


def _fd(fun: Callable[[FloatArray], FloatArray], q: FloatArray, qd: FloatArray) -> FloatArray:
    """d/dt fun(q) along q̇ by central differences (step _FD_STEP in ∞-norm)."""
    scale = float(np.max(np.abs(qd)))
    if scale == 0.0:
        return np.zeros_like(fun(q))
    h = _FD_STEP / scale
    return (fun(q + h * qd) - fun(q - h * qd)) / (2.0 * h)


def _norm(a: Any) -> float:
    return float(np.linalg.norm(a))


# --------------------------------------------------------------------------------------------
# the checks: each returns (value, detail)


def _mass_symmetric(robot: Robot, states: list[_State]) -> tuple[float, str]:
    model, data = robot.model, robot.model.createData()
    worst = 0.0
    for s in states:
        M = robot.mass_matrix(s.q)
        zero = np.zeros(robot.nv)
        g = pin.rnea(model, data, s.q, zero, zero).copy()
        cols = [pin.rnea(model, data, s.q, zero, e) - g for e in np.eye(robot.nv)]
        M_rnea = np.column_stack(cols)
        worst = max(worst, _norm(M - M.T) / _norm(M), _norm(M - M_rnea) / _norm(M))
    return worst, "robot.mass_matrix vs its transpose and RNEA columns"


def _mass_definite(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst, lam_min = 1.0, math.inf
    for s in states:
        M = robot.mass_matrix(s.q)
        lam = np.linalg.eigvalsh(0.5 * (M + M.T))
        lam_min = min(lam_min, float(lam[0]))
        worst = max(worst, float(lam[-1] / lam[0]) if lam[0] > 0 else math.inf)
    return worst, f"condition number; smallest eigenvalue {lam_min:.3g}"


def _skew(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst = 0.0
    for s in states:
        Mdot = _fd(robot.mass_matrix, s.q, s.v)
        A = Mdot - 2.0 * robot.coriolis_matrix(s.q, s.v)
        worst = max(worst, _norm(A + A.T) / _norm(robot.mass_matrix(s.q)))
    return worst, "Ṁ by central differences along a random q̇ (‖q̇‖∞ = 1)"


def _coriolis_force(robot: Robot, states: list[_State]) -> tuple[float, str]:
    model, data = robot.model, robot.model.createData()
    worst = 0.0
    for s in states:
        ref = pin.nonLinearEffects(model, data, s.q, s.v) - pin.computeGeneralizedGravity(
            model, data, s.q)
        err = robot.coriolis_matrix(s.q, s.v) @ s.v - ref
        worst = max(worst, _norm(err) / _norm(robot.mass_matrix(s.q)))
    return worst, "vs Pinocchio's nonLinearEffects − gravity (catches a transposed C)"


def _null_space(robot: Robot, states: list[_State]) -> tuple[float, str]:
    if robot.base_model.n_constraints == 0:
        return 0.0, "no constraint (holonomic base)"
    worst = 0.0
    for s in states:
        J, S = robot.constraint_jacobian(s.q), robot.null_space(s.q)
        worst = max(worst, _norm(J @ S) / (_norm(J) * _norm(S)))
    return worst, f"{robot.base_model.n_constraints} constraint(s), m = {robot.n_reduced}"


def _spans(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst = 1.0
    for s in states:
        J, S = robot.constraint_jacobian(s.q), robot.null_space(s.q)
        if S.shape != (robot.nv, robot.nv - J.shape[0]):
            return math.inf, f"S has shape {S.shape}, expected {(robot.nv, robot.nv - J.shape[0])}"
        blocks = [S / _norm(S)] + ([J.T / _norm(J)] if J.size else [])
        worst = max(worst, float(np.linalg.cond(np.hstack(blocks))))
    return worst, "S full column rank and, with Jᵀ, spanning R^nv"


def _sdot(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst = 0.0
    for s in states:
        qd = robot.velocity(s.q, s.nu)
        ref = _fd(robot.null_space, s.q, qd)
        err = robot.null_space_dot(s.q, s.nu) - ref
        worst = max(worst, _norm(err) / (_norm(robot.null_space(s.q)) * max(
            float(np.max(np.abs(qd))), 1e-300)))
    return worst, "central differences of S along q̇ = S ν"


def _kkt(robot: Robot, s: _State) -> tuple[FloatArray, FloatArray]:
    """(q̈, λ) from the constrained equations of motion, by the KKT system (module docstring)."""
    model, data = robot.model, robot.model.createData()
    q, qd = s.q, robot.velocity(s.q, s.nu)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nonLinearEffects(model, data, q, qd) + robot.spring_forces(q) \
        - robot.damping_forces(qd)
    J = robot.constraint_jacobian(q)
    k = J.shape[0]
    Jdot_qd = _fd(robot.constraint_jacobian, q, qd) @ qd
    K = np.block([[M, J.T], [J, np.zeros((k, k))]])
    rhs = np.concatenate((robot.input_matrix(q) @ s.tau - h, -Jdot_qd))
    sol = np.linalg.solve(K, rhs)
    return sol[: robot.nv], -sol[robot.nv:]


def _reduced_kkt(robot: Robot, states: list[_State]) -> tuple[float, str]:
    worst = 0.0
    for s in states:
        qdd_ref, _ = _kkt(robot, s)
        nud = _reduced.reduced_acceleration(robot, s.q, s.nu, s.tau)
        qdd = robot.null_space(s.q) @ nud + robot.null_space_dot(s.q, s.nu) @ s.nu
        M = robot.mass_matrix(s.q)
        e = qdd - qdd_ref
        err, ref = float(e @ M @ e), float(qdd_ref @ M @ qdd_ref)
        worst = max(worst, math.sqrt(max(err, 0.0) / max(ref, 1e-300)))
    return worst, "mmrbd.reduced_acceleration vs [[M, Jᵀ], [J, 0]] with Pinocchio's M, h"


def _multiplier(robot: Robot, states: list[_State]) -> tuple[float, str]:
    if robot.base_model.n_constraints == 0:
        return 0.0, "no constraint (holonomic base)"
    worst = 0.0
    for s in states:
        _, lam_ref = _kkt(robot, s)
        lam = _reduced.constraint_force(robot, s.q, s.nu, s.tau)
        worst = max(worst, _norm(lam - lam_ref) / max(_norm(lam_ref), 1e-300))
    return worst, "mmrbd.constraint_force vs the KKT multiplier"


def conservative(robot: Robot) -> Robot:
    """``robot`` with every passive joint's damping set to zero (springs kept)."""
    damped = {n: PassiveJoint(p.stiffness, p.rest, 0.0)
              for n, p in robot.passive.items() if p.damping != 0.0}
    return robot.with_passive(damped) if damped else robot


def _drift(plant: Robot, q0: FloatArray, nu0: FloatArray, duration: float,
           dt: float) -> tuple[float, float]:
    """(max_t |E(t) − E(0)| [J], max_t T(t) [J]) of an unforced run of ``plant``."""
    zero = np.zeros(plant.n_inputs)
    res = simulate(plant, lambda t, q, nu: zero, q0, nu0, duration, dt,
                   record_every=max(1, round(0.01 / dt)), progress=False)
    E: list[float] = []
    T: list[float] = []
    for q, nu in zip(res.q, res.nu):
        v = plant.velocity(q, nu)
        T.append(plant.kinetic_energy(q, v))
        E.append(plant.energy(q, v))
    return float(np.max(np.abs(np.array(E) - E[0]))), float(np.max(T))


def _energy(robot: Robot, seed: int, duration: float, dt: float) -> tuple[float, str]:
    """Relative energy drift; a run over the limit is repeated once at dt/4 (RK4's energy error
    then falls ~256×, a non-conservative model term does not), and that run is reported."""
    plant = conservative(robot)
    rng = np.random.default_rng(seed + 1)
    q0 = sample_configuration(plant, rng)
    nu0 = 0.5 * rng.standard_normal(plant.n_reduced)
    drift, t_max = _drift(plant, q0, nu0, duration, dt)
    step = dt
    if drift > LIMITS["energy conserved, unforced"] * max(t_max, 1e-300):
        step = dt / 4
        drift, t_max = _drift(plant, q0, nu0, duration, step)
    what = "damping zeroed, " if plant is not robot else ""
    return drift / max(t_max, 1e-300), (
        f"{duration:g} s at dt = {step:g} s, zero input, {what}"
        f"|ΔE| = {drift:.2e} J, max T = {t_max:.3g} J")


def _inertia_violation(robot: Robot) -> tuple[float, str]:
    worst, where = 0.0, "none"
    for name, mass, lam in _link_inertias(robot):
        bad = max(-mass, -lam[0], lam[2] - lam[0] - lam[1])
        if bad > worst:
            worst, where = bad, name
    return worst, f"kg m², worst link {where!r} (loader tolerance 1e-6 kg m²)"


# --------------------------------------------------------------------------------------------
# notes


def _link_inertias(robot: Robot) -> Iterator[tuple[str, float, FloatArray]]:
    """(link name, mass [kg], sorted principal moments [kg m²]) of the URDF links."""
    for link in robot.composed.robot.links:
        inertial = link.inertial
        if inertial is None or inertial.inertia is None:
            continue
        I3 = np.asarray(inertial.inertia, dtype=float)
        yield link.name, float(inertial.mass or 0.0), np.linalg.eigvalsh(0.5 * (I3 + I3.T))


def _notes(robot: Robot) -> list[str]:
    masses = robot.link_masses()
    notes = [f"total mass {sum(masses.values()):.4g} kg over {len(masses)} links with "
             "<inertial>",
             "link masses [kg]: " + ", ".join(f"{n} {m:.4g}" for n, m in masses.items())]
    near = []
    for name, mass, lam in _link_inertias(robot):
        if mass <= 0.0 or lam[2] <= 0.0:
            continue
        if lam[0] < 1e-3 * lam[2]:
            near.append(f"{name} (principal moments {lam[0]:.2g}, {lam[1]:.2g}, {lam[2]:.2g})")
        elif lam[0] + lam[1] - lam[2] < 1e-3 * lam[2]:
            near.append(f"{name} (I1 + I2 − I3 = {lam[0] + lam[1] - lam[2]:.2g} kg m²)")
    if near:
        notes.append("inertias near the physical limit (a rod, a plate, or a placeholder?): "
                     + "; ".join(near))
    missing = [n for n, lim in zip(robot.input_names, robot.input_limits) if not np.isfinite(lim)]
    if missing:
        notes.append(f"inputs without an effort limit (treated as unbounded): {missing}")
    if robot.passive:
        notes.append("unactuated (passive) joints: " + ", ".join(
            f"{n} (K = {p.stiffness:g}, rest = {p.rest:g}, D = {p.damping:g})"
            for n, p in robot.passive.items()))
    else:
        notes.append("unactuated joints: none")
    if robot.composed.locked_wheels:
        notes.append(f"locked wheel joints (rigid with the base, spin inertia not modelled): "
                     f"{list(robot.composed.locked_wheels)}")
    mimic = [f"{j.name} = {j.mimic.multiplier or 1.0:g} × {j.mimic.joint} + "
             f"{j.mimic.offset or 0.0:g}"
             for j in robot.composed.robot.joints if j.mimic is not None]
    if mimic:
        notes.append("mimic joints (independent coordinates in mmrbd, not enforced): "
                     + "; ".join(mimic))
    dyn = [j.name for j in robot.composed.robot.joints
           if j.type != "fixed" and j.dynamics is not None
           and ((j.dynamics.damping or 0.0) != 0.0 or (j.dynamics.friction or 0.0) != 0.0)]
    if dyn:
        notes.append(f"URDF <dynamics damping/friction> not modelled (use PassiveJoint or "
                     f"friction=): {dyn}")
    return notes


# --------------------------------------------------------------------------------------------


#: a-priori bound of each check (see the module docstring for what each value measures)
LIMITS = {
    "M symmetric, = RNEA columns": 1e-10,
    "M positive definite": 1e12,
    "Ṁ − 2C skew": 1e-6,
    "C q̇ = Coriolis force (RNEA)": 1e-9,
    "J S = 0": 1e-12,
    "S spans null(J)": 1e8,
    "Ṡ = dS/dt": 1e-6,
    "reduced ν̇ = KKT solution": 1e-8,
    "constraint force λ = KKT multiplier": 1e-7,
    "energy conserved, unforced": 1e-6,
    "link inertias physical": 1e-6,
}


def _run(name: str, fn: Callable[[], tuple[float, str]]) -> CheckResult:
    limit = LIMITS[name]
    try:
        value, detail = fn()
    except Exception as exc:  # a diagnostic: any failure to compute is a failed check
        return CheckResult(name, math.nan, limit, False,
                           f"could not be computed: {type(exc).__name__}: {exc}")
    value = float(value)
    return CheckResult(name, value, limit, bool(value <= limit), detail)


def check_robot(robot: Robot, *, samples: int = 5, seed: int = 0,
                energy_duration: float = 1.0, dt: float = 1e-3) -> CheckReport:
    """Run the physics self-checks of the module docstring on ``robot``.

    Args:
        robot: any :class:`mmrbd.Robot`.
        samples: number of random states (q, ν, q̇, τ) per check, ≥ 1.
        seed: seed of the random states (the report is deterministic).
        energy_duration: length of the unforced energy run [s].
        dt: its integration step [s].

    Returns:
        A :class:`CheckReport`; ``report.ok`` is True when every check passed.

    Raises:
        ConfigurationError: not a Robot, samples < 1, or a non-positive duration or step.
    """
    if not isinstance(robot, Robot):
        raise ConfigurationError(f"check_robot needs an mmrbd.Robot, got {type(robot).__name__}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ConfigurationError(f"samples must be an integer ≥ 1, got {samples!r}")
    for label, x in (("energy_duration", energy_duration), ("dt", dt)):
        if not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
            raise ConfigurationError(f"{label} must be finite and > 0 s, got {x!r}")
    seed = int(seed)
    states = _states(robot, int(samples), seed)
    fns: dict[str, Callable[[], tuple[float, str]]] = {
        "M symmetric, = RNEA columns": lambda: _mass_symmetric(robot, states),
        "M positive definite": lambda: _mass_definite(robot, states),
        "Ṁ − 2C skew": lambda: _skew(robot, states),
        "C q̇ = Coriolis force (RNEA)": lambda: _coriolis_force(robot, states),
        "J S = 0": lambda: _null_space(robot, states),
        "S spans null(J)": lambda: _spans(robot, states),
        "Ṡ = dS/dt": lambda: _sdot(robot, states),
        "reduced ν̇ = KKT solution": lambda: _reduced_kkt(robot, states),
        "constraint force λ = KKT multiplier": lambda: _multiplier(robot, states),
        "energy conserved, unforced": lambda: _energy(robot, seed, energy_duration, dt),
        "link inertias physical": lambda: _inertia_violation(robot),
    }
    checks = [_run(name, fn) for name, fn in fns.items()]
    return CheckReport(robot.name, checks, _notes(robot), int(samples), seed)
