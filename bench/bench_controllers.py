"""`make bench`: what the controllers cost, as wall-time ratios against an open-loop run.

For each scenario: the closed loop as ``run_scenario`` simulates it (controller, its log, the
scenario's outputs and hooks; the scenario's own ``post`` processing left out) against
``mmrbd.simulate`` of the same plant, initial state, span, step, friction and disturbance with a
zero input, in the same process, best of ``REPEATS`` alternating runs (the ratio, not the
absolute time, is the measure: the machine's other core is usually busy). Targets from issue 13.

Then the Monte Carlo sweep's throughput: samples/s per worker on a 2-worker LocalCluster,
with and without the per-worker cache of the nominal robot and the plant's URDF parse.
"""

from __future__ import annotations

import time

import numpy as np

import mmrbd
from mmrbd.faults import simulate_with_faults
from mmrbd.scenarios import ScenarioSetup, scenario

SPAN = 3.0  # simulated seconds per run
#: wall time; `--cpu` switches to this process's CPU time (steadier when other jobs share the
#: cores: a wall-time ratio then mixes in how long each run waited for a core)
CLOCK = time.perf_counter
REPEATS = 3

#: (scenario, what, target ratio)
CASES = (
    ("dongxu", "Dong–Xu robust law (split form), 1 kHz", 3.0),
    ("dongxu-friction", "Dong–Xu robust law, friction + disturbance", 3.0),
    ("dongxu-ct", "Dong–Xu law with ρ = χ = 0 (certainty equivalence)", 2.0),
    ("dongxu-ct-nominal", "ComputedTorque on the Dong–Xu robot", 2.0),
    ("rigatos-ct-nominal", "ComputedTorque on the Rigatos robot", 2.0),
    ("gpi", "GPI observers + flat-output control", 2.0),
    ("rigatos-1", "Rigatos flatness + derivative-free Kalman filter", 2.0),
)


def _open_loop(setup: ScenarioSetup) -> float:
    zero = np.zeros(setup.plant.n_inputs)
    t0 = CLOCK()
    mmrbd.simulate(setup.plant, lambda t, q, nu: zero, setup.q0, setup.nu0, setup.duration,
                   setup.dt, friction=setup.friction, disturbance=setup.disturbance,
                   record_every=setup.record_every, progress=False)
    return CLOCK() - t0


def _closed_loop(name: str) -> float:
    setup = scenario(name).build(duration=SPAN)
    t0 = CLOCK()
    simulate_with_faults(setup, progress=False)
    return CLOCK() - t0


def controller_ratio(name: str) -> tuple[float, float, float]:
    """(closed-loop s, open-loop s, ratio), best of REPEATS alternating runs."""
    setup = scenario(name).build(duration=SPAN)
    closed, opened = [], []
    for _ in range(REPEATS):
        opened.append(_open_loop(setup))
        closed.append(_closed_loop(name))
    c, o = min(closed), min(opened)
    return c, o, c / o


def bench_controllers() -> None:
    print(f"\nControllers against an open-loop run of the same plant ({SPAN:g} s simulated, "
          f"best of {REPEATS}, same process)")
    print(f"  {'scenario':20s} {'closed':>8s} {'open':>8s} {'ratio':>7s}  target")
    for name, what, target in CASES:
        c, o, r = controller_ratio(name)
        verdict = "met" if r <= target else "NOT met"
        print(f"  {name:20s} {c:7.2f}s {o:7.2f}s {r:6.2f}×  ≤ {target:g}× {verdict}   ({what})")


def bench_sweep(samples: int = 8, duration: float = 1.0) -> None:
    """Samples/s per worker of a small sweep on a 2-worker LocalCluster."""
    from distributed import Client, LocalCluster

    from mmrbd.sweep import Perturbation, sweep

    kw = dict(samples=samples, perturb=Perturbation(mass_spread=0.1), seed=0,
              duration=duration, progress=False)
    print(f"\nMonte Carlo sweep, 2-worker LocalCluster, {samples} samples of {duration:g} s "
          "simulated (samples/s per worker)")
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        for name in ("dongxu-ct-nominal", "dongxu"):
            sweep(name, client=client, **{**kw, "samples": 2})  # warm-up: imports
            res = sweep(name, client=client, **kw)
            per_worker = res.summary["samples_per_second"] / res.summary["workers"]
            print(f"  {name:20s}: {per_worker:6.2f} samples/s per worker")


if __name__ == "__main__":
    bench_controllers()
    bench_sweep()
