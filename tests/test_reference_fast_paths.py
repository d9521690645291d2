"""Oracles for the float fast paths of the references (controllers/references.py): each equals
the general path it short-cuts; and the chain layer's checked entry (controllers/chain_tracking.py;
its compiled kernel against the formulas written out: tests/test_dongxu_kernels.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmrbd.controllers.references import (
    CirclePath,
    FigureEightPath,
    SinusoidJoints,
    UnicycleReference,
)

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


def test_sinusoid_copies_its_arrays_so_both_paths_ignore_later_mutation():
    """An ndarray offset / amplitude mutated after construction: __call__ and the compiled
    fast path must both keep the constructed values (they once disagreed: 9.24 vs 0.34)."""
    off, amp = np.array([0.1, -0.2]), np.array([0.5, 0.3])
    arm = SinusoidJoints(off, amp, [0.5, 0.4], [0.1, 0.0])
    t = 0.7
    expect = 0.1 + 0.5 * math.sin(0.5 * t + 0.1)  # closed form, joint 0
    off[0], amp[0] = 9.0, 4.0
    q_arr, _, _ = arm(t)
    assert q_arr[0] == pytest.approx(expect, abs=1e-15)
    path = CirclePath(radius=2.0, rate=0.2)
    np.testing.assert_allclose(UnicycleReference(path, arm)(t).q, _general(path, arm)(t).q,
                               rtol=1e-14, atol=1e-15)


def test_unicycle_reference_memo_follows_a_reassigned_path_or_arm():
    """The memo of the last sample must not return the old path's (or arm's) sample at the
    same t after ``ref.path = other``."""
    arm = SinusoidJoints([0.0], [0.5], [0.5])
    a, b = CirclePath(radius=2.0, rate=0.2), CirclePath(radius=-1.0, rate=0.5, start=(1.0, 0.0))
    ref, t = UnicycleReference(a, arm), 1.3
    ref(t)
    ref.path = b
    np.testing.assert_array_equal(ref(t).q, UnicycleReference(b, arm)(t).q)
    arm2 = SinusoidJoints([0.4], [0.1], [0.2])
    ref.arm = arm2
    np.testing.assert_array_equal(ref(t).q, UnicycleReference(b, arm2)(t).q)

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


def test_sinusoid_arrays_equal_closed_form():
    off, amp, freq, ph = [0.1, -0.5], [0.5, 0.3], [0.5, 1.4], [0.0, 0.3]
    arm = SinusoidJoints(off, amp, freq, ph)
    for t in TIMES:
        q, qd, qdd = arm(t)
        arg = np.array(freq) * t + np.array(ph)
        np.testing.assert_allclose(q, np.array(off) + np.array(amp) * np.sin(arg),
                                   rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(qd, np.array(amp) * np.array(freq) * np.cos(arg),
                                   rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(qdd, -np.array(amp) * np.array(freq) ** 2 * np.sin(arg),
                                   rtol=1e-14, atol=1e-15)


def test_unicycle_reference_flat_output_closed_form_on_a_circle():
    """The flat map on a circle of radius R at rate w: v* = |R w|, ω* = w, v̇* = ω̇* = 0,
    (x*, y*) on the circle; both code paths."""
    path = CirclePath(radius=1.3, rate=0.6, start=(0.2, -0.1))
    arm = SinusoidJoints([0.0], [0.5], [0.5])
    for ref in (UnicycleReference(path, arm), _general(path, arm)):
        for t in TIMES:
            s = ref(t)
            assert s.nu[0] == pytest.approx(1.3 * 0.6, rel=1e-14)
            assert s.nu[1] == pytest.approx(0.6, rel=1e-14)
            np.testing.assert_allclose(s.nudot[:2], 0.0, atol=1e-14)
            assert math.hypot(s.q[0] - 0.2, s.q[1] - 1.2) == pytest.approx(1.3, rel=1e-14)
            assert not (s.q.flags.writeable or s.nu.flags.writeable
                        or s.nudot.flags.writeable)


def test_unicycle_reference_refuses_a_path_at_rest():
    import mmrbd

    class Still:
        def __call__(self, t):
            z = np.zeros(2)
            return z, z, z, z

    arm = SinusoidJoints([0.0], [0.5], [0.5])
    with pytest.raises(mmrbd.ControllerError, match="undefined at rest"):
        UnicycleReference(Still(), arm)(0.0)
    with pytest.raises(mmrbd.ControllerError, match="undefined at rest"):
        UnicycleReference(CirclePath(radius=1.0, rate=0.0), arm)(0.0)


def test_chain_evaluate_accepts_lists_and_checks_its_inputs():
    import mmrbd
    from mmrbd.controllers.chain_tracking import ChainGains, ChainTracking

    ct = ChainTracking(ChainGains(k=(1.0,)))
    lists = ([0.1, 0.2, 0.3], [1.0, 0.5], [0.0, 0.1, 0.2], [0.8, 0.4], [0.0, 0.1], 0.05)
    r, ra = ct.evaluate(*lists), ct.evaluate(*(np.asarray(v) for v in lists))
    for x, y in zip(r, ra):
        np.testing.assert_array_equal(x, y)
    with pytest.raises(mmrbd.ModelError, match="z must be a vector of the chain's length s = 3"):
        ct.evaluate([0.1, 0.2], *lists[1:])
    with pytest.raises(mmrbd.ModelError, match="u must be a vector of length = 2"):
        ct.evaluate(lists[0], [1.0, 0.5, 0.0], *lists[2:])
    with pytest.raises(mmrbd.ModelError, match=r"z\* must"):
        ct.evaluate(lists[0], lists[1], [[0.0, 1.0], [2.0]], *lists[3:])
    with pytest.raises(mmrbd.ConfigurationError, match="numbers"):
        ct.evaluate(lists[0], ["a", "b"], *lists[2:])
    with pytest.raises(mmrbd.ConfigurationError, match="non-finite"):
        ct.evaluate([0.1, np.nan, 0.3], *lists[1:])
    with pytest.raises(mmrbd.ConfigurationError, match="p must be a real number"):
        ct.evaluate(*lists[:5], "x")


def test_psi_matrix_rejects_bad_arguments_with_mmrbd_errors():
    import mmrbd
    from mmrbd.controllers.chain_tracking import psi_matrix

    with pytest.raises(mmrbd.ConfigurationError, match="integer"):
        psi_matrix((1.0, 2.0), 4.5)
    with pytest.raises(mmrbd.ConfigurationError, match="k"):
        psi_matrix("a", 4)
    with pytest.raises(mmrbd.ConfigurationError, match=r"k\[0\] \(k_1\)"):
        psi_matrix(("a",), 4)
    with pytest.raises(mmrbd.ConfigurationError, match="> 0"):
        psi_matrix((-1.0, 2.0), 5)
    np.testing.assert_array_equal(psi_matrix((2.0,), 4.0), psi_matrix((2.0,), 4))


def test_heading_branch_equals_wrap_angle_form():
    from mmrbd.angles import wrap_angle
    from mmrbd.scenarios.core import _heading_branch

    rng = np.random.default_rng(7)
    for scale in (1.0, 10.0, 1e3):
        for _ in range(2000):
            q_ref, q = rng.normal(size=6) * scale, rng.normal(size=6) * scale
            out = _heading_branch(q_ref, q)
            want = q_ref.copy()
            want[2] = q[2] + wrap_angle(q_ref[2] - q[2])
            np.testing.assert_array_equal(out, want)
            assert abs(out[2] - q[2]) <= math.pi + 1e-9 * scale
            k = (out[2] - q_ref[2]) / (2 * math.pi)  # θ* moved by whole turns only
            assert abs(k - round(k)) < 1e-9 * scale


def test_measurement_noise_checks_shapes_once_per_shape():
    import mmrbd
    from mmrbd.sensors import MeasurementNoise

    seen = []
    noisy = MeasurementNoise(lambda t, q, nu: seen.append((q, nu)), [0.1, 0.2, 0.0], 0.5, seed=4)
    noisy(0.0, np.zeros(3), np.zeros(2))
    noisy(0.0, np.zeros(3), np.zeros(2))
    rng = np.random.default_rng(4)  # the same stream: q noise, then ν noise, per call
    for q, nu in seen:
        np.testing.assert_array_equal(q, np.array([0.1, 0.2, 0.0]) * rng.standard_normal(3))
        np.testing.assert_array_equal(nu, 0.5 * rng.standard_normal(2))
    with pytest.raises(mmrbd.ShapeError, match="q_std"):  # a new shape is checked again
        noisy(0.0, np.zeros(4), np.zeros(2))


@pytest.mark.parametrize("path", [FigureEightPath(4.0, 2.0, 20.0, start=(0.3, -0.2)),
                                  CirclePath(radius=-1.5, rate=0.7)], ids=["eight", "circle"])
def test_unicycle_reference_derivatives_by_central_differences(path):
    """ν̇* = dν*/dt and q̇* = S_b(q*) ν* = dq*/dt (central differences), on a path whose
    speed and curvature change (the general path's flat map) and on the circle (fast path)."""
    from mmrbd.bases import unicycle_null_space

    ref = UnicycleReference(path, SinusoidJoints([0.0, 0.3], [0.5, 0.2], [0.5, 1.1]))
    h = 1e-5
    for t in (0.3, 2.9, 6.1, 13.7):
        s, sp, sm = ref(t), ref(t + h), ref(t - h)
        np.testing.assert_allclose(s.nudot, (sp.nu - sm.nu) / (2 * h), rtol=1e-6, atol=1e-8)
        qd = np.concatenate((unicycle_null_space(s.q) @ s.nu[:2], s.nu[2:]))
        np.testing.assert_allclose(qd, (sp.q - sm.q) / (2 * h), rtol=1e-6, atol=1e-8)
