"""See the motion in Meshcat: live, and as a self-contained HTML file that works offline.

* :class:`MeshcatServer` runs meshcat's server in a subprocess bound to 127.0.0.1 only (meshcat's
  own server listens on all interfaces) and stops it with the process (atexit, SIGTERM, Ctrl-C).
* :class:`RobotViewer` shows a :class:`~mmrbd.Robot`'s URDF visual geometry (through Pinocchio's
  MeshcatVisualizer), displays configurations, draws paths as lines, plays a
  :class:`~mmrbd.SimulationResult` in real time, and records it as a meshcat animation.
* :func:`export_html` writes the recorded animation and the reference and traced paths of the
  base and of the end effector into one HTML file (meshcat's static HTML: three.js and the
  scene inlined, no server needed to open it), framed so that the whole motion is in view.

Size: every frame stores one 4×4 transform per visual geometry; frames are sub-sampled to at most
``fps`` per simulated second and at most ``max_frames`` in all (defaults 25 and 1000), so a
10-geometry robot gives a file of a few MB.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .errors import MmrbdError
from .result import SimulationResult
from .robot import Robot

__all__ = ["MeshcatServer", "RobotViewer", "VizError", "export_html"]


class VizError(MmrbdError, RuntimeError):
    """The viewer cannot be started or cannot show this robot."""


_SERVERS: list[MeshcatServer] = []


def _stop_all() -> None:
    for server in list(_SERVERS):
        server.stop()


atexit.register(_stop_all)


class MeshcatServer:
    """A loopback-only meshcat server subprocess. Use as a context manager or call stop().

    Attributes:
        zmq_url: where clients send commands (tcp://127.0.0.1:…).
        web_url: the page to open in a browser (http://127.0.0.1:…/static/).
    """

    def __init__(self, timeout: float = 30.0) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "mmrbd._meshcat_server"],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
            text=True, start_new_session=True,
        )
        _SERVERS.append(self)
        self.zmq_url = self.web_url = ""
        deadline = time.monotonic() + timeout
        if self.proc.stdout is None:  # pragma: no cover - Popen with stdout=PIPE
            raise VizError("the meshcat server has no output pipe")
        while not (self.zmq_url and self.web_url):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.stop()
                raise VizError("the meshcat server did not start (is meshcat installed?)")
            line = self.proc.stdout.readline().strip()
            if line.startswith("zmq_url="):
                self.zmq_url = line.split("=", 1)[1]
            elif line.startswith("web_url="):
                self.web_url = line.split("=", 1)[1]
        if "127.0.0.1" not in self.web_url:
            self.stop()
            raise VizError(f"meshcat server is not on the loopback interface: {self.web_url}")

    def stop(self) -> None:
        """Terminate the server (idempotent)."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=5)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        if self in _SERVERS:
            _SERVERS.remove(self)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def trace(robot: Robot, result: SimulationResult, frame: str,
          every: int = 1) -> np.ndarray:
    """World positions (N, 3) of ``frame`` along ``result`` (every ``every``-th sample)."""
    ws = robot.workspace()
    return np.array([robot.frame_position(q, frame, ws) for q in result.q[::every]])


class RobotViewer:
    """A robot in a Meshcat scene.

    Args:
        robot: loaded with ``geometry=True`` (the default of :func:`mmrbd.load_robot`).
        server: a running :class:`MeshcatServer`; by default one is started (and owned).
        grid: show the ground grid.
    """

    def __init__(self, robot: Robot, server: MeshcatServer | None = None,
                 grid: bool = True) -> None:
        if robot.visual_model is None:
            raise VizError(f"robot {robot.name!r} has no visual geometry: load it with "
                           "geometry=True")
        import meshcat
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self._own = server is None
        self.server = server or MeshcatServer()
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL itself
            self.vis = meshcat.Visualizer(zmq_url=self.server.zmq_url)
        self.pviz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
        self.pviz.initViewer(viewer=self.vis)
        self.pviz.loadViewerModel(rootNodeName=robot.name)
        self.vis["/Grid"].set_property("visible", bool(grid))
        self.set_camera_offset((2.5, -2.5, 1.8))
        self.display(robot.neutral())

    def set_camera_offset(self, offset: tuple[float, float, float]) -> None:
        """Camera position relative to its target, world frame (z up) [m]."""
        x, y, z = offset  # meshcat's camera node is y-up: world (x, y, z) → (x, z, −y)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    def fit_grid(self, extent: float) -> None:
        """Scale the ground grid (10 m across by default) to cover ±``extent`` metres."""
        s = max(1.0, 2.2 * float(extent) / 10.0)
        self.vis["/Grid"].set_transform(np.diag([s, s, 1.0, 1.0]))

    @property
    def url(self) -> str:
        """The loopback URL of the live viewer."""
        return self.server.web_url

    def display(self, q: Any) -> None:
        """Show configuration q (nq,)."""
        self.pviz.display(self.robot.check_q(q))

    def draw_path(self, name: str, points: Any, color: int = 0xFF0000) -> None:
        """Draw a polyline through ``points`` (N, 3) [m] at scene path ``paths/<name>``."""
        import meshcat.geometry as g

        pts = np.asarray(points, dtype=np.float32)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
            raise VizError(f"path {name!r} needs points of shape (N ≥ 2, 3), got {pts.shape}")
        self.vis["paths"][name].set_object(
            g.Line(g.PointsGeometry(pts.T), g.LineBasicMaterial(color=color, linewidth=2)))

    def _frames(self, result: SimulationResult, fps: float, max_frames: int) -> np.ndarray:
        duration = float(result.t[-1] - result.t[0])
        n = int(min(max_frames, max(2, round(duration * fps) + 1)))
        return np.unique(np.linspace(0, len(result) - 1, n).round().astype(int))

    def play(self, result: SimulationResult, speed: float = 1.0, fps: float = 30.0) -> None:
        """Play ``result`` live, ``speed`` × real time (blocks for duration / speed)."""
        idx = self._frames(result, fps / max(speed, 1e-9), 10**9)
        t0 = time.perf_counter()
        for i in idx:
            wait = (result.t[i] - result.t[0]) / speed - (time.perf_counter() - t0)
            if wait > 0:
                time.sleep(wait)
            self.display(result.q[i])

    def frame_motion(self, xy: Any) -> None:
        """Centre the scene on the bounding box of the planar points ``xy`` (N, 2) [m], scale
        the grid to cover it and back the camera off so that all of it is in view."""
        xy = np.asarray(xy, dtype=float)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        centre = 0.5 * (lo + hi)
        extent = max(1.0, 0.5 * float(np.linalg.norm(hi - lo)))
        T = np.eye(4)
        T[:2, 3] = -centre
        T[2, 3] = float(getattr(self.robot.base_model, "wheel_radius", 0.0))  # wheels on z = 0
        self.vis["/meshcat"].set_transform(T)
        self.fit_grid(extent)
        d = 1.2 * extent + 1.0
        self.set_camera_offset((0.8 * d, -0.8 * d, 0.7 * d))

    def animate(self, result: SimulationResult, fps: float = 25.0, max_frames: int = 1000
                ) -> int:
        """Record ``result`` as a meshcat animation (sub-sampled); returns the frame count."""
        from meshcat.animation import Animation

        idx = self._frames(result, fps, max_frames)
        duration = float(result.t[idx[-1]] - result.t[idx[0]])
        rate = max(1.0, (len(idx) - 1) / duration) if duration > 0 else fps
        anim = Animation(default_framerate=rate)
        viewer = self.pviz.viewer
        try:
            for k, i in enumerate(idx):
                with anim.at_frame(self.vis, k) as frame:
                    self.pviz.viewer = frame
                    self.pviz.display(result.q[i])
        finally:
            self.pviz.viewer = viewer
        self.vis.set_animation(anim, play=True, repetitions=0)
        return len(idx)

    def static_html(self) -> str:
        """The current scene (with any animation) as one self-contained HTML page."""
        return str(self.vis.static_html())

    def close(self) -> None:
        """Stop the server if this viewer started it."""
        if self._own:
            self.server.stop()

    def __enter__(self) -> RobotViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def export_html(robot: Robot, result: SimulationResult, path: str | os.PathLike[str],
                fps: float = 25.0, max_frames: int = 1000,
                end_effector: str | None = None) -> Path:
    """Write ``result`` as a self-contained, offline HTML animation; returns the path.

    Lines: the base's reference path (red, from ``y_ref`` when the result tracks x, y) and its
    traced path (blue); the end effector's traced path (orange; ``end_effector`` frame,
    default the last link). The scene is centred on the motion and the camera backed off to
    show all of it (zoom with the mouse wheel). A temporary loopback server builds the page
    and is stopped.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with RobotViewer(robot) as viewer:
        z = 0.01
        base = np.column_stack([result.q[:, 0], result.q[:, 1], np.full(len(result), z)])
        every = max(1, len(result) // 2000)
        viewer.draw_path("base", base[::every], 0x1F4FCC)
        names = list(result.y_names)
        for xs, ys in (("x", "y"), ("X", "Y")):
            if xs in names and ys in names and result.y_ref.size:
                ref = np.column_stack([result.y_ref[:, names.index(xs)],
                                       result.y_ref[:, names.index(ys)],
                                       np.full(len(result), z)])
                viewer.draw_path("base_reference", ref[::every], 0xD62728)
        viewer.frame_motion(base[:, :2])
        ee = end_effector or robot.end_effector
        viewer.draw_path("end_effector", trace(robot, result, ee, every), 0xFF7F0E)
        viewer.animate(result, fps=fps, max_frames=max_frames)
        out.write_text(viewer.static_html(), encoding="utf-8")
    return out
