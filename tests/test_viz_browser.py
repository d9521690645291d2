"""The exported animation of a robot with real meshes plays as ONE robot in a real browser.

A UR5 (example-robot-data's ur_description, DAE meshes) on the Dong–Xu base follows a synthetic
motion that moves the base along an arc and every arm joint. The test

1. decodes the scene out of the HTML file and checks its keyframes against Pinocchio's
   forward kinematics of the motion (the file is right);
2. opens the file in headless Chromium with the CPU throttled 8× (a slow or loaded machine:
   meshcat's own page then handled some static transforms after its animation had ended and
   left links where they started), reads every visual's world pose out of the page's three.js
   scene on every animation frame while it plays and once after it has ended, and compares
   them with the file's keyframes interpolated at the page's own animation time (the page
   plays the file).

A screenshot alone would not do: a torn robot still draws pixels.
"""

from __future__ import annotations

import base64
import gzip
import json
import os
import re
import struct
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation, Slerp

import mmrbd
from mmrbd.viz import export_html, frame_indices

from .chromium import CHROMIUM, SKIP_REASON, Chromium

pytestmark = pytest.mark.slow

FPS = 10.0
DURATION = 4.0


def _ur5_path() -> Path:
    for f in metadata.files("example-robot-data") or []:
        if str(f).endswith("robots/ur_description/urdf/ur5_robot.urdf"):
            return Path(str(f.locate()))
    pytest.fail("example-robot-data's UR5 URDF was not found")


@pytest.fixture(scope="module")
def ur5_on_base() -> mmrbd.Robot:
    return mmrbd.load_robot(base=mmrbd.paper_robots.urdf_path("dongxu_base.urdf"),
                            arm=_ur5_path(), mount="arm_mount")


def motion(robot: mmrbd.Robot) -> mmrbd.SimulationResult:
    """Base on a 1 m arc (turning), every arm joint on its own sinusoid; 4 s at 100 Hz."""
    t = np.linspace(0.0, DURATION, 401)
    q = np.tile(robot.neutral(), (len(t), 1))
    q[:, 0], q[:, 1], q[:, 2] = np.sin(0.5 * t), 1.0 - np.cos(0.5 * t), 0.5 * t
    for j in range(3, robot.nq):
        q[:, j] = 0.6 * np.sin(1.3 * t + j)
    zeros = np.zeros((len(t), 1))
    return mmrbd.SimulationResult(t=t, q=q, nu=zeros, tau=zeros)


@pytest.fixture(scope="module")
def exported(ur5_on_base, tmp_path_factory):
    res = motion(ur5_on_base)
    path = export_html(ur5_on_base, res, tmp_path_factory.mktemp("ur5") / "ur5.html", fps=FPS)
    return ur5_on_base, res, path


def scene_commands(html: str) -> list[dict]:
    """The meshcat commands stored in an exported page, decoded, in replay order."""
    import umsgpack

    m = re.search(r'<script type="text/plain" id="mmrbd-scene">([^<]*)</script>', html)
    if m is None:  # meshcat's own static page: one base64 fetch per command
        blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)', html)
        return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    raw = gzip.decompress(base64.b64decode(m.group(1)))
    out, i = [], 0
    while i < len(raw):
        (n,) = struct.unpack_from("<I", raw, i)
        out.append(umsgpack.unpackb(raw[i + 4:i + 4 + n]))
        i += 4 + n
    return out


def keyframes(commands: list[dict]) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """node path → (times [s], positions (K, 3), quaternions xyzw (K, 4)) of the animation."""
    anim = [c for c in commands if c["type"] == "set_animation"]
    assert len(anim) == 1
    out = {}
    for a in anim[0]["animations"]:
        clip = a["clip"]
        tracks = {tr["name"]: tr["keys"] for tr in clip["tracks"]}
        pos, quat = tracks[".position"], tracks[".quaternion"]
        times = np.array([k["time"] for k in pos]) / clip["fps"]
        out[a["path"]] = (times, np.array([k["value"] for k in pos]),
                          np.array([k["value"] for k in quat]))
    return out


def node_transform(commands: list[dict], path: str) -> np.ndarray:
    found = [c for c in commands if c["type"] == "set_transform" and c["path"] == path]
    assert len(found) == 1
    return np.array(found[0]["matrix"], dtype=float).reshape(4, 4).T  # column-major


def visual_paths(robot: mmrbd.Robot) -> dict[str, str]:
    return {g.name: f"/meshcat/{robot.name}/visuals/{g.name}"
            for g in robot.visual_model.geometryObjects}


def test_file_keyframes_are_the_forward_kinematics(exported):
    robot, res, path = exported
    cmds = scene_commands(path.read_text())
    assert cmds[-1]["type"] == "set_animation", "the animation must be replayed last"
    keys = keyframes(cmds)
    idx = frame_indices(res, FPS, 1000)
    assert len(idx) == 41
    data, gdata = robot.model.createData(), pin.GeometryData(robot.visual_model)
    for name, p in visual_paths(robot).items():
        times, pos, quat = keys[p]
        np.testing.assert_allclose(times, res.t[idx] - res.t[0], atol=1e-9)
        gid = robot.visual_model.getGeometryId(name)
        for k, i in enumerate(idx):
            pin.forwardKinematics(robot.model, data, res.q[i])
            pin.updateGeometryPlacements(robot.model, data, robot.visual_model, gdata)
            M = gdata.oMg[gid]
            np.testing.assert_allclose(pos[k], M.translation, atol=1e-9)
            R = Rotation.from_quat(quat[k]).as_matrix()
            np.testing.assert_allclose(R, M.rotation, atol=1e-9)
    # the scene is lifted so that the wheels touch the ground (model base frame at the axle)
    lift = node_transform(cmds, "/meshcat")
    np.testing.assert_allclose(lift, np.eye(4) + np.outer(np.eye(4)[2], np.eye(4)[3]) * 0.1,
                               atol=1e-12)
    # every mesh stored once, the collision geometry not at all
    objects = [c["path"] for c in cmds if c["type"] == "set_object"]
    assert len(objects) == len(set(objects))
    assert not any("/collisions/" in p for p in objects)


# one snapshot of the page: animation time, every action's time, every visual's world pose
# (z-up world: the inverse of the scene's rotation applied), column-major 4×4
SNAPSHOT = """((viewer) => {
  const a = viewer.animator, scene = viewer.scene;
  scene.updateMatrixWorld(true);
  const inv = scene.matrixWorld.clone().invert();
  const poses = {};
  for (const p of %s) {
    const obj = viewer.scene_tree.find(p.split("/").filter((s) => s)).object;
    poses[p] = Array.from(inv.clone().multiply(obj.matrixWorld).elements);
  }
  return {time: a.time, playing: a.playing, duration: a.duration,
          actions: a.actions.map((x) => x.time), poses: poses};
})"""

# Playback on a clock that advances a fixed step per drawn frame, not with the wall clock, so
# that what the test reads does not depend on how fast this machine draws; and a snapshot of
# the scene right after every frame drawn while the animation plays. The hook is installed as
# soon as meshcat's script defines window.MeshCat, before the page's own script runs.
INSTRUMENT = """(() => {
  let meshcat;
  window.samples = [];
  Object.defineProperty(window, "MeshCat", {configurable: true,
    get() { return meshcat; },
    set(m) {
      m.THREE.Clock.prototype.getDelta = function () { return %r; };
      const render = m.Viewer.prototype.render;
      m.Viewer.prototype.render = function () {
        render.call(this);
        if (this.animator.playing) window.samples.push((%s)(this));
      };
      meshcat = m;
    }});
})()"""
THROTTLE = float(os.environ.get("MMRBD_TEST_THROTTLE", "8"))
STEP = 0.37  # [s] of animation per frame: 10 frames while playing, none on a keyframe

# the page has handled its scene (meshcat's own static page: its animation has arrived)
READY = """(() => {
  if (window.mmrbd) return (window.mmrbd.ready || window.mmrbd.error) ? window.mmrbd : null;
  return (typeof viewer !== "undefined" && viewer.animator.duration > 0) ? {error: null} : null;
})()"""

def expected_pose(keys, lift: np.ndarray, tau: float) -> np.ndarray:
    """The pose three.js must show at animation time tau: positions interpolated linearly,
    rotations by slerp, between the file's keyframes; then the scene's lift."""
    times, pos, quat = keys
    tau = float(np.clip(tau, times[0], times[-1]))
    T = np.eye(4)
    T[:3, 3] = [np.interp(tau, times, pos[:, i]) for i in range(3)]
    T[:3, :3] = Slerp(times, Rotation.from_quat(quat))(tau).as_matrix()
    return lift @ T


def pose_errors(snapshot: dict, keys: dict, lift: np.ndarray) -> tuple[float, float]:
    """Max position [m] and rotation [rad] error of a snapshot against the keyframes."""
    dp = dr = 0.0
    for p, flat in snapshot["poses"].items():
        got = np.array(flat).reshape(4, 4).T
        want = expected_pose(keys[p], lift, snapshot["time"])
        dp = max(dp, float(np.linalg.norm(got[:3, 3] - want[:3, 3])))
        dr = max(dr, float(Rotation.from_matrix(want[:3, :3].T @ got[:3, :3]).magnitude()))
    return dp, dr


@pytest.mark.skipif(CHROMIUM is None, reason=SKIP_REASON)
def test_meshed_robot_plays_whole_in_chromium(exported, tmp_path):
    robot, _, path = exported
    cmds = scene_commands(path.read_text())
    keys = keyframes(cmds)
    lift = node_transform(cmds, "/meshcat")
    paths = list(visual_paths(robot).values())
    snap = SNAPSHOT % json.dumps(paths)  # a function of the viewer
    with Chromium(width=800, height=500, timeout=300) as browser:
        browser.init_scripts.append(INSTRUMENT % (STEP, snap))
        browser.open(path, cpu_throttling=THROTTLE)
        state = browser.wait_for(READY)
        assert state.get("error") is None, state["error"]
        browser.wait_for("window.samples.length > 0 && !viewer.animator.playing", 300)
        samples = browser.evaluate("window.samples")
        # a few more frames after the end: a command handled late must not move anything
        browser.evaluate("new Promise((done) => { let n = 0; const f = () => "
                         "(++n < 4 ? requestAnimationFrame(f) : done(n)); "
                         "requestAnimationFrame(f); })")
        end = browser.evaluate(f"({snap})(viewer)")
        browser.screenshot(tmp_path / "ur5_end.png")
    duration = DURATION
    playing = [s for s in samples if 0.0 < s["time"] < duration]
    assert len(playing) == int(DURATION / STEP), f"{len(playing)} frames drawn while playing"
    for s in samples:  # all links on one clock
        assert max(s["actions"]) - min(s["actions"]) < 1e-9
    errors = [pose_errors(s, keys, lift) for s in playing]
    worst_play = max(e[0] for e in errors), max(e[1] for e in errors)
    assert not end["playing"] and end["time"] == pytest.approx(duration)
    worst_end = pose_errors(end, keys, lift)
    print(f"{len(playing)} frames while playing: max |Δp| {worst_play[0]:.2e} m, "
          f"max |Δθ| {worst_play[1]:.2e} rad; after the end: {worst_end[0]:.2e} m, "
          f"{worst_end[1]:.2e} rad")
    assert worst_play[0] < 1e-4 and worst_play[1] < 1e-4
    assert worst_end[0] < 1e-4 and worst_end[1] < 1e-4
