"""mmrbd's exception hierarchy: one root, :class:`MmrbdError`, and a few subclasses.

Every error mmrbd raises on purpose derives from :class:`MmrbdError`, so a caller can catch
them all with one ``except``. Each subclass also derives from the closest built-in exception
(``ValueError``, ``FileNotFoundError``, ``KeyError`` ...) so that generic code keeps working.
Errors carry the data that explains them as attributes, and their messages say what was
wrong and what would have been valid.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "ConfigurationError",
    "ControllerError",
    "MmrbdError",
    "ModelError",
    "ShapeError",
    "SimulationError",
    "URDFError",
    "UnknownNameError",
]


class MmrbdError(Exception):
    """Root of every error raised by mmrbd."""


class URDFError(MmrbdError, ValueError):
    """A URDF file is missing, malformed, or describes a physically invalid robot.

    Attributes:
        source: the file (or ``"<string>"``) the problem was found in.
    """

    def __init__(self, message: str, source: str | None = None) -> None:
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)


class ModelError(MmrbdError, ValueError):
    """A robot model cannot be built as asked (base not recognised, bad spring spec, ...)."""


class UnknownNameError(MmrbdError, KeyError):
    """A name (frame, joint, scenario, paper robot, ...) does not exist.

    Attributes:
        kind: what was looked up (``"frame"``, ``"joint"``, ``"scenario"``...).
        name: the name that was asked for.
        valid: the names that do exist.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = sorted(valid)
        shown = ", ".join(self.valid[:60]) + (" ..." if len(self.valid) > 60 else "")
        super().__init__(f"unknown {kind} {name!r}; valid {kind}s are: {shown}")

    def __str__(self) -> str:  # KeyError would quote the whole message otherwise
        return str(self.args[0])


class ShapeError(MmrbdError, ValueError):
    """An array argument has the wrong shape.

    Attributes:
        name: the argument's name.
        expected: the expected shape.
        received: the shape that was passed.
    """

    def __init__(self, name: str, expected: tuple[int, ...], received: tuple[int, ...]) -> None:
        self.name = name
        self.expected = expected
        self.received = received
        super().__init__(f"{name} must have shape {expected}, received shape {received}")


class ConfigurationError(MmrbdError, ValueError):
    """A configuration, velocity or input contains NaN/inf or violates a bound."""


class SimulationError(MmrbdError, RuntimeError):
    """A simulation stopped: non-finite state or input, or a failing controller.

    Attributes:
        time: simulated time [s] at which the problem was detected (``None`` if unknown).
        quantity: what was non-finite or failing (``"q"``, ``"nu"``, ``"tau"``, ...).
    """

    def __init__(self, message: str, time: float | None = None, quantity: str | None = None):
        self.time = time
        self.quantity = quantity
        where = f"at t = {time:.6g} s: " if time is not None else ""
        super().__init__(where + message)


class ControllerError(SimulationError):
    """A controller met a configuration it cannot handle (a singularity, a bad reference)."""
