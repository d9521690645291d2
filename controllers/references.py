"""Reference trajectories q*(t), ν*(t), ν̇*(t) that satisfy the base's constraint.

A reference is a callable ``ref(t) -> RefSample`` with ``q`` (nq,), ``nu`` (m,), ``nudot`` (m,).
For a differential drive the base part follows from a flat output, the axle midpoint's path
p*(t) = (x*, y*) (C³): θ* = atan2(ẏ*, ẋ*), v* = |ṗ*|, ω* = (ẋ*ÿ* − ẏ*ẍ*)/v*²; it needs v* ≠ 0.
θ* is continuous (not wrapped to (−π, π]): from the path's own ``heading(t)`` when it has one,
otherwise the atan2 branch nearest the previous evaluation.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from mmrbd._checks import FloatArray
from mmrbd.errors import ControllerError

__all__ = ["CirclePath", "PlanarPath", "RefSample", "SinusoidJoints", "UnicycleReference"]


class RefSample(NamedTuple):
    """One sample of a reference: configuration, reduced velocity and its derivative."""

    q: FloatArray
    nu: FloatArray
    nudot: FloatArray


#: p(t) -> (p, ṗ, p̈, p⃛), each (2,)
PlanarPath = Callable[[float], tuple[FloatArray, FloatArray, FloatArray, FloatArray]]


@dataclass(frozen=True)
class CirclePath:
    """Circle of ``radius`` [m] travelled at angular rate ``rate`` [rad/s], starting at
    ``start`` heading along +x (counter-clockwise for rate > 0)."""

    radius: float
    rate: float
    start: tuple[float, float] = (0.0, 0.0)

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        r, w = self.radius, self.rate
        s, c = math.sin(w * t), math.cos(w * t)
        p = np.array([self.start[0] + r * s, self.start[1] + r * (1.0 - c)])
        return (p, np.array([r * w * c, r * w * s]), np.array([-r * w * w * s, r * w * w * c]),
                np.array([-r * w**3 * c, -r * w**3 * s]))

    def heading(self, t: float) -> float:
        """Continuous tangent heading [rad] (π added when travelling backwards)."""
        return self.rate * t + (0.0 if self.radius * self.rate >= 0 else math.pi)


@dataclass(frozen=True)
class SinusoidJoints:
    """q_i*(t) = offset_i + amplitude_i sin(frequency_i t + phase_i) [rad, rad/s]."""

    offset: Sequence[float]
    amplitude: Sequence[float]
    frequency: Sequence[float]
    phase: Sequence[float] | None = None

    def __post_init__(self) -> None:  # the arrays once, not per call (a controller's hot path)
        o, a, w = (np.asarray(x, float) for x in (self.offset, self.amplitude, self.frequency))
        ph = np.zeros_like(o) if self.phase is None else np.asarray(self.phase, float)
        object.__setattr__(self, "_arrays", (o, a, w, ph, a * w, -a * w * w))

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        o, a, w, ph, aw, aww = self._arrays  # type: ignore[attr-defined]
        arg = w * t + ph
        s = np.sin(arg)
        return o + a * s, aw * np.cos(arg), aww * s


@dataclass
class UnicycleReference:
    """Feasible reference for a differential-drive base (flat output p*) plus arm joints."""

    path: PlanarPath
    arm: Callable[[float], tuple[FloatArray, FloatArray, FloatArray]]
    min_speed: float = 1e-6
    _last_heading: float | None = field(default=None, init=False, repr=False)
    #: the last (t, sample): a controller and the scenario's outputs ask for the same t
    _memo: tuple[float, RefSample] | None = field(default=None, init=False, repr=False)

    def __call__(self, t: float) -> RefSample:
        """The sample at t. Its arrays are read-only: the last sample is shared with the next
        caller at the same t."""
        memo = self._memo
        if memo is not None and memo[0] == t:
            return memo[1]
        sample = self._sample(t)
        for a in sample:
            a.flags.writeable = False
        self._memo = (t, sample)
        return sample

    def _sample(self, t: float) -> RefSample:
        p, pd, pdd, pddd = self.path(t)
        # Python floats: this runs every control step, and numpy scalars cost more per operation
        x1, y1, x2, y2 = float(pd[0]), float(pd[1]), float(pdd[0]), float(pdd[1])
        v = math.hypot(x1, y1)
        if v < self.min_speed:
            raise ControllerError(
                f"reference speed |ṗ*| = {v:.3g} m/s: the heading of a differential drive is "
                "undefined at rest (the flat parameterisation needs v* ≠ 0)"
            )
        heading = getattr(self.path, "heading", None)
        if heading is not None:
            th = float(heading(t))
        else:
            th = math.atan2(y1, x1)
            if self._last_heading is not None:
                th += 2 * math.pi * round((self._last_heading - th) / (2 * math.pi))
            self._last_heading = th
        cross = x1 * y2 - y1 * x2
        dot = x1 * x2 + y1 * y2
        w = cross / v**2
        vd = dot / v
        # d/dt (cross / v²) with cross' = ẋ y⃛ − ẏ x⃛ and (v²)' = 2 dot
        crossd = x1 * float(pddd[1]) - y1 * float(pddd[0])
        wd = crossd / v**2 - 2.0 * cross * dot / v**4
        qa, qad, qadd = self.arm(t)
        return RefSample(
            q=np.concatenate(((float(p[0]), float(p[1]), th), qa)),
            nu=np.concatenate(((v, w), qad)),
            nudot=np.concatenate(((vd, wd), qadd)),
        )
