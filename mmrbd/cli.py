"""The ``mmrbd`` command: ``list``, ``run NAME|FILE.toml``, ``demo``, ``sweep``, ``inspect``,
``view``, ``check``.

Errors (an MmrbdError or any OSError) are one line on stderr with exit code 2 (``--debug``
shows the traceback); ``--out`` folders are created and checked for writing before anything
is simulated. ``check`` exits 1 when a physics check fails.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .errors import ConfigurationError, MmrbdError, UnknownNameError

__all__ = ["main"]

def _tail_max(res: Any, seconds: float) -> Any:
    import numpy as np

    from .metrics import tracking_error

    e = tracking_error(res)
    k = res.t >= res.t[-1] - seconds
    return np.abs(e[k]).max(axis=0), np.linalg.norm(e[k], axis=1).max()


def _gpi_headline(res: Any) -> tuple[str, bool]:
    m, _ = _tail_max(res, 20.0)
    ok = bool(m[0] <= 1e-3 and m[1] <= 1e-3 and m[2] <= 1e-3)
    return f"last 20 s max |e|: x {m[0]:.1e} m, y {m[1]:.1e} m, F {m[2]:.1e} rad", ok


def _rigatos_headline(res: Any) -> tuple[str, bool]:
    import numpy as np

    k = res.t >= 5.0
    rms = np.sqrt(np.mean(res.error[k] ** 2, axis=0))
    return ("RMS after 5 s: " + ", ".join(f"{n} {v:.1e}" for n, v in zip(res.y_names, rms)),
            bool(np.all(rms <= 5e-3)))


def _norm_headline(limit: float | None) -> Any:
    def f(res: Any) -> tuple[str, bool | None]:
        _, n = _tail_max(res, 2.0)
        return f"max ‖q − q*‖ over the last 2 s: {n:.2e}", None if limit is None else n <= limit
    return f


#: scenarios ``mmrbd demo`` runs: (the paper's claim or our target, headline function)
DEMO: dict[str, tuple[str, Any]] = {
    "gpi": ("Morales et al.: last 20 s |x−x*|, |y−y*| ≤ 1 mm, |F−F*| ≤ 1 mrad", _gpi_headline),
    "gpi-mass-error": ("same, with 5 % link-mass errors", _gpi_headline),
    "rigatos-1": ("Rigatos et al. test 1 (set-points): RMS ≤ 5 mm / 5 mrad", _rigatos_headline),
    "rigatos-2": ("test 2 (circle): RMS ≤ 5 mm / 5 mrad", _rigatos_headline),
    "rigatos-3": ("test 3 (arm sinusoids): RMS ≤ 5 mm / 5 mrad", _rigatos_headline),
    "rigatos-4": ("test 4 (figure-eight): RMS ≤ 5 mm / 5 mrad", _rigatos_headline),
    "dongxu": ("Dong–Xu robust, 15–20 % mass errors, 1 kHz: ≤ 1e-2", _norm_headline(1e-2)),
    "dongxu-ct": ("computed-torque baseline on the same plant (for comparison)",
                  _norm_headline(None)),
    "dongxu-friction": ("Dong–Xu robust with friction and a disturbance: ≤ 5e-2",
                        _norm_headline(5e-2)),
    "dongxu-friction-ct": ("computed torque with the same friction (for comparison)",
                           _norm_headline(None)),
    "dongxu-panda": ("Dong–Xu robust on a Panda arm: ≤ 5e-2", _norm_headline(5e-2)),
}

#: (robust scenario, its baseline, required factor): ``mmrbd demo`` checks the robust run's
#: max ‖q − q*‖ over the last 2 s is at most 1/factor of the baseline's
DEMO_RATIOS: tuple[tuple[str, str, float], ...] = (
    ("dongxu", "dongxu-ct", 5.0),
    ("dongxu-friction", "dongxu-friction-ct", 2.0),
)


def _cmd_list(_: argparse.Namespace) -> int:
    from .paper_robots import PAPER_ROBOTS
    from .scenarios import list_scenarios

    print("scenarios:")
    for sc in list_scenarios():
        print(f"  {sc.name:22s} {sc.description}")
    print("paper robots (mmrbd.load_paper_robot):")
    for name, entry in PAPER_ROBOTS.items():
        print(f"  {name:22s} {entry[2]}  [urdf/{entry[0]} + urdf/{entry[1]}]")
    return 0


def prepare_out(out: str | Path) -> Path:
    """Create the output folder ``out`` and check a file can be written in it, before any
    simulation; ConfigurationError naming the folder otherwise."""
    import tempfile

    path = Path(out)
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise ConfigurationError(f"cannot write to output folder {str(path)!r}: "
                                 f"{exc.strerror or exc}") from None
    return path


def _write_outputs(name: str, result: Any, robot: Any, out: Path, plots: bool, html: bool
                   ) -> dict[str, Any]:
    from .metrics import compute_metrics

    path = result.save(out / "result.npz")
    metrics = compute_metrics(result)
    metrics["scenario"] = name
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    files = [str(path), str(out / "metrics.json")]
    if plots:
        from .plots import plot_result

        files += [str(p) for p in plot_result(result, out)]
    if html:
        from .viz import export_html

        files.append(str(export_html(robot, result, out / "animation.html")))
    metrics["_files"] = files
    return metrics


def _summary(m: dict[str, Any]) -> str:
    lines = [f"scenario {m['scenario']}: {m['duration_s']:.3g} s simulated in "
             f"{m['wall_time_s']:.3g} s (real-time factor {m['real_time_factor']:.3g})"]
    if "final_abs_error" in m:
        w = max(14, *(len(k) for k in m["final_abs_error"]))
        lines.append(f"  {'output':{w}s} {'final |e|':>12s} {'peak |e|':>12s} {'tail RMS':>12s}")
        for k in m["final_abs_error"]:
            lines.append(f"  {k:{w}s} {m['final_abs_error'][k]:12.3e} "
                         f"{m['peak_abs_error'][k]:12.3e} {m['tail_rms_error'][k]:12.3e}")
    peaks = ", ".join(f"{k} {v:.3g}" for k, v in m["peak_abs_input"].items())
    lines.append(f"  peak |input|: {peaks}")
    lines.append("  wrote " + "\n        ".join(m["_files"]))
    return "\n".join(lines)


def _cmd_run(args: argparse.Namespace) -> int:
    from .faults import parse_fault
    from .scenarios import build_setup, is_scenario_file, run_scenario

    overrides: dict[str, Any] = {}
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.dt is not None:
        overrides["dt"] = args.dt
    stem = Path(args.name).stem if is_scenario_file(args.name) else args.name
    out = prepare_out(args.out if args.out else Path("out") / stem)
    setup = build_setup(args.name, **overrides)
    faults = [parse_fault(f, setup.plant) for f in args.fault]
    result = run_scenario(setup, progress=not args.no_progress, faults=faults)
    m = _write_outputs(str(setup.meta.get("scenario", stem)), result, setup.robot, out,
                       plots=not args.no_plots, html=not args.no_html)
    print(_summary(m))
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .scenarios import build_setup, run_scenario

    rows = []
    tail: dict[str, float] = {}
    outs = {name: prepare_out(Path(args.out) / name) for name in DEMO}
    for name, (claim, headline) in DEMO.items():
        setup = build_setup(name)
        res = run_scenario(setup, progress=not args.no_progress)
        m = _write_outputs(name, res, setup.robot, outs[name], plots=not args.no_plots,
                           html=not args.no_html)
        print(_summary(m), flush=True)
        text, ok = headline(res)
        tail[name] = float(_tail_max(res, 2.0)[1])
        rows.append((name, text, ok, claim, f"   [RTF {m['real_time_factor']:.1f}]"))
    for robust, base, factor in DEMO_RATIOS:
        if robust in tail and base in tail:
            ratio = tail[base] / tail[robust] if tail[robust] > 0 else float("inf")
            rows.append((f"{robust} / {base}", f"error ratio {ratio:.2f}", ratio >= factor,
                         f"robust at most 1/{factor:g} of the baseline's max ‖q − q*‖", ""))
    print("\nheadline numbers (outputs in " + str(Path(args.out)) + "/<scenario>/)")
    for name, text, ok, claim, extra in rows:
        status = "  -   " if ok is None else "meets " if ok else "MISSES"
        print(f"  {status} {name:16s} {text}{extra}")
        print(f"  {'':6s} {'':16s} claim: {claim}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import Perturbation, sweep

    spread = args.spread.strip()
    frac = float(spread[:-1]) / 100 if spread.endswith("%") else float(spread)
    out = prepare_out(args.out if args.out else Path("out") / f"sweep-{Path(args.name).stem}")
    res = sweep(args.name, samples=args.samples,
                perturb=Perturbation(mass_spread=frac, friction=args.friction,
                                     disturbance=args.disturbance,
                                     initial_state=args.initial_state),
                seed=args.seed, client=args.scheduler, duration=args.duration,
                tolerance=args.tolerance, out=out, progress=not args.no_progress,
                workers=args.workers)
    s = res.summary
    print(f"sweep {args.name}: {s['samples']} samples on {s['workers']} workers in "
          f"{s['wall_time_s']:.1f} s ({s['samples_per_second']:.2f} samples/s)")
    print(f"  completed {s['completed']}/{s['samples']} (success rate {s['success_rate']:.1%}),"
          f" converged {s['converged_rate']:.1%} (tail error ≤ {args.tolerance})")
    if s["tail_max_error_percentiles"]:
        print("  tail max error percentiles: " + ", ".join(
            f"{k} {v:.2e}" for k, v in s["tail_max_error_percentiles"].items()))
    for seed, reason in list(s["failures"].items())[:5]:
        print(f"  failed: seed {seed}: {reason}")
    print("  wrote " + ", ".join(res.files))
    return 0


def _robot_args(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("robot", help="a URDF file (base or whole robot), a scenario file (.toml), "
                    "a paper robot (gpi, rigatos, dongxu) or a scenario name (see `mmrbd list`)")
    sp.add_argument("--arm", help="arm URDF to mount on the base (with a URDF)")
    sp.add_argument("--mount", help="link of the base to mount the arm on (with a URDF)")
    sp.add_argument("--package-dir", action="append", default=None,
                    help="folder to resolve package:// URIs in (repeatable)")
    sp.add_argument("--base-model", help="the base's kinematics (with a URDF; default: "
                    "recognised from two coaxial wheel joints): diff-drive:R,b | car-like:L,R "
                    "| holonomic   (R wheel radius, b half track, L wheelbase, in m)")


def parse_base_model(text: str) -> Any:
    """``diff-drive:R,b`` | ``car-like:L,R`` | ``holonomic`` → a base model (lengths in m)."""
    from .scenarios.files import BASE_MODELS, base_model_from_spec

    kind, _, rest = text.partition(":")
    kind = {"diff-drive": "differential-drive"}.get(kind, kind)
    if kind not in BASE_MODELS:
        raise UnknownNameError("base model", kind, ("diff-drive", "car-like", "holonomic"))
    keys = BASE_MODELS[kind]
    try:
        values = [float(v) for v in rest.split(",")] if rest else []
    except ValueError:
        values = []
    if len(values) != len(keys):
        raise ConfigurationError(f"--base-model {text!r}: {kind} takes "
                                 f"{','.join(keys) or 'no values'} (m), e.g. "
                                 "diff-drive:0.1,0.25 | car-like:0.5,0.1 | holonomic")
    return base_model_from_spec({"kind": kind, **dict(zip(keys, values))})


def _load_cli_robot(args: argparse.Namespace, geometry: bool) -> Any:
    """The robot ``args.robot`` names: a paper robot, a scenario file's or a scenario's
    robot (the setup's own), or a URDF (with ``--arm``, ``--mount``, ``--base-model``)."""
    from .load import load_robot
    from .paper_robots import PAPER_ROBOTS, load_paper_robot
    from .scenarios import build_setup, is_scenario_file, list_scenarios
    from .scenarios.files import load_scenario_robot

    name = args.robot
    given = [k for k, v in (("--arm", args.arm), ("--mount", args.mount),
                            ("--base-model", args.base_model)) if v]
    named = not Path(name).exists() and (
        name in PAPER_ROBOTS or name in {sc.name for sc in list_scenarios()})
    if given and (named or (is_scenario_file(name) and name.endswith(".toml"))):
        raise ConfigurationError(f"{', '.join(given)} go with a URDF file, not {name!r}")
    if name.endswith(".toml"):
        return load_scenario_robot(name, geometry=geometry)
    if named:
        return (load_paper_robot(name, geometry=geometry) if name in PAPER_ROBOTS
                else build_setup(name).robot)
    base_model = parse_base_model(args.base_model) if args.base_model else None
    if args.arm:
        return load_robot(base=name, arm=args.arm, mount=args.mount, base_model=base_model,
                          package_dirs=args.package_dir, geometry=geometry)
    return load_robot(name, package_dirs=args.package_dir, geometry=geometry,
                      base_model=base_model)


def _cmd_inspect(args: argparse.Namespace) -> int:
    import numpy as np

    robot = _load_cli_robot(args, geometry=False)
    print(robot.summary())
    print(f"actuated inputs: {list(robot.input_names)}")
    lim = ", ".join(f"{n} {v:g}" for n, v in zip(robot.input_names, robot.input_limits)
                    if np.isfinite(v))
    print(f"input limits [N m | N]: {lim or 'none given'}")
    print("link masses [kg]: " + ", ".join(f"{k} {v:.4g}" for k, v in
                                           robot.link_masses().items() if v > 0))
    with np.printoptions(precision=4, suppress=True, linewidth=120):
        print("M(q) at the neutral configuration:")
        print(robot.mass_matrix(robot.neutral()))
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    import time

    from .viz import RobotViewer

    robot = _load_cli_robot(args, geometry=True)
    with RobotViewer(robot) as viewer:
        print(f"Meshcat viewer for {robot.name!r}: {viewer.url}   (Ctrl-C to stop)",
              flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            print("stopped")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from .check import check_robot

    report = check_robot(_load_cli_robot(args, geometry=False))
    print(report.format())
    return 0 if report.ok else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mmrbd", description="mobile-manipulator dynamics and control")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True)
    sp = sub.add_parser("list", help="list scenarios and paper robots")
    sp.set_defaults(func=_cmd_list)
    sp = sub.add_parser("run", help="run a scenario, write result.npz and metrics.json")
    sp.add_argument("name", help="scenario name (see `mmrbd list`) or scenario file (.toml)")
    sp.add_argument("--duration", type=float, help="simulated time [s]")
    sp.add_argument("--dt", type=float, help="integration step [s]")
    sp.add_argument("--out", help="output folder (default out/NAME; created first)")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.add_argument("--no-plots", action="store_true", help="do not write the PNG figures")
    sp.add_argument("--no-html", action="store_true",
                    help="do not write the Meshcat animation (animation.html)")
    sp.add_argument("--fault", action="append", default=[],
                    help="inject a fault (repeatable): stuck:INPUT@T, weak:INPUT@T*FACTOR, "
                         "payload:MASS@T[:LINK], impulse:COORD=FORCE@T+DURATION, noise:STD")
    sp.set_defaults(func=_cmd_run)
    sp = sub.add_parser("demo", help="run the demo scenarios and print their headline numbers")
    sp.add_argument("--out", default="out", help="output folder (default out/)")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.add_argument("--no-plots", action="store_true", help="do not write the PNG figures")
    sp.add_argument("--no-html", action="store_true", help="do not write the animations")
    sp.set_defaults(func=_cmd_demo)
    sp = sub.add_parser("sweep", help="Monte Carlo robustness study of a scenario on Dask")
    sp.add_argument("name", help="scenario name")
    sp.add_argument("--samples", type=int, default=100)
    sp.add_argument("--spread", default="10%", help="link-mass spread, e.g. 10%% or 0.1")
    sp.add_argument("--friction", type=float, default=0.0, help="max extra viscous friction")
    sp.add_argument("--disturbance", type=float, default=0.0,
                    help="max disturbance amplitude [N | N m]")
    sp.add_argument("--initial-state", type=float, default=0.0,
                    help="std of the initial-configuration offset [m | rad]")
    sp.add_argument("--duration", type=float, help="simulated time per sample [s]")
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument("--tolerance", type=float, default=0.05,
                    help="a sample converges when its tail error norm is below this")
    sp.add_argument("--scheduler", help="address of a Dask scheduler (default: a local cluster)")
    sp.add_argument("--workers", type=int, help="local cluster size (default: the cores)")
    sp.add_argument("--out", help="output folder (default out/sweep-NAME)")
    sp.add_argument("--no-progress", action="store_true")
    sp.set_defaults(func=_cmd_sweep)
    sp = sub.add_parser("inspect", help="print a robot's degrees of freedom, base, masses, "
                        "actuation and M at the neutral configuration")
    _robot_args(sp)
    sp.set_defaults(func=_cmd_inspect)
    sp = sub.add_parser("view", help="show a robot in the live Meshcat viewer (loopback URL "
                        "printed; Ctrl-C to stop)")
    _robot_args(sp)
    sp.set_defaults(func=_cmd_view)
    sp = sub.add_parser("check", help="physics self-checks of a robot (M SPD, Ṁ − 2C skew, "
                        "J S = 0, reduced dynamics vs KKT, energy drift); exit 1 if one fails")
    _robot_args(sp)
    sp.set_defaults(func=_cmd_check)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except MmrbdError as exc:
        if args.debug:
            raise
        print(f"mmrbd: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mmrbd: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `mmrbd list | head`
        return 0
    except OSError as exc:  # a file or folder the command could not read or write
        if args.debug:
            raise
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        print(f"mmrbd: error:{where} {exc.strerror or exc}".replace("\n", " "),
              file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
