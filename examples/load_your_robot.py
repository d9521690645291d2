"""Load a base URDF and an arm URDF, inspect the model, and simulate a few seconds.

Run: python examples/load_your_robot.py   (headless; prints numbers)
"""

import numpy as np

import mmrbd
from mmrbd.paper_robots import urdf_path

# 1. your robot: a base URDF (two coaxial wheel joints → a differential drive is recognised)
#    and an arm URDF mounted at a named link of the base.
robot = mmrbd.load_robot(
    base=urdf_path("dongxu_base.urdf"),
    arm=urdf_path("dongxu_arm.urdf"),
    mount="arm_mount",
    geometry=False,
)
print(robot.summary())

# 2. the dynamics at a configuration: q = [x, y, θ, arm joints], ν = [v, ω, arm rates]
q = np.array([0.0, 0.0, 0.3, 0.2, -0.4, 0.8])
nu = np.array([0.5, 0.1, 0.0, 0.2, -0.1])
M = robot.mass_matrix(q)                       # (nv, nv)
C = robot.coriolis_matrix(q, robot.velocity(q, nu))
G = robot.gravity(q)
red = robot.reduced(q, nu)                     # SᵀMS, SᵀMṠ + SᵀCS, SᵀG, SᵀB
print("M̄ =\n", red.M.round(4))
print("J S =", np.abs(robot.constraint_jacobian(q) @ robot.null_space(q)).max())

# 3. simulate 2 s with gravity compensation on the arm and a gentle push on the wheels
def controller(t, q, nu):
    red = robot.reduced(q, nu)
    # least-squares inputs for "hold the arm, accelerate forward at 0.2 m/s²"
    target = red.M @ np.r_[0.2, 0.0, -nu[2:] * 2.0] + red.C @ nu + red.G
    return np.linalg.lstsq(red.B, target, rcond=None)[0]


result = mmrbd.simulate(robot, controller, q, nu, duration=2.0, dt=1e-3)
print(f"final pose x = {result.q[-1, 0]:.3f} m, y = {result.q[-1, 1]:.3f} m, "
      f"v = {result.nu[-1, 0]:.3f} m/s (expected {0.5 + 0.2 * 2:.3f})")
