"""Slotine–Li regressor, chained form, and the Dong–Xu robust controller (issue: Dong–Xu)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mmrbd
from mmrbd.controllers.chained import ThetaChain, XChain
from mmrbd.controllers.dongxu import (
    DongXuGains,
    DongXuRobust,
    RobustnessBound,
    chained_dynamics,
)
from mmrbd.controllers.references import CirclePath, RefSample, SinusoidJoints, UnicycleReference
from mmrbd.regressor import inertial_bodies, parameter_vector, slotine_li_regressor

from .conftest import random_state


@pytest.mark.parametrize("name", ["dongxu", "panda_on_base", "gpi"])
def test_regressor_reproduces_dynamics(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(30)
    a = parameter_vector(robot)
    assert a.size == 10 * len(inertial_bodies(robot)) and a.size < 10 * robot.nv
    for _ in range(10):
        q, _ = random_state(robot, rng)
        v, xi, xid = (rng.standard_normal(robot.nv) for _ in range(3))
        Y = slotine_li_regressor(robot, q, v, xi, xid)
        ref = robot.mass_matrix(q) @ xid + robot.coriolis_matrix(q, v) @ xi + robot.gravity(q)
        np.testing.assert_allclose(Y @ a, ref, atol=1e-9 * max(1.0, np.abs(ref).max()))


def test_regressor_parameter_error_of_a_perturbed_plant(dongxu):
    plant = dongxu.with_parameters(masses={"link2": 1.2})
    bodies = inertial_bodies(dongxu)
    da = parameter_vector(plant, bodies) - parameter_vector(dongxu, bodies)
    assert np.count_nonzero(np.abs(da) > 1e-12) > 0
    assert da[10 * bodies.index(5)] == pytest.approx(0.2 * 2.5)  # link2's mass, joint 5


@pytest.mark.parametrize("chain", [ThetaChain(), XChain()], ids=["theta", "x"])
def test_chained_form_kinematics(chain):
    rng = np.random.default_rng(31)
    for _ in range(20):
        qI = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-1.2, 1.2)])
        nuI = rng.standard_normal(2)
        u = chain.u(qI, nuI)
        qdot = np.array([nuI[0] * math.cos(qI[2]), nuI[0] * math.sin(qI[2]), nuI[1]])
        np.testing.assert_allclose(chain.omega(qI) @ u, qdot, atol=1e-12)  # q̇ = Ω u
        eps = 1e-6
        zd = (chain.z(qI + eps * qdot) - chain.z(qI - eps * qdot)) / (2 * eps)
        z = chain.z(qI)
        np.testing.assert_allclose(zd, [u[0], z[2] * u[0], u[1]], atol=1e-7)  # (10)
        Od = (chain.omega(qI + eps * qdot) - chain.omega(qI - eps * qdot)) / (2 * eps)
        np.testing.assert_allclose(chain.omega_dot(qI, nuI), Od, atol=1e-7)


def test_chain_reference_derivative():
    ref = UnicycleReference(CirclePath(1.5, 0.3), SinusoidJoints([0.0], [0.1], [1.0]))
    for chain in (ThetaChain(), XChain()):
        t, eps = 0.7, 1e-6
        _, _, ud = chain.reference(ref(t).q[:3], ref(t).nu[:2], ref(t).nudot[:2])
        up = chain.reference(ref(t + eps).q[:3], ref(t + eps).nu[:2], ref(t + eps).nudot[:2])[1]
        um = chain.reference(ref(t - eps).q[:3], ref(t - eps).nu[:2], ref(t - eps).nudot[:2])[1]
        np.testing.assert_allclose(ud, (up - um) / (2 * eps), atol=1e-6)


def test_reduced_chained_model_skew(dongxu):
    rng = np.random.default_rng(32)
    chain = ThetaChain()
    for _ in range(10):
        q, nu = random_state(dongxu, rng)
        M2, C2, _, _ = chained_dynamics(dongxu, chain, q, nu)
        qdot = dongxu.velocity(q, nu)
        eps = 1e-6

        def m2(x, nu=nu):
            return chained_dynamics(dongxu, chain, x, nu)[0]

        N = (m2(q + eps * qdot) - m2(q - eps * qdot)) / (2 * eps) - 2 * C2
        np.testing.assert_allclose(N + N.T, 0, atol=1e-6 * max(1.0, np.abs(M2).max()))


def _ref():
    return UnicycleReference(CirclePath(1.5, 0.3),
                             SinusoidJoints([0.0, -0.5, 0.8], [0.4, 0.3, 0.3], [0.5, 0.4, 0.6]))


def test_lyapunov_function_decreases_with_exact_parameters(dongxu):
    """ρ = χ1 = 0, exact model, continuous evaluation: V̇ ≤ −μ2 p² − … ≤ 0."""
    ref = _ref()
    ctrl = DongXuRobust(dongxu, ref, 1e-3,
                        gains=DongXuGains(mu1=4.0, mu2=4.0, mu3=2.0, k1=10.0, K_II=5.0, Kp=25.0))
    q0 = ref(0.0).q + np.array([-0.2, 0.2, 0.15, 0.2, 0.1, -0.1])
    res = mmrbd.simulate(dongxu, ctrl, q0, np.zeros(5), 6.0, 1e-3, continuous=True)
    V = res.V
    assert V[-1] < 0.2 * V[0]
    assert np.all(np.diff(V) <= 1e-9 * V[0])


def test_shortened_dongxu_run_converges():
    res = mmrbd.run_scenario("dongxu", duration=15.0)
    e = res.error.copy()
    e[:, 2] = mmrbd.wrap_angle(e[:, 2])
    n = np.linalg.norm(e, axis=1)
    assert n[0] > 0.3
    assert n[res.t >= 13.0].max() < 0.1
    assert res.meta["rho"] > 0 and "V" in res.logs
    tail = res.t >= 10.0
    assert np.abs(np.diff(res.tau[tail], axis=0)).mean() < 0.1  # no chattering


def test_chattering_below_the_sampling_threshold(dongxu):
    """ERRATA: held over T, δ < δ_c makes the robust torques chatter; the guard prevents it."""
    plant = dongxu.with_parameters(masses={"base_link": 1.2, "link2": 1.15, "link3": 1.2})
    bodies = inertial_bodies(dongxu)
    rho = 1.1 * np.linalg.norm(parameter_vector(plant, bodies) - parameter_vector(dongxu, bodies))
    ref = _ref()
    q0 = ref(0.0).q
    runs = {}
    for margin in (0.0, 2.0):
        ctrl = DongXuRobust(dongxu, ref, 1e-3, rho=rho,
                            delta=RobustnessBound(delta0=0.01, alpha=1.0, floor=0.01),
                            sampling_margin=margin)
        res = mmrbd.simulate(plant, ctrl, q0, ref(0.0).nu, 1.5, 1e-3, control_period=1e-3)
        runs[margin] = np.abs(np.diff(res.tau[res.t >= 1.0], axis=0)).mean()
        if margin:
            assert np.all(res.delta >= margin * res.delta_c - 1e-12)
    assert runs[0.0] > 1.0      # N m per sample: chattering
    assert runs[2.0] < 0.05


def test_failure_modes_are_reported(dongxu):
    still = UnicycleReference(CirclePath(1.5, 0.3), SinusoidJoints([0, 0, 0], [0, 0, 0], [0, 0, 0]))

    def straight(t):  # ω* = 0: the z1 = θ chain is not controllable along it
        return RefSample(np.array([0.45 * t, 0, 0, 0, 0, 0]), np.array([0.45, 0, 0, 0, 0]),
                         np.zeros(5))

    ctrl = DongXuRobust(dongxu, straight, 1e-3)
    with pytest.raises(mmrbd.ControllerError, match=r"t = 0 s: reference u1\* = 0 .*chain"):
        mmrbd.simulate(dongxu, ctrl, dongxu.neutral(), np.zeros(5), 0.1)
    ctrl = DongXuRobust(dongxu, still, 1e-3, chain=XChain())
    q0 = dongxu.neutral()
    q0[2] = math.pi / 2 - 0.01
    with pytest.raises(mmrbd.ControllerError, match="z1 = x is singular"):
        mmrbd.simulate(dongxu, ctrl, q0, np.zeros(5), 0.1)


def test_robustness_bound_forms():
    assert RobustnessBound(2.0, 0.5, "exp")(2.0) == pytest.approx(2.0 * math.exp(-1.0))
    assert RobustnessBound(2.0, 2.0, "power")(1.0) == pytest.approx(0.5)
    assert RobustnessBound(2.0, 0.5, "exp", floor=0.1)(100.0) == 0.1
    with pytest.raises(mmrbd.ModelError, match="alpha > 1"):
        RobustnessBound(1.0, 1.0, "power")


def test_needs_differential_drive(rigatos):
    with pytest.raises(mmrbd.ModelError, match="differential-drive"):
        DongXuRobust(rigatos, _ref(), 1e-3)
