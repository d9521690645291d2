"""`make bench`: speed of the reduced dynamics and of the simulator, as ratios against
baselines measured in the same process (never asserted in the test suite).

* one reduced-dynamics evaluation ν̇ = f(q, ν, τ): mmrbd's generic path (the simulator's
  right-hand side) vs a hand-written numpy closed form of the GPI plant (Morales et al. (17))
  and vs the raw Pinocchio calls it makes (CRBA + RNEA);
* real-time factor of a 1 kHz RK4 simulation (zero input), generic vs the closed form in the
  same RK4 loop; on the GPI robot (5 DoF) and on TIAGo (49 DoF);
* per-call cost of the public Robot methods on a UR5 on a differential-drive base, against
  Pinocchio (``mass_matrix`` vs ``pin.crba``) and against a hand-written pin + numpy
  evaluation of SᵀMS, Sᵀ(MṠ + CS), SᵀG (``reduced``).
"""

from __future__ import annotations

import math
import time
import timeit
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

import mmrbd
from mmrbd.simulate import PlantRHS

P = mmrbd.paper_robots.PAPER_ROBOTS["gpi"][3]


def gpi_closed_form(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Hand-written GPI plant: ẋ for x = [x, y, θ, θ1, θ2, v, θ̇, θ̇1, θ̇2] ((17)-(18))."""
    m0, m1, m2, a, d, l1 = P["m0"], P["m1"], P["m2"], P["a"], P["d"], P["l1"]
    lc1 = P["lc1"]
    c0 = m0 * a + (m1 + m2) * d
    a1 = m1 * lc1**2 + m2 * l1**2
    a22 = m0 * a**2 + (m1 + m2) * d**2 + a1 + P["I0"] + P["I1"] + P["I2"]
    a3, a4 = a1 + P["I1"] + P["I2"], P["I2"]
    A = np.array([[m0 + m1 + m2, 0, 0, 0], [0, a22, a3, a4], [0, a3, a3, a4], [0, a4, a4, a4]])
    th, v, w = x[2], x[5], x[6]
    D = np.array([-c0 * w * w, c0 * w * v, 0.0, 0.0])
    G = np.array([0.0, 0.0, 0.0, P["k2"] * x[4]])
    R, b = P["R"], P["b"]
    Jt = np.array([(tau[0] + tau[1]) / R, b * (tau[0] - tau[1]) / R, tau[2], 0.0])
    nud = np.linalg.solve(A, Jt - D - G)
    return np.array([v * math.cos(th), v * math.sin(th), w, x[7], x[8], *nud])


# Per-call costs are CPU time of this process (time.process_time): on a machine whose other core
# is busy they stay comparable, where wall-clock times swing by ±20 %.
CPU = time.process_time


def per_call_us(fn, number: int) -> float:
    return min(timeit.repeat(fn, number=number, repeat=5, timer=CPU)) / number * 1e6


def paired_us(fn, baseline, number: int, repeat: int = 9) -> tuple[float, float]:
    """Best per-call times [µs] of ``fn`` and ``baseline``, measured alternately so that a
    change in the machine's load affects both alike."""
    a, b = [], []
    for _ in range(repeat):
        a.append(timeit.timeit(fn, number=number, timer=CPU))
        b.append(timeit.timeit(baseline, number=number, timer=CPU))
    return min(a) / number * 1e6, min(b) / number * 1e6


def rk4_loop(f, x0: np.ndarray, tau: np.ndarray, steps: int, dt: float) -> float:
    """Real-time factor (simulated / CPU time) of the closed form in a plain RK4 loop."""
    x = x0.copy()
    t0 = CPU()
    for _ in range(steps):
        k1 = f(x, tau)
        k2 = f(x + 0.5 * dt * k1, tau)
        k3 = f(x + 0.5 * dt * k2, tau)
        k4 = f(x + dt * k3, tau)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return steps * dt / (CPU() - t0)


def tiago_path() -> Path:
    for f in metadata.files("example-robot-data") or []:
        if str(f).endswith("tiago_description/robots/tiago.urdf"):
            return Path(str(f.locate()))
    raise SystemExit("example-robot-data is needed for the TIAGo benchmark (pip install .[dev])")


def bench_robot(label: str, robot: mmrbd.Robot, closed_form=None) -> None:
    rng = np.random.default_rng(0)
    q = np.zeros(robot.nq)
    q[3:] = 0.1 * rng.standard_normal(robot.nq - 3)
    nu = 0.2 * rng.standard_normal(robot.n_reduced)
    tau = np.zeros(robot.n_inputs)
    x = np.concatenate((q, nu))
    plant = PlantRHS(robot)
    plant.tau = tau
    model, data = robot.model, robot.model.createData()
    v = robot.velocity(q, nu)
    n = 20000 if robot.nv < 10 else 2000
    generic = per_call_us(lambda: plant(0.0, x), n)
    raw = per_call_us(lambda: (pin.crba(model, data, q), pin.rnea(model, data, q, v, v)), n)
    print(f"\n{label} (nv = {robot.nv}, m = {robot.n_reduced})")
    print(f"  one reduced-dynamics evaluation, generic  : {generic:8.2f} µs")
    print(f"  raw Pinocchio CRBA + RNEA alone          : {raw:8.2f} µs   "
          f"(generic / raw = {generic / raw:.2f})")
    if closed_form is not None:
        cf = per_call_us(lambda: closed_form(x, tau), n)
        print(f"  hand-written numpy closed form           : {cf:8.2f} µs   "
              f"(closed form / generic = {cf / generic:.2f}; ≥ 1 means generic is no slower)")
    steps = 4000 if robot.nv < 10 else 1000
    t_sim, t_cf = open_loop_times(robot, closed_form, q, nu, tau, steps)
    print(f"  1 kHz RK4 real-time factor, mmrbd.simulate: {steps * 1e-3 / t_sim:8.1f}   "
          f"(per CPU second)")
    if closed_form is not None:
        print(f"  1 kHz RK4 real-time factor, closed form   : {steps * 1e-3 / t_cf:8.1f}")
        print(f"  open loop, time simulate / closed form   : {t_sim / t_cf:8.2f}×   "
              f"(target ≤ 1.0×)")


def open_loop_times(robot: mmrbd.Robot, closed_form, q: np.ndarray, nu: np.ndarray,
                    tau: np.ndarray, steps: int, repeat: int = 5) -> tuple[float, float]:
    """CPU seconds of ``steps`` 1 kHz RK4 steps (zero-order-held τ, from the same state): an
    open-loop ``mmrbd.simulate`` (recording every step, as a user runs it) and the closed form
    in the bare :func:`rk4_loop` (no recording, no checks: the baseline at its best). Both are
    warmed up first (imports, compiled kernels, caches), then timed alternately, the best of
    ``repeat`` each, so that a change in the machine's load affects both alike."""
    x = np.concatenate((q, nu))

    def sim(n: int) -> float:
        cpu0 = CPU()
        mmrbd.simulate(robot, lambda t, q, nu: tau, q, nu, n * 1e-3, 1e-3, progress=False)
        return CPU() - cpu0

    def cf(n: int) -> float:
        return n * 1e-3 / rk4_loop(closed_form, x, tau, n, 1e-3)

    sim(50)
    if closed_form is not None:
        cf(50)
    t_sim, t_cf = math.inf, math.inf
    for _ in range(repeat):
        t_sim = min(t_sim, sim(steps))
        if closed_form is not None:
            t_cf = min(t_cf, cf(steps))
    return t_sim, t_cf


def main() -> None:
    print("mmrbd benchmark — CPU times of this process, the best of 5 repeats, on one core")
    gpi = mmrbd.load_paper_robot("gpi", geometry=False)
    x = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9])
    tau = np.array([0.3, -0.2, 0.1])
    plant = PlantRHS(gpi)
    plant.tau = tau
    err = np.abs(plant(0.0, x) - gpi_closed_form(x, tau)).max()
    print(f"closed form and generic path agree to {err:.1e}")
    bench_robot("GPI robot (Morales et al., 5 DoF)", gpi, gpi_closed_form)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tiago = mmrbd.load_robot(tiago_path(), geometry=False)
    bench_robot("TIAGo (example-robot-data, whole robot)", tiago)
    print("\ntarget: generic no slower than the closed form on the paper robot; "
          "real-time factor ≥ 20 for the 5-DoF robot at 1 kHz")


def ur5_on_diff_drive() -> mmrbd.Robot:
    """A UR5 (example-robot-data) on the Dong–Xu differential-drive base, at "arm_mount"."""
    for f in metadata.files("example-robot-data") or []:
        if str(f).endswith("ur_description/urdf/ur5_robot.urdf"):
            return mmrbd.load_robot(base=mmrbd.paper_robots.urdf_path("dongxu_base.urdf"),
                                    arm=Path(str(f.locate())), mount="arm_mount",
                                    geometry=False)
    raise SystemExit("example-robot-data is needed for the UR5 benchmark (pip install .[dev])")


def hand_written_reduced(robot: mmrbd.Robot, data: pin.Data, q: np.ndarray, nu: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """SᵀMS, Sᵀ(MṠ + CS), SᵀG for a differential drive, written directly on pin + numpy."""
    model, nv, m = robot.model, robot.nv, robot.n_reduced
    c, s, w = math.cos(q[2]), math.sin(q[2]), nu[1]
    S = np.zeros((nv, m))
    S[0, 0], S[1, 0], S[2, 1] = c, s, 1.0
    S[3:, 2:] = np.eye(nv - 3)
    Sd = np.zeros((nv, m))
    Sd[0, 0], Sd[1, 0] = -s * w, c * w
    v = S.dot(nu)
    M = pin.crba(model, data, q)
    C = pin.computeCoriolisMatrix(model, data, q, v)
    G = pin.computeGeneralizedGravity(model, data, q)
    St = S.T
    StM = St.dot(M)
    return StM.dot(S), StM.dot(Sd) + St.dot(C).dot(S), St.dot(G)


def bench_per_call() -> None:
    """Public Robot methods against Pinocchio, no ``ws=`` passed (the per-thread data)."""
    robot = ur5_on_diff_drive()
    rng = np.random.default_rng(0)
    q, nu = rng.standard_normal(robot.nq), rng.standard_normal(robot.n_reduced)
    model, data = robot.model, robot.model.createData()
    red, ref = robot.reduced(q, nu), hand_written_reduced(robot, data, q, nu)
    err = max(np.abs(a - b).max() for a, b in zip((red.M, red.C, red.G), ref))
    mm, crba = paired_us(lambda: robot.mass_matrix(q), lambda: pin.crba(model, data, q), 20000)
    rd, hand = paired_us(lambda: robot.reduced(q, nu),
                         lambda: hand_written_reduced(robot, data, q, nu), 5000)
    print(f"\nper-call cost, UR5 on a differential drive (nv = {robot.nv}, m = "
          f"{robot.n_reduced}); reduced terms agree with the hand-written ones to {err:.1e}")
    print(f"  pin.crba                          : {crba:8.2f} µs")
    print(f"  Robot.mass_matrix(q)              : {mm:8.2f} µs   ({mm / crba:.2f}× pin.crba; "
          f"target ≤ 2×)")
    print(f"  hand-written SᵀMS, Sᵀ(MṠ+CS), SᵀG : {hand:8.2f} µs")
    print(f"  Robot.reduced(q, nu)              : {rd:8.2f} µs   ({rd / hand:.2f}× hand-written;"
          f" target ≤ 2×)")


def bench_allocation() -> None:
    from mmrbd.allocation import InputAllocator

    robot = mmrbd.load_paper_robot("dongxu", geometry=False)
    alloc = InputAllocator(robot)
    q = robot.neutral()
    w_free = np.array([5.0, 1.0, 0.5, 2.0, 0.3])
    w_sat = np.array([2000.0, 50.0, 0.5, 2.0, 0.3])
    Bbar = robot.null_space(q).T @ robot.input_matrix(q)
    t_pinv = per_call_us(lambda: np.linalg.lstsq(Bbar, w_free, rcond=None), 2000)
    t_free = per_call_us(lambda: alloc(q, w_free), 2000)
    t_sat = per_call_us(lambda: alloc(q, w_sat), 2000)
    print("\nQP input allocation (Dong–Xu robot, 5 inputs, daqp through qpsolvers)")
    print(f"  B̄⁺ w by lstsq (baseline)         : {t_pinv:8.1f} µs")
    print(f"  allocation, no bound active       : {t_free:8.1f} µs   ({t_free / t_pinv:.1f}×)")
    print(f"  allocation, bounds active (QP)    : {t_sat:8.1f} µs   ({t_sat / t_pinv:.1f}×)")


def bench_dongxu_step() -> None:
    """One Dong–Xu control step: computed torque (baseline), the paper's robust form, the
    split form (per-body ρ, per-axis χ, each guarded), all at the same state."""
    from mmrbd.scenarios import scenario

    times = {}
    for label, kw in (("computed torque (ρ = χ = 0)", {"name": "dongxu-ct"}),
                      ("paper form, guarded", {"name": "dongxu-friction", "form": "paper"}),
                      ("split form, guarded", {"name": "dongxu-friction", "form": "split"})):
        name = kw.pop("name")
        setup = scenario(name).build(duration=0.01, **kw)
        ctrl, q, nu = setup.controller, setup.q0, setup.nu0 + 0.1
        times[label] = per_call_us(lambda c=ctrl, q=q, nu=nu: c(0.5, q, nu), 300)
    base = times["computed torque (ρ = χ = 0)"]
    print("\nDong–Xu control step (Dong–Xu robot, chained form + regressor + guard)")
    for label, t in times.items():
        print(f"  {label:32s}: {t:8.1f} µs   ({t / base:.2f}× computed torque)")


def bench_sweep() -> None:
    from distributed import Client, LocalCluster

    from mmrbd.sweep import Perturbation, sweep

    kw = dict(samples=16, perturb=Perturbation(mass_spread=0.1), seed=0, duration=2.0,
              progress=False)
    serial = sweep("dongxu-ct-nominal", client="serial", **kw)
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        sweep("dongxu-ct-nominal", client=client, **{**kw, "samples": 2})  # warm-up imports
        local = sweep("dongxu-ct-nominal", client=client, **kw)
    s1 = serial.summary["samples_per_second"]
    s2 = local.summary["samples_per_second"]
    print("\nMonte Carlo sweep throughput (dongxu-ct-nominal, 2 s simulated per sample)")
    print(f"  serial, this process              : {s1:8.2f} samples/s")
    print(f"  Dask LocalCluster, 2 workers      : {s2:8.2f} samples/s   ({s2 / s1:.2f}× serial)")
    print(f"  on paper: a 64-worker cluster at the same per-worker rate runs 10 000 such "
          f"samples in about {10000 / (s1 * 64) / 60:.1f} min")


if __name__ == "__main__":
    main()
    bench_per_call()
    bench_allocation()
    bench_dongxu_step()
    bench_sweep()
