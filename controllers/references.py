"""Reference trajectories q*(t), ν*(t), ν̇*(t) that satisfy the base's constraint.

A reference is a callable ``ref(t) -> RefSample`` with ``q`` (nq,), ``nu`` (m,), ``nudot`` (m,).
For a differential drive the base part follows from a flat output, the axle midpoint's path
p*(t) = (x*, y*) (C³): θ* = atan2(ẏ*, ẋ*), v* = |ṗ*|, ω* = (ẋ*ÿ* − ẏ*ẍ*)/v*²; it needs v* ≠ 0.
θ* is continuous (not wrapped to (−π, π]): from the path's own ``heading(t)`` (or
``tangent_heading(t)``) when it has one, otherwise the atan2 branch nearest the previous
evaluation. A holonomic base follows the same paths with θ* along the tangent
(:class:`HolonomicReference`, ν* = q̇*).

Paths p*(t) return (p, ṗ, p̈, p⃛), (2,) each [m, m/s, m/s², m/s³]: :class:`CirclePath`,
:class:`LinePath` (a straight line, optionally with one turn eased in and out),
:class:`FigureEightPath` (a 1:2 Lissajous figure eight) and :class:`WaypointsPath` (a C² cubic
spline through points at a nominal speed).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from mmrbd._checks import FloatArray, as_array, as_callable, as_positive, as_scalar
from mmrbd._jit import jit
from mmrbd.errors import ConfigurationError, ControllerError

__all__ = ["CirclePath", "FigureEightPath", "HolonomicReference", "LinePath", "PlanarPath",
           "RefSample", "SinusoidJoints", "UnicycleReference", "WaypointsPath"]


class RefSample(NamedTuple):
    """One sample of a reference: configuration, reduced velocity and its derivative."""

    q: FloatArray
    nu: FloatArray
    nudot: FloatArray

    @staticmethod
    def shapes(nq: int, m: int) -> dict[str, tuple[int, ...]]:
        """The field shapes for a robot with nq coordinates and m reduced velocities (for
        :func:`mmrbd._checks.call_checked`)."""
        return {"q": (nq,), "nu": (m,), "nudot": (m,)}

    @classmethod
    def frozen(cls, q: FloatArray, nu: FloatArray, nudot: FloatArray) -> RefSample:
        """A sample of read-only float64 C-contiguous arrays, the one kind every reference
        returns (a compiled step then has one signature, and a sample a reference shares
        with its next caller cannot be edited). Fresh arrays are frozen in place (pass
        arrays the reference owns, e.g. from ``np.concatenate``)."""
        arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (q, nu, nudot)]
        for a in arrays:
            a.flags.writeable = False
        return cls(*arrays)


#: p(t) -> (p, ṗ, p̈, p⃛), each (2,)
PlanarPath = Callable[[float], tuple[FloatArray, FloatArray, FloatArray, FloatArray]]


@dataclass(frozen=True)
class CirclePath:
    """Circle of ``radius`` [m] travelled at angular rate ``rate`` [rad/s], starting at
    ``start`` heading along +x (counter-clockwise for rate > 0)."""

    radius: float
    rate: float
    start: tuple[float, float] = (0.0, 0.0)
    #: (r, rate, x0, y0) as floats: the compiled kernel's arguments
    _params: tuple[float, float, float, float] = field(
        default=(0.0, 0.0, 0.0, 0.0), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if as_scalar("CirclePath.radius", self.radius) == 0.0:
            raise ConfigurationError("CirclePath.radius must be ≠ 0 (a point has no heading)")
        as_scalar("CirclePath.rate", self.rate)
        x0, y0 = as_array("CirclePath.start", self.start, (2,)).tolist()
        object.__setattr__(self, "_params", (float(self.radius), float(self.rate), x0, y0))

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        out = np.empty((4, 2))
        _circle(*self._params, float(t), out)
        return out[0], out[1], out[2], out[3]

    def heading(self, t: float) -> float:
        """Continuous tangent heading [rad] (π added when travelling backwards)."""
        return self.rate * t + (0.0 if self.radius * self.rate >= 0 else math.pi)


PathSample = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def _branch(raw: float, guess: float) -> float:
    """``raw`` + 2πk nearest ``guess`` [rad]."""
    return raw + 2.0 * math.pi * round((guess - raw) / (2.0 * math.pi))


def _smoothstep(u: float) -> tuple[float, float, float]:
    """σ(u) = 35u⁴ − 84u⁵ + 70u⁶ − 20u⁷ on [0, 1] (0 before, 1 after), σ' and σ''. σ', σ'' and
    σ⁽³⁾ vanish at both ends, so a heading eased by σ keeps p⃛ (and ω̇*) continuous."""
    if u <= 0.0 or u >= 1.0:
        return (0.0 if u <= 0.0 else 1.0), 0.0, 0.0
    w = 1.0 - u
    return (u**4 * (35.0 - 84.0 * u + 70.0 * u * u - 20.0 * u**3), 140.0 * u**3 * w**3,
            420.0 * u * u * w * w * (1.0 - 2.0 * u))


_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)


@dataclass(frozen=True)
class LinePath:
    """A straight line at ``speed`` [m/s] from ``start`` [m] along ``heading`` [rad]. With
    ``turn_angle`` ≠ 0 [rad, + to the left]: after ``turn_after`` [m] the heading turns by
    ``turn_angle`` at a mean radius ``turn_radius`` [m] (turn time T = |angle| radius / speed),
    eased in and out by a C³ smoothstep σ (the tightest radius is turn_radius / 2.19), then the
    line goes on. θ*(t) = heading + angle σ((t − t1)/T), t1 = turn_after / speed, and
    ṗ* = speed (cos θ*, sin θ*)."""

    speed: float
    heading: float = 0.0
    start: tuple[float, float] = (0.0, 0.0)
    turn_after: float = 0.0
    turn_angle: float = 0.0
    turn_radius: float = 1.0

    def __post_init__(self) -> None:
        vals = (self.speed, self.heading, self.turn_after, self.turn_angle, self.turn_radius)
        if not all(math.isfinite(float(v)) for v in (*vals, *self.start)):
            raise ControllerError(f"LinePath needs finite numbers, got {self!r}")
        if self.speed <= 0 or self.turn_radius <= 0 or self.turn_after < 0:
            raise ControllerError("LinePath needs speed > 0 m/s, turn_radius > 0 m and "
                                  f"turn_after ≥ 0 m; got {self!r}")

    def _times(self) -> tuple[float, float]:
        """(t1, T): start and duration [s] of the turn (T = 0: no turn)."""
        return (self.turn_after / self.speed,
                abs(self.turn_angle) * self.turn_radius / self.speed)

    def _theta(self, t: float) -> tuple[float, float, float]:
        t1, T = self._times()
        if T == 0.0:
            return self.heading, 0.0, 0.0
        s, sd, sdd = _smoothstep((t - t1) / T)
        a = self.turn_angle
        return self.heading + a * s, a * sd / T, a * sdd / T**2

    def _position(self, t: float) -> FloatArray:
        v, (t1, T) = self.speed, self._times()
        h0, h1 = self.heading, self.heading + self.turn_angle
        p = np.asarray(self.start, float) + v * min(t, t1) * np.array([math.cos(h0), math.sin(h0)])
        if t <= t1:
            return p
        te = min(t, t1 + T)
        if T > 0.0:  # ∫_{t1}^{te} v (cos θ, sin θ) dτ: 8 pieces × 12-point Gauss–Legendre
            edges = np.linspace(t1, te, 9)
            mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * np.diff(edges)
            tau = (mid[:, None] + half[:, None] * _GL_X[None, :]).ravel()
            th = np.array([self._theta(float(x))[0] for x in tau])
            wts = (half[:, None] * _GL_W[None, :]).ravel()
            p = p + v * np.array([wts @ np.cos(th), wts @ np.sin(th)])
        return p + v * max(0.0, t - t1 - T) * np.array([math.cos(h1), math.sin(h1)])

    def __call__(self, t: float) -> PathSample:
        v = self.speed
        th, thd, thdd = self._theta(t)
        c, s = math.cos(th), math.sin(th)
        return (self._position(t), v * np.array([c, s]), v * thd * np.array([-s, c]),
                v * thdd * np.array([-s, c]) - v * thd * thd * np.array([c, s]))

    def tangent_heading(self, t: float) -> float:
        """Continuous tangent heading θ*(t) [rad]."""
        return self._theta(t)[0]


@dataclass(frozen=True)
class FigureEightPath:
    """x* = x0 + (length/2) sin(2π t/period), y* = y0 + (width/2) sin(4π t/period) [m]: a
    figure eight ``length`` × ``width`` [m] travelled once per ``period`` [s], starting at its
    crossing point ``start``. The speed never vanishes (|ṗ*| ≥ 2π width / period · 1/2 > 0)."""

    length: float
    width: float
    period: float
    start: tuple[float, float] = (0.0, 0.0)
    _table: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        vals = (self.length, self.width, self.period)
        if not all(math.isfinite(float(v)) and v > 0 for v in vals):
            raise ControllerError(f"FigureEightPath needs length, width > 0 m and period > 0 s,"
                                  f" got {vals}")
        grid = np.linspace(0.0, self.period, 2049)
        raw = [math.atan2(self(float(t))[1][1], self(float(t))[1][0]) for t in grid]
        object.__setattr__(self, "_table", (grid, np.unwrap(raw)))

    def __call__(self, t: float) -> PathSample:
        w = 2.0 * math.pi / self.period
        a, b = 0.5 * self.length, 0.5 * self.width
        s1, c1, s2, c2 = math.sin(w * t), math.cos(w * t), math.sin(2 * w * t), math.cos(2 * w * t)
        return (np.array([self.start[0] + a * s1, self.start[1] + b * s2]),
                np.array([a * w * c1, 2 * b * w * c2]),
                np.array([-a * w * w * s1, -4 * b * w * w * s2]),
                np.array([-a * w**3 * c1, -8 * b * w**3 * c2]))

    def tangent_heading(self, t: float) -> float:
        """Continuous tangent heading [rad] (periodic: a figure eight does not wind)."""
        grid, table = self._table
        pd = self(t)[1]
        return _branch(math.atan2(pd[1], pd[0]), float(np.interp(t % self.period, grid, table)))


@dataclass(frozen=True)
class WaypointsPath:
    """A cubic spline P(s) (C², :class:`scipy.interpolate.CubicSpline`) through ``points``
    (n, 2) [m], parameterised by the cumulative chord length s and travelled at ds/dt =
    ``speed`` [m/s]; the true speed |ṗ*| = speed |P'(s)| is within a few % of it for smoothly
    spaced points. Open (natural ends, P'' = 0): before the first and after the last point the
    path is straight at the end velocity (still C²). ``closed``: a periodic spline through the
    points and back to the first, travelled again and again."""

    points: Sequence[Sequence[float]]
    speed: float
    closed: bool = False
    _spline: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import CubicSpline

        try:
            pts = np.asarray(self.points, dtype=float)
        except (TypeError, ValueError):
            raise ControllerError("waypoints must be a list of [x, y] pairs [m]") from None
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
            raise ControllerError(f"waypoints must be ≥ 2 finite [x, y] pairs [m], got shape "
                                  f"{pts.shape}")
        if self.closed and pts.shape[0] < 3:
            raise ControllerError("a closed waypoints path needs ≥ 3 points")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ControllerError(f"waypoints speed must be > 0 m/s, got {self.speed}")
        if self.closed:
            pts = np.vstack([pts, pts[:1]])
        chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(chord <= 1e-9):
            raise ControllerError("two consecutive waypoints coincide")
        s = np.concatenate(([0.0], np.cumsum(chord)))
        spline = CubicSpline(s, pts, bc_type="periodic" if self.closed else "natural")
        grid = np.linspace(0.0, s[-1], max(512, int(50 * s[-1])))
        d = spline(grid, 1)
        table = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        object.__setattr__(self, "_spline", (spline, float(s[-1]), grid, table))

    def __call__(self, t: float) -> PathSample:
        spline, S, _, _ = self._spline
        v, s = self.speed, self.speed * t
        if self.closed:
            s = s % S
        elif s > S or s < 0.0:
            e = S if s > S else 0.0
            p, d = spline(e), spline(e, 1)
            z = np.zeros(2)
            return p + d * (s - e), v * d, z, z
        return spline(s), v * spline(s, 1), v * v * spline(s, 2), v**3 * spline(s, 3)

    def tangent_heading(self, t: float) -> float:
        """Continuous tangent heading [rad] (a closed path adds its winding each loop)."""
        _, S, grid, table = self._spline
        s = self.speed * t
        loops = 0.0
        if self.closed:
            loops, s = divmod(s, S)
        s = min(max(s, 0.0), S)
        guess = float(np.interp(s, grid, table)) + loops * float(table[-1] - table[0])
        d = self(t)[1]
        return _branch(math.atan2(d[1], d[0]), guess)


@dataclass(frozen=True)
class SinusoidJoints:
    """q_i*(t) = offset_i + amplitude_i sin(frequency_i t + phase_i) [rad, rad/s]."""

    offset: Sequence[float]
    amplitude: Sequence[float]
    frequency: Sequence[float]
    phase: Sequence[float] | None = None
    #: rows [o, a, ω, φ, a ω, −a ω²] per joint (n, 6): the compiled kernel's table
    _table: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:  # the table once, not per call (a controller's hot path)
        n = np.size(self.offset)
        for name in ("offset", "amplitude", "frequency", "phase"):
            val = getattr(self, name)
            if val is not None:
                as_array(f"SinusoidJoints.{name} (one value per arm joint)", val, (n,))
        # a copy (an ndarray argument mutated later must not change the joints)
        o, a, w = (np.array(x, float) for x in (self.offset, self.amplitude, self.frequency))
        ph = np.zeros_like(o) if self.phase is None else np.array(self.phase, float)
        object.__setattr__(self, "_table", np.stack(
            [np.broadcast_to(x, (n,)) for x in (o, a, w, ph, a * w, -a * w * w)], axis=1))

    @property
    def n(self) -> int:
        """The number of joints."""
        return int(self._table.shape[0])

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        out = np.empty((3, self.n))
        _sinusoids(self._table, float(t), out[0], out[1], out[2])
        return out[0], out[1], out[2]


@jit
def _circle(r: float, w: float, x0: float, y0: float, t: float, out: FloatArray) -> None:
    """Rows p, ṗ, p̈, p⃛ (4, 2) of :class:`CirclePath` at t."""
    s, c = math.sin(w * t), math.cos(w * t)
    out[0, 0], out[0, 1] = x0 + r * s, y0 + r * (1.0 - c)
    out[1, 0], out[1, 1] = r * w * c, r * w * s
    out[2, 0], out[2, 1] = -r * w * w * s, r * w * w * c
    out[3, 0], out[3, 1] = -r * w**3 * c, -r * w**3 * s


@jit
def _sinusoids(table: FloatArray, t: float, q: FloatArray, qd: FloatArray, qdd: FloatArray
               ) -> None:
    """q_i* = o + a sin(ω t + φ), q̇_i* = a ω cos(…), q̈_i* = −a ω² sin(…) for the rows
    [o, a, ω, φ, a ω, −a ω²] of ``table`` (n, 6) into q, qd, qdd (n,)."""
    for i in range(table.shape[0]):
        arg = table[i, 2] * t + table[i, 3]
        s = math.sin(arg)
        q[i] = table[i, 0] + table[i, 1] * s
        qd[i] = table[i, 4] * math.cos(arg)
        qdd[i] = table[i, 5] * s


@jit
def _flat_unicycle(x1: float, y1: float, x2: float, y2: float, x3: float, y3: float,
                   min_speed: float) -> tuple[float, float, float, float]:
    """(v*, ω*, v̇*, ω̇*) of the flat output's derivatives ṗ*, p̈*, p⃛*: v* = |ṗ*|,
    ω* = (ẋ ÿ − ẏ ẍ)/v*², v̇* = ṗ*·p̈*/v*, ω̇* = (ẋ y⃛ − ẏ x⃛)/v*² − 2 (ẋ ÿ − ẏ ẍ)(ṗ*·p̈*)/v*⁴;
    (v*, 0, 0, 0) if v* < min_speed (the caller refuses it)."""
    v = math.hypot(x1, y1)
    if v < min_speed:
        return v, 0.0, 0.0, 0.0
    cross = x1 * y2 - y1 * x2
    dot = x1 * x2 + y1 * y2
    # d/dt (cross / v²) with cross' = ẋ y⃛ − ẏ x⃛ and (v²)' = 2 dot
    crossd = x1 * y3 - y1 * x3
    return v, cross / v**2, dot / v, crossd / v**2 - 2.0 * cross * dot / v**4


@jit
def _circle_sinusoid_sample(r: float, w: float, x0: float, y0: float, table: FloatArray,
                            t: float, heading: float, min_speed: float, out: FloatArray
                            ) -> float:
    """One :class:`UnicycleReference` sample of a :class:`CirclePath` and
    :class:`SinusoidJoints` into the rows q* (3 + n), ν*, ν̇* (the first 2 + n entries) of out
    (3, 3 + n); returns v*."""
    p = np.empty((4, 2))
    _circle(r, w, x0, y0, t, p)
    v, om, vd, omd = _flat_unicycle(p[1, 0], p[1, 1], p[2, 0], p[2, 1], p[3, 0], p[3, 1],
                                    min_speed)
    out[0, 0], out[0, 1], out[0, 2] = p[0, 0], p[0, 1], heading
    out[1, 0], out[1, 1], out[2, 0], out[2, 1] = v, om, vd, omd
    _sinusoids(table, t, out[0, 3:], out[1, 2:], out[2, 2:])
    return v


@dataclass
class UnicycleReference:
    """Feasible reference for a differential-drive base (flat output p*) plus arm joints."""

    path: PlanarPath
    arm: Callable[[float], tuple[FloatArray, FloatArray, FloatArray]]
    min_speed: float = 1e-6
    _last_heading: float | None = field(default=None, init=False, repr=False)
    #: the last (t, path, arm, sample): a controller and the scenario's outputs ask for the
    #: same t (path and arm by identity: a reassigned field must not return the old sample)
    _memo: tuple[float, Any, Any, RefSample] | None = field(default=None, init=False,
                                                             repr=False)
    #: (path, its heading method or None), looked up once per path
    _heading_of: tuple[Any, Any] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        as_callable("UnicycleReference.path", self.path, "(t) -> (p, ṗ, p̈, p⃛)")
        as_callable("UnicycleReference.arm", self.arm, "(t) -> (q_arm, q̇_arm, q̈_arm)")
        as_positive("UnicycleReference.min_speed", self.min_speed)

    def __call__(self, t: float) -> RefSample:
        """The sample at t. Its arrays are read-only: the last sample is shared with the next
        caller at the same t."""
        memo = self._memo
        if memo is not None and memo[0] == t and memo[1] is self.path and memo[2] is self.arm:
            return memo[3]
        sample = self._sample(t)
        self._memo = (t, self.path, self.arm, sample)
        return sample

    def _sample(self, t: float) -> RefSample:
        """The sample at t, its arrays read-only."""
        path, arm = self.path, self.arm
        if type(path) is CirclePath and type(arm) is SinusoidJoints:  # one compiled call
            table = arm._table
            m = 2 + table.shape[0]
            out = np.empty((3, m + 1))
            v = _circle_sinusoid_sample(*path._params, table, float(t), path.heading(t),
                                        self.min_speed, out)
            if v < self.min_speed:
                self._check_speed(v)
            out.flags.writeable = False  # and so its rows
            return RefSample(out[0], out[1, :m], out[2, :m])
        p, pd, pdd, pddd = path(t)  # Python floats: numpy scalars cost more per operation
        x1, y1 = float(pd[0]), float(pd[1])
        v, w, vd, wd = _flat_unicycle(x1, y1, float(pdd[0]), float(pdd[1]), float(pddd[0]),
                                      float(pddd[1]), self.min_speed)
        self._check_speed(v)
        th = self._heading(t, x1, y1)
        qa, qad, qadd = arm(t)
        return RefSample.frozen(np.concatenate(((float(p[0]), float(p[1]), th), qa)),
                                np.concatenate(((v, w), qad)), np.concatenate(((vd, wd), qadd)))

    def _check_speed(self, v: float) -> None:
        if v < self.min_speed:
            raise ControllerError(
                f"reference speed |ṗ*| = {v:.3g} m/s: the heading of a differential drive is "
                "undefined at rest (the flat parameterisation needs v* ≠ 0)"
            )

    def _heading(self, t: float, x1: float, y1: float) -> float:
        """θ*(t): the path's own continuous heading if it has one, else atan2(ẏ*, ẋ*) on the
        branch nearest the previous evaluation."""
        path = self.path
        if self._heading_of is None or self._heading_of[0] is not path:
            fn = getattr(path, "tangent_heading", None) or getattr(path, "heading", None)
            self._heading_of = (path, fn if callable(fn) else None)
        fn = self._heading_of[1]
        if fn is not None:
            return float(fn(t))
        th = math.atan2(y1, x1)
        if self._last_heading is not None:
            th += 2 * math.pi * round((self._last_heading - th) / (2 * math.pi))
        self._last_heading = th
        return th


@dataclass
class HolonomicReference:
    """The same paths for a holonomic base: q* = (x*, y*, θ*) with θ* along the tangent (as
    :class:`UnicycleReference`) and ν* = q̇* = (ẋ*, ẏ*, θ̇*, arm rates)."""

    path: PlanarPath
    arm: Callable[[float], tuple[FloatArray, FloatArray, FloatArray]]
    min_speed: float = 1e-6
    _uni: UnicycleReference | None = field(default=None, init=False, repr=False)

    def __call__(self, t: float) -> RefSample:
        if self._uni is None:
            self._uni = UnicycleReference(self.path, self.arm, self.min_speed)
        r = self._uni(t)
        _, pd, pdd, _ = self.path(t)
        return RefSample.frozen(r.q, np.concatenate((pd, r.nu[1:])),
                                np.concatenate((pdd, r.nudot[1:])))
