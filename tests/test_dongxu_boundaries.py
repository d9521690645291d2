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


# ----------------------------------------------------------------------------- chains (2)
def _chains(carlike):
    return [(ThetaChain(origin=(0.3, -0.2)), 3), (XChain(), 3),
            (CarLikeChain(carlike.base_model), 4)]


def test_chains_refuse_wrong_lengths(carlike):
    """z / maps / reference of every chain: a q_I or ν_I of the wrong length is a ShapeError
    naming it (ThetaChain's compiled maps read past a short array; the others raised
    IndexError or used the first entries of a long one)."""
    for chain, nb in _chains(carlike):
        qI, nuI = np.array([0.4, -0.3, 0.2, 0.1][:nb]), np.array([0.7, 0.2])
        for bad in (qI[:nb - 1], np.append(qI, 1.0), qI.reshape(nb, 1)):
            for method, args in (("z", (bad,)), ("maps", (bad, nuI)),
                                 ("reference", (bad, nuI, nuI))):
                with pytest.raises(mmrbd.ShapeError, match=rf"q_I must have shape \({nb},\)"):
                    getattr(chain, method)(*args)
        for bad in (nuI[:1], np.append(nuI, 1.0)):
            with pytest.raises(mmrbd.ShapeError, match=r"nu_I must have shape \(2,\)"):
                chain.maps(qI, bad)
            with pytest.raises(mmrbd.ShapeError, match=r"nu_I must have shape \(2,\)"):
                chain.reference(qI, bad, nuI)
            with pytest.raises(mmrbd.ShapeError, match=r"nu_I_dot must have shape \(2,\)"):
                chain.reference(qI, nuI, bad)
        # lists: the numbers of arrays
        for a, b in zip(chain.maps(list(qI), list(nuI)), chain.maps(qI, nuI)):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(chain.z(list(qI)), chain.z(qI))


def test_evaluate_checks_xc(dongxu):
    """DongXuRobust.evaluate: xc of a wrong size is a ShapeError (the kernel read xc[0] out of
    range); a list [p] gives the numbers of np.array([p])."""
    ctrl = _controller(dongxu)
    ref = ctrl.reference(0.4)
    q, nu = ref.q + 0.05, ref.nu + 0.02
    for bad in (np.zeros(0), np.zeros(2), np.zeros((1, 1))):
        with pytest.raises(mmrbd.ShapeError, match=r"xc must have shape \(1,\)"):
            ctrl.evaluate(0.4, q, nu, bad)
    want = ctrl.evaluate(0.4, q, nu, np.array([0.3]))[0].copy()
    np.testing.assert_array_equal(ctrl.evaluate(0.4, q, nu, [0.3])[0], want)
    # float32 / int [p]: converted at the boundary, so the compiled step keeps one signature
    from mmrbd.controllers import dongxu_kernels as K
    n = len(K.prepare_step.signatures)
    for other in (np.array([0.3], np.float32), np.array([0], np.int64)):
        tau = ctrl.evaluate(0.4, q, nu, other)[0]
        np.testing.assert_array_equal(
            tau, ctrl.evaluate(0.4, q, nu, np.array([float(other[0])]))[0])
    assert len(K.prepare_step.signatures) == n


# ---------------------------------------------------------------- read-only attributes (3)
def _controller(robot, **kw):
    ref = UnicycleReference(CirclePath(1.5, 0.3, start=(0.2, -0.4)),
                            SinusoidJoints([0.0, -0.5, 0.8], [0.4, 0.3, 0.3], [0.5, 0.4, 0.6]))
    gains = DongXuGains(mu1=4.0, mu2=3.0, mu3=2.0, k1=10.0, K_II=[5.0, 4.0, 3.0],
                        Kp=[25.0, 20.0, 15.0, 10.0, 5.0])
    return DongXuRobust(robot, ref, 1e-3, gains=gains, chain=ThetaChain(origin=(0.2, 1.1)),
                        **kw)


@pytest.mark.parametrize("how", ["original", "deepcopy", "pickle"])
def test_snapshotted_attributes_are_read_only(dongxu, how):
    """Kp, K_II, a0 are snapshots in the compiled step (and the guard's Kp): assigning one is
    a ConfigurationError saying to build a new controller, an in-place edit is refused by
    numpy, and both hold for a deep copy or an unpickled controller (a sweep copies setups:
    a writable copy would take edits the step silently ignores)."""
    ctrl = _controller(dongxu, rho=2.0, c1=0.3, c2=0.1)
    if how == "deepcopy":
        ctrl = copy.deepcopy(ctrl)
    elif how == "pickle":
        ctrl = pickle.loads(pickle.dumps(ctrl))
    np.testing.assert_array_equal(ctrl.Kp, [25.0, 20.0, 15.0, 10.0, 5.0])
    np.testing.assert_array_equal(ctrl.K_II, [5.0, 4.0, 3.0])
    np.testing.assert_array_equal(ctrl.a0, mmrbd.parameter_vector(dongxu))
    for name in ("Kp", "K_II", "a0"):
        arr = getattr(ctrl, name)
        assert arr.flags.writeable is False, name
        with pytest.raises(mmrbd.ConfigurationError, match=rf"{name} is read-only.*new "
                                                           r"controller"):
            setattr(ctrl, name, arr * 10.0)
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0


# ------------------------------------------------------------- one kind of reference (5)
def _kinds(sample):
    return [(a.dtype, a.flags.c_contiguous, a.flags.writeable) for a in sample]


def test_every_reference_returns_read_only_float64_arrays(carlike):
    """UnicycleReference (compiled circle and generic path), HolonomicReference and the
    car-like scenario's ChainedReference: read-only float64 C-contiguous arrays, so a compiled
    step sees one array type (a writable one would compile a second signature)."""
    arm = SinusoidJoints([0.0, -0.5, 0.8], [0.4, 0.3, 0.3], [0.5, 0.4, 0.6])
    refs = [UnicycleReference(CirclePath(1.5, 0.3), arm),
            UnicycleReference(LinePath(0.5, heading=0.3), arm),
            HolonomicReference(CirclePath(1.5, 0.3), arm),
            scenario("dongxu-carlike").build(duration=0.01).controller.reference]
    want = [(np.dtype(np.float64), True, False)] * 3
    for ref in refs:
        assert _kinds(ref(0.3)) == want, ref


def test_prepare_step_compiles_once_across_the_dongxu_scenarios():
    """A fresh process running dongxu and dongxu-carlike: prepare_step has one signature (the
    references' arrays are one kind; main compiled it twice)."""
    code = ("import warnings; warnings.simplefilter('ignore')\n"
            "from mmrbd.scenarios import scenario\n"
            "from mmrbd.faults import simulate_with_faults\n"
            "from mmrbd.controllers import dongxu_kernels as K\n"
            "for n in ('dongxu', 'dongxu-carlike'):\n"
            "    simulate_with_faults(scenario(n).build(duration=0.005), progress=False)\n"
            "print(len(K.prepare_step.signatures))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600, check=True)
    assert out.stdout.split()[-1] == "1", out.stdout + out.stderr
