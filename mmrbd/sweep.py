"""Monte Carlo robustness studies of any scenario, on Dask.

Each sample perturbs the scenario's plant — link masses and inertias within ±``mass_spread``
(uniform, per link, mass and rotational inertia scaled together), an extra viscous friction
(uniform in [0, ``friction``] N s/m | N m s/rad on every coordinate), a sinusoidal disturbance
(amplitude uniform in [0, ``disturbance``] N | N m, random phases and frequencies in
[0.2, 1] rad/s) and the initial configuration (Gaussian, std ``initial_state`` m | rad on the
arm joints and the base position) — with its own deterministic seed, runs the scenario and
returns one row of metrics. A sample that raises (NaN, a controller singularity, its wall-time
budget) is recorded with its reason; it does not stop the sweep. ``run_sample(name, seed, …)``
re-runs one sample exactly.

Per-sample set-up: each sample builds its scenario afresh (the URDFs parsed again). With
``reuse_setup=True`` a worker process builds a scenario once and gives every sample a deep copy
of that build — the same setup a fresh build gives (a scenario's builder is deterministic), with
its own controller, reference and robot state; the plant's perturbed masses are still rebuilt
per sample. ``make bench`` measured the copy slower than a build (0.7–0.9× the samples/s), so it
is off by default.

Scheduling: with no ``client``, a ``distributed.LocalCluster`` sized to the machine (one worker
process per core, one thread each, scheduler and workers on 127.0.0.1, no dashboard); with a
``client`` (or ``mmrbd sweep --scheduler tcp://HOST:8786``), the user's cluster — its workers
need mmrbd installed. Results are gathered as they finish, with a progress bar.
"""

from __future__ import annotations

import copy
import csv
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import MmrbdError, SimulationError
from .metrics import tracking_error

__all__ = ["Perturbation", "SweepResult", "run_sample", "sweep"]


@dataclass(frozen=True)
class Perturbation:
    """Spreads of the per-sample perturbations (see the module docstring); fractions and SI."""

    mass_spread: float = 0.1
    friction: float = 0.0
    disturbance: float = 0.0
    initial_state: float = 0.0
    links: Sequence[str] | None = None  # default: every link with mass (the base's included)


@dataclass
class SweepResult:
    """Rows (one dict per sample, ordered by sample index), a summary, and written files."""

    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    files: list[str] = field(default_factory=list)


class _Budget:
    """Controller wrapper that stops a sample past its wall-time budget."""

    def __init__(self, controller: Any, seconds: float) -> None:
        self.controller = controller
        self.seconds = seconds
        self.deadline = math.inf

    def reset(self) -> None:
        self.deadline = time.perf_counter() + self.seconds
        if hasattr(self.controller, "reset"):
            self.controller.reset()

    def __call__(self, t: float, q: Any, nu: Any) -> Any:
        if time.perf_counter() > self.deadline:
            raise SimulationError(f"sample exceeded its wall-time budget of {self.seconds} s",
                                  t, "time")
        return self.controller(t, q, nu)

    def log(self) -> dict[str, Any]:
        fn = getattr(self.controller, "log", None)
        return fn() if fn is not None else {}


def _perturb(setup: Any, perturb: Perturbation, rng: np.random.Generator) -> dict[str, Any]:
    plant = setup.plant
    masses = plant.link_masses()
    links = list(perturb.links) if perturb.links is not None else [
        n for n, m in masses.items() if m > 0]
    factors = {n: float(1.0 + perturb.mass_spread * rng.uniform(-1.0, 1.0)) for n in links}
    if factors:
        setup.plant = plant.with_parameters(masses=factors)
    info: dict[str, Any] = {"max_mass_error": max((abs(f - 1) for f in factors.values()),
                                                  default=0.0)}
    nv = plant.nv
    c = float(rng.uniform(0.0, perturb.friction)) if perturb.friction > 0 else 0.0
    amp = float(rng.uniform(0.0, perturb.disturbance)) if perturb.disturbance > 0 else 0.0
    phase, freq = rng.uniform(0, 2 * np.pi, nv), rng.uniform(0.2, 1.0, nv)
    base_fric, base_dist = setup.friction, setup.disturbance
    if c > 0:
        def friction(q: Any, v: Any) -> Any:
            out = -c * v
            return out if base_fric is None else out + base_fric(q, v)
        setup.friction = friction
    if amp > 0:
        def disturbance(t: float, q: Any, v: Any) -> Any:
            out = amp * np.sin(freq * t + phase)
            return out if base_dist is None else out + base_dist(t, q, v)
        setup.disturbance = disturbance
    if perturb.initial_state > 0:
        dq = perturb.initial_state * rng.standard_normal(plant.nq)
        dq[2] = 0.0  # keep the heading (the flat parameterisations need the robot moving on)
        setup.q0 = np.asarray(setup.q0, float) + dq
    info.update(friction=c, disturbance=amp)
    return info


#: this process's built scenarios, {(Scenario, duration): ScenarioSetup}, copied per sample
_BUILT: dict[tuple[Any, float | None], Any] = {}
_BUILT_MAX = 8


def _fresh_setup(name: str, duration: float | None, reuse: bool) -> Any:
    """A ScenarioSetup for ``name`` (a registered scenario or a scenario file): a deep copy of
    this process's first build (reuse), or a new build. The registry's Scenario is part of the
    key, so a re-registered name rebuilds (a file is keyed by its path)."""
    from .scenarios import build_setup, is_scenario_file, scenario

    kw = {"duration": duration} if duration is not None else {}
    if not reuse:
        return build_setup(name, **kw)
    key = (name if is_scenario_file(name) else scenario(name), duration)
    if key not in _BUILT:
        if len(_BUILT) >= _BUILT_MAX:
            _BUILT.pop(next(iter(_BUILT)))
        _BUILT[key] = build_setup(name, **kw)
    return copy.deepcopy(_BUILT[key])


def run_sample(name: str, seed: int, perturb: Perturbation | None = None,
               duration: float | None = None, tolerance: float = 0.05,
               budget_s: float = 600.0, index: int = 0, reuse_setup: bool = False
               ) -> dict[str, Any]:
    """Run one perturbed sample of scenario ``name``; returns its row (never raises for a
    failing simulation: ``success`` False and ``reason`` say why). ``reuse_setup``: start
    from a copy of this process's build of the scenario (see the module docstring)."""
    from .faults import simulate_with_faults

    perturb = perturb or Perturbation()
    rng = np.random.default_rng(seed)
    setup = _fresh_setup(name, duration, reuse_setup)
    row: dict[str, Any] = {"index": index, "seed": int(seed), "scenario": name}
    row.update(_perturb(setup, perturb, rng))
    ctrl = setup.controller
    if getattr(ctrl, "rho", 0) and hasattr(ctrl, "parameter_bound_ratio"):
        from .regressor import parameter_vector  # a robust law with a bound on ‖a − a0‖

        row["param_error_over_rho"] = ctrl.parameter_bound_ratio(
            parameter_vector(setup.plant, ctrl.bodies))
    t0 = time.perf_counter()
    try:
        setup.controller = _Budget(setup.controller, budget_s)
        res = simulate_with_faults(setup, setup.faults, progress=False)
    except (MmrbdError, np.linalg.LinAlgError) as exc:
        row.update(success=False, converged=False, reason=f"{type(exc).__name__}: {exc}",
                   final_error=math.nan, rms_error=math.nan, peak_input=math.nan,
                   wall_time=time.perf_counter() - t0)
        return row
    norm = np.linalg.norm(tracking_error(res), axis=1)
    tail = res.t >= res.t[-1] - 0.1 * (res.t[-1] - res.t[0])
    row.update(
        success=True, reason="",
        final_error=float(norm[-1]), tail_max_error=float(norm[tail].max()),
        rms_error=float(np.sqrt(np.mean(norm[tail] ** 2))),
        peak_input=float(np.abs(res.tau).max()), wall_time=time.perf_counter() - t0,
    )
    row["converged"] = bool(row["tail_max_error"] <= tolerance)
    return row


def _seeds(seed: int, n: int) -> list[int]:
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(n)]


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in rows if r["success"]]
    err = np.array([r["tail_max_error"] for r in ok]) if ok else np.zeros(0)
    pct = {f"p{p}": float(np.percentile(err, p)) for p in (50, 90, 95, 99)} if ok else {}
    return {
        "samples": len(rows), "completed": len(ok),
        "success_rate": len(ok) / len(rows) if rows else math.nan,
        "converged_rate": (sum(r["converged"] for r in rows) / len(rows)) if rows else math.nan,
        "tail_max_error_percentiles": pct,
        "failures": {r["seed"]: r["reason"] for r in rows if not r["success"]},
    }


def _write(result: SweepResult, out: Path) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    keys: list[str] = []
    for r in result.rows:
        keys += [k for k in r if k not in keys]
    table = out / "samples.csv"
    with table.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(result.rows)
    summary = out / "summary.json"
    summary.write_text(json.dumps(result.summary, indent=2, default=str) + "\n")
    files = [str(table), str(summary)]
    ok = [r for r in result.rows if r["success"]]
    if ok:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11, 4.2), constrained_layout=True)
        a1, a2 = fig.subplots(1, 2)
        err = np.array([r["tail_max_error"] for r in ok])
        a1.hist(np.log10(np.maximum(err, 1e-16)), bins=30, color="tab:blue")
        a1.set_xlabel("log10 max tracking-error norm over the last 10 % of the run")
        a1.set_ylabel("samples")
        a2.scatter([100 * r["max_mass_error"] for r in ok], err, s=10)
        a2.set_yscale("log")
        a2.set_xlabel("largest link-mass error of the sample [%]")
        a2.set_ylabel("tail max error norm")
        for ax in (a1, a2):
            ax.grid(alpha=0.3)
        fig.suptitle(f"{result.summary.get('scenario', '')}: {len(ok)}/{len(result.rows)} "
                     "completed")
        FigureCanvasAgg(fig)
        fig.savefig(out / "errors.png", dpi=110)
        files.append(str(out / "errors.png"))
    return files


def sweep(scenario: str, samples: int = 100, perturb: Perturbation | None = None,
          seed: int = 0, client: Any = None, duration: float | None = None,
          tolerance: float = 0.05, out: str | os.PathLike[str] | None = None,
          progress: bool = True, budget_s: float = 600.0, workers: int | None = None,
          reuse_setup: bool = False) -> SweepResult:
    """Run ``samples`` perturbed runs of ``scenario`` on Dask (see the module docstring).

    Args:
        client: a ``distributed.Client``, a scheduler address ("tcp://HOST:8786"), "serial"
            (no Dask: in this process, one after another), or None (a LocalCluster).
        workers: LocalCluster size (default: the machine's cores).
        reuse_setup: each worker copies its one build of the scenario for every sample
            (default False: a fresh build, URDFs parsed again, per sample).
    """
    from .scenarios import is_scenario_file
    from .scenarios import scenario as lookup

    if not is_scenario_file(scenario):
        lookup(scenario)  # fail early on an unknown name (a scenario file is read per sample)
    perturb = perturb or Perturbation()
    seeds = _seeds(seed, samples)
    args = [(scenario, s, perturb, duration, tolerance, budget_s, i, reuse_setup)
            for i, s in enumerate(seeds)]
    rows: list[dict[str, Any]] = []
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=samples, unit="sample", desc=f"sweep {scenario}")
    t0 = time.perf_counter()
    if client == "serial":
        for a in args:
            rows.append(run_sample(*a))
            if bar is not None:
                bar.update(1)
        n_workers = 1
    else:
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        if client is None:
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                                   threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None)
            cl = Client(cluster)
        elif isinstance(client, str):
            cl = Client(client)
        else:
            cl = client
        try:
            n_workers = len(cl.scheduler_info().get("workers", {})) or 1
            futures = [cl.submit(run_sample, *a, pure=False) for a in args]
            for fut in as_completed(futures):
                rows.append(fut.result())
                if bar is not None:
                    bar.update(1)
        finally:
            if cl is not client:
                cl.close()
            if cluster is not None:
                cluster.close()
    if bar is not None:
        bar.close()
    rows.sort(key=lambda r: r["index"])
    wall = time.perf_counter() - t0
    summary = _summary(rows)
    summary.update(scenario=scenario, perturbation=asdict(perturb), seed=seed,
                   duration=duration, tolerance=tolerance, wall_time_s=wall,
                   samples_per_second=samples / wall if wall > 0 else math.nan,
                   workers=n_workers)
    result = SweepResult(rows, summary)
    if out is not None:
        result.files = _write(result, Path(out))
    return result
