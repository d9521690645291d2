"""Meshcat for real: the loopback server, the self-contained HTML, and a headless-Chromium
screenshot of it (the WebGL canvas must draw the robot)."""

from __future__ import annotations

import shutil
import socket
import subprocess
from pathlib import Path

import numpy as np
import pytest

import mmrbd
from mmrbd.viz import MeshcatServer, RobotViewer, export_html

from .test_viz_browser import scene_commands

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def dongxu_html(tmp_path_factory) -> Path:
    res = mmrbd.run_scenario("dongxu-ct-nominal", duration=3.0)
    robot = mmrbd.load_paper_robot("dongxu")
    return export_html(robot, res, tmp_path_factory.mktemp("html") / "anim.html", fps=10)


def test_server_listens_on_loopback_only():
    with MeshcatServer() as server:
        assert server.web_url.startswith("http://127.0.0.1:")
        port = int(server.web_url.split(":")[2].split("/")[0])
        # reachable on loopback ...
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass
        # ... and not on another local address of this machine
        other = socket.gethostbyname(socket.gethostname())
        if not other.startswith("127."):
            with pytest.raises(OSError), socket.create_connection((other, port), timeout=2):
                pass
        proc = server.proc
    assert proc.poll() is not None  # stopped with the context


def test_viewer_needs_geometry(dongxu):
    with pytest.raises(mmrbd.MmrbdError, match="no visual geometry"):
        RobotViewer(dongxu)


def test_html_is_self_contained_with_animation(dongxu_html):
    html = dongxu_html.read_text()
    cmds = scene_commands(html)
    assert cmds[-1]["type"] == "set_animation"  # replayed after everything it animates
    assert 'src="http' not in html and "src='http" not in html  # nothing fetched: inlined
    assert 50_000 < dongxu_html.stat().st_size < 20_000_000
    for label in ("base reference path", "base path, simulated", "end-effector path"):
        assert label in html  # the legend names the three lines


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (.ci/run installs the "
                    "Debian package chromium); cannot render the HTML")
def test_headless_chromium_draws_the_robot(dongxu_html, tmp_path):
    from PIL import Image

    shot = tmp_path / "shot.png"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--use-gl=swiftshader",
           "--enable-unsafe-swiftshader", "--disable-background-networking",
           "--disable-component-update", "--no-first-run", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--window-size=800,600",
           "--virtual-time-budget=3000", f"--screenshot={shot}", dongxu_html.as_uri()]
    subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    assert shot.is_file(), "Chromium wrote no screenshot"
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    # the background is a vertical gradient: whatever differs from its row's median is content
    background = np.median(img, axis=1, keepdims=True)
    content = np.abs(img - background).sum(axis=2) > 60
    assert content.mean() > 0.01, "the 3-D canvas looks blank"
    # the robot's orange/blue links (materials of urdf/dongxu_arm.urdf) are on screen
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    orange = (r > 180) & (g > 70) & (g < 190) & (b < 90)
    assert orange.sum() > 50
