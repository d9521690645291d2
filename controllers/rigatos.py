"""Rigatos et al.: flatness-based control of the four-wheel mobile manipulator with the
derivative-free Kalman filter (DKF) as disturbance observer. Equations as corrected in ERRATA.md.

The controller's model is the paper's block-diagonal one (22)-(29), in Brunovsky form with flat
outputs y = [X, Y, ψ, θ1, θ2] (θ1 from the upward vertical, θ2 relative):

    ÿ_i = F̃_i(x) + (G(x) u)_i + d_i,  u = [F_X, F_Y, T_Z, T1, T2]
    g11 = g22 = 1/(M + m1 + m2),  F̃1 = F̃2 = 0
    g33 = 1/J(θ2), J = Iz + I1 + I2 + m1 lc1² + m2 (l1 + lc2 c2)²,
        F̃3 = 2 m2 lc2 s2 (l1 + lc2 c2) θ̇2 ψ̇ / J          ((24) with the term its Lagrangian implies)
    [g44 g45; g54 g55] = D⁻¹,  [F̃4; F̃5] = −D⁻¹ (h + g)     ((25)-(29) corrected)

Control (36)-(39) with compensation (51)-(54): per channel, the virtual input
    v_i = ÿ*_i − k1 (ẏ̂_i − ẏ*_i) − k2 (ŷ_i − y*_i) − d̂_i,   u = G⁻¹ (v − F̃)
so that on the nominal model each error obeys ë + k1 ė + k2 e = 0 (poles chosen below).

DKF (43)-(50): the 20-state extended model (per channel y_i, ẏ_i, d_i, ḋ_i; d̈_i = f_di white),
ordered as the paper's z (z1..z10 = y, ẏ pairs; z11..z20 = d, ḋ pairs), exact ZOH discretisation
(A is nilpotent), the Kalman recursion fed with the measured flat outputs and the virtual inputs v
actually applied (ERRATA: ṽ holds v, not u).

The model's terms (22)-(29), u = G⁻¹ (v − F̃) and the per-step law are compiled kernels
(:func:`mmrbd._jit.jit`) on one array of parameter products; :class:`RigatosModel`'s methods
check their vectors and call the same kernels. A controller step is then three compiled calls
(the filter's correct, the law, the filter's predict): ≈ 26 → ≈ 7 µs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from mmrbd._checks import FloatArray, as_array, as_instance, as_positive, as_scalar, call_checked
from mmrbd._jit import jit
from mmrbd.errors import ConfigurationError, ControllerError, ShapeError

from .kalman import LinearKalmanFilter, discretize, discretize_noise
from .polynomials import coefficients_from_roots

__all__ = [
    "FlatSample",
    "RigatosFlatController",
    "RigatosModel",
    "extended_model",
    "recover_vehicle_inputs",
]


class FlatSample(NamedTuple):
    """Reference for the five flat outputs: y*, ẏ*, ÿ*, each (5,)."""

    y: FloatArray
    yd: FloatArray
    ydd: FloatArray


# The parameter products of (22)-(29) that do not depend on the state: indices into the float
# array of _constants (one kernel argument).
(_M2, _L1, _LC2, _I1, _I2, _M1LC1_2, _L1_2_LC2_2, _TWO_L1LC2, _LC2_2, _L1LC2, _D22, _NEG_M2L1LC2,
 _M2L1LC2, _M2LC2, _M1LC1, _NEG_G, _J0, _TWO_M2LC2, _MT) = range(19)


def _constants(p: Mapping[str, float]) -> FloatArray:
    """The products indexed above, each computed as the leading operations of its term (so
    the terms round exactly as written out); read-only."""
    m1, m2, l1, lc1, lc2, I1, I2 = (p[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2"))
    c = np.empty(19)
    c[[_M2, _L1, _LC2, _I1, _I2]] = m2, l1, lc2, I1, I2
    c[_M1LC1_2] = m1 * lc1**2
    c[_L1_2_LC2_2] = l1**2 + lc2**2
    c[_TWO_L1LC2] = 2 * l1 * lc2
    c[_LC2_2] = lc2**2
    c[_L1LC2] = l1 * lc2
    c[_D22] = m2 * lc2**2 + I2
    c[_NEG_M2L1LC2] = -m2 * l1 * lc2
    c[_M2L1LC2] = m2 * l1 * lc2
    c[_M2LC2] = m2 * lc2
    c[_M1LC1] = m1 * lc1
    c[_NEG_G] = -p["g"]
    c[_J0] = p["Iz"] + I1 + I2 + m1 * lc1**2
    c[_TWO_M2LC2] = 2 * m2 * lc2
    c[_MT] = p["M"] + m1 + m2
    c.setflags(write=False)
    return c


@jit
def _arm(c: FloatArray, th1: float, th2: float, t1d: float, t2d: float, psid: float
         ) -> tuple[float, float, float, float, float, float, float]:
    """D11, D12, D22, h1, h2, g1, g2 of (25)-(27) (corrected); c from :func:`_constants`."""
    m2, l1, lc2 = c[_M2], c[_L1], c[_LC2]
    s1, s2, c2 = math.sin(th1), math.sin(th2), math.cos(th2)
    s12 = math.sin(th1 + th2)
    # D11 = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2 c2) + I1 + I2
    d11 = c[_M1LC1_2] + m2 * (c[_L1_2_LC2_2] + c[_TWO_L1LC2] * c2) + c[_I1] + c[_I2]
    d12 = m2 * (c[_LC2_2] + c[_L1LC2] * c2) + c[_I2]  # m2 (lc2² + l1 lc2 c2) + I2
    # h1 = −m2 l1 lc2 s2 (2 θ̇1 θ̇2 + θ̇2²), h2 = m2 l1 lc2 s2 θ̇1² + m2 lc2 s2 (l1 + lc2 c2) ψ̇²
    h0 = c[_NEG_M2L1LC2] * s2 * (2 * t1d * t2d + t2d * t2d)
    h1 = c[_M2L1LC2] * s2 * (t1d * t1d) + c[_M2LC2] * s2 * (l1 + lc2 * c2) * (psid * psid)
    # g = −g [m1 lc1 s1 + m2 (l1 s1 + lc2 s12), m2 lc2 s12]
    return (d11, d12, c[_D22], h0, h1, c[_NEG_G] * (c[_M1LC1] * s1 + m2 * (l1 * s1 + lc2 * s12)),
            c[_NEG_G] * (c[_M2LC2] * s12))


@jit
def _yaw_inertia(c: FloatArray, th2: float) -> float:
    """J(θ2) of (24): Iz + I1 + I2 + m1 lc1² + m2 (l1 + lc2 cos θ2)² (it ignores θ1)."""
    r = c[_L1] + c[_LC2] * math.cos(th2)
    return c[_J0] + c[_M2] * (r * r)


@jit
def _terms(c: FloatArray, y: FloatArray, yd: FloatArray
           ) -> tuple[float, float, float, float, float, float, float]:
    """J(θ2), D11, D12, D22 and F̃'s nonzero entries F̃3, F̃4, F̃5 at (y, ẏ) (each (5,)):
    [F̃4; F̃5] = −D⁻¹ (h + g) with the 2 × 2 inverse written out."""
    psid, t1d, t2d, th2 = yd[2], yd[3], yd[4], y[4]
    J = _yaw_inertia(c, th2)
    d11, d12, d22, h0, h1, g0, g1 = _arm(c, y[3], th2, t1d, t2d, psid)
    det = d11 * d22 - d12 * d12
    s2, c2 = math.sin(th2), math.cos(th2)
    # F̃3 = 2 m2 lc2 s2 (l1 + lc2 c2) θ̇2 ψ̇ / J
    f2 = c[_TWO_M2LC2] * s2 * (c[_L1] + c[_LC2] * c2) * t2d * psid / J
    b0, b1 = h0 + g0, h1 + g1
    return J, d11, d12, d22, f2, -(d22 * b0 - d12 * b1) / det, -(d11 * b1 - d12 * b0) / det


@jit
def _inputs(c: FloatArray, y: FloatArray, yd: FloatArray, v: FloatArray, u: FloatArray) -> None:
    """u = G⁻¹ (v − F̃) (5,) with G⁻¹ = diag(M + m1 + m2, M + m1 + m2, J(θ2), D), in place."""
    J, d11, d12, d22, f2, f3, f4 = _terms(c, y, yd)
    mt, r3, r4 = c[_MT], v[3] - f3, v[4] - f4
    u[0], u[1], u[2] = mt * v[0], mt * v[1], J * (v[2] - f2)
    u[3], u[4] = d11 * r3 + d12 * r4, d12 * r3 + d22 * r4


@jit
def _flat_law(c: FloatArray, x: FloatArray, ref: FloatArray, k1: float, k2: float,
              compensate: bool, v: FloatArray, u: FloatArray) -> None:
    """The control (36)-(39) with (51)-(54) from the DKF's x̂ (20,) (paper order) and the
    reference rows ``ref`` (3, 5) = (y*, ẏ*, ÿ*): per channel
    v_i = ÿ*_i − k1 (ẏ̂_i − ẏ*_i) − k2 (ŷ_i − y*_i) − d̂_i (d̂ = 0 without compensation), then
    u = G⁻¹ (v − F̃) at (ŷ, ẏ̂); v, u (5,) in place."""
    for i in range(5):
        d = x[10 + 2 * i] if compensate else 0.0  # v − 0 = v exactly
        v[i] = ref[2, i] - k1 * (x[2 * i + 1] - ref[1, i]) - k2 * (x[2 * i] - ref[0, i]) - d
    _inputs(c, x[0:10:2], x[1:10:2], v, u)


@jit
def _drift_and_gain(c: FloatArray, y: FloatArray, yd: FloatArray, F: FloatArray,
                    G: FloatArray) -> None:
    """F̃ (5,) and G (5×5) at (y, ẏ), every entry written: G = diag(1/(M + m1 + m2),
    1/(M + m1 + m2), 1/J(θ2), D⁻¹)."""
    J, d11, d12, d22, f2, f3, f4 = _terms(c, y, yd)
    det = d11 * d22 - d12 * d12
    F[0], F[1], F[2], F[3], F[4] = 0.0, 0.0, f2, f3, f4
    G[:, :] = 0.0
    G[0, 0] = G[1, 1] = 1.0 / c[_MT]
    G[2, 2] = 1.0 / J
    G[3, 3], G[3, 4], G[4, 3], G[4, 4] = d22 / det, -d12 / det, -d12 / det, d11 / det  # D⁻¹


@jit
def _applied_input(c: FloatArray, y: FloatArray, yd: FloatArray, v: FloatArray,
                   ua: FloatArray, dv: FloatArray) -> None:
    """dv = G (u_a − u) (5,), u = G⁻¹ (v − F̃) at (y, ẏ), in place."""
    F, G, u = np.empty(5), np.empty((5, 5)), np.empty(5)
    _drift_and_gain(c, y, yd, F, G)
    _inputs(c, y, yd, v, u)
    for i in range(5):
        acc = 0.0
        for j in range(5):
            acc += G[i, j] * (ua[j] - u[j])
        dv[i] = acc


def _vector(name: str, value: FloatArray) -> FloatArray:
    """``value`` as a float (5,) array (one per flat output), or ShapeError."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (5,):
        raise ShapeError(f"{name} (one per flat output X, Y, ψ, θ1, θ2)", (5,), arr.shape)
    return arr


class RigatosModel:
    """The paper's (corrected) model in Brunovsky form; ``p`` uses the paper's symbols
    (M, Iz, m1, l1, lc1, I1, m2, l2, lc2, I2, g)."""

    #: the paper's symbols the model needs
    SYMBOLS = ("M", "Iz", "m1", "l1", "lc1", "I1", "m2", "l2", "lc2", "I2", "g")

    def __init__(self, p: Mapping[str, float]) -> None:
        as_instance("params", p, Mapping, f"a dict of the paper's symbols {self.SYMBOLS}")
        missing = [k for k in self.SYMBOLS if k not in p]
        if missing:
            raise ConfigurationError(f"params lacks {missing}; the Rigatos model needs "
                                     f"{list(self.SYMBOLS)}")
        for k in self.SYMBOLS:
            as_scalar(f"params[{k!r}]", p[k])
        self._p = dict(p)
        self._c = _constants(self._p)

    @property
    def p(self) -> Mapping[str, float]:
        """The parameters (read-only: the model's constants are derived from them once)."""
        return MappingProxyType(self._p)

    @property
    def constants(self) -> FloatArray:
        """The parameter products the compiled terms take (19,), read-only."""
        return self._c

    def arm_terms(self, th: FloatArray, thd: FloatArray, psid: float
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """D (2×2), h (2,), g (2,) of (25)-(27), corrected."""
        d11, d12, d22, h0, h1, g0, g1 = _arm(self._c, float(th[0]), float(th[1]),
                                             float(thd[0]), float(thd[1]), float(psid))
        return np.array([[d11, d12], [d12, d22]]), np.array([h0, h1]), np.array([g0, g1])

    def yaw_inertia(self, th2: float) -> float:
        """J(θ2) of (24): the paper's yaw inertia (it ignores θ1)."""
        return float(_yaw_inertia(self._c, float(th2)))

    def drift_and_gain(self, y: FloatArray, yd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """F̃ (5,) and G (5×5) at flat outputs y and rates ẏ."""
        F, G = np.empty(5), np.empty((5, 5))
        _drift_and_gain(self._c, _vector("y", y), _vector("yd", yd), F, G)
        return F, G

    def inputs(self, y: FloatArray, yd: FloatArray, v: FloatArray) -> FloatArray:
        """u = G⁻¹ (v − F̃) (5,) (Rigatos (36)-(39)) with the block structure of G:
        G⁻¹ = diag(M + m1 + m2, M + m1 + m2, J(θ2), D), no 5 × 5 solve."""
        u = np.empty(5)
        _inputs(self._c, _vector("y", y), _vector("yd", yd), _vector("v", v), u)
        return u


def extended_model() -> tuple[FloatArray, FloatArray, FloatArray]:
    """A (20×20), B (20×10), C (5×20) of (44), in the paper's state order (ERRATA.md).

    z = [y1, ẏ1, …, y5, ẏ5, d1, ḋ1, …, d5, ḋ5]; inputs ṽ = [v1..v5, f_d1..f_d5]; z_m = y.
    """
    A = np.zeros((20, 20))
    B = np.zeros((20, 10))
    C = np.zeros((5, 20))
    for i in range(5):
        A[2 * i, 2 * i + 1] = 1.0            # ẏ_i
        A[2 * i + 1, 10 + 2 * i] = 1.0       # ÿ_i = v_i + d_i
        A[10 + 2 * i, 10 + 2 * i + 1] = 1.0  # ḋ_i
        B[2 * i + 1, i] = 1.0
        B[10 + 2 * i + 1, 5 + i] = 1.0       # d̈_i = f_di
        C[i, 2 * i] = 1.0
    return A, B, C


def recover_vehicle_inputs(FX: float, FY: float, TZ: float, psi: float, L_bar: float,
                           sin_min: float = 0.05) -> dict[str, float]:
    """Vehicle inputs (propulsion F, steering θ, brake F_b) from (F_X, F_Y, T_Z).

    Printed (55): F_X = F cos(ψ−θ) − F_b cos ψ, F_Y = F sin(ψ−θ) − F_b sin ψ,
    T_Z = F sin(ψ−θ) L̄. Inverted: F sin(ψ−θ) = T_Z/L̄, F_b = (T_Z/L̄ − F_Y)/sin ψ (singular at
    sin ψ = 0), F cos(ψ−θ) = F_X + F_b cos ψ. Feasible when |sin ψ| ≥ sin_min and F_b ≥ 0.

    Rotation-invariant form (ERRATA): in the body frame f = R(ψ)ᵀ [F_X, F_Y], propulsion at
    steering angle θ and the brake give f_x = F cos θ − F_b, f_y = −F sin θ, T_Z = −F L̄ sin θ
    = L̄ f_y: a rank-2 map, so only commands with T_Z = L̄ f_y are realisable; ``residual`` is
    |T_Z − L̄ f_y| [N m].
    """
    s, c = math.sin(psi), math.cos(psi)
    out: dict[str, float] = {}
    singular = abs(s) < sin_min
    if singular:
        out.update(F=math.nan, steer=math.nan, brake=math.nan)
    else:
        brake = (TZ / L_bar - FY) / s
        a, b = FX + brake * c, TZ / L_bar
        out.update(F=math.hypot(a, b), steer=psi - math.atan2(b, a), brake=brake)
    out["singular"] = float(singular)
    out["feasible"] = float((not singular) and out["brake"] >= 0.0)
    fy_body = -s * FX + c * FY
    out["residual"] = abs(TZ - L_bar * fy_body)
    return out


class RigatosFlatController:
    """Flatness-based controller (36)-(39) + DKF disturbance observer (43)-(54).

    Args:
        params: the paper's symbols (the nominal model), e.g. ``robot.params``.
        reference: ``ref(t) -> FlatSample``.
        dt: control period T [s] (the filter is discretised for it).
        poles: the two roots of each channel's error polynomial s² + k1 s + k2 (default −3, −4
            rad/s: errors settle in about 2 s, well inside the 5 s transient allowed, while the
            noise-driven input jitter stays moderate; the filter's disturbance channels are
            several times faster).
        compensate: subtract d̂ ((51)-(54)); False gives the uncompensated controller (36)-(39).
        meas_std: standard deviation of the measured outputs (5,) [m, m, rad, rad, rad] (R).
        dist_intensity: intensity of the white f_d = d̈ per channel (5,) (Q of the disturbance
            states) [(m/s⁴)² s or (rad/s⁴)² s]. Default [10, 10, 10, 3e3, 1e4]: the base's
            effective disturbances are small (≈ 0.3 m/s²), the arm's large (≈ 3 and 15 rad/s²,
            mostly the couplings the paper's model neglects), so the arm channels get the
            faster estimators.
        accel_intensity: small intensity on the ẏ states (model error in the chains) (5,).
    """

    def __init__(self, params: Mapping[str, float], reference: Callable[[float], FlatSample],
                 dt: float, poles: tuple[float, float] = (-3.0, -4.0), compensate: bool = True,
                 meas_std: FloatArray | None = None, dist_intensity: FloatArray | None = None,
                 accel_intensity: FloatArray | None = None) -> None:
        dt = as_positive("dt", dt)
        as_array("poles", poles, (2,))
        as_instance("compensate", compensate, (bool, np.bool_), "True or False")
        for name, val in (("meas_std", meas_std), ("dist_intensity", dist_intensity),
                          ("accel_intensity", accel_intensity)):
            if val is not None and np.any(as_array(name, val, (5,)) < 0):
                raise ConfigurationError(f"{name} must be ≥ 0, got {val!r}")
        if meas_std is not None and not np.all(np.asarray(meas_std, float) > 0):
            raise ConfigurationError(f"meas_std must be > 0 (R must be invertible), got "
                                     f"{meas_std!r}")
        call_checked("reference", reference, (0.0,), {"y": (5,), "yd": (5,), "ydd": (5,)})
        self.model = RigatosModel(params)
        self.reference = reference
        self.dt = float(dt)
        c = coefficients_from_roots(list(poles))
        self.k1, self.k2 = float(c[0]), float(c[1])
        self.compensate = bool(compensate)
        self.meas_std = (np.array([5e-4, 5e-4, 5e-4, 5e-4, 5e-4]) if meas_std is None
                         else np.asarray(meas_std, float))
        self.dist_intensity = (np.array([10.0, 10.0, 10.0, 3e3, 1e4]) if dist_intensity is None
                               else np.asarray(dist_intensity, float))
        self.accel_intensity = (np.full(5, 1e-2) if accel_intensity is None
                                else np.asarray(accel_intensity, float))
        A, B, C = extended_model()
        self.A_c, self.B_c, self.C_c = A, B, C
        Ad, Bd = discretize(A, B[:, :5], self.dt)
        Qc = np.zeros((20, 20))
        for i in range(5):
            Qc[2 * i + 1, 2 * i + 1] = self.accel_intensity[i]
            Qc[11 + 2 * i, 11 + 2 * i] = self.dist_intensity[i]
        Qd = discretize_noise(A, Qc, self.dt)
        R = np.diag(self.meas_std**2)
        self.kf = LinearKalmanFilter(Ad, Bd, C, Qd, R)
        self.reset()

    @property
    def channel_poles(self) -> FloatArray:
        """Roots of s² + k1 s + k2 (each channel's closed loop on the nominal model)."""
        return np.asarray(np.roots([1.0, self.k1, self.k2]).real, dtype=float)

    def reset(self) -> None:
        self._started = False
        self._xh: FloatArray | None = None  # the posterior x̂ of the last call (never written)
        self._v = np.zeros(5)
        self._v_applied: FloatArray | None = None

    def _reference(self, t: float) -> FloatArray:
        """The reference at t as rows (y*, ẏ*, ÿ*) (3, 5), or ControllerError."""
        sample = self.reference(t)
        try:
            ref = np.asarray(sample, dtype=float)
        except (TypeError, ValueError):
            ref = None
        if ref is None or ref.shape != (3, 5):
            raise ControllerError(f"reference({t!r}) must return a FlatSample of three (5,) "
                                  f"arrays (y*, ẏ*, ÿ*), got {sample!r}", t, "reference")
        return ref

    def __call__(self, t: float, q: FloatArray, nu: FloatArray) -> FloatArray:
        z = np.asarray(q[:5], dtype=float)  # measured flat outputs (no velocities)
        kf = self.kf
        if not self._started:
            x0 = np.zeros(20)
            x0[0:10:2] = z
            P0 = np.diag(np.r_[np.tile([self.meas_std.max() ** 2, 1.0], 5), np.full(10, 10.0)])
            kf.x, kf.P = x0, P0
            self._started = True
        xh = kf.correct(z)  # a new array each step, never written to: the log keeps views
        v, u = np.empty(5), np.empty(5)
        _flat_law(self.model.constants, xh, self._reference(t), self.k1, self.k2,
                  self.compensate, v, u)
        kf.predict(v)
        self._xh, self._v, self._v_applied = xh, v, None
        return u

    def input_applied(self, u_applied: FloatArray) -> None:
        """Tell the filter the inputs the plant actually received (e.g. what a vehicle's wheels
        could realise of u, :class:`mmrbd.vehicle.WheelAllocation`), after ``__call__``.

        ERRATA (44): ṽ holds the virtual input actually applied. With u_a ≠ u the applied one is
        v_a = v + G(ŷ) (u_a − u) (G of (22)-(29) at the estimate used by the call), and since the
        prediction is linear in ṽ the last one is corrected by x̂⁻ += B_d (v_a − v): the filter
        then estimates the true disturbance instead of the allocation deficit (no wind-up)."""
        xh = self._xh
        if xh is None:
            raise ConfigurationError("input_applied() follows a call of the controller")
        ua = as_array("u_applied", u_applied, (5,))
        dv = np.empty(5)
        _applied_input(self.model.constants, xh[0:10:2], xh[1:10:2], self._v, ua, dv)
        self.kf.x = self.kf.x + self.kf.B @ dv
        self._v_applied = self._v + dv

    def log(self) -> dict[str, FloatArray]:
        xh = self._xh
        if xh is None:
            return {}
        out = {"d_hat": xh[10:20:2], "v": self._v, "y_hat": xh[0:10:2], "yd_hat": xh[1:10:2]}
        if self._v_applied is not None:
            out["v_applied"] = self._v_applied
        return out
