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
from collections.abc import Callable

import numpy as np

import mmrbd
from mmrbd.faults import simulate_with_faults
from mmrbd.scenarios import ScenarioSetup, scenario

SPAN = 3.0  # simulated seconds per run
REPEATS = 5
WARM_UP = 0.2  # [s] simulated by one untimed closed-loop run first (compiled kernels load)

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


#: [s] pause before each timed run: a scenario's build calls multithreaded BLAS (``expm`` of
#: the Kalman and observer models), whose helper threads keep spinning for 60–90 ms after it
#: and would be counted in the process CPU time of the run that follows (measured: +0.2 on
#: the rigatos-1 and gpi ratios)
SETTLE = 0.2


def _timed(fn: Callable[[], object]) -> np.ndarray:
    """(wall, CPU of this process) seconds of fn(), after :data:`SETTLE`."""
    time.sleep(SETTLE)
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return np.array([time.perf_counter() - w0, time.process_time() - c0])


def _open_loop(setup: ScenarioSetup) -> np.ndarray:
    zero = np.zeros(setup.plant.n_inputs)
    return _timed(lambda: mmrbd.simulate(
        setup.plant, lambda t, q, nu: zero, setup.q0, setup.nu0, setup.duration, setup.dt,
        friction=setup.friction, disturbance=setup.disturbance,
        record_every=setup.record_every, progress=False))


def _closed_loop(name: str) -> np.ndarray:
    setup = scenario(name).build(duration=SPAN)
    return _timed(lambda: simulate_with_faults(setup, progress=False))


def controller_ratio(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(closed-loop s, open-loop s, ratio), each as [wall, CPU], best of REPEATS alternating
    runs, after one short untimed closed-loop run (numba's compiled kernels load or compile on
    their first call)."""
    simulate_with_faults(scenario(name).build(duration=WARM_UP), progress=False)
    setup = scenario(name).build(duration=SPAN)
    closed, opened = [], []
    for _ in range(REPEATS):
        opened.append(_open_loop(setup))
        closed.append(_closed_loop(name))
    c, o = np.min(closed, axis=0), np.min(opened, axis=0)
    return c, o, c / o


def bench_controllers() -> None:
    print(f"\nControllers against an open-loop run of the same plant ({SPAN:g} s simulated, "
          f"best of {REPEATS}, same process)")
    print("  ratio = closed-loop / open-loop time, in CPU time of this process (wall time in "
          "brackets: it also counts waiting for a core when other jobs share the machine)")
    print(f"  {'scenario':20s} {'closed':>7s} {'open':>7s} {'ratio':>7s} {'(wall)':>8s}  target")
    for name, what, target in CASES:
        c, o, r = controller_ratio(name)
        verdict = "met" if r[1] <= target else "NOT met"
        print(f"  {name:20s} {c[1]:6.2f}s {o[1]:6.2f}s {r[1]:6.2f}× ({r[0]:5.2f}×)  ≤ {target:g}× "
              f"{verdict}   {what}")


def bench_sweep_serial(samples: int = 5, duration: float = 1.0) -> None:
    """Samples per CPU-second of one process running samples back to back (what one worker
    does), each sample building the scenario (reuse_setup=False) or copying one build."""
    from mmrbd.sweep import Perturbation, run_sample

    pert = Perturbation(mass_spread=0.1)
    print(f"\nMonte Carlo samples in one process, {samples} samples of {duration:g} s simulated "
          "(samples per CPU-second of the process)")
    for name in ("dongxu-ct-nominal", "dongxu"):
        run_sample(name, 0, pert, duration=duration)  # warm-up: imports, this process's build
        rates = []
        for reuse in (False, True):
            c0 = time.process_time()
            for seed in range(1, samples + 1):
                run_sample(name, seed, pert, duration=duration, reuse_setup=reuse)
            rates.append(samples / (time.process_time() - c0))
        print(f"  {name:20s}: {rates[0]:6.2f} built per sample, {rates[1]:6.2f} copied from "
              f"the process's build ({rates[1] / rates[0]:.2f}×)")


def bench_sweep(samples: int = 8, duration: float = 1.0) -> None:
    """Samples/s per worker of a small sweep on a 2-worker LocalCluster, each worker building
    the scenario per sample (reuse_setup=False, as before) or copying its one build."""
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
            rates = []
            for reuse in (False, True):
                res = sweep(name, client=client, reuse_setup=reuse, **kw)
                rates.append(res.summary["samples_per_second"] / res.summary["workers"])
            print(f"  {name:20s}: {rates[0]:6.2f} built per sample, {rates[1]:6.2f} copied "
                  f"from the worker's build ({rates[1] / rates[0]:.2f}×)")


if __name__ == "__main__":
    bench_controllers()
    bench_sweep_serial()
    bench_sweep()
