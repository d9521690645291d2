"""Oracles for the float fast paths of the references (controllers/references.py) and of the
chain layer (controllers/chain_tracking.py): each equals the general path it short-cuts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmrbd.controllers.references import CirclePath, SinusoidJoints, UnicycleReference

TIMES = (0.0, 0.013, 0.37, 1.9, 7.25, 31.4)


class _Wrapped:
    """A path of no known type (the general code path) with the circle's own heading."""

    def __init__(self, path):
        self.path = path

    def __call__(self, t):
        return self.path(t)

    def heading(self, t):
        return self.path.heading(t)


def _general(path, arm):
    """The same reference through the general code path (callables of no known type)."""
    return UnicycleReference(_Wrapped(path), lambda t: arm(t))


@pytest.mark.parametrize("radius, rate", [(2.0, 0.2), (-1.5, 0.7), (3.0, -0.4)])
def test_unicycle_reference_circle_sinusoid_fast_path_equals_general(radius, rate):
    path = CirclePath(radius=radius, rate=rate, start=(0.3, -0.2))
    arm = SinusoidJoints([0.0, -0.5, 0.8], [0.5, 0.3, 0.3], [0.5, 0.4, 0.6], [0.1, 0.0, -1.0])
    fast, slow = UnicycleReference(path, arm), _general(path, arm)
    for t in TIMES:
        a, b = fast(t), slow(t)
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-15)
    # and the heading against the closed form θ* = rate t (+π backwards)
    for t in TIMES:
        th = rate * t + (0.0 if radius * rate >= 0 else math.pi)
        assert fast(t).q[2] == pytest.approx(th, abs=1e-12)


def test_circle_floats_match_closed_form():
    r, w, x0, y0 = 1.7, 0.45, 0.2, -0.4
    path = CirclePath(radius=r, rate=w, start=(x0, y0))
    for t in TIMES:
        p, pd, pdd, pddd = path(t)
        s, c = math.sin(w * t), math.cos(w * t)
        np.testing.assert_allclose(p, [x0 + r * s, y0 + r - r * c], atol=1e-14)
        np.testing.assert_allclose(pd, [r * w * c, r * w * s], atol=1e-14)
        np.testing.assert_allclose(pdd, [-r * w**2 * s, r * w**2 * c], atol=1e-14)
        np.testing.assert_allclose(pddd, [-r * w**3 * c, -r * w**3 * s], atol=1e-14)


def test_sinusoid_lists_equal_arrays_and_closed_form():
    off, amp, freq, ph = [0.1, -0.5], [0.5, 0.3], [0.5, 1.4], [0.0, 0.3]
    arm = SinusoidJoints(off, amp, freq, ph)
    for t in TIMES:
        lists, arrays = arm._lists(t), arm(t)
        for x, y in zip(lists, arrays):
            np.testing.assert_allclose(x, y, rtol=1e-14, atol=1e-15)
        arg = np.array(freq) * t + np.array(ph)
        np.testing.assert_allclose(lists[0], np.array(off) + np.array(amp) * np.sin(arg))
        np.testing.assert_allclose(lists[1], np.array(amp) * np.array(freq) * np.cos(arg))
        np.testing.assert_allclose(lists[2], -np.array(amp) * np.array(freq) ** 2 * np.sin(arg))
