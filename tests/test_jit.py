"""The compiled kernels' house rule (mmrbd/_jit.py): a kernel that calls another kernel shares
its file, because numba's on-disk cache is invalidated only by edits to the caller's own file
(a callee from another file would stay stale in the cache)."""

from __future__ import annotations

import importlib
import pkgutil
import types
from collections.abc import Iterator

import numba
import pytest
from numba.core.dispatcher import Dispatcher

import mmrbd
import mmrbd.controllers


def _modules() -> Iterator[types.ModuleType]:
    for pkg in (mmrbd, mmrbd.controllers):
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            yield importlib.import_module(info.name)


def _kernels() -> list[Dispatcher]:
    found = {}
    for mod in _modules():
        for obj in vars(mod).values():
            if isinstance(obj, Dispatcher) and obj.py_func.__module__ == mod.__name__:
                found[(mod.__name__, obj.py_func.__name__)] = obj
    return list(found.values())


def _names(code: types.CodeType) -> Iterator[str]:
    yield from code.co_names
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _names(const)


def callees_elsewhere(kernel: Dispatcher) -> list[str]:
    """The kernels ``kernel`` calls that are defined in another module."""
    fn = kernel.py_func
    out = []
    for name in set(_names(fn.__code__)):
        g = fn.__globals__.get(name)
        if isinstance(g, Dispatcher) and g.py_func.__module__ != fn.__module__:
            out.append(f"{name} (from {g.py_func.__module__})")
    return out


KERNELS = _kernels()


def test_the_package_has_kernels():
    assert len(KERNELS) >= 10
    assert {k.py_func.__module__ for k in KERNELS} >= {
        "mmrbd.reduced", "mmrbd.simulate", "mmrbd.controllers.dongxu_kernels",
        "mmrbd.controllers.kalman", "mmrbd.controllers.sampling_guard"}


@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: f"{k.py_func.__module__}."
                         f"{k.py_func.__name__}")
def test_a_kernel_calls_only_kernels_of_its_own_file(kernel):
    assert callees_elsewhere(kernel) == []


def test_the_rule_sees_a_callee_from_another_file():
    from mmrbd.reduced import _motion  # a kernel of another module

    space = {"__name__": "tests.somewhere_else", "_motion": _motion}
    exec("def outer(a):\n    return _motion(a)\n", space)
    k = numba.njit(space["outer"])  # never called: only its bytecode is read
    assert callees_elsewhere(k) == ["_motion (from mmrbd.reduced)"]
