"""A Meshcat scene recorded in order, and the self-contained HTML page that replays it.

meshcat's own static page (``Visualizer.static_html()``) lists ``set_animation`` before the
objects it animates and decodes every command in its own asynchronous ``fetch(...)``, so the
browser may handle them in any order: a node's static ``set_transform`` that lands after the
animation has ended puts that link back where it started, and a robot with large meshes plays
torn apart. Here:

* :class:`SceneRecorder` is a meshcat "window" (what ``meshcat.Visualizer`` sends commands to)
  that keeps the scene as meshcat's server does — per node the latest object, its properties and
  the latest transform, in creation order — and forwards every command to a live window if given.
  The animation is kept apart and always replayed last.
* :func:`page` writes one HTML file: meshcat's viewer script, then all commands in one gzip blob
  (4-byte little-endian length + msgpack, repeated) that the page decodes once and applies
  strictly in order, objects first, the animation last. Each mesh is stored once (the node's
  latest object); the collision geometry, never shown in an animation, is left out. A legend
  names the lines, the camera frames a given box, and ``window.mmrbd`` reports the state
  (``ready``, ``error``) to scripts and tests.
"""

from __future__ import annotations

import base64
import gzip
import html
import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Framing", "LegendEntry", "SceneRecorder", "page"]


@dataclass
class _Node:
    object: bytes | None = None
    properties: list[bytes] = field(default_factory=list)
    transform: bytes | None = None
    children: dict[str, _Node] = field(default_factory=dict)


class SceneRecorder:
    """Records meshcat commands into an ordered scene tree (and forwards them to ``forward``).

    Args:
        forward: a live meshcat window (``meshcat.visualizer.ViewerWindow``) or None.
        skip: top-level subtrees under ``/meshcat/<robot>/`` not to record (default collisions).
    """

    def __init__(self, forward: Any = None, skip: tuple[str, ...] = ("collisions",)) -> None:
        self.forward = forward
        self.skip = skip
        self.root = _Node()
        self.animation: bytes | None = None

    def send(self, command: Any) -> None:
        """Record one meshcat command (anything with ``lower()``) and forward it."""
        import umsgpack

        data = command.lower()
        packed = umsgpack.packb(data)
        self._record(str(data["type"]), _split(str(data.get("path", ""))), packed)
        if self.forward is not None:
            self.forward.send(command)

    def _record(self, kind: str, path: list[str], packed: bytes) -> None:
        if kind == "set_animation":
            self.animation = packed
            return
        if len(path) >= 3 and path[2] in self.skip:
            return
        if kind == "delete":
            if path:
                self._find(path[:-1]).children.pop(path[-1], None)
            else:
                self.root = _Node()
            return
        node = self._find(path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_transform":
            node.transform = packed

    def _find(self, path: list[str]) -> _Node:
        node = self.root
        for name in path:
            node = node.children.setdefault(name, _Node())
        return node

    def commands(self) -> list[bytes]:
        """The scene's commands in replay order: per node (parents first) its object, its
        properties and its transform; the animation last."""
        out: list[bytes] = []
        stack = [self.root]
        while stack:
            node = stack.pop()
            out += [c for c in (node.object, *node.properties, node.transform) if c is not None]
            stack.extend(reversed(list(node.children.values())))
        if self.animation is not None:
            out.append(self.animation)
        return out

    # what meshcat.Visualizer may call on its window besides send()
    def get_scene(self) -> str:  # pragma: no cover - not used: page() replaces it
        raise NotImplementedError("use mmrbd._meshcat_page.page()")


def _split(path: str) -> list[str]:
    return [p for p in path.split("/") if p]


@dataclass(frozen=True)
class LegendEntry:
    """One line of the legend: a colour (0xRRGGBB) and what the line drawn in it shows."""

    color: int
    label: str


@dataclass(frozen=True)
class Framing:
    """What the camera must show: ``points`` (N, 3) [m] (world frame, z up), each with a
    margin ``pad`` [m] around it, seen from the direction ``view`` (from the points towards
    the camera), looking at the centre of their bounding box. With ``follow`` (a scene node's
    path) the camera then moves with that node, which is at ``follow_start`` [m] when the
    points are framed."""

    points: tuple[tuple[float, float, float], ...]
    pad: float = 0.0
    view: tuple[float, float, float] = (1.0, -1.0, 0.6)
    follow: str | None = None
    follow_start: tuple[float, ...] = (0.0, 0.0, 0.0)

    def to_json(self) -> str:
        return json.dumps({"points": [[round(float(x), 4) for x in p] for p in self.points],
                           "pad": float(self.pad), "view": list(self.view),
                           "follow": self.follow,
                           "follow_start": [float(x) for x in self.follow_start]})


def _blob(commands: list[bytes]) -> str:
    raw = b"".join(struct.pack("<I", len(c)) + c for c in commands)
    return base64.b64encode(gzip.compress(raw, compresslevel=9, mtime=0)).decode("ascii")


_STYLE = """
body { margin: 0; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#mmrbd-legend { position: absolute; left: 12px; bottom: 12px; padding: 8px 12px;
  background: rgba(255, 255, 255, 0.85); border-radius: 6px; font: 14px/1.5 sans-serif;
  color: #222; pointer-events: none; }
#mmrbd-legend .swatch { display: inline-block; width: 28px; height: 4px; margin-right: 8px;
  vertical-align: middle; }
#mmrbd-legend .title { font-weight: bold; }
"""

_SCRIPT = """
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
window.mmrbd = {ready: false, error: null};
function mmrbdFrame(f) {
  // world (x, y, z), z up  ->  three.js (x, z, -y): meshcat's scene is rotated about x
  const three = (p) => new MeshCat.THREE.Vector3(p[0], p[2], -p[1]);
  const pts = f.points.map(three);
  const box = new MeshCat.THREE.Box3().setFromPoints(pts);
  const target = box.getCenter(new MeshCat.THREE.Vector3());
  const w = three(f.view).normalize();
  const cam = viewer.camera;
  const tanV = Math.tan(0.5 * cam.fov * Math.PI / 180);
  const tanH = tanV * Math.max(cam.aspect, 1e-3);
  const u = new MeshCat.THREE.Vector3().crossVectors(cam.up, w).normalize();
  const v = new MeshCat.THREE.Vector3().crossVectors(w, u);
  let d = 0;  // the nearest distance along w at which every padded point is in view
  for (const q of pts) {
    const p = q.clone().sub(target);
    const h = p.dot(w) + f.pad;
    d = Math.max(d, h + (Math.abs(p.dot(u)) + f.pad) / tanH,
                 h + (Math.abs(p.dot(v)) + f.pad) / tanV);
  }
  d *= 1.05;
  cam.position.copy(target).addScaledVector(w, d);
  cam.far = Math.max(cam.far, 10 * d);
  viewer.controls.target.copy(target);
  viewer.controls.update();
  viewer.set_dirty();
}
function mmrbdFollow(f) {  // keep the camera's offset to a moving node (the user may orbit)
  const node = viewer.scene_tree.find(f.follow.split("/").filter((s) => s)).object;
  let last = new MeshCat.THREE.Vector3(f.follow_start[0], f.follow_start[2], -f.follow_start[1]);
  const track = () => {
    const p = node.getWorldPosition(new MeshCat.THREE.Vector3());
    const d = p.clone().sub(last);
    if (d.lengthSq() > 0) {
      viewer.camera.position.add(d);
      viewer.controls.target.add(d);
      viewer.set_dirty();
    }
    last = p;
    requestAnimationFrame(track);
  };
  requestAnimationFrame(track);
}
(async function () {
  const res = await fetch("data:application/gzip;base64," + document.getElementById(
    "mmrbd-scene").textContent.trim());
  const stream = res.body.pipeThrough(new DecompressionStream("gzip"));
  const buf = new Uint8Array(await new Response(stream).arrayBuffer());
  const dv = new DataView(buf.buffer, buf.byteOffset, buf.byteLength);
  let n = 0;
  for (let i = 0; i < buf.length; n++) {  // strictly in order: objects first, animation last
    const len = dv.getUint32(i, true);
    viewer.handle_command_bytearray(buf.slice(i + 4, i + 4 + len));
    i += 4 + len;
  }
  const framing = JSON.parse(document.getElementById("mmrbd-framing").textContent);
  viewer.set_3d_pane_size();
  if (framing) mmrbdFrame(framing);
  if (framing && framing.follow) mmrbdFollow(framing);
  window.addEventListener("resize", () => { if (framing) mmrbdFrame(framing); });
  window.mmrbd.commands = n;
  window.mmrbd.ready = true;
})().catch((e) => {
  window.mmrbd.error = String(e);
  document.getElementById("mmrbd-legend").textContent = "could not load the scene: " + e;
});
"""


def page(recorder: SceneRecorder, framing: Framing | None = None,
         legend: tuple[LegendEntry, ...] = (), title: str = "mmrbd") -> str:
    """The recorded scene as one self-contained HTML page (works offline from a file)."""
    from meshcat.servers.zmqserver import VIEWER_ROOT

    viewer_js = (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
    rows = "".join(
        f'<div><span class="swatch" style="background:#{e.color:06x}"></span>'
        f"{html.escape(e.label)}</div>" for e in legend)
    legend_html = (f'<div id="mmrbd-legend"><div class="title">{html.escape(title)}</div>'
                   f"{rows}</div>")
    frame_json = "null" if framing is None else framing.to_json()
    return (
        "<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>"
        f"{html.escape(title)}</title><style>{_STYLE}</style></head>\n<body>\n"
        f'<div id="meshcat-pane"></div>\n{legend_html}\n'
        f'<script type="application/json" id="mmrbd-framing">{frame_json}</script>\n'
        f'<script type="text/plain" id="mmrbd-scene">{_blob(recorder.commands())}</script>\n'
        f"<script>{viewer_js}</script>\n<script>{_SCRIPT}</script>\n</body>\n</html>\n"
    )
