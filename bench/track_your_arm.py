"""Track a trajectory with an arm of your choice on a base of your own, with default gains
(the measurement behind the README's table; in bench/, not examples/, because its 30 s runs
take minutes).

Any example-robot-data arm on examples/robots/my_base.urdf (or the Dong–Xu paper robot), with
``mmrbd.controllers.build_controller`` and no hand tuning. The plant's arm links are 15 %
heavier than the controller's model (mass and rotational inertia ×1.15). Reference: the axle
midpoint on a 2 m circle at 0.3 m/s (0.15 rad/s), every arm joint a 0.3 rad sinusoid of period
10 s about a nominal pose (UR5 and Jaco: the URDF's zero pose, i.e. the neutral pose; Panda
and the paper robot: a non-singular pose within their joint limits, see POSES). Start 5 cm,
5 cm, 0.05 rad off on the base and 0.05 rad on every joint, at the reference's velocity.
Digital control at 1 kHz, RK4 at 1 ms. Prints, over the last 5 s, max ‖q − q*‖ and the peak
|τ|/limit per input.

Run: python bench/track_your_arm.py [--robot ur5|panda|jaco|dongxu|all]
         [--kind dongxu|computed-torque|all] [--duration 30] [--kp-scale 1]
         [--rho-fraction 0.2]
(needs example-robot-data; a 30 s run takes 0.5–3 min).
"""

from __future__ import annotations

import argparse
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

import mmrbd
from mmrbd.controllers import CirclePath, SinusoidJoints, UnicycleReference, build_controller
from mmrbd.scenarios.dongxu import panda_urdf

BASE = Path(__file__).resolve().parents[1] / "examples" / "robots" / "my_base.urdf"
ARMS = {"ur5": "ur_description/urdf/ur5_robot.urdf", "panda": "panda_description/urdf/panda.urdf",
        "jaco": "kinova_description/robots/kinova.urdf"}
POSES = {"ur5": None, "jaco": None, "panda": [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8],
         "dongxu": [0.0, -0.5, 0.8]}
LOCK = {"panda": ("panda_finger_joint1", "panda_finger_joint2")}
TARGETS = {"dongxu": 1e-2, "computed-torque": 5e-2}
TAIL = 5.0


def load(name: str) -> tuple[mmrbd.Robot, list[str]]:
    """(robot, the arm's link names) for ``name``."""
    if name == "dongxu":
        return mmrbd.load_paper_robot("dongxu", geometry=False), ["link1", "link2", "link3"]
    arm = Path(panda_urdf()).parents[2] / ARMS[name]
    robot = mmrbd.load_robot(base=BASE, arm=arm, mount="arm_mount", geometry=False,
                             lock=LOCK.get(name, ()))
    renamed = robot.composed.renamed
    links = [renamed.get(e.attrib["name"], e.attrib["name"])
             for e in ET.parse(arm).getroot().iter("link") if e.find("inertial") is not None]
    return robot, links


def run(name: str, kind: str, duration: float, options: dict[str, float]) -> dict[str, float]:
    robot, arm_links = load(name)
    plant = robot.with_parameters(masses=dict.fromkeys(arm_links, 1.15))
    n2 = robot.nv - 3
    pose = np.zeros(n2) if POSES[name] is None else np.asarray(POSES[name], float)
    ref = UnicycleReference(CirclePath(radius=2.0, rate=0.15),
                            SinusoidJoints(pose, np.full(n2, 0.3), np.full(n2, 2 * np.pi / 10)))
    s0 = ref(0.0)
    dq0 = np.full(robot.nq, 0.05)
    dq0[0] = -0.05
    q0 = s0.q + dq0
    T = 1e-3
    ctrl = build_controller(kind, robot, ref, control_period=T, q0=q0, options=options)
    wall = time.perf_counter()
    res = mmrbd.simulate(plant, ctrl, q0, s0.nu, duration, 1e-3, control_period=T,
                         outputs=lambda t, q, nu: (q, ref(t).q), y_names=robot.velocity_names)
    wall = time.perf_counter() - wall
    tail = res.t >= duration - TAIL
    err = float(np.linalg.norm(res.y - res.y_ref, axis=1)[tail].max())
    peak = np.abs(res.tau).max(axis=0) / np.asarray(robot.input_limits, float)
    over = res.meta["inputs_over_limit"]
    ok = err <= TARGETS[kind] and not over
    print(f"{name:7s} {kind:16s} {options or ''} max‖q−q*‖ last {TAIL:g} s = {err:.2e} "
          f"(target {TARGETS[kind]:.0e}) peak |τ|/limit = {peak.max():.2f} "
          f"({robot.input_names[int(peak.argmax())]}) over limit: {over or 'none'} "
          f"{'OK' if ok else 'MISSED'}  [{wall:.0f} s wall]", flush=True)
    print("         peak |τ|/limit per input: "
          + ", ".join(f"{n} {p:.2f}" for n, p in zip(robot.input_names, peak, strict=True)))
    return {"error": err, "peak_ratio": float(peak.max())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", default="ur5", choices=[*POSES, "all"])
    ap.add_argument("--kind", default="all", choices=[*TARGETS, "all"])
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--kp-scale", type=float, default=1.0,
                    help="multiplies the default Kp (computed torque: kp, kd by its root)")
    ap.add_argument("--rho-fraction", type=float, default=None,
                    help="Dong–Xu's a priori parameter bound f (default 0.2)")
    a = ap.parse_args()
    robots = list(POSES) if a.robot == "all" else [a.robot]
    kinds = list(TARGETS) if a.kind == "all" else [a.kind]
    for name in robots:
        for kind in kinds:
            opts = {} if a.kp_scale == 1.0 else {"kp_scale": a.kp_scale}
            if a.rho_fraction is not None and kind == "dongxu":
                opts["rho_fraction"] = a.rho_fraction
            run(name, kind, a.duration, opts)


if __name__ == "__main__":
    main()
