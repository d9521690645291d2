"""One decorator for mmrbd's compiled hot paths (numba).

A controller that runs every step of a 1 kHz simulation spends most of its time in the Python
overhead of dozens of small numpy calls (≈ 0.3–1 µs each on (n,) and (n, n) arrays with
n ≈ 5–10), not in arithmetic. The few kernels that dominate a step are written as plain loops
and compiled with :func:`jit`:

- ``numba.njit(cache=True, nogil=True)``: compiled on the first call for each argument type
  signature, the machine code cached on disk beside the module (``__pycache__``), so only a
  fresh install pays the compile (≈ 0.3–2 s per kernel);
- no ``fastmath``: IEEE arithmetic in the order the loop is written (a kernel may still differ
  from the numpy code it replaced in the last digits, where numpy sums in another order);
- a kernel takes float64 arrays and floats only, and checks nothing: the Python method that
  calls it validates at the boundary;
- a kernel that calls another kernel must live in the same file: numba's cache is invalidated
  by edits to the caller's own file only, so a cached caller would keep a stale copy of a
  callee edited in another file (a documented limitation of ``cache=True``, numba issue
  #1833). Kernels in different files may call each other only through Python;
- module globals a kernel reads are compile-time constants (also cached): pass anything that
  can change as an argument.

``NUMBA_DISABLE_JIT=1`` in the environment runs every kernel as plain Python (for a debugger
or coverage; slow).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

__all__ = ["jit"]

F = TypeVar("F", bound=Callable[..., Any])


def jit(fn: F) -> F:
    """``fn`` compiled by ``numba.njit(cache=True, nogil=True)`` (see the module doc)."""
    return cast(F, numba.njit(cache=True, nogil=True)(fn))
