"""One simulated hour (not part of the test suite; the closing note of the robustness work
reports its numbers): a closed-loop paper scenario (GPI controller, 1 kHz) with decimated
recording, and an unforced run of the GPI robot with its spring and no damping (energy).

Run: .venv/bin/python bench/long_run.py [closed|energy]
"""

from __future__ import annotations

import resource
import sys
import time

import numpy as np

import mmrbd


def closed_loop(hours: float = 1.0) -> None:
    t0 = time.perf_counter()
    res = mmrbd.run_scenario("gpi", duration=3600.0 * hours, record_every=1000)
    robot = mmrbd.load_paper_robot("gpi", geometry=False)
    drift = max(abs(float((robot.constraint_jacobian(q) @ robot.velocity(q, nu))[0]))
                for q, nu in zip(res.q, res.nu))
    e = np.abs(res.error)
    print(f"closed loop gpi, {res.t[-1]:.0f} s simulated in {time.perf_counter() - t0:.0f} s: "
          f"{len(res)} rows kept, finite {np.all(np.isfinite(res.q))}, max |J q̇| {drift:.1e}, "
          f"last-hour-tail max |e| x {e[-100:, 0].max():.1e} m, F {e[-100:, 2].max():.1e} rad, "
          f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


def energy(hours: float = 1.0, dt: float = 1e-3) -> None:
    robot = mmrbd.load_paper_robot("gpi", geometry=False)
    q0 = np.array([0.0, 0.0, 0.3, 0.5, 0.4])
    nu0 = np.array([0.5, 0.3, -0.4, 0.2])
    t0 = time.perf_counter()
    res = mmrbd.simulate(robot, lambda t, q, nu: np.zeros(3), q0, nu0, 3600.0 * hours, dt,
                         record_every=1000, progress=False)
    E = np.array([robot.energy(q, robot.velocity(q, nu)) for q, nu in zip(res.q, res.nu)])
    print(f"unforced gpi with spring k2, no damping, {res.t[-1]:.0f} s at dt = {dt} s in "
          f"{time.perf_counter() - t0:.0f} s: E0 = {E[0]:.6f} J, max |E − E0| = "
          f"{np.abs(E - E[0]).max():.2e} J (relative {np.abs(E - E[0]).max() / E[0]:.1e})")


if __name__ == "__main__":
    which = sys.argv[1] if len(sys.argv) > 1 else "both"
    if which in ("energy", "both"):
        energy()
    if which in ("closed", "both"):
        closed_loop()
