"""Scenarios, the `mmrbd` command and the examples, run for real (shortened)."""

from __future__ import annotations

import json
import os
import runpy
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mmrbd
from mmrbd.cli import main

from .processes import meshcat_server_child, port_of, session_ports, stopped, wait_until

ROOT = Path(__file__).resolve().parents[1]


def test_dongxu_ct_nominal_converges():
    res = mmrbd.run_scenario("dongxu-ct-nominal", duration=8.0)
    assert res.y.shape == res.y_ref.shape == (8001, 6)
    assert res.y_names == ("x", "y", "theta", "joint1", "joint2", "joint3")
    e0 = np.abs(res.error[0])
    e = np.abs(res.error[-1])
    assert np.all(e0[:3] > 0.1)  # it starts off the reference ...
    assert np.all(e[:3] < 1e-4)  # ... and the base converges
    assert np.all(e[3:] < 3e-3)  # arm: ZOH at 1 kHz on the light distal link leaves ~1e-3 rad
    m = mmrbd.compute_metrics(res)
    assert set(m["final_abs_error"]) == set(res.y_names)


def test_rigatos_ct_nominal_converges():
    res = mmrbd.run_scenario("rigatos-ct-nominal", duration=6.0)
    assert np.all(np.abs(res.error[-1]) < 5e-3)


def test_list_scenarios():
    names = [s.name for s in mmrbd.list_scenarios()]
    assert "dongxu-ct-nominal" in names


def test_readme_controllers_table_lists_exactly_the_registered_scenarios():
    """The scenarios column of the README's controllers table ("The papers in the code") names
    every registered scenario, and every hyphenated name in it is one (no stale names; the
    options in that column have no hyphen)."""
    import re

    text = (ROOT / "README.md").read_text()
    start = text.index("Controllers (`mmrbd.controllers`, folder `controllers/`):")
    table = text[start: text.index("\n\n", text.index("|---|", start))]
    rows = [line for line in table.splitlines() if line.startswith("| ")][1:]
    listed = {name for row in rows for name in re.findall(r"`([^`]+)`", row.split(" | ")[-1])}
    registered = {s.name for s in mmrbd.list_scenarios()}
    assert registered - listed == set()
    assert {n for n in listed if "-" in n} - registered == set()


def test_cli_run_writes_result_and_metrics(tmp_path, capsys):
    rc = main(["run", "rigatos-ct-nominal", "--duration", "0.5", "--out", str(tmp_path),
               "--no-progress"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "real-time factor" in out and "result.npz" in out
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["scenario"] == "rigatos-ct-nominal"
    res = mmrbd.SimulationResult.load(tmp_path / "result.npz")
    assert res.t[-1] == pytest.approx(0.5)


def test_cli_error_is_one_line_exit_2(capsys):
    assert main(["run", "no-such-scenario"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown scenario 'no-such-scenario'" in err


def test_console_script_installed():
    exe = Path(sys.executable).with_name("mmrbd")
    out = subprocess.run([str(exe), "list"], capture_output=True, text=True, check=True).stdout
    assert "dongxu-ct-nominal" in out and "gpi" in out


#: examples with their own test (paper_figures.py runs the papers' full spans, 5–10 min;
#: tests/test_paper_figures.py runs it on a short span)
OWN_TEST = {"paper_figures.py"}


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "examples").glob("*.py")
                                          if p.name not in OWN_TEST))
def test_examples_run_headless(script, capsys, tmp_path, monkeypatch):
    # the scripts read sys.argv[1] as their output folder: give them a temporary one
    monkeypatch.setattr(sys, "argv", [script, str(tmp_path)])
    runpy.run_path(str(ROOT / "examples" / script), run_name="__main__")
    assert capsys.readouterr().out


def test_plots_are_written(tmp_path):
    from mmrbd.plots import plot_result

    res = mmrbd.run_scenario("gpi", duration=2.0)
    paths = plot_result(res, tmp_path)
    names = {p.name for p in paths}
    assert {"path.png", "outputs.png", "errors.png", "states.png", "inputs.png",
            "disturbance_estimates.png"} <= names
    for p in paths:
        assert p.stat().st_size > 10_000  # a real figure, not an empty canvas


def test_cli_inspect(capsys):
    assert main(["inspect", "gpi"]) == 0
    out = capsys.readouterr().out
    assert "DifferentialDrive(wheel_radius=0.1, half_track=0.2" in out
    assert "passive" in out and "M(q) at the neutral configuration" in out


def _start_view() -> subprocess.Popen[str]:
    exe = Path(sys.executable).with_name("mmrbd")
    return subprocess.Popen([str(exe), "view", "gpi"], stdout=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen[str]) -> tuple[int, str]:
    try:
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, out


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_cli_view_prints_loopback_url_and_stops_with_its_server_on(sig):
    """`mmrbd view` prints the URL; the signal stops it (exit 0) and its meshcat server, and
    frees both ports."""
    proc = _start_view()
    try:
        line = proc.stdout.readline()
        assert "http://127.0.0.1:" in line, line
        zmq = proc.stdout.readline()
        assert "zmq_url='tcp://127.0.0.1:" in zmq, zmq
        ports = [port_of(line.split()[-4]), port_of(zmq.split("'")[1])]
        server = meshcat_server_child(proc.pid)
        assert server is not None and set(ports) <= session_ports(server)
        proc.send_signal(getattr(signal, sig))
    finally:
        rc, out = _finish(proc)
    assert rc == 0 and "stopped" in out
    wait_until(lambda: stopped(server, ports), f"the server and its ports {ports} to go")


def test_cli_view_stops_both_processes_on_a_signal_during_start_up():
    """SIGINT while `mmrbd view` waits for its server to start: both processes still stop.

    The server is frozen (SIGSTOP) before it has bound any port, so the viewer is certainly
    still starting when SIGINT arrives; then the server is let go (SIGCONT)."""
    for _attempt in range(5):
        proc = _start_view()
        server = None
        try:
            server = wait_until(lambda p=proc: meshcat_server_child(p.pid), "the meshcat server")
            os.kill(server, signal.SIGSTOP)
            early = not session_ports(server)  # frozen before binding, so before its URLs
            proc.send_signal(signal.SIGINT)
            os.kill(server, signal.SIGCONT)
        finally:
            rc, out = _finish(proc)
        assert rc == 0 and "stopped" in out
        wait_until(lambda s=server: stopped(s), "the server and its ports to go")
        if early:
            assert "http://" not in out  # it never reported a viewer that was stopping
            return
    pytest.fail("the meshcat server bound its ports before it could be frozen, 5 times")


# ------------------------------------------------------------ custom robots
BASE = ROOT / "examples" / "robots" / "my_base.urdf"
TUTORIAL = ROOT / "examples" / "your_robot.toml"
PANDA_JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


def _ct_file(tmp_path: Path, duration: float = 0.2) -> Path:
    """The tutorial's file with computed torque and absolute paths, in tmp_path."""
    text = TUTORIAL.read_text().replace('"robots/my_base.urdf"', f'"{BASE}"')
    text = text.replace('kind = "dongxu"', 'kind = "computed-torque"')
    text = text.replace("duration = 30.0", f"duration = {duration}")
    p = tmp_path / "ct.toml"
    p.write_text(text)
    return p


def test_cli_inspect_dongxu_panda_shows_the_panda(capsys):
    assert main(["inspect", "dongxu-panda"]) == 0
    out = capsys.readouterr().out
    assert "'dongxu+panda'" in out
    assert all(j in out for j in PANDA_JOINTS)


def test_cli_inspect_a_scenario_file_and_a_urdf_with_options(capsys):
    assert main(["inspect", str(TUTORIAL)]) == 0
    out = capsys.readouterr().out
    assert "shoulder_pan_joint" in out and "wrist_3_joint" in out and "my_base" in out
    assert main(["inspect", str(BASE), "--base-model", "holonomic"]) == 0
    out = capsys.readouterr().out
    assert "base: Holonomic()" in out and "F_X" in out
    assert main(["inspect", str(BASE), "--base-model", "diff-drive:0.12,0.3"]) == 0
    assert "wheel_radius=0.12, half_track=0.3" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [
    ["inspect", "gpi", "--arm", "x.urdf"],
    ["inspect", str(BASE), "--base-model", "diff-drive:0.1"],
    ["inspect", str(BASE), "--base-model", "tank:1"],
    ["inspect", "no-such-robot"],
    ["check", "/no/such/file.urdf"],
    ["check", "/no/such/file.toml"],
])
def test_cli_robot_bad_input_is_one_line_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mmrbd: error:")


def test_cli_check_exit_codes(capsys, monkeypatch):
    assert main(["check", str(TUTORIAL)]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and "FAIL" not in out
    import mmrbd.check

    class Failing:
        ok = False

        def format(self) -> str:
            return "[FAIL] a check"

    monkeypatch.setattr(mmrbd.check, "check_robot", lambda robot: Failing())
    assert main(["check", "dongxu"]) == 1
    assert "[FAIL] a check" in capsys.readouterr().out


def test_cli_run_scenario_file_writes_the_outputs(tmp_path, capsys):
    out = tmp_path / "out" / "deep"
    rc = main(["run", str(_ct_file(tmp_path)), "--out", str(out), "--no-progress",
               "--duration", "0.1"])
    assert rc == 0
    assert "scenario ct:" in capsys.readouterr().out
    res = mmrbd.SimulationResult.load(out / "result.npz")
    assert res.t[-1] == pytest.approx(0.1)
    assert res.y_names == ("x", "y", "theta", "shoulder_pan_joint", "shoulder_lift_joint",
                           "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
    assert res.y.shape == res.y_ref.shape == (101, 9)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "ct"
    assert "set_animation" in (out / "animation.html").read_text()
    assert {"path.png", "errors.png", "inputs.png"} <= {p.name for p in out.iterdir()}


def test_cli_unwritable_out_fails_before_simulating(tmp_path, capsys, monkeypatch):
    import importlib

    calls = []
    monkeypatch.setattr(importlib.import_module("mmrbd.simulate"), "simulate",
                        lambda *a, **k: calls.append(1))
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    bad = blocker / "out"
    for name in ("rigatos-ct-nominal", str(_ct_file(tmp_path))):
        assert main(["run", name, "--out", str(bad), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(bad) in err and "cannot write" in err
    assert calls == [] and not bad.exists()


def test_cli_oserror_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    def refuse(self, path):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(mmrbd.SimulationResult, "save", refuse)
    rc = main(["run", "rigatos-ct-nominal", "--duration", "0.01", "--out", str(tmp_path),
               "--no-progress", "--no-plots", "--no-html"])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Permission denied" in err and "result.npz" in err


@pytest.mark.slow
def test_tutorial_file_runs_with_dongxu(tmp_path, capsys):
    """examples/your_robot.toml as written (Dong–Xu), shortened to 1 s."""
    out = tmp_path / "tutorial"
    assert main(["run", str(TUTORIAL), "--duration", "1.0", "--out", str(out),
                 "--no-progress", "--no-html"]) == 0
    res = mmrbd.SimulationResult.load(out / "result.npz")
    assert res.meta["controller"] == "dongxu" and res.t[-1] == pytest.approx(1.0)
    assert res.meta["inputs_over_limit"] == []  # within the URDF's effort limits
    # it starts at rest on a moving reference: the base catches up over seconds (the README
    # gives the 30 s numbers); the arm already tracks to a few mrad after 1 s
    assert np.max(np.abs(res.error[-1][3:])) < 5e-3
    assert np.max(np.abs(res.error[:, 3:])) < 2e-2


def test_demo_runs_every_scenario_in_parallel_and_prints_the_table(tmp_path, capsys):
    """`mmrbd demo` (shortened): every scenario's folder written by the worker processes, one
    headline row per scenario and per ratio, in the table's order."""
    from mmrbd.cli import DEMO, DEMO_RATIOS

    rc = main(["demo", "--duration", "0.05", "--jobs", "2", "--no-plots", "--no-html",
               "--out", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    table = out[out.index("headline numbers"):]
    rows = [line.split()[1] for line in table.splitlines()[1:] if "claim:" not in line]
    assert rows == [*DEMO, *(f"{a}" for a, _, _ in DEMO_RATIOS)]
    for name in DEMO:
        res = mmrbd.SimulationResult.load(tmp_path / name / "result.npz")
        assert res.t[-1] == pytest.approx(0.05) and res.meta["scenario"] == name
