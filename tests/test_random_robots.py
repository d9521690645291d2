"""Property-based tests on random valid robots: serial and branched arms with random joint types,
axes, placements and physically consistent inertias, on random bases."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mmrbd

finite = st.floats(-0.3, 0.3, allow_nan=False)
angles = st.floats(-3.1, 3.1, allow_nan=False)


def _inertia_xml(rng: np.random.Generator) -> str:
    m = rng.uniform(0.2, 3.0)
    a, b, c = rng.uniform(0.05, 0.5, 3)
    principal = m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = pin.rpy.rpyToMatrix(*rng.uniform(-3, 3, 3))
    Inn = R @ np.diag(principal) @ R.T
    com = rng.uniform(-0.2, 0.2, 3)
    return (f'<inertial><origin xyz="{com[0]} {com[1]} {com[2]}"/><mass value="{m}"/>'
            f'<inertia ixx="{Inn[0, 0]}" iyy="{Inn[1, 1]}" izz="{Inn[2, 2]}" ixy="{Inn[0, 1]}" '
            f'ixz="{Inn[0, 2]}" iyz="{Inn[1, 2]}"/></inertial>')


@st.composite
def robots(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    base_kind = draw(st.sampled_from(["diff", "holonomic", "car"]))
    n = draw(st.integers(1, 4))
    branched = draw(st.booleans())
    parts = [f'<link name="base">{_inertia_xml(rng)}</link>']
    if base_kind == "diff":
        b = rng.uniform(0.15, 0.4)
        r = rng.uniform(0.05, 0.2)
        for side, y in (("l", b), ("r", -b)):
            parts.append(f'<link name="w{side}"><collision><geometry><cylinder radius="{r}" '
                         f'length="0.03"/></geometry></collision></link>'
                         f'<joint name="jw{side}" type="continuous"><parent link="base"/>'
                         f'<child link="w{side}"/><origin xyz="0 {y} 0"/><axis xyz="0 1 0"/>'
                         "</joint>")
    names = ["base"]
    for i in range(n):
        parent = names[int(rng.integers(0, len(names)))] if branched else names[-1]
        jtype = ["revolute", "prismatic", "continuous"][int(rng.integers(0, 3))]
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        xyz, rpy = rng.uniform(-0.3, 0.3, 3), rng.uniform(-3, 3, 3)
        limit = ('<limit lower="-1" upper="1" effort="10" velocity="1"/>'
                 if jtype != "continuous" else "")
        parts.append(
            f'<link name="l{i}">{_inertia_xml(rng)}</link>'
            f'<joint name="j{i}" type="{jtype}"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>'
            f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>{limit}</joint>')
        names.append(f"l{i}")
    xml = f'<robot name="rand">{"".join(parts)}</robot>'
    base_model = {"diff": None, "holonomic": mmrbd.Holonomic(),
                  "car": mmrbd.CarLike(wheelbase=0.5, wheel_radius=0.1)}[base_kind]
    robot = mmrbd.load_robot(xml, base_model=base_model, geometry=False)
    q = np.zeros(robot.nq)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for k in range(robot.nq):
        q[k] = rng.uniform(max(lo[k], -2.0), min(hi[k], 2.0))
    if robot.n_base == 4:
        q[3] = rng.uniform(-1, 1)
    return robot, q, rng.standard_normal(robot.n_reduced), rng.standard_normal(robot.n_inputs)


# derandomize: CI sees the same examples every run; MMRBD_HYPOTHESIS_EXAMPLES=500 explores more
SETTINGS = settings(max_examples=int(os.environ.get("MMRBD_HYPOTHESIS_EXAMPLES", "25")),
                    deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@SETTINGS
@given(robots())
def test_random_robot_model_axioms(sample):
    robot, q, nu, _ = sample
    M = robot.mass_matrix(q)
    assert np.allclose(M, M.T) and np.linalg.eigvalsh(M)[0] > 0
    v = robot.velocity(q, nu)
    eps = 1e-6
    Mdot = (robot.mass_matrix(q + eps * v) - robot.mass_matrix(q - eps * v)) / (2 * eps)
    N = Mdot - 2 * robot.coriolis_matrix(q, v)
    assert np.allclose(N + N.T, 0, atol=1e-6 * max(1.0, np.abs(Mdot).max()))
    J, S = robot.constraint_jacobian(q), robot.null_space(q)
    assert np.allclose(J @ S, 0, atol=1e-14)
    assert np.linalg.matrix_rank(S) == robot.n_reduced


@SETTINGS
@given(robots())
def test_random_robot_reduced_dynamics_equals_kkt(sample):
    robot, q, nu, tau = sample
    S, Sd = robot.null_space(q), robot.null_space_dot(q, nu)
    v = S @ nu
    J = robot.constraint_jacobian(q)
    qdd = S @ mmrbd.reduced_acceleration(robot, q, nu, tau) + Sd @ nu
    data = robot.model.createData()
    gen = robot.input_matrix(q) @ tau
    if J.shape[0]:
        eps = 1e-6
        Jd = (robot.constraint_jacobian(q + eps * v) - robot.constraint_jacobian(q - eps * v)) / (
            2 * eps)
        ref = pin.forwardDynamics(robot.model, data, q, v, gen, J, Jd @ v)
    else:
        ref = pin.aba(robot.model, data, q, v, gen)
    assert np.allclose(qdd, ref, atol=1e-6 * max(1.0, np.abs(ref).max()))
