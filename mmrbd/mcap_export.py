"""A run as an MCAP file of ROS 2 messages, for robotics viewers (Foxglove, ROS 2 tools).

:func:`export_mcap` writes one file that Foxglove opens as it is. Topics (ROS 2 types):

- ``/robot_description`` (``std_msgs/msg/String``), once at the first sample: the robot's URDF
  as mmrbd built it (arm mounted, wheels locked, meshes as ``file://`` URIs).
- ``/tf_static`` (``tf2_msgs/msg/TFMessage``), once: every rigid parent-link → child-link
  transform (fixed joints, locked wheels).
- ``/tf`` (``tf2_msgs/msg/TFMessage``), per sample: ``world`` → the base root link (the base
  pose x, y, θ), then parent → child for every moving joint.
- ``/joint_states`` (``sensor_msgs/msg/JointState``), per sample: the joints after the base,
  by URDF name: position [rad or m], velocity q̇ [rad/s or m/s], effort = the actuator input
  [N m or N] (0 for a passive joint).
- ``/mmrbd/torques`` (``sensor_msgs/msg/JointState``), per sample: every input τ by
  ``input_names`` (wheels included), in ``effort``.
- ``/mmrbd/output`` and ``/mmrbd/reference`` (``sensor_msgs/msg/JointState``), per sample when
  the run tracked outputs: y and y_ref by ``y_names``, in ``position``.

Transforms come from Pinocchio's forward kinematics of the recorded q: the transform of link c
under its URDF parent p is ``oMf[p]⁻¹ · oMf[c]``. Time stamps are ``start_time + t`` [s], in
nanoseconds for the MCAP log time. mmrbd's planar base chain (``mmrbd_world``, ``mmrbd_x_link``…) is
left out of both the URDF and the transforms: the base root link hangs from ``world`` directly.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from lxml import etree

from .errors import ShapeError
from .result import SimulationResult
from .robot import Robot

__all__ = ["WORLD_FRAME", "export_mcap", "link_tree"]

#: The fixed frame that the base root link's transform is given in.
WORLD_FRAME = "world"
_MMRBD_PREFIX = "mmrbd_"  # mmrbd's own links (the planar base chain) are named mmrbd_*
_SEP = "=" * 80

_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_MSGDEFS = {
    "std_msgs/msg/String": "string data\n",
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        f"float64[] effort\n{_SEP}\nMSG: std_msgs/Header\n{_HEADER}"
        f"{_SEP}\nMSG: builtin_interfaces/Time\n{_TIME}"
    ),
    "tf2_msgs/msg/TFMessage": (
        f"geometry_msgs/TransformStamped[] transforms\n"
        f"{_SEP}\nMSG: geometry_msgs/TransformStamped\n"
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"
        f"{_SEP}\nMSG: std_msgs/Header\n{_HEADER}"
        f"{_SEP}\nMSG: builtin_interfaces/Time\n{_TIME}"
        f"{_SEP}\nMSG: geometry_msgs/Transform\n"
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
        f"{_SEP}\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
        f"{_SEP}\nMSG: geometry_msgs/Quaternion\n"
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    ),
}


def link_tree(robot: Robot) -> list[tuple[str, str]]:
    """``(parent link, child link)`` for every URDF joint of the robot, base root first as
    ``(WORLD_FRAME, root)``; mmrbd's planar base chain is left out."""
    pairs: list[tuple[str, str]] = []
    for j in robot.composed.robot.joints:
        if j.child.startswith(_MMRBD_PREFIX):
            continue
        parent = WORLD_FRAME if j.parent.startswith(_MMRBD_PREFIX) else j.parent
        pairs.append((parent, j.child))
    pairs.sort(key=lambda p: p[0] != WORLD_FRAME)
    return pairs


def _urdf_for_viewers(robot: Robot) -> str:
    """The composed URDF without the planar base chain, meshes as ``file://`` URIs."""
    root = etree.fromstring(robot.composed.xml().encode("utf-8"))
    for el in list(root):
        if el.tag == "link" and el.get("name", "").startswith(_MMRBD_PREFIX):
            root.remove(el)
        elif el.tag == "joint" and el.find("parent").get("link", "").startswith(_MMRBD_PREFIX):
            root.remove(el)
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("/"):
            mesh.set("filename", "file://" + name)
    return etree.tostring(root, encoding="unicode")


def _stamp(t: float) -> dict[str, int]:
    ns = round(t * 1e9)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _transform(parent: str, child: str, m: pin.SE3, stamp: dict[str, int]) -> dict[str, Any]:
    x, y, z, w = pin.Quaternion(m.rotation).coeffs()  # Pinocchio stores (x, y, z, w)
    tx, ty, tz = m.translation
    return {
        "header": {"stamp": stamp, "frame_id": parent},
        "child_frame_id": child,
        "transform": {
            "translation": {"x": float(tx), "y": float(ty), "z": float(tz)},
            "rotation": {"x": float(x), "y": float(y), "z": float(z), "w": float(w)},
        },
    }


def _joint_state(stamp: dict[str, int], names: Sequence[str], position: Any = (),
                 velocity: Any = (), effort: Any = ()) -> dict[str, Any]:
    return {
        "header": {"stamp": stamp, "frame_id": ""},
        "name": list(names),
        "position": [float(v) for v in position],
        "velocity": [float(v) for v in velocity],
        "effort": [float(v) for v in effort],
    }


def _check(robot: Robot, result: SimulationResult) -> None:
    n = len(result)
    for name, arr, width in (("q", result.q, robot.nq), ("nu", result.nu, robot.n_reduced),
                             ("tau", result.tau, robot.n_inputs)):
        if np.shape(arr) != (n, width):
            raise ShapeError(
                f"result.{name} (was the result simulated with robot {robot.name!r}?)",
                (n, width), tuple(np.shape(arr)),
            )


def _relative(oMf: Any, ids: dict[str, int], parent: str, child: str) -> pin.SE3:
    """Pose of ``child`` in ``parent``: oMf[parent]⁻¹ · oMf[child] (or oMf[child] in world)."""
    c = oMf[ids[child]]
    return c if parent == WORLD_FRAME else oMf[ids[parent]].actInv(c)


def _transforms(robot: Robot, result: SimulationResult, start_time: float
                ) -> Iterator[tuple[int, dict[str, Any], list[dict[str, Any]]]]:
    """Per sample: (log time [ns], stamp, moving transforms); the static ones at k = 0 are
    yielded first as (-1, stamp, static transforms)."""
    model = robot.model
    ws = robot.workspace()
    ids = {name: robot.frame_id(name) for pair in link_tree(robot) for name in pair
           if name != WORLD_FRAME}
    pairs = link_tree(robot)
    moving = [(p, c) for p, c in pairs if p == WORLD_FRAME
              or model.frames[ids[p]].parentJoint != model.frames[ids[c]].parentJoint]
    static = [pc for pc in pairs if pc not in moving]
    for k, (t, q) in enumerate(zip(result.t, result.q)):
        pin.framesForwardKinematics(model, ws.data, q)
        stamp = _stamp(start_time + float(t))
        if k == 0:
            yield -1, stamp, [_transform(p, c, _relative(ws.data.oMf, ids, p, c), stamp)
                              for p, c in static]
        yield k, stamp, [_transform(p, c, _relative(ws.data.oMf, ids, p, c), stamp)
                         for p, c in moving]


def export_mcap(robot: Robot, result: SimulationResult, path: str | os.PathLike[str], *,
                start_time: float = 0.0) -> Path:
    """Write ``result`` (a run of ``robot``) as an MCAP file of ROS 2 messages; returns the path.

    The topics and their units are listed in the module docstring. Open the file in Foxglove
    (its 3D panel shows the robot from ``/robot_description`` and ``/tf``), or in ROS 2 tools
    that read MCAP (the file uses the ``ros2`` profile and ``cdr`` encoding; it has no rosbag2
    QoS metadata: mcap-ros2-support's writer does not write channel metadata).

    Args:
        robot: the robot that was simulated (its URDF and kinematics).
        result: the run; q (N, nq), nu (N, m), tau (N, n_inputs), optional y / y_ref.
        path: the file to write (folders are created).
        start_time: the time stamp of t = 0 [s since the UNIX epoch]; 0 by default.

    Raises:
        ShapeError: the result's arrays do not fit the robot.
    """
    from mcap_ros2.writer import Writer

    _check(robot, result)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = list(robot.model.names)[1 + robot.n_base:]
    inputs = list(result.input_names) or [f"tau{i}" for i in range(robot.n_inputs)]
    actuated = {name: i for i, name in enumerate(inputs)}
    with open(path, "wb") as f:
        writer = Writer(f)
        schemas = {k: writer.register_msgdef(k, v) for k, v in _MSGDEFS.items()}
        tf, js, string = (schemas["tf2_msgs/msg/TFMessage"], schemas["sensor_msgs/msg/JointState"],
                          schemas["std_msgs/msg/String"])
        for k, stamp, transforms in _transforms(robot, result, start_time):
            ns = stamp["sec"] * 1_000_000_000 + stamp["nanosec"]
            if k < 0:
                writer.write_message("/robot_description", string,
                                     {"data": _urdf_for_viewers(robot)}, log_time=ns)
                writer.write_message("/tf_static", tf, {"transforms": transforms}, log_time=ns)
                continue
            writer.write_message("/tf", tf, {"transforms": transforms}, log_time=ns, sequence=k)
            q, nu, tau = result.q[k], result.nu[k], result.tau[k]
            v = robot.velocity(q, nu)[robot.n_base:]
            effort = [tau[actuated[n]] if n in actuated else 0.0 for n in names]
            writer.write_message("/joint_states", js, _joint_state(
                stamp, names, q[robot.n_base:], v, effort), log_time=ns, sequence=k)
            writer.write_message("/mmrbd/torques", js, _joint_state(stamp, inputs, effort=tau),
                                 log_time=ns, sequence=k)
            if result.y_names and result.y.shape[1] == len(result.y_names):
                for topic, arr in (("/mmrbd/output", result.y), ("/mmrbd/reference",
                                                                  result.y_ref)):
                    writer.write_message(topic, js, _joint_state(stamp, result.y_names, arr[k]),
                                         log_time=ns, sequence=k)
        writer.finish()
    return path
