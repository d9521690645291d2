"""Argument checking shared by every layer: one helper per kind of argument, messages with
expected vs received (the name of the argument, what was passed, what would be valid).

Every helper raises an :class:`~mmrbd.errors.MmrbdError` subclass, never a raw Python or numpy
error: ``ShapeError`` for a wrong shape, ``ConfigurationError`` for a wrong type, a non-finite
value or a violated bound, ``UnknownNameError`` for a name outside a fixed set.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ConfigurationError, ShapeError, UnknownNameError

FloatArray = NDArray[np.float64]

__all__ = [
    "FloatArray",
    "as_array",
    "as_callable",
    "as_choice",
    "as_gains",
    "as_instance",
    "as_matrix",
    "as_nonnegative",
    "as_positive",
    "as_positive_int",
    "as_sample",
    "as_scalar",
    "as_vector",
    "call_checked",
]


def _numbers(name: str, value: Any, what: str) -> FloatArray:
    """``value`` as a float64 array, or :class:`ConfigurationError` ("{name} must be {what} of
    numbers") for text, ragged or non-numeric input."""
    if isinstance(value, (str, bytes)):
        raise ConfigurationError(f"{name} must be {what} of numbers, received {value!r}")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ConfigurationError(f"{name} must be {what} of numbers: {exc}") from None


def as_array(name: str, value: Any, shape: tuple[int, ...], *, finite: bool = True) -> FloatArray:
    """Return ``value`` as a float64 array of exactly ``shape``.

    Raises:
        ShapeError: the shape differs (the message gives expected and received shapes).
        ConfigurationError: not numbers, or ``finite`` and the array holds NaN or inf.
    """
    arr = _numbers(name, value, "an array")
    if arr.shape != shape:
        raise ShapeError(name, shape, arr.shape)
    if finite and not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr.ravel()))
        raise ConfigurationError(
            f"{name} contains non-finite values (NaN or inf) at flat indices {bad.tolist()}"
        )
    return arr


def as_vector(name: str, value: Any, n: int) -> FloatArray:
    """``value`` as a C-contiguous float64 (n,) array: itself when it already is one (a
    type and shape-tuple compare, for public methods in front of compiled kernels), else
    :func:`as_array` (values not checked for finiteness) made contiguous.

    Raises:
        ShapeError: not (n,).
        ConfigurationError: not numbers.
    """
    if (type(value) is np.ndarray and value.shape == (n,) and value.dtype == np.float64
            and value.flags.c_contiguous):
        return value
    return np.ascontiguousarray(as_array(name, value, (n,), finite=False))


def as_matrix(name: str, value: Any, rows: int | None = None, cols: int | None = None,
              *, finite: bool = True) -> FloatArray:
    """Return ``value`` as a float64 2-D array, (rows, cols) where those are given.

    Raises:
        ShapeError: not 2-D, or the wrong number of rows or columns (-1 marks "any").
        ConfigurationError: not numbers (or ragged), or ``finite`` and NaN/inf.
    """
    arr = _numbers(name, value, "a matrix")
    want = (-1 if rows is None else rows, -1 if cols is None else cols)
    if arr.ndim != 2 or any(w not in (-1, a) for w, a in zip(want, arr.shape)):
        raise ShapeError(name, want, arr.shape)
    return as_array(name, arr, arr.shape, finite=finite)


def as_scalar(name: str, value: Any, *, finite: bool = True) -> float:
    """Return ``value`` (a real number: int, float, numpy scalar or 0-d array) as a float.

    Raises:
        ConfigurationError: a string, a bool, a sequence, a complex number, or (``finite``)
            NaN or inf; the message names the argument and shows what was received.
    """
    if isinstance(value, (bool, np.bool_)) or isinstance(value, (str, bytes)) or (
        isinstance(value, np.ndarray) and value.ndim != 0
    ) or not isinstance(value, (numbers.Real, np.ndarray)):
        raise ConfigurationError(f"{name} must be a real number, received {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigurationError(f"{name} must be a real number, received {value!r}") from None
    if finite and not math.isfinite(x):
        raise ConfigurationError(f"{name} must be finite, received {x}")
    return x


def as_positive(name: str, value: Any) -> float:
    """Return ``value`` as a finite float > 0, or raise :class:`ConfigurationError`."""
    x = as_scalar(name, value, finite=False)
    if not math.isfinite(x) or x <= 0.0:
        raise ConfigurationError(f"{name} must be finite and > 0, received {x}")
    return x


def as_nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as a finite float ≥ 0, or raise :class:`ConfigurationError`."""
    x = as_scalar(name, value, finite=False)
    if not math.isfinite(x) or x < 0.0:
        raise ConfigurationError(f"{name} must be finite and ≥ 0, received {x}")
    return x


def as_positive_int(name: str, value: Any, minimum: int = 1) -> int:
    """Return ``value`` as an int ≥ ``minimum`` (an integral float such as 3.0 is accepted)."""
    if isinstance(value, (bool, np.bool_)):
        raise ConfigurationError(f"{name} must be an integer ≥ {minimum}, received {value!r}")
    if isinstance(value, numbers.Integral):
        k = int(value)
    elif isinstance(value, numbers.Real) and math.isfinite(value) and float(value).is_integer():
        k = int(float(value))
    else:
        raise ConfigurationError(f"{name} must be an integer ≥ {minimum}, received {value!r}")
    if k < minimum:
        raise ConfigurationError(f"{name} must be an integer ≥ {minimum}, received {k}")
    return k


def as_callable(name: str, value: Any, signature: str = "") -> Callable[..., Any]:
    """Return ``value`` if it is callable, else raise :class:`ConfigurationError` (the message
    gives the expected call ``signature``, e.g. ``"(t, q, nu) -> tau"``)."""
    if not callable(value):
        form = f" {signature}" if signature else ""
        raise ConfigurationError(
            f"{name} must be a callable{form}, received {type(value).__name__} {value!r:.80}"
        )
    return value


def as_instance(name: str, value: Any, cls: type | tuple[type, ...], what: str) -> Any:
    """Return ``value`` if it is an instance of ``cls``, else :class:`ConfigurationError`
    saying ``what`` was expected (e.g. ``"an mmrbd.Robot (from mmrbd.load_robot)"``)."""
    if not isinstance(value, cls):
        raise ConfigurationError(
            f"{name} must be {what}, received {type(value).__name__} {value!r:.80}"
        )
    return value


def as_gains(name: str, value: Any, n: int) -> FloatArray:
    """Per-axis gains: a scalar (broadcast) or ``n`` values, finite and ≥ 0, as an (n,) array."""
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ConfigurationError(f"{name} must be ≥ 0, a scalar or {n} values; got {value!r}")
    try:
        g = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ConfigurationError(
            f"{name} must be ≥ 0, a scalar or {n} values; got {value!r}") from None
    if g.ndim == 0:
        g = np.full(n, float(g))
    if g.shape != (n,):
        raise ShapeError(f"{name} (a scalar or one gain per axis)", (n,), g.shape)
    if not np.all(np.isfinite(g)) or np.any(g < 0):
        raise ConfigurationError(f"{name} must be finite and ≥ 0, got {g.tolist()}")
    return g


def call_checked(name: str, fn: Callable[..., Any], args: tuple[Any, ...],
                 shapes: Mapping[str, tuple[int, ...]]) -> Any:
    """Call a user callback once (``fn(*args)``) at build time and check its result's fields
    with :func:`as_sample`: a reference whose arm dimension differs from the robot's is refused
    when the controller is built, not by a numpy broadcast error during the run.

    An mmrbd error from the callback passes through; any other exception becomes a
    :class:`ConfigurationError` naming the callback and the call.
    """
    from .errors import MmrbdError

    as_callable(name, fn)
    call = f"{name}({', '.join(repr(a) for a in args)})"
    try:
        out = fn(*args)
    except MmrbdError:
        raise
    except Exception as exc:
        raise ConfigurationError(f"{call} raised {type(exc).__name__}: {exc}") from exc
    as_sample(call, out, shapes)
    return out


def as_choice(name: str, value: Any, valid: Iterable[str]) -> str:
    """Return ``value`` if it is one of the strings ``valid``, else :class:`UnknownNameError`
    (which lists them)."""
    options = tuple(valid)
    if not isinstance(value, str) or value not in options:
        raise UnknownNameError(name, str(value), options)
    return value


def as_sample(name: str, sample: Any, shapes: Mapping[str, tuple[int, ...]]) -> None:
    """Check that ``sample`` (a named tuple or object, e.g. a reference's ``RefSample``) has
    finite array fields of the given shapes; raise :class:`ShapeError` naming
    ``name.field`` otherwise, or :class:`ConfigurationError` for a missing field."""
    for field, shape in shapes.items():
        if not hasattr(sample, field):
            raise ConfigurationError(
                f"{name} must return an object with fields {list(shapes)}; "
                f"received {type(sample).__name__} without {field!r}"
            )
        as_array(f"{name}.{field}", getattr(sample, field), shape)
