"""Angle helpers (rad)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["wrap_angle"]


def wrap_angle(angle: ArrayLike) -> np.ndarray:
    """Map angles to [−π, π) elementwise."""
    a = np.asarray(angle, dtype=float)
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi)
