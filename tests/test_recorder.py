"""The simulator's recorder: preallocated log and output buffers against the lists-of-copies
reference (what the recorder did before, written here), and its documented errors.

The reference wraps the controller's ``log()`` and the ``outputs`` callback: at each call it
keeps ``np.array(value, dtype=float)`` of every value (a copy taken at the time of the call)
and stacks the rows with ``np.array`` at the end. The recorder must give the same arrays to
the bit, with the same dtype, shape and layout, for values of every kind (floats, numpy
scalars, ints, bools, lists, 0-d arrays, matrices, float32 and int arrays, and arrays the
controller reuses and overwrites in place), decimated and in both control modes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mmrbd


@pytest.fixture(scope="module")
def gpi():
    return mmrbd.load_paper_robot("gpi", geometry=False)


GAIN = np.array([[1.0, 0.5, 0.0, 0.0], [-0.5, 1.0, 0.2, 0.0], [0.0, 0.0, 2.0, 0.3]])


class Varied:
    """A sampled law whose log has values of every kind; ``reused`` is one array overwritten in
    place at every call (a recorder keeping references would record its last value only)."""

    def __init__(self):
        self.reused = np.zeros(3)
        self.k = 0

    def reset(self):
        self.k = 0

    def __call__(self, t, q, nu):
        self.k += 1
        self.reused[:] = (t, self.k, -t)
        self.last = (t, q.copy(), nu.copy())
        return -GAIN @ nu + np.array([math.sin(3 * t), 0.5, -0.2 * t])

    def log(self):
        t, q, nu = self.last
        return {"t": t, "k": self.k, "np_scalar": np.float64(2 * t), "flag": self.k % 2 == 0,
                "as_list": [t, 2 * t], "zero_d": np.array(3 * t), "reused": self.reused,
                "matrix": np.outer(nu[:2], q[:3]), "single": q[:2].astype(np.float32),
                "ints": np.array([self.k, -self.k]), "column": nu[:3].reshape(3, 1),
                "fortran": np.asfortranarray(np.outer(q[:2], nu[:2])), "strided": q[::2]}


class Continuous(Varied):
    def initial_state(self, t, q, nu):
        return np.zeros(2)

    def evaluate(self, t, q, nu, xc):
        return self(t, q, nu), nu[:2] - xc


class Reference:
    """The controller, its log rows kept the old way (copies in lists, stacked at the end)."""

    def __init__(self, inner):
        self.inner, self.rows = inner, {}
        if hasattr(inner, "evaluate"):
            self.initial_state, self.evaluate = inner.initial_state, inner.evaluate

    def reset(self):
        self.inner.reset()

    def __call__(self, t, q, nu):
        return self.inner(t, q, nu)

    def log(self):
        row = self.inner.log()
        for key, val in row.items():
            self.rows.setdefault(key, []).append(np.array(val, dtype=float))
        return row

    def stacked(self):
        return {k: np.array(v) for k, v in self.rows.items()}


def outputs_reused():
    """An outputs callback returning the same two arrays, overwritten in place, and the list of
    copies of what it returned at each call."""
    y, yr, seen = np.zeros(2), np.zeros(2), []

    def outputs(t, q, nu):
        y[:], yr[:] = q[:2], (t, -t)
        seen.append((y.copy(), yr.copy()))
        return y, yr
    return outputs, seen


def _same(a, b):
    assert a.dtype == b.dtype == np.float64
    assert a.shape == b.shape
    assert a.flags.c_contiguous and b.flags.c_contiguous
    np.testing.assert_array_equal(a, b)


def _start(robot):
    return robot.neutral() + np.array([0.3, -0.2, 0.4, 0.5, -0.3]), np.array([0.4, 0.3, -0.5, 0.2])


@pytest.mark.parametrize("continuous, every, duration", [
    (False, 1, 0.006), (False, 3, 0.0105), (True, 1, 0.006), (True, 2, 0.007)])
def test_logs_and_outputs_equal_the_lists_of_copies(gpi, continuous, every, duration):
    ref = Reference(Continuous() if continuous else Varied())
    outputs, seen = outputs_reused()
    res = mmrbd.simulate(gpi, ref, *_start(gpi), duration, 1e-3, continuous=continuous,
                         record_every=every, outputs=outputs, y_names=("x", "y"))
    expected = ref.stacked()
    assert list(res.logs) == list(expected)  # same keys, in the first row's order
    for key in expected:
        _same(res.logs[key], expected[key])
    assert len(expected["t"]) == len(res.t) == len(seen)
    _same(res.y, np.array([y for y, _ in seen]))
    _same(res.y_ref, np.array([yr for _, yr in seen]))
    # the reused array: each row its value at that row's call, not the last value
    np.testing.assert_array_equal(res.reused[:, 1], res.k)
    assert len(set(res.k.tolist())) > 1


def test_an_empty_log_and_no_log(gpi):
    class Empty(Varied):
        def log(self):
            return {}

    res = mmrbd.simulate(gpi, Empty(), *_start(gpi), 0.003, 1e-3)
    assert res.logs == {}
    res = mmrbd.simulate(gpi, lambda t, q, nu: np.zeros(3), *_start(gpi), 0.003, 1e-3)
    assert res.logs == {}


class Changing(Varied):
    """The log changes at the third sample (t = 2 ms): ``change(row)`` edits that row."""

    def __init__(self, change):
        super().__init__()
        self.change = change

    def log(self):
        row = {"a": 1.0, "b": np.arange(3.0), "c": np.eye(2)}
        if self.k >= 3:
            row = self.change(row)
        return row


def _log_error(gpi, change):
    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(gpi, Changing(change), *_start(gpi), 0.005, 1e-3)
    return info.value


def _with(row, **kw):
    return {**row, **kw}


@pytest.mark.parametrize("change, key, got, first", [
    (lambda r: _with(r, b=np.arange(4.0)), "b", (4,), (3,)),
    (lambda r: _with(r, b=np.ones((1, 3))), "b", (1, 3), (3,)),  # broadcastable: still refused
    (lambda r: _with(r, b=5.0), "b", (), (3,)),                  # a scalar would broadcast
    (lambda r: _with(r, a=[1.0]), "a", (1,), ()),
    (lambda r: _with(r, a=np.ones(2)), "a", (2,), ()),
    (lambda r: _with(r, c=np.eye(3)), "c", (3, 3), (2, 2)),
    (lambda r: _with(r, c=[[1.0, 2.0]]), "c", (1, 2), (2, 2)),
])
def test_a_log_value_changing_shape_is_named(gpi, change, key, got, first):
    err = _log_error(gpi, change)
    assert str(err) == (f"at t = 0.002 s: the controller's log() returned {key!r} of shape "
                        f"{got}, but of shape {first} in its first row (a logged value keeps its "
                        f"shape for the whole run)")
    assert (err.time, err.quantity) == (0.002, key)


def test_a_new_or_missing_log_key_is_named(gpi):
    err = _log_error(gpi, lambda r: _with(r, d=1.0))
    assert str(err) == ("at t = 0.002 s: the controller's log() returned 'd', not in its first "
                        "row (every row has the first row's keys: ['a', 'b', 'c'])")
    assert (err.time, err.quantity) == (0.002, "d")
    err = _log_error(gpi, lambda r: {"a": 1.0, "c": np.eye(2)})
    assert str(err) == ("at t = 0.002 s: the controller's log() did not return 'b', which its "
                        "first row had (every row has the first row's keys: ['a', 'b', 'c'])")
    assert (err.time, err.quantity) == (0.002, "b")
    # the same number of keys, one renamed
    err = _log_error(gpi, lambda r: {"a": 1.0, "b": np.arange(3.0), "e": np.eye(2)})
    assert str(err).startswith("at t = 0.002 s: the controller's log() returned 'e', not in")


def test_a_log_of_the_wrong_kind_is_named(gpi):
    err = _log_error(gpi, lambda r: _with(r, a="fast"))
    assert str(err).startswith("at t = 0.002 s: the controller's log() returned 'a' that is not "
                               "numbers: ")
    assert err.quantity == "a"
    err = _log_error(gpi, lambda r: list(r.items()))
    assert str(err) == ("at t = 0.002 s: the controller's log() must return a dict of arrays, "
                        "got list")
    assert err.quantity == "log"

    class NoDict(Varied):
        def log(self):
            return None

    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(gpi, NoDict(), *_start(gpi), 0.002, 1e-3, t0=0.5)
    assert str(info.value) == ("at t = 0.5 s: the controller's log() must return a dict of "
                               "arrays, got NoneType")


def test_a_mapping_with_the_same_keys_is_recorded(gpi):
    """A dict subclass (or another mapping) takes the checked path and records as a dict."""
    class Sub(dict):
        pass

    class Law(Varied):
        def log(self):
            return Sub(a=float(self.k), b=np.full(2, self.k))

    res = mmrbd.simulate(gpi, Law(), *_start(gpi), 0.003, 1e-3)
    np.testing.assert_array_equal(res.a, [1, 2, 3, 3])
    np.testing.assert_array_equal(res.b, np.repeat([[1.0], [2], [3], [3]], 2, axis=1))


@pytest.mark.parametrize("bad, what, got", [
    (lambda t: (np.zeros(3), np.zeros(2)), "y", (3,)),
    (lambda t: (np.zeros(2), np.zeros(1)), "y_ref", (1,)),
    (lambda t: (np.zeros(2), 0.0), "y_ref", ()),          # would broadcast
    (lambda t: ([0.0, 1.0, 2.0], [0.0, 1.0]), "y", (3,)),
])
def test_outputs_changing_shape_are_named(gpi, bad, what, got):
    def outputs(t, q, nu):
        return bad(t) if t > 0.0015 else (np.zeros(2), np.zeros(2))

    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(gpi, Varied(), *_start(gpi), 0.004, 1e-3, outputs=outputs)
    assert str(info.value) == (f"at t = 0.002 s: the outputs callback returned a bad {what}: "
                               f"{what} must have shape (2,), received shape {got}")
    assert (info.value.time, info.value.quantity) == (0.002, what)
    with pytest.raises(mmrbd.SimulationError) as info:
        mmrbd.simulate(gpi, Varied(), *_start(gpi), 0.004, 1e-3,
                       outputs=lambda t, q, nu: (q[:2], q[:2]) if t < 0.0015 else q[:2])
    assert str(info.value) == ("at t = 0.002 s: the outputs callback must return a pair "
                               "(y, y_ref), got ndarray")
