"""Dong–Xu on the car-like base (chain s = 4): the scenario's reference is feasible, DongXuRobust
accepts the car-like chain and refuses mismatches, and the ``dongxu-carlike`` scenario tracks."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd
from mmrbd.controllers.chain_tracking import ChainGains
from mmrbd.controllers.chained import CarLikeChain, ThetaChain
from mmrbd.controllers.dongxu import DongXuGains, DongXuRobust
from mmrbd.controllers.references import SinusoidJoints
from mmrbd.paper_robots import urdf_path
from mmrbd.scenarios import run_scenario
from mmrbd.scenarios.carlike import ChainedReference, sine_lane

BASE = mmrbd.CarLike(wheelbase=0.5, wheel_radius=0.1)


@pytest.fixture(scope="module")
def car() -> mmrbd.Robot:
    return mmrbd.load_robot(base=urdf_path("dongxu_base.urdf"), arm=urdf_path("dongxu_arm.urdf"),
                            mount="arm_mount", base_model=BASE, geometry=False)


def _ref(speed: float = 0.4) -> ChainedReference:
    return ChainedReference(CarLikeChain(BASE), sine_lane(0.5, 10.0, speed),
                            SinusoidJoints([0.0, -0.5, 0.8], [0.4, 0.3, 0.3], [0.5, 0.4, 0.6]))


def test_chained_reference_is_feasible_and_consistent(car):
    """q̇* (central difference) = S(q*) ν*, ν̇* = dν*/dt, and the chain maps q* back to the
    path's z*, u*, u̇*."""
    ref, chain, path = _ref(), CarLikeChain(BASE), sine_lane(0.5, 10.0, 0.4)
    h = 1e-5
    for t in (0.0, 1.3, 4.7, 9.1):
        s = ref(t)
        qd = (ref(t + h).q - ref(t - h).q) / (2 * h)
        np.testing.assert_allclose(qd, car.null_space(s.q) @ s.nu, atol=1e-8)
        nud = (ref(t + h).nu - ref(t - h).nu) / (2 * h)
        np.testing.assert_allclose(s.nudot, nud, atol=1e-7)
        z, u, ud = chain.reference(s.q[:4], s.nu[:2], s.nudot[:2])
        zp, up, udp = path(t)
        np.testing.assert_allclose(z, zp, atol=1e-12)
        np.testing.assert_allclose(u, up, atol=1e-12)
        np.testing.assert_allclose(ud, udp, atol=1e-12)


def test_dongxu_accepts_the_car_like_chain_and_refuses_mismatches(car):
    ctrl = DongXuRobust(car, _ref(), 1e-3, gains=DongXuGains(k=(2.0, 16.0)))
    assert isinstance(ctrl.chain, CarLikeChain) and ctrl.n2 == 3
    tau = ctrl(0.0, _ref()(0.0).q + 0.01, np.zeros(car.n_reduced))
    assert tau.shape == (5,) and np.all(np.isfinite(tau))
    with pytest.raises(mmrbd.ModelError, match="CarLikeChain"):
        DongXuRobust(car, _ref(), 1e-3, chain=ThetaChain(), gains=DongXuGains(k=(2.0, 16.0)))
    other = CarLikeChain(mmrbd.CarLike(wheelbase=0.7, wheel_radius=0.1))
    with pytest.raises(mmrbd.ModelError, match="CarLikeChain"):
        DongXuRobust(car, _ref(), 1e-3, chain=other, gains=DongXuGains(k=(2.0, 16.0)))
    with pytest.raises(mmrbd.ModelError, match="needs s − 2 = 2 gains"):
        DongXuRobust(car, _ref(), 1e-3)  # DongXuGains' default is the s = 3 chain's (k1,)
    # the paper's χ1 on the car-like base: ‖Ω‖₂ [c1 + c2 (‖q̇_I‖ + ‖q̇_II‖)], q̇_I (4,)
    paper = DongXuRobust(car, _ref(), 1e-3, gains=DongXuGains(k=(2.0, 16.0)), c1=0.5, c2=0.2)
    q, nu = _ref()(0.0).q + 0.01, np.full(car.n_reduced, 0.1)
    paper(0.0, q, nu)
    log = paper.log()
    Om = np.zeros((car.nv, car.n_reduced))
    Om[:4, :2], Om[4:, 2:] = CarLikeChain(BASE).omega(q[:4]), np.eye(car.nv - 4)
    qdot = Om @ np.concatenate((CarLikeChain(BASE).u(q[:4], nu[:2]), nu[2:]))
    chi1 = np.linalg.norm(Om, 2) * (0.5 + 0.2 * (np.linalg.norm(qdot[:4])
                                                  + np.linalg.norm(qdot[4:])))
    assert log["chi1"] == pytest.approx(chi1, rel=1e-12)
    with pytest.raises(mmrbd.ConfigurationError, match="k_2"):
        DongXuGains(k=(2.0, 0.0))


def test_car_like_reference_needs_u1_star(car):
    """u1* = v* cos θ* below CarLikeChain.min_rate: the controller refuses the reference."""
    ctrl = DongXuRobust(car, _ref(speed=1e-4), 1e-3, gains=DongXuGains(k=(2.0, 16.0)))
    with pytest.raises(mmrbd.ControllerError, match="u1\\* bounded away from zero"):
        ctrl(0.0, _ref(speed=1e-4)(0.0).q, np.zeros(car.n_reduced))


@pytest.mark.slow
def test_dongxu_carlike_tracks():
    """The scenario, 12 s instead of 30: from ‖q0 − q*(0)‖ = 0.37 the error is below 1e-2 over
    [10, 12] s (measured 2.2e-3; the 30 s run: 1.9e-3 over its last 5 s, the issue's target
    2e-2), and the hypothesis of the proof holds (true parameters inside the a-priori bounds:
    ratio 0.75)."""
    r = run_scenario("dongxu-carlike", duration=12.0)
    err = np.linalg.norm(r.y - r.y_ref, axis=1)
    assert err[0] > 0.3
    assert err[r.t >= 10.0].max() < 1e-2
    assert r.meta["parameter_bound_ratio"] <= 1.0


def test_gains_k_is_checked_and_stored_as_a_tuple():
    """k goes through ChainGains' checks: a scalar or a string is refused naming k (a string
    would iterate into digits, '12' → (1, 2)), a list is stored as the checked tuple of floats
    (the dataclass is frozen), and k with a non-default k1 is refused (k1 would be ignored)."""
    for bad in (2.0, "12", b"12"):
        with pytest.raises(mmrbd.ConfigurationError, match=r"DongXuGains\.k: .*sequence"):
            DongXuGains(k=bad)  # type: ignore[arg-type]
    with pytest.raises(mmrbd.ConfigurationError, match="sequence"):
        ChainGains(k="12")  # type: ignore[arg-type]
    g = DongXuGains(k=[2, 16.0])
    assert g.k == (2.0, 16.0) and type(g.k) is tuple and all(type(v) is float for v in g.k)
    with pytest.raises(mmrbd.ConfigurationError, match="k1=5"):
        DongXuGains(k=(1.0, 2.0), k1=5.0)
    assert DongXuGains(k=(1.0, 2.0), k1=1.0).k == (1.0, 2.0)  # k1 at its default: k alone
