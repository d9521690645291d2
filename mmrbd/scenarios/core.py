"""Scenarios of the core framework: computed torque on the reduced model (baseline)."""

from __future__ import annotations

import math

import numpy as np

from ..paper_robots import load_paper_robot
from .registry import ScenarioSetup, register


def _heading_branch(q_ref: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Express the reference heading on the robot's branch (θ* + 2πk nearest θ): θ +
    :func:`mmrbd.angles.wrap_angle` (θ* − θ), in Python floats (it runs every step)."""
    out = np.array(q_ref, dtype=float)
    th = float(q[2])  # Python floats: wrap_angle's arithmetic without the 0-d arrays
    out[2] = th + ((float(q_ref[2]) - th + math.pi) % (2.0 * math.pi) - math.pi)
    return out


@register(
    "dongxu-ct-nominal",
    "computed torque on the reduced model of the Dong–Xu robot, exact model, circle + arm "
    "sinusoids, starting off the reference",
    "Dong and Xu (robot); baseline controller",
)
def dongxu_ct_nominal(duration: float = 20.0, dt: float = 1e-3, kp: float = 4.0,
                      kd: float = 4.0) -> ScenarioSetup:
    from mmrbd.controllers.computed_torque import ComputedTorque
    from mmrbd.controllers.references import CirclePath, SinusoidJoints, UnicycleReference

    robot = load_paper_robot("dongxu")
    ref = UnicycleReference(
        CirclePath(radius=2.0, rate=0.2),
        SinusoidJoints(offset=[0.0, -0.5, 0.8], amplitude=[0.5, 0.3, 0.3],
                       frequency=[0.5, 0.4, 0.6]),
    )
    ctrl = ComputedTorque(robot, ref, kp=kp, kd=kd, lookahead=0.2)
    s0 = ref(0.0)
    q0 = s0.q + np.array([-0.3, 0.3, 0.2, 0.2, 0.1, -0.1])
    nu0 = 0.5 * s0.nu

    def outputs(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q, _heading_branch(ref(t).q, q)

    return ScenarioSetup(robot, ctrl, q0, nu0, duration, dt, outputs, robot.velocity_names,
                         meta={"reference": "circle R = 2 m at 0.2 rad/s; arm sinusoids"},
                         robot=robot)


@register(
    "rigatos-ct-nominal",
    "computed torque on the Rigatos robot (holonomic base, arm under gravity), exact model",
    "Rigatos et al. (robot); baseline controller",
)
def rigatos_ct_nominal(duration: float = 10.0, dt: float = 1e-3, kp: float = 9.0,
                       kd: float = 6.0) -> ScenarioSetup:
    from mmrbd.controllers.computed_torque import ComputedTorque
    from mmrbd.controllers.references import RefSample

    robot = load_paper_robot("rigatos")
    amp = np.array([1.0, 0.5, 0.3, 0.4, 0.3])
    w = np.array([0.3, 0.3, 0.2, 0.5, 0.7])
    off = np.array([0.0, 0.0, 0.0, 0.3, 0.4])

    aw, aww = amp * w, -amp * w * w
    memo: dict[float, RefSample] = {}  # the last t's sample: the outputs hook asks again

    def ref(t: float) -> RefSample:
        hit = memo.get(t)
        if hit is None:
            s = np.sin(w * t)
            memo.clear()
            hit = memo[t] = RefSample(off + amp * s, aw * np.cos(w * t), aww * s)
        return hit

    ctrl = ComputedTorque(robot, ref, kp=kp, kd=kd)
    q0 = ref(0.0).q + np.array([0.2, -0.2, 0.1, -0.2, 0.2])

    def outputs(t: float, q: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q, ref(t).q

    return ScenarioSetup(robot, ctrl, q0, np.zeros(5), duration, dt, outputs,
                         robot.velocity_names, meta={"reference": "sinusoids on all of q"},
                         robot=robot)
