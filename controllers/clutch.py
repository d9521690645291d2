"""The smooth clutch s_f(t) of Morales et al. (58)/(61): s_f = sin^q(π t / (2ε)) for t < ε,
1 afterwards (q even), used to fade in observer-based feedback and hide the peaking."""

from __future__ import annotations

import math
from dataclasses import dataclass

from mmrbd._checks import as_positive, as_positive_int
from mmrbd.errors import ConfigurationError

__all__ = ["Clutch"]


@dataclass(frozen=True)
class Clutch:
    """s_f(t) ∈ [0, 1]; ``epsilon`` [s] is the engagement time, ``power`` the even exponent q."""

    epsilon: float = 3.0
    power: int = 8

    def __post_init__(self) -> None:
        as_positive("Clutch.epsilon", self.epsilon)
        as_positive_int("Clutch.power", self.power, minimum=2)
        if not self.epsilon > 0 or self.power < 2 or self.power % 2:
            raise ConfigurationError(f"need epsilon > 0 and an even power ≥ 2, got {self}")

    def __call__(self, t: float) -> float:
        if t >= self.epsilon:
            return 1.0
        if t <= 0.0:
            return 0.0
        return math.sin(math.pi * t / (2.0 * self.epsilon)) ** self.power
