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

from mmrbd._checks import FloatArray, as_array, as_callable, as_positive, as_scalar
from mmrbd.errors import ConfigurationError, ControllerError

__all__ = ["CirclePath", "PlanarPath", "RefSample", "SinusoidJoints", "UnicycleReference"]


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


#: p(t) -> (p, ṗ, p̈, p⃛), each (2,)
PlanarPath = Callable[[float], tuple[FloatArray, FloatArray, FloatArray, FloatArray]]


@dataclass(frozen=True)
class CirclePath:
    """Circle of ``radius`` [m] travelled at angular rate ``rate`` [rad/s], starting at
    ``start`` heading along +x (counter-clockwise for rate > 0)."""

    radius: float
    rate: float
    start: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if as_scalar("CirclePath.radius", self.radius) == 0.0:
            raise ConfigurationError("CirclePath.radius must be ≠ 0 (a point has no heading)")
        as_scalar("CirclePath.rate", self.rate)
        as_array("CirclePath.start", self.start, (2,))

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

    def __post_init__(self) -> None:
        n = np.size(self.offset)
        for name in ("offset", "amplitude", "frequency", "phase"):
            val = getattr(self, name)
            if val is not None:
                as_array(f"SinusoidJoints.{name} (one value per arm joint)", val, (n,))

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        o, a, w = (np.asarray(x, float) for x in (self.offset, self.amplitude, self.frequency))
        ph = np.zeros_like(o) if self.phase is None else np.asarray(self.phase, float)
        arg = w * t + ph
        return o + a * np.sin(arg), a * w * np.cos(arg), -a * w * w * np.sin(arg)


@dataclass
class UnicycleReference:
    """Feasible reference for a differential-drive base (flat output p*) plus arm joints."""

    path: PlanarPath
    arm: Callable[[float], tuple[FloatArray, FloatArray, FloatArray]]
    min_speed: float = 1e-6
    _last_heading: float | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        as_callable("UnicycleReference.path", self.path, "(t) -> (p, ṗ, p̈, p⃛)")
        as_callable("UnicycleReference.arm", self.arm, "(t) -> (q_arm, q̇_arm, q̈_arm)")
        as_positive("UnicycleReference.min_speed", self.min_speed)

    def __call__(self, t: float) -> RefSample:
        p, pd, pdd, pddd = self.path(t)
        v = math.hypot(pd[0], pd[1])
        if v < self.min_speed:
            raise ControllerError(
                f"reference speed |ṗ*| = {v:.3g} m/s: the heading of a differential drive is "
                "undefined at rest (the flat parameterisation needs v* ≠ 0)"
            )
        heading = getattr(self.path, "heading", None)
        if heading is not None:
            th = float(heading(t))
        else:
            th = math.atan2(pd[1], pd[0])
            if self._last_heading is not None:
                th += 2 * math.pi * round((self._last_heading - th) / (2 * math.pi))
            self._last_heading = th
        cross = pd[0] * pdd[1] - pd[1] * pdd[0]
        dot = pd[0] * pdd[0] + pd[1] * pdd[1]
        w = cross / v**2
        vd = dot / v
        # d/dt (cross / v²) with cross' = ẋ y⃛ − ẏ x⃛ and (v²)' = 2 dot
        crossd = pd[0] * pddd[1] - pd[1] * pddd[0]
        wd = crossd / v**2 - 2.0 * cross * dot / v**4
        qa, qad, qadd = self.arm(t)
        return RefSample(
            q=np.concatenate(([p[0], p[1], th], qa)),
            nu=np.concatenate(([v, w], qad)),
            nudot=np.concatenate(([vd, wd], qadd)),
        )
