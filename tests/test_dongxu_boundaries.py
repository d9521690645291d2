"""The public boundaries in front of the Dong–Xu kernels (review 1): wrong-sized arguments give
a ShapeError naming the argument (never a write or read past a kernel's array), lists give the
numbers of arrays, the controller's snapshotted attributes are read-only (also after a copy),
and every reference returns one kind of array (one compiled signature per kernel)."""

from __future__ import annotations

import copy
import pickle
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import mmrbd
from mmrbd.controllers.chained import CarLikeChain, ThetaChain, XChain
from mmrbd.controllers.dongxu import DongXuGains, DongXuRobust
from mmrbd.controllers.references import (
    CirclePath,
    HolonomicReference,
    LinePath,
    SinusoidJoints,
    UnicycleReference,
)
from mmrbd.regressor import SlotineLiRegressor
from mmrbd.scenarios import scenario


def _state(robot, rng):
    q = robot.neutral() + rng.uniform(-0.4, 0.4, robot.nq)
    return q, *(rng.uniform(-0.5, 0.5, robot.nv) for _ in range(3))


# ------------------------------------------------------------------- SlotineLiRegressor (1a)
def test_regressor_torque_equals_mass_coriolis_gravity(dongxu):
    """Y a = M ξ̇ + C(q, q̇) ξ + G (Pinocchio's CRBA, Coriolis matrix, gravity: an oracle
    independent of the polarisation), through the checked and the unchecked methods."""
    reg = SlotineLiRegressor(dongxu)
    m, d = dongxu.model, dongxu.model.createData()
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, v, xi, xid = _state(dongxu, rng)
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        want = M @ xid + pin.computeCoriolisMatrix(m, d, q, v) @ xi \
            + pin.computeGeneralizedGravity(m, d, q)
        np.testing.assert_allclose(reg.torque(q, v, xi, xid), want, rtol=1e-10, atol=1e-10)
        np.testing.assert_array_equal(reg.torque(q, v, xi, xid),
                                      reg.torque_unchecked(q, v, xi, xid).copy())
        a = mmrbd.parameter_vector(dongxu)
        np.testing.assert_allclose(reg(q, v, xi, xid) @ a, want, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("method", ["torque", "__call__"])
@pytest.mark.parametrize("which", range(4))
@pytest.mark.parametrize("delta", [-2, 3])
def test_regressor_refuses_wrong_sizes(dongxu, method, which, delta):
    """A shorter or longer q, v, ξ or ξ̇: a ShapeError naming it and its shape (nq,) / (nv,)
    (the kernel would write v.shape[0] entries into (nv,) scratch, or read past ξ)."""
    reg = SlotineLiRegressor(dongxu)
    args = list(_state(dongxu, np.random.default_rng(6)))
    args[which] = np.full(args[which].size + delta, 0.3)
    name = ("q", "v", "xi", "xi_dot")[which]
    n = dongxu.nq if which == 0 else dongxu.nv
    with pytest.raises(mmrbd.ShapeError, match=rf"^{name} must have shape \({n},\)") as err:
        getattr(reg, method)(*args)
    assert err.value.received == (n + delta,)


def test_regressor_lists_and_non_numbers(dongxu):
    """Lists (and float32 or strided arrays) give the numbers of float64 arrays; text is a
    ConfigurationError naming the argument."""
    reg = SlotineLiRegressor(dongxu)
    q, v, xi, xid = _state(dongxu, np.random.default_rng(7))
    want_t, want_Y = reg.torque(q, v, xi, xid).copy(), reg(q, v, xi, xid)
    np.testing.assert_array_equal(reg.torque(list(q), list(v), list(xi), list(xid)), want_t)
    np.testing.assert_array_equal(reg(list(q), list(v), list(xi), list(xid)), want_Y)
    strided = np.repeat(xi, 2)[::2]
    np.testing.assert_array_equal(reg.torque(q, v, strided, xid), want_t)
    with pytest.raises(mmrbd.ConfigurationError, match="xi_dot"):
        reg.torque(q, v, xi, ["a"] * dongxu.nv)
