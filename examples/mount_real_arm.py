"""Mount a real arm (example-robot-data's Panda) on a bundled differential-drive base and look
at its reduced dynamics.

Run: python examples/mount_real_arm.py   (needs example-robot-data: pip install example-robot-data)
"""

import numpy as np

import mmrbd
from mmrbd.paper_robots import urdf_path
from mmrbd.scenarios.dongxu import panda_urdf

robot = mmrbd.load_robot(
    base=urdf_path("dongxu_base.urdf"),        # two wheels → DifferentialDrive recognised
    arm=panda_urdf(),                          # …/panda_description/urdf/panda.urdf
    mount="arm_mount",                         # a link of the base
    mount_pose=np.eye(4),                      # or a pin.SE3 / 4×4 offset
    lock=("panda_finger_joint1", "panda_finger_joint2"),
    geometry=False,
)
print(robot.summary())
q = robot.neutral()
q[3:10] = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]
red = robot.reduced(q, np.zeros(robot.n_reduced))
print("reduced mass matrix SᵀMS diagonal:", np.diag(red.M).round(4))
print("gravity torques on the arm [N m]:", robot.gravity(q)[3:].round(3))
print("end effector at", robot.frame_position(q, "panda_hand").round(3), "m")
