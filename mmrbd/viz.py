"""See the motion in Meshcat: live, and as a self-contained HTML file that works offline.

* :class:`MeshcatServer` runs meshcat's server in a subprocess bound to 127.0.0.1 only (meshcat's
  own server listens on all interfaces). The server and this process stop together: ``stop()``,
  the context manager and ``atexit`` stop it; SIGINT, SIGTERM and SIGHUP are held while it is
  spawned, so a signal during start-up cannot leave it behind; and the server watches its parent
  (Linux ``PR_SET_PDEATHSIG`` when started from the main thread, and a poll of its parent pid),
  so it exits when this process dies, however it dies.
* :class:`StopSignals` turns SIGINT, SIGTERM and SIGHUP into a request to stop (for a
  foreground viewer such as ``mmrbd view``).
* :class:`RobotViewer` shows a :class:`~mmrbd.Robot`'s URDF visual geometry (through Pinocchio's
  MeshcatVisualizer), displays configurations, draws paths as lines, plays a
  :class:`~mmrbd.SimulationResult` in real time, and records it as a meshcat animation. With
  ``live=False`` it needs no server: it only records the scene.
* :func:`export_html` writes the recorded animation and the reference and traced paths of the
  base and of the end effector into one HTML file (three.js and the scene inlined, no server
  needed to open it) that replays the scene in order (see :mod:`mmrbd._meshcat_page`), with a
  legend for the lines and a camera that frames the robot and its path.

Size: every frame stores one 4×4 transform per visual geometry, every mesh is stored once, and
the scene is gzip-compressed: frames are sub-sampled to at most ``fps`` per simulated second and
at most ``max_frames`` in all (defaults 25 and 1000). The GPI robot's 60 s run is ~1 MB (most of
it meshcat's viewer script), a UR5 with its meshes on a base a few MB.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ._meshcat_page import Framing, LegendEntry, SceneRecorder, page
from .errors import MmrbdError
from .result import SimulationResult
from .robot import Robot

__all__ = ["MeshcatServer", "RobotViewer", "StopSignals", "VizError", "export_html",
           "frame_indices"]

#: the signals that stop a viewer (those a terminal, a service manager or a logout send)
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, n))


class VizError(MmrbdError, RuntimeError):
    """The viewer cannot be started or cannot show this robot."""


_SERVERS: list[MeshcatServer] = []


def _stop_all() -> None:
    for server in list(_SERVERS):
        server.stop()


atexit.register(_stop_all)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Block the stop signals in this thread (they stay pending and are delivered on exit)."""
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not POSIX
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class MeshcatServer:
    """A loopback-only meshcat server subprocess. Use as a context manager or call stop().

    Attributes:
        zmq_url: where clients send commands (tcp://127.0.0.1:…).
        web_url: the page to open in a browser (http://127.0.0.1:…/static/).
        proc: the server's :class:`subprocess.Popen`.
    """

    def __init__(self, timeout: float = 60.0) -> None:
        self.proc: subprocess.Popen[bytes] | None = None
        self.zmq_url = self.web_url = ""
        cmd = [sys.executable, "-m", "mmrbd._meshcat_server", "--parent", str(os.getpid())]
        if threading.current_thread() is threading.main_thread():
            cmd.append("--pdeathsig")  # the kernel signal follows the thread that forked
        try:
            with _signals_held():  # a stop signal now is handled once the server is registered
                self.proc = subprocess.Popen(
                    cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                    stdin=subprocess.DEVNULL, start_new_session=True)
                _SERVERS.append(self)
            self._read_urls(timeout)
        except BaseException:
            self.stop()
            raise
        if "127.0.0.1" not in self.web_url:
            self.stop()
            raise VizError(f"meshcat server is not on the loopback interface: {self.web_url}")

    def _read_urls(self, timeout: float) -> None:
        import select

        assert self.proc is not None and self.proc.stdout is not None
        fd, buf = self.proc.stdout.fileno(), b""
        deadline = time.monotonic() + timeout
        while not (self.zmq_url and self.web_url):
            ready = select.select([fd], [], [], max(0.0, min(1.0, deadline - time.monotonic())))
            chunk = os.read(fd, 4096) if ready[0] else b""
            if not chunk and (self.proc.poll() is not None or time.monotonic() > deadline):
                raise VizError("the meshcat server did not start within "
                               f"{timeout:g} s (is meshcat installed?)")
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                if key == "zmq_url":
                    self.zmq_url = value
                elif key == "web_url":
                    self.web_url = value

    @property
    def pid(self) -> int:
        """The server process's id."""
        return -1 if self.proc is None else self.proc.pid

    def stop(self) -> None:
        """Terminate the server and wait for it (idempotent)."""
        proc = self.proc
        if proc is not None and proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        if proc is not None and proc.stdout is not None:
            proc.stdout.close()
        if self in _SERVERS:
            _SERVERS.remove(self)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


class StopSignals:
    """While active, SIGINT, SIGTERM and SIGHUP set :attr:`received` instead of interrupting.

    Use it around a foreground server: a signal at any moment (also during start-up) ends
    :meth:`wait`, and the ``with`` blocks inside it unwind normally::

        with StopSignals() as stop, RobotViewer(robot) as viewer:
            stop.wait()

    Only from the main thread (where Python runs signal handlers).
    """

    def __init__(self) -> None:
        self._event = threading.Event()
        self._old: dict[int, Any] = {}
        self.received: int | None = None

    def _handle(self, signum: int, frame: object) -> None:
        self.received = signum
        self._event.set()

    def __enter__(self) -> StopSignals:
        for s in STOP_SIGNALS:
            self._old[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until a stop signal arrives (True) or ``timeout`` [s] passes (False)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._event.is_set():
            left = 0.5 if deadline is None else min(0.5, deadline - time.monotonic())
            if left <= 0:
                return False
            self._event.wait(left)
        return True


def trace(robot: Robot, result: SimulationResult, frame: str,
          every: int = 1) -> np.ndarray:
    """World positions (N, 3) of ``frame`` along ``result`` (every ``every``-th sample)."""
    ws = robot.workspace()
    return np.array([robot.frame_position(q, frame, ws) for q in result.q[::every]])


def frame_indices(result: SimulationResult, fps: float, max_frames: int) -> np.ndarray:
    """Indices of the samples of ``result`` that become animation frames: evenly spaced, at
    most ``fps`` per simulated second and ``max_frames`` in all, first and last included."""
    duration = float(result.t[-1] - result.t[0])
    n = int(min(max_frames, max(2, round(duration * fps) + 1)))
    return np.unique(np.linspace(0, len(result) - 1, n).round().astype(int))


class RobotViewer:
    """A robot in a Meshcat scene.

    Args:
        robot: loaded with ``geometry=True`` (the default of :func:`mmrbd.load_robot`).
        server: a running :class:`MeshcatServer`; by default one is started (and owned).
        grid: show the ground grid.
        live: False: no server, the scene is only recorded (for :meth:`static_html`).
    """

    def __init__(self, robot: Robot, server: MeshcatServer | None = None,
                 grid: bool = True, live: bool = True) -> None:
        if robot.visual_model is None:
            raise VizError(f"robot {robot.name!r} has no visual geometry: load it with "
                           "geometry=True")
        import meshcat
        from meshcat.visualizer import ViewerWindow
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self._own = live and server is None
        self.server = (server or MeshcatServer()) if live else None
        try:
            forward = None
            if self.server is not None:
                with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
                    forward = ViewerWindow(self.server.zmq_url, False, [])
            self.scene = SceneRecorder(forward)
            self.vis = meshcat.Visualizer(window=self.scene)
            self.pviz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
            self.pviz.initViewer(viewer=self.vis)
            self.pviz.loadViewerModel(rootNodeName=robot.name)
            self.vis["/Grid"].set_property("visible", bool(grid))
            self.set_camera_offset((2.5, -2.5, 1.8))
            self.display(robot.neutral())
        except BaseException:
            self.close()
            raise

    def set_camera_offset(self, offset: tuple[float, float, float]) -> None:
        """Camera position relative to its target, world frame (z up) [m]."""
        x, y, z = offset  # meshcat's camera node is y-up: world (x, y, z) → (x, z, −y)
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    def fit_grid(self, lo: Any, hi: Any) -> None:
        """Centre and scale the ground grid (20 m across) to cover the planar box lo..hi [m]."""
        lo, hi = np.asarray(lo, float)[:2], np.asarray(hi, float)[:2]
        s = max(1.0, 1.2 * float(np.max(hi - lo)) / 20.0)
        T = np.diag([s, s, 1.0, 1.0])
        T[:2, 3] = np.round(0.5 * (lo + hi) / (0.5 * s)) * 0.5 * s  # on a grid line
        self.vis["/Grid"].set_transform(T)

    @property
    def url(self) -> str:
        """The loopback URL of the live viewer ("" when not live)."""
        return "" if self.server is None else self.server.web_url

    @property
    def zmq_url(self) -> str:
        """Where scripts send meshcat commands to the live viewer ("" when not live)."""
        return "" if self.server is None else self.server.zmq_url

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

    def play(self, result: SimulationResult, speed: float = 1.0, fps: float = 30.0) -> None:
        """Play ``result`` live, ``speed`` × real time (blocks for duration / speed)."""
        idx = frame_indices(result, fps / max(speed, 1e-9), 10**9)
        t0 = time.perf_counter()
        for i in idx:
            wait = (result.t[i] - result.t[0]) / speed - (time.perf_counter() - t0)
            if wait > 0:
                time.sleep(wait)
            self.display(result.q[i])

    def animate(self, result: SimulationResult, fps: float = 25.0, max_frames: int = 1000
                ) -> int:
        """Record ``result`` as a meshcat animation (sub-sampled, played once); returns the
        frame count. Frame k is sample ``frame_indices(...)[k]``, at k / rate seconds."""
        from meshcat.animation import Animation

        idx = frame_indices(result, fps, max_frames)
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
        self.vis.set_animation(anim, play=True, repetitions=1)
        return len(idx)

    def static_html(self, framing: Framing | None = None,
                    legend: tuple[LegendEntry, ...] = ()) -> str:
        """The current scene (with any animation) as one self-contained HTML page that
        replays it in order (objects first, the animation last)."""
        return page(self.scene, framing, legend, title=self.robot.name)

    def close(self) -> None:
        """Stop the server if this viewer started it."""
        if self._own and self.server is not None:
            self.server.stop()

    def __enter__(self) -> RobotViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: the lines export_html draws: scene path name → (colour, legend text)
PATHS = {
    "base_reference": (0xD62728, "base reference path (x*, y*)"),
    "base": (0x1F4FCC, "base path, simulated (x, y)"),
    "end_effector": (0xFF7F0E, "end-effector path, simulated"),
}


def _visual_origins(robot: Robot, qs: np.ndarray) -> np.ndarray:
    """World positions (len(qs), n_visuals, 3) [m] of every visual geometry's origin."""
    import pinocchio as pin

    model, gmodel = robot.model, robot.visual_model
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    out = []
    for q in qs:
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gmodel, gdata)
        out.append(np.array([M.translation for M in gdata.oMg]))  # copies, not views
    return np.array(out)


def _base_visual(robot: Robot) -> tuple[str, int] | None:
    """Name and index of a visual geometry carried by the chassis (the body moved by θ)."""
    theta = next((j for j in range(1, robot.model.njoints)
                  if robot.model.joints[j].idx_q == 2), None)
    for k, g in enumerate(getattr(robot.visual_model, "geometryObjects", [])):
        if g.parentJoint == theta:
            return str(g.name), k
    return None


def _framing(robot: Robot, result: SimulationResult, idx: np.ndarray,
             lines: list[np.ndarray], ground: float, lift: float) -> Framing:
    """The camera's view: the whole motion when the path is not much larger than the robot;
    otherwise the robot with some room around it, and the camera follows the chassis.

    Robot size: the extent of its visual origins relative to the base's (x, y), over the
    frames; each point framed with a margin of 15 % of it + 5 cm for the meshes around those
    origins. Points in world coordinates with the scene's ``lift`` applied."""
    origins = _visual_origins(robot, result.q[idx])                     # (K, G, 3)
    base = np.column_stack([result.q[idx, 0], result.q[idx, 1], np.zeros(len(idx))])
    rel = (origins - base[:, None, :]).reshape(-1, 3)
    size = float(np.max(np.ptp(rel, axis=0)))
    pad = 0.05 + 0.15 * size
    lift3 = np.array([0.0, 0.0, lift])
    ground_pts = np.column_stack([base[:, :2], np.full(len(base), ground)])
    allp = np.vstack([*lines, origins.reshape(-1, 3), ground_pts])
    span = float(np.max(np.ptp(allp[:, :2], axis=0)))
    follow = _base_visual(robot)
    if span <= 3.0 * (size + 2 * pad) or follow is None:
        step = max(1, len(allp) // 3000)
        return Framing(tuple(map(tuple, allp[::step] + lift3)), pad)
    # the robot in every pose it takes, placed at the start, and some room around it
    near = np.vstack([rel, rel * [1.25, 1.25, 1.0], [[0.0, 0.0, ground]]]) + base[0]
    step = max(1, len(near) // 3000)
    return Framing(tuple(map(tuple, near[::step] + lift3)), pad,
                   follow=f"/meshcat/{robot.name}/visuals/{follow[0]}",
                   follow_start=tuple(origins[0, follow[1]] + lift3))


def export_html(robot: Robot, result: SimulationResult, path: str | os.PathLike[str],
                fps: float = 25.0, max_frames: int = 1000,
                end_effector: str | None = None) -> Path:
    """Write ``result`` as a self-contained, offline HTML animation; returns the path.

    Lines (named in the page's legend): the base's reference path (red, from ``y_ref`` when
    the result tracks x, y), the base's simulated path (blue) and the end effector's simulated
    path (orange; ``end_effector`` frame, default the last link). The camera frames the whole
    motion, or, when the path is much larger than the robot, frames the robot and follows its
    chassis (orbit and zoom with the mouse either way). No server is started.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    # the model's base frame is at the axle: lift the scene so that the wheels touch the grid
    lift = float(getattr(robot.base_model, "wheel_radius", 0.0))
    with RobotViewer(robot, live=False) as viewer:
        z = 0.01 - lift  # the base's lines lie on the ground
        every = max(1, len(result) // 2000)
        lines = {"base": np.column_stack([result.q[:, 0], result.q[:, 1],
                                          np.full(len(result), z)])[::every]}
        names = list(result.y_names)
        for xs, ys in (("x", "y"), ("X", "Y")):
            if xs in names and ys in names and result.y_ref.size:
                lines["base_reference"] = np.column_stack([
                    result.y_ref[:, names.index(xs)], result.y_ref[:, names.index(ys)],
                    np.full(len(result), z)])[::every]
        lines["end_effector"] = trace(robot, result, end_effector or robot.end_effector, every)
        for name in PATHS:  # drawn and listed in one order
            if name in lines:
                viewer.draw_path(name, lines[name], PATHS[name][0])
        idx = frame_indices(result, fps, max_frames)
        framing = _framing(robot, result, idx, list(lines.values()), -lift, lift)
        T = np.eye(4)
        T[2, 3] = lift
        viewer.vis.set_transform(T)  # the node /meshcat: robot and lines
        every_xy = np.vstack([lines["base"], framing.points])
        viewer.fit_grid(every_xy.min(axis=0) - framing.pad, every_xy.max(axis=0) + framing.pad)
        viewer.animate(result, fps=fps, max_frames=max_frames)
        legend = tuple(LegendEntry(*PATHS[n]) for n in PATHS if n in lines)
        html = viewer.static_html(framing, legend)
    out.write_text(html, encoding="utf-8")
    return out
