"""Controllers that work on any arm out of the box: default gains from the robot's own inertia,
robust bounds in physical terms, and :func:`build_controller`.

Gain rules (T the control period [s]; M̄ = SᵀMS the reduced mass matrix, M2 = ΩᵀMΩ the
chained one (:func:`~mmrbd.controllers.dongxu.chained_dynamics`), both at the start q0, ν = 0):

* **Sampled-loop number** of a velocity gain K (m, m) [N m s/rad | N s/m] on inertia M:
  ``σ = T λmax(K, M)/2`` (generalised eigenvalue). Held over T, M ė = −K e is forward Euler,
  stable for σ < 1; every rule keeps σ ≤ ``loop_budget`` (default 0.2), well below 1, and the
  Dong–Xu guard keeps Kp plus the robust terms below 1/``sampling_margin``.
* **Computed torque** (gains at the acceleration level, the model's M̄ multiplies them): every
  arm joint gets the poles of s² + 2ζω s + ω²: kp = ω² [1/s²], kd = 2ζω [1/s] (ζ = 1: critical
  damping), ω = ``bandwidth`` [rad/s]. As a velocity gain on M̄ this is K = kd M̄, whose σ is
  T kd/2: ω is lowered to keep it ≤ ``loop_budget``. The base's look-ahead point (differential
  drive) or (x, y, θ) (holonomic) gets ω_b = ``base_bandwidth``, lowered where its stiffness
  on the base's apparent mass, m_a ω_b² [N/m], would ask more than half the wheels' force
  limit for a 0.1 m error (m_a = M̄_vv, the force limit Σ|B̄_v,k| τ_max,k).
* **Dong–Xu** (:class:`~mmrbd.controllers.dongxu.DongXuRobust`): the arm is the cascade
  ė_II = −K_II e_II + ũ_II, M2 ũ̇ = −Kp ũ + …: K_II = ω [1/s] and Kp_i = r / (M2⁻¹)_ii
  [N m s/rad | N s/m], r = ``inner_rate`` [1/s] (the inner loop, r ≫ ω). 1/(M2⁻¹)_ii is the
  inertia axis i shows when the other axes move freely (≤ M2_ii, equal for a decoupled axis),
  so r ≤ λmax(Kp, M2) ≤ m r (trace bound); r M2_ii would not be bounded so on the chained base,
  whose (u1, u2) block is strongly coupled (u2 = v − z2 ω). Kp is then scaled down uniformly
  until σ(Kp, M2) ≤ ``loop_budget``. The base's chain (s = 3, z1 = θ, about the reference's
  osculating centre at t = 0, :func:`osculating_centre`): the (e1, p) loop s² + μ2 s + μ1 gets
  a double root at −ω_h (μ1 = ω_h², μ2 = 2ω_h, ω_h = ``heading_bandwidth``), the (e2, e3) loop
  s² + μ3 s + k1 ω*² (ω* = |u1*(0)|, the reference's heading rate) a double root at −ω_b
  (μ3 = 2ω_b, k1 = ω_b²/ω*², ω_b = ``base_bandwidth``). With the cascade at K_II = r = ω
  (the double root −ω), its static error under a force error ΔG is ΔG/(M ω²), that of
  computed torque at the same ω: the robust terms act on top.

Robust bounds (a priori, never from the plant): ``rho_fraction`` f_l bounds each link's
parameter error by a fraction of its own nominal 10-vector, ‖Δa_l‖ ≤ f_l ‖a0_l‖ (the vector in
the frame of the joint that carries the link, :func:`link_parameters`); links merged into one
body add up (‖Δa_k‖ ≤ Σ_l f_l ‖a0_l‖). ``c1`` [N | N m] and ``c2`` [N s/m | N m s/rad] bound
friction plus disturbance on each coordinate, |F_j + D_j| ≤ c1_j + c2_j |q̇_j|.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.linalg import eigh

from mmrbd._checks import FloatArray
from mmrbd.bases import DifferentialDrive, Holonomic
from mmrbd.errors import ConfigurationError, ModelError, UnknownNameError
from mmrbd.regressor import inertial_bodies, link_bodies
from mmrbd.robot import Robot

from .chained import ChainedForm, ThetaChain
from .references import RefSample

__all__ = ["ComputedTorqueGains", "bandwidth_kp", "build_controller", "computed_torque_gains",
           "controller_options", "describe_options", "dongxu_gains", "friction_bounds",
           "link_parameters", "osculating_centre", "reference_heading_rate", "rho_bodies",
           "sampled_loop_number"]

Reference = Callable[[float], RefSample]
#: the wheels' force limit may be asked at most this share for a BASE_ERROR_SCALE error
BASE_FORCE_SHARE, BASE_ERROR_SCALE = 0.5, 0.1


# ------------------------------------------------------------------------------ rules
def sampled_loop_number(K: FloatArray, M: FloatArray, period: float) -> float:
    """σ = T λmax(K, M)/2 of the velocity gain K (m, m) on the inertia M (m, m) held over
    ``period`` T [s]: the held loop M ė = −K e is stable for σ < 1."""
    return float(period * eigh(K, M, eigvals_only=True)[-1] / 2.0)


def _within_budget(K: FloatArray, M: FloatArray, period: float, budget: float) -> float:
    """The factor s ≤ 1 with σ(s K, M) ≤ budget (σ is linear in K)."""
    sigma = sampled_loop_number(np.diag(K), M, period)
    return 1.0 if sigma <= budget else budget / sigma


def bandwidth_kp(robot: Robot, chain: Any, q0: np.ndarray, kp_max: float = 25.0,
                 bandwidth: float = 100.0) -> np.ndarray:
    """Per-axis Kp = min(kp_max, bandwidth × M2_ii(q0)) [N m s/rad | N s/m …]: one loop rate
    Kp/M2 ≈ 100/s on the light axes instead of, with a uniform Kp = 25, 400/s on the Dong–Xu
    wrist (M2 ≈ 0.06 kg m²) or 3400/s on the Panda's (≈ 0.007): those loops leave a 1 kHz
    sample no room for the robust terms (T λmax(Kp, M2)/2 reaches 0.5 on the Dong–Xu arm).
    (The paper scenarios' rule; :func:`dongxu_gains` is the general one, without kp_max.)"""
    from .dongxu import chained_dynamics

    M2 = chained_dynamics(robot, chain, q0, np.zeros(robot.n_reduced))[0]
    return np.asarray(np.minimum(kp_max, bandwidth * np.diag(M2)))


@dataclass(frozen=True)
class ComputedTorqueGains:
    """kp [1/s²], kd [1/s] per error channel (base, then arm joints) and the look-ahead L [m]."""

    kp: FloatArray
    kd: FloatArray
    lookahead: float


def _base_force_limit(robot: Robot, q0: FloatArray, axis: int) -> float:
    """The largest generalised force Σ_k |B̄_ak| τ_max,k the inputs can put on reduced axis
    ``axis`` [N | N m] (∞ without effort limits)."""
    B = robot.reduced(q0, np.zeros(robot.n_reduced)).B
    lim = np.asarray(robot.input_limits, float)
    return float(np.abs(B[axis]) @ lim) if np.all(np.isfinite(lim[B[axis] != 0])) else math.inf


def computed_torque_gains(robot: Robot, q0: FloatArray, control_period: float, *,
                          bandwidth: float = 15.0, base_bandwidth: float = 2.0,
                          damping: float = 1.0, loop_budget: float = 0.2,
                          lookahead: float | None = None) -> ComputedTorqueGains:
    """The computed-torque rule of the module docstring. ``lookahead`` default: the
    differential drive's half track b (a length of the base's own size)."""
    base = robot.base_model
    red = robot.reduced(q0, np.zeros(robot.n_reduced))
    M = red.M
    # σ(kd M̄, M̄) = T kd / 2 ≤ budget  ⇒  ω ≤ budget / (ζ T)
    w_max = loop_budget / (damping * control_period)
    w = min(bandwidth, w_max)
    if isinstance(base, DifferentialDrive):
        base_axes = [0]  # the look-ahead point's force comes through v
        nb = 2
        L = float(base.half_track) if lookahead is None else float(lookahead)
    elif isinstance(base, Holonomic):
        base_axes, nb, L = [0, 1], 3, 0.2 if lookahead is None else float(lookahead)
    else:
        raise ModelError(f"computed torque supports DifferentialDrive and Holonomic bases, got "
                         f"{base!r}")
    wb = min(base_bandwidth, w_max)
    for a in base_axes:
        f_max = _base_force_limit(robot, q0, a)
        wb = min(wb, math.sqrt(BASE_FORCE_SHARE * f_max / (M[a, a] * BASE_ERROR_SCALE)))
    n_arm = len(robot.arm_joint_names)
    om = np.concatenate((np.full(nb, wb), np.full(n_arm, w)))
    return ComputedTorqueGains(kp=om**2, kd=2.0 * damping * om, lookahead=L)


def reference_heading_rate(chain: ChainedForm, reference: Reference, t0: float = 0.0) -> float:
    """ω* = |u1*(t0)| [rad/s] of the reference in the chain (z1 = θ: the heading rate)."""
    s = reference(t0)
    return abs(float(chain.reference(s.q[:3], s.nu[:2], s.nudot[:2])[1][0]))


def osculating_centre(reference: Reference, t0: float = 0.0) -> tuple[float, float]:
    """Centre [m] of the reference path's osculating circle at t0, p* + (v*/ω*) n (n the left
    normal of the heading): for a circle, its centre. The z1 = θ chain taken about it keeps
    z2* = ±R, z3* = 0 and M2 constant along a circle (ThetaChain: about a point the reference
    stays close to)."""
    s = reference(t0)
    v, w, th = float(s.nu[0]), float(s.nu[1]), float(s.q[2])
    if abs(w) < 1e-9:
        raise ConfigurationError("the reference does not turn at t = 0 (ω* = 0): give the "
                                 "controller option chain_origin = (x0, y0) [m]")
    r = v / w
    return float(s.q[0] - r * math.sin(th)), float(s.q[1] + r * math.cos(th))


def dongxu_gains(robot: Robot, chain: ChainedForm, reference: Reference, q0: FloatArray,
                 control_period: float, *, bandwidth: float = 10.0, inner_rate: float = 100.0,
                 base_bandwidth: float = 1.0, heading_bandwidth: float = 2.0,
                 loop_budget: float = 0.2) -> Any:
    """:class:`~mmrbd.controllers.dongxu.DongXuGains` by the Dong–Xu rule of the module
    docstring."""
    from .dongxu import DongXuGains, chained_dynamics

    w_star = reference_heading_rate(chain, reference)
    if w_star < 1e-6:
        raise ConfigurationError(
            f"the reference's heading rate ω* = {w_star:.3g} rad/s: the z1 = θ chain needs "
            f"ω* ≠ 0 (k1 = ω_b²/ω*²); give mu = (μ1, μ2, μ3, k1) explicitly or a turning path")
    M2 = chained_dynamics(robot, chain, q0, np.zeros(robot.n_reduced))[0]
    # Kp_i = r / (M2⁻¹)_ii: r times the inertia axis i shows when the others are free
    kp = inner_rate / np.diag(np.linalg.inv(M2))
    kp = kp * _within_budget(kp, M2, control_period, loop_budget)
    wh, wb = heading_bandwidth, base_bandwidth
    return DongXuGains(mu1=wh**2, mu2=2.0 * wh, mu3=2.0 * wb, k1=wb**2 / w_star**2,
                       K_II=bandwidth, Kp=kp)


# ------------------------------------------------------------------------------ bounds
def link_parameters(robot: Robot) -> dict[str, FloatArray]:
    """{link name: its own 10-vector a_l (10,)} in the frame of the joint whose body carries it
    (Pinocchio's order, :data:`mmrbd.regressor.PARAMETER_NAMES`); only links with mass. The
    a_l of the links carried by one body add up to that body's vector."""
    links = {link.name: link for link in robot.composed.robot.links}
    out: dict[str, FloatArray] = {}
    for f in robot.model.frames:
        link = links.get(str(f.name))
        if f.type != pin.FrameType.BODY or link is None or link.inertial is None:
            continue
        m = float(link.inertial.mass or 0.0)
        if m <= 0.0:
            continue
        o = np.eye(4) if link.inertial.origin is None else np.asarray(link.inertial.origin)
        R = f.placement.rotation @ o[:3, :3]
        c = f.placement.translation + f.placement.rotation @ o[:3, 3]
        inertia = np.asarray(link.inertial.inertia, float)
        out[str(f.name)] = np.asarray(pin.Inertia(m, c, R @ inertia @ R.T).toDynamicParameters())
    return out


def _per_name(value: float | Mapping[str, float], names: Sequence[str], what: str,
              default: float) -> dict[str, float]:
    """{name: value} from a scalar or a mapping with an optional "default" entry."""
    if isinstance(value, Mapping):
        for k in value:
            if k != "default" and k not in names:
                raise UnknownNameError(what, k, [*names, "default"])
        base = float(value.get("default", default))
        out = {n: float(value.get(n, base)) for n in names}
    else:
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{what} values must be numbers or a mapping "
                                     f"{{name: number}}, got {value!r}") from None
        out = dict.fromkeys(names, v)
    bad = {k: v for k, v in out.items() if not (math.isfinite(v) and v >= 0)}
    if bad:
        raise ConfigurationError(f"{what} values must be finite and ≥ 0, got {bad}")
    return out


def rho_bodies(robot: Robot, rho_fraction: float | Mapping[str, float]) -> dict[str, float]:
    """{link name: ρ_l = f_l ‖a0_l‖} for :class:`DongXuRobust`'s ``rho_bodies`` (it adds the
    links of one body). ``rho_fraction``: one f for every link, or {link: f, "default": f}."""
    a = link_parameters(robot)
    f = _per_name(rho_fraction, list(link_bodies(robot)), "link", 0.2)
    carried = link_bodies(robot)
    inertial = set(inertial_bodies(robot))
    return {n: f[n] * float(np.linalg.norm(v)) for n, v in a.items()
            if f[n] > 0 and carried[n] in inertial}


def friction_bounds(robot: Robot, c: float | Mapping[str, float]) -> FloatArray:
    """(nv,) per-coordinate coefficient from one value or {coordinate name: value, "default"}
    (names: ``robot.velocity_names``)."""
    d = _per_name(c, list(robot.velocity_names), "coordinate", 0.0)
    return np.array([d[n] for n in robot.velocity_names])


# ------------------------------------------------------------------------------ factory
#: option → (default, unit and meaning); ``None`` default: derived from the robot
_COMMON: dict[str, tuple[Any, str]] = {
    "bandwidth": (None, "arm joint loop ω [rad/s] (computed torque 15, Dong–Xu 10)"),
    "base_bandwidth": (None, "base loop ω_b [rad/s] (computed torque 2, Dong–Xu 1)"),
    "kp_scale": (1.0, "multiplies the derived Kp (computed torque: kp, and kd by √scale)"),
    "loop_budget": (0.2, "cap on T λmax(K, M)/2 for the derived gains"),
    "kp": (None, "explicit Kp: scalar or one per error channel (replaces the rule)"),
}
_CT: dict[str, tuple[Any, str]] = {
    **_COMMON,
    "kd": (None, "explicit kd [1/s]: scalar or one per error channel"),
    "damping": (1.0, "ζ of s² + 2ζω s + ω² (1: critical)"),
    "lookahead": (None, "look-ahead L [m] of the differential drive (default: half track)"),
}
_DX: dict[str, tuple[Any, str]] = {
    **_COMMON,
    "inner_rate": (100.0, "Kp_i = inner_rate × M2_ii(q0) [1/s]"),
    "heading_bandwidth": (2.0, "ω_h [rad/s] of the (e1, p) loop: μ1 = ω_h², μ2 = 2ω_h"),
    "k_ii": (None, "explicit K_II [1/s] (default: bandwidth)"),
    "mu": (None, "explicit (μ1, μ2, μ3, k1)"),
    "rho_fraction": (0.2, "‖Δa_l‖ ≤ f ‖a0_l‖: one f, or {link: f, 'default': f}"),
    "c1": (0.0, "|F_j + D_j| ≤ c1_j + c2_j |q̇_j|: c1 [N | N m], one or {coordinate: c1}"),
    "c2": (0.0, "c2 [N s/m | N m s/rad], one or {coordinate: c2}"),
    "delta0": (1.0, "δ(t) = δ0 e^{−α t} [same units as the robust terms' argument]"),
    "delta_rate": (0.5, "α [1/s] of δ(t)"),
    "delta_floor": (5e-4, "floor of δ(t)"),
    "sampling_margin": (1.25, "the guard keeps T λmax(Kp + G/δ, M2)/2 ≤ 1/margin"),
    "chain_origin": (None, "(x0, y0) [m] of the z1 = θ chain (default: the reference at t=0)"),
}
_OPTIONS = {"computed-torque": _CT, "dongxu": _DX}


def controller_options(kind: str) -> tuple[str, ...]:
    """The option keys :func:`build_controller` accepts for ``kind``."""
    return tuple(_spec(kind))


def describe_options(kind: str) -> dict[str, str]:
    """{option: unit and meaning (default)} for ``kind`` (for documentation and errors)."""
    return {k: f"{doc} (default {d!r})" if d is not None else doc
            for k, (d, doc) in _spec(kind).items()}


def _spec(kind: str) -> dict[str, tuple[Any, str]]:
    if kind not in _OPTIONS:
        raise UnknownNameError("controller kind", kind, list(_OPTIONS))
    return _OPTIONS[kind]


def _positive(opts: Mapping[str, Any], key: str) -> float:
    v = opts[key]
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ConfigurationError(f"controller option {key!r} must be a number, got {v!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ConfigurationError(f"controller option {key!r} must be finite and > 0, got {v!r}")
    return x


def _vector(opts: Mapping[str, Any], key: str, n: int) -> FloatArray | None:
    v = opts[key]
    if v is None:
        return None
    try:
        arr = np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise ConfigurationError(f"controller option {key!r} must be a number or {n} numbers, "
                                 f"got {v!r}") from None
    if not (np.all(np.isfinite(arr)) and np.all(arr >= 0)):
        raise ConfigurationError(f"controller option {key!r} must be finite and ≥ 0, got {v!r}")
    return arr


def _resolve(kind: str, options: Mapping[str, Any] | None) -> dict[str, Any]:
    spec = _spec(kind)
    opts = dict(options or {})
    for k in opts:
        if k not in spec:
            raise UnknownNameError(f"{kind} controller option", k, spec)
    out = {k: d for k, (d, _) in spec.items()}
    out.update(opts)
    out["bandwidth"] = out["bandwidth"] or (15.0 if kind == "computed-torque" else 10.0)
    out["base_bandwidth"] = out["base_bandwidth"] or (2.0 if kind == "computed-torque" else 1.0)
    for k in ("bandwidth", "base_bandwidth", "kp_scale", "loop_budget"):
        out[k] = _positive(out, k)
    return out


def build_controller(kind: str, robot: Robot, reference: Reference, *, control_period: float,
                     q0: Any, options: Mapping[str, Any] | None = None) -> Any:
    """A controller for ``robot`` (the controller's nominal model) tracking ``reference``.

    Args:
        kind: "dongxu" (:class:`DongXuRobust`, split form; differential drive) or
            "computed-torque" (:class:`ComputedTorque`; differential drive or holonomic).
        reference: ``ref(t) -> RefSample``, feasible for the base.
        control_period: T [s], the sample time the controller will run at (the gain caps
            and the Dong–Xu guard use it).
        q0: (nq,) the start configuration (the mass matrices of the rules are taken there).
        options: keys of :func:`controller_options` (``describe_options`` gives units);
            gains not given are derived from the robot by the rules of this module.

    Raises:
        UnknownNameError: an unknown kind, option, link or coordinate name (valid listed).
        ConfigurationError: an option value of the wrong type or range.
        ModelError: a base the controller does not support.
    """
    opts = _resolve(kind, options)
    T = _positive({"control_period": control_period}, "control_period")
    q0 = robot.check_q(q0)
    if kind == "computed-torque":
        return _computed_torque(robot, reference, T, q0, opts)
    return _dongxu(robot, reference, T, q0, opts)


def _computed_torque(robot: Robot, reference: Reference, T: float, q0: FloatArray,
                     opts: dict[str, Any]) -> Any:
    from .computed_torque import ComputedTorque

    L = None if opts["lookahead"] is None else _positive(opts, "lookahead")
    g = computed_torque_gains(robot, q0, T, bandwidth=opts["bandwidth"],
                              base_bandwidth=opts["base_bandwidth"],
                              damping=_positive(opts, "damping"),
                              loop_budget=opts["loop_budget"], lookahead=L)
    n = g.kp.size
    s = opts["kp_scale"]
    kp = _vector(opts, "kp", n)
    kd = _vector(opts, "kd", n)
    return ComputedTorque(robot, reference, kp=(g.kp if kp is None else kp) * s,
                          kd=(g.kd if kd is None else kd) * math.sqrt(s),
                          lookahead=g.lookahead)


def _chain_origin(opts: dict[str, Any], reference: Reference) -> tuple[float, float]:
    o = opts["chain_origin"]
    if o is None:
        return osculating_centre(reference)
    try:
        x0, y0 = (float(v) for v in o)
    except (TypeError, ValueError):
        raise ConfigurationError(f"controller option 'chain_origin' must be (x0, y0) [m], got "
                                 f"{o!r}") from None
    return x0, y0


def _dongxu(robot: Robot, reference: Reference, T: float, q0: FloatArray,
            opts: dict[str, Any]) -> Any:
    from .dongxu import DongXuGains, DongXuRobust, RobustnessBound

    if not isinstance(robot.base_model, DifferentialDrive):
        raise ModelError(f"the dongxu controller needs a differential-drive base, got "
                         f"{robot.base_model!r}; use kind 'computed-torque'")
    chain = ThetaChain(origin=_chain_origin(opts, reference))
    g = dongxu_gains(robot, chain, reference, q0, T, bandwidth=opts["bandwidth"],
                     inner_rate=_positive(opts, "inner_rate"),
                     base_bandwidth=opts["base_bandwidth"],
                     heading_bandwidth=_positive(opts, "heading_bandwidth"),
                     loop_budget=opts["loop_budget"])
    kp = _vector(opts, "kp", robot.n_reduced)
    k_ii = _vector(opts, "k_ii", robot.nv - 3)
    mu = opts["mu"]
    if mu is not None:
        m = _vector(opts, "mu", 4)
        if m is None or np.ndim(mu) != 1 or not np.all(m > 0):
            raise ConfigurationError(f"controller option 'mu' must be (μ1, μ2, μ3, k1), all "
                                     f"> 0, got {mu!r}")
        mu1, mu2, mu3, k1 = (float(x) for x in m)
    else:
        mu1, mu2, mu3, k1 = g.mu1, g.mu2, g.mu3, g.k1
    gains = DongXuGains(mu1=mu1, mu2=mu2, mu3=mu3, k1=k1,
                        K_II=g.K_II if k_ii is None else k_ii,
                        Kp=(np.asarray(g.Kp) if kp is None else kp) * opts["kp_scale"])
    delta = RobustnessBound(delta0=_positive(opts, "delta0"),
                            alpha=_positive(opts, "delta_rate"), kind="exp",
                            floor=float(_vector(opts, "delta_floor", 1)[0]))  # type: ignore[index]
    return DongXuRobust(robot, reference, T, chain=chain, delta=delta, gains=gains,
                        sampling_margin=float(_vector(opts, "sampling_margin", 1)[0]),  # type: ignore[index]
                        form="split", rho_bodies=rho_bodies(robot, opts["rho_fraction"]),
                        c1=friction_bounds(robot, opts["c1"]),
                        c2=friction_bounds(robot, opts["c2"]))
