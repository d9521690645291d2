"""Control laws and references built on mmrbd, installed as ``mmrbd.controllers``.

A controller is any callable ``(t, q, nu) -> tau`` and may have ``reset()`` and ``log()``.
"""

from .computed_torque import ComputedTorque
from .references import CirclePath, RefSample, SinusoidJoints, UnicycleReference

__all__ = ["CirclePath", "ComputedTorque", "RefSample", "SinusoidJoints", "UnicycleReference"]
