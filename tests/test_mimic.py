"""``load_robot(..., mimic=True)``: URDF ``<mimic>`` joints enforced through S.

Robots: the Panda (panda_finger_joint2 mimics panda_finger_joint1, multiplier 1, offset 0) on the
Dong–Xu base, and the same with the tag rewritten to multiplier 0.5, offset 0.01 (so a swapped
leader/follower or a dropped multiplier shows). TIAGo's URDF in example-robot-data has no
``<mimic>`` tags (its gripper is not in it), so it is not tested here.

Oracles: the substitution written here from the URDF text (xml.etree) applied to Pinocchio's M,
G and nonLinearEffects, a KKT solution with the mimic row written here, and energy.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import mmrbd
from mmrbd.paper_robots import urdf_path

from .helpers import panda_xml, urdf_mimic

BASE = urdf_path("dongxu_base.urdf")
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


@pytest.fixture(scope="module", params=["urdf", "rewritten"])
def case(request, erd):
    """(robot with mimic enforced, arm XML)."""
    xml = panda_xml(erd) if request.param == "urdf" else panda_xml(erd, 0.5, 0.01)
    robot = mmrbd.load_robot(base=BASE, arm=xml, mount="arm_mount", geometry=False, mimic=True)
    return robot, xml


def _substitution(robot: mmrbd.Robot, xml: str, q: np.ndarray) -> np.ndarray:
    """T (nv, m) by hand: the unicycle rows for (x, y, θ), the identity on the free joints, and
    the follower's row = multiplier × its leader's."""
    names = list(robot.velocity_names)
    mimic = urdf_mimic(xml)
    free = [n for n in names[3:] if n not in mimic]
    T = np.zeros((len(names), 2 + len(free)))
    T[0, 0], T[1, 0], T[2, 1] = math.cos(q[2]), math.sin(q[2]), 1.0
    for col, n in enumerate(free):
        T[names.index(n), 2 + col] = 1.0
    for f, (lead, m, _) in mimic.items():
        T[names.index(f), 2 + free.index(lead)] = m
    return T


def _state(robot: mmrbd.Robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = rng.uniform(-1.0, 1.0, robot.nq)
    q[robot.velocity_names.index(FINGERS[0])] = rng.uniform(0.0, 0.04)
    return robot.apply_mimic(q), rng.standard_normal(robot.n_reduced)


def test_layout(case):
    robot, xml = case
    (f, (lead, m, off)), = urdf_mimic(xml).items()
    assert f in robot.velocity_names and f not in robot.reduced_names
    assert f not in robot.input_names and lead in robot.input_names
    assert robot.n_reduced == robot.nv - 1 - 1  # one no-slip and one mimic constraint
    assert robot.composed.mimic == ((f, lead, m, off),)
    q = robot.apply_mimic(np.full(robot.nq, 0.02))
    assert q[robot.velocity_names.index(f)] == m * 0.02 + off


def test_reduced_terms_match_the_substitution_by_hand(case):
    """M̄ = Tᵀ M T, Ḡ = Tᵀ G and B̄ with T written here and Pinocchio's M, G (1e-12)."""
    robot, xml = case
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(1)
    for _ in range(3):
        q, nu = _state(robot, rng)
        T = _substitution(robot, xml, q)
        np.testing.assert_allclose(robot.null_space(q), T, atol=1e-15)
        r = robot.reduced(q, nu)
        M = pin.crba(model, data, q)
        np.testing.assert_allclose(r.M, T.T @ M @ T, rtol=0, atol=1e-12)
        G = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(r.G, T.T @ G, rtol=0, atol=1e-11)
        np.testing.assert_allclose(robot.constraint_jacobian(q) @ T, 0.0, atol=1e-15)


def test_reduced_acceleration_matches_kkt(case):
    """ν̇ vs [[M, Jᵀ], [J, 0]] with J = [no-slip row; e_f − m e_l] written here."""
    robot, xml = case
    model, data = robot.model, robot.model.createData()
    names = list(robot.velocity_names)
    (f, (lead, m, _)), = urdf_mimic(xml).items()
    rng = np.random.default_rng(2)
    for _ in range(3):
        q, nu = _state(robot, rng)
        tau = rng.standard_normal(robot.n_inputs)
        v = robot.velocity(q, nu)
        c, s = math.cos(q[2]), math.sin(q[2])
        J = np.zeros((2, robot.nv))
        J[0, :3] = [s, -c, 0.0]
        J[1, names.index(f)], J[1, names.index(lead)] = 1.0, -m
        Jdv = np.array([v[2] * (c * v[0] + s * v[1]), 0.0])
        M = pin.crba(model, data, q)
        h = pin.nonLinearEffects(model, data, q, v)
        K = np.block([[M, J.T], [J, np.zeros((2, 2))]])
        qdd = np.linalg.solve(K, np.concatenate((robot.input_matrix(q) @ tau - h, -Jdv)))[:-2]
        free = [i for i, n in enumerate(names[3:], 3) if n != f]
        expect = np.concatenate(([c * qdd[0] + s * qdd[1], qdd[2]], qdd[free]))
        got = mmrbd.reduced_acceleration(robot, q, nu, tau)
        np.testing.assert_allclose(got, expect, atol=1e-9 * (1 + np.abs(expect).max()))


def test_simulation_follower_tracks_leader_and_energy(case):
    robot, xml = case
    (f, (lead, m, off)), = urdf_mimic(xml).items()
    i_f, i_l = robot.velocity_names.index(f), robot.velocity_names.index(lead)
    q0 = robot.neutral()
    q0[3:10] = [0.2, -0.4, 0.1, -1.8, 0.3, 1.6, 0.5]
    q0[i_l] = 0.02
    q0 = robot.apply_mimic(q0)
    nu0 = np.zeros(robot.n_reduced)
    nu0[:2] = [0.3, 0.4]
    nu0[-1] = 0.05  # the fingers opening
    k = robot.input_names.index(lead)

    def squeeze(t, q, nu):
        tau = np.zeros(robot.n_inputs)
        tau[k] = 2.0 * math.sin(6.0 * t)
        return tau

    res = mmrbd.simulate(robot, squeeze, q0, nu0, duration=1.0, dt=1e-3)
    assert np.abs(res.q[:, i_l] - res.q[0, i_l]).max() > 1e-3  # the leader did move
    np.testing.assert_allclose(res.q[:, i_f], m * res.q[:, i_l] + off, rtol=0, atol=1e-9)
    free = mmrbd.simulate(robot, lambda t, q, nu: np.zeros(robot.n_inputs), q0, nu0,
                          duration=1.0, dt=1e-3)
    E = np.array([robot.energy(q, robot.velocity(q, nu)) for q, nu in zip(free.q, free.nu)])
    T = max(robot.kinetic_energy(q, robot.velocity(q, nu)) for q, nu in zip(free.q, free.nu))
    assert np.abs(E - E[0]).max() < 1e-6 * max(T, 1.0)


def test_default_and_locked_fingers_unchanged(erd):
    xml = panda_xml(erd)
    free = mmrbd.load_robot(base=BASE, arm=xml, mount="arm_mount", geometry=False)
    assert FINGERS[1] in free.reduced_names and free.composed.mimic == ()
    locked = mmrbd.load_robot(base=BASE, arm=xml, mount="arm_mount", geometry=False,
                              mimic=True, lock=FINGERS)
    assert locked.composed.mimic == () and not set(FINGERS) & set(locked.velocity_names)
    with pytest.raises(mmrbd.ModelError, match="follows 'panda_finger_joint1', which is locked"):
        mmrbd.load_robot(base=BASE, arm=xml, mount="arm_mount", geometry=False, mimic=True,
                         lock=FINGERS[:1])
    robot = mmrbd.load_robot(base=BASE, arm=xml, mount="arm_mount", geometry=False, mimic=True)
    with pytest.raises(mmrbd.UnknownNameError, match=f"unknown passive joint '{FINGERS[1]}'") as e:
        robot.with_passive({FINGERS[1]: {"damping": 1.0}})  # a follower is no coordinate of ν
    assert FINGERS[1] not in e.value.valid and FINGERS[0] in e.value.valid


def test_joint_states_round_trip(case):
    """ROS joint names both ways with the follower out of ν: its rate is m × the leader's."""
    robot, xml = case
    (f, (lead, m, _)), = urdf_mimic(xml).items()
    rng = np.random.default_rng(3)
    q, nu = _state(robot, rng)
    np.testing.assert_array_equal(
        robot.q_from_joint_positions(robot.joint_positions(q), base_pose=q[:3]), q)
    vel = robot.joint_velocities(q, nu)
    assert vel[f] == pytest.approx(m * vel[lead], rel=1e-15)
    np.testing.assert_allclose(robot.nu_from_joint_velocities(q, vel, base_twist=nu[:2]), nu,
                               rtol=0, atol=1e-15)
