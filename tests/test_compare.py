"""The honest comparison protocol: saturation wrapper, scenario options (saturate, kp_scale,
a-priori bounds, plant masses), tail-window scoring, best-of-sweep, shared limits."""

import math

import numpy as np
import pytest

from mmrbd import SimulationResult
from mmrbd.compare import best, markdown_table, run_case, score
from mmrbd.controllers.saturation import Saturated
from mmrbd.errors import ConfigurationError
from mmrbd.paper_robots import load_paper_robot
from mmrbd.regressor import inertial_bodies, parameter_vector
from mmrbd.scenarios.runner import build_setup, run_scenario


# ------------------------------------------------------------------ the wrapper
class _Sequence:
    """A controller returning a fixed τ per call (the oracle's input)."""

    def __init__(self, taus):
        self.taus, self.k = taus, 0

    def __call__(self, t, q, nu):
        tau = self.taus[min(self.k, len(self.taus) - 1)]
        self.k += 1
        return np.array(tau, dtype=float)


def test_saturated_clips_and_counts_the_time_clipped():
    lim = [1.0, 2.0, math.inf]
    law = Saturated(_Sequence([[3.0, -5.0, 1e6], [0.5, -5.0, -1e6], [0.5, 1.0, 0.0]]), lim,
                    ("a", "b", "c"))
    out = [law(t, None, None) for t in (0.0, 0.1, 0.3)]
    np.testing.assert_array_equal(out[0], [1.0, -2.0, 1e6])
    np.testing.assert_array_equal(out[1], [0.5, -2.0, -1e6])
    np.testing.assert_array_equal(out[2], [0.5, 1.0, 0.0])
    # a: clipped over [0, 0.1); b: over [0, 0.3); c: never (no limit)
    s = law.saturation_summary(t_end=0.5)
    assert s["a"]["saturated_time_s"] == pytest.approx(0.1)
    assert s["b"]["saturated_time_s"] == pytest.approx(0.3)
    assert s["c"]["saturated_time_s"] == 0.0
    assert s["b"]["peak_commanded"] == 5.0 and s["a"]["limit"] == 1.0
    # the last command (not clipped) held to t_end adds nothing; a clipped one would
    law2 = Saturated(_Sequence([[3.0, 0.0, 0.0]]), lim)
    law2(0.0, None, None)
    assert law2.saturation_summary(t_end=0.25)["u0"]["saturated_time_s"] == pytest.approx(0.25)
    law2.reset()
    assert law2.saturation_summary()["u0"]["saturated_time_s"] == 0.0


@pytest.mark.parametrize("limits", [[1.0, -1.0], [0.0], [], [float("nan")], "abc"])
def test_saturated_rejects_bad_limits(limits):
    with pytest.raises(ConfigurationError, match="limits"):
        Saturated(_Sequence([[0.0]]), limits)


def test_saturate_option_keeps_applied_torque_within_the_urdf_limits():
    """kp × 8 commands more than joint1's 50 N m at the start: the plant gets ≤ the limit,
    and the time clipped equals the logged commands over the limit × the control period."""
    res = run_scenario("dongxu-ct", duration=0.05, saturate=True, kp_scale=8.0)
    lim = load_paper_robot("dongxu").input_limits
    assert np.all(np.abs(res.tau) <= lim + 1e-12)
    cmd = res.logs["tau_commanded"]
    over = np.abs(cmd[:-1]) > lim  # held over [t_k, t_k+1)
    assert over[:, 2].any(), "the case must saturate joint1 for the test to mean anything"
    expected = (over * np.diff(res.t)[:, None]).sum(axis=0)
    got = [res.meta["saturation"][n]["saturated_time_s"] for n in res.input_names]
    np.testing.assert_allclose(got, expected, atol=1e-12)
    assert all(v["fraction_over_limit"] == 0 for v in res.meta["input_saturation"].values())
    # without the option the plant receives the over-limit torques
    raw = run_scenario("dongxu-ct", duration=0.05, kp_scale=8.0)
    assert np.abs(raw.tau[:, 2]).max() > lim[2]
    np.testing.assert_allclose(np.abs(raw.tau[:, 2]).max(),
                               res.meta["saturation"]["joint1"]["peak_commanded"])


# ------------------------------------------------------------------ scenario options
def test_kp_scale_multiplies_the_default_gains():
    k1 = np.array(build_setup("dongxu-ct", duration=0.01).meta["kp"])
    k4 = np.array(build_setup("dongxu-ct", duration=0.01, kp_scale=4.0).meta["kp"])
    np.testing.assert_allclose(k4, 4.0 * k1)
    k2 = np.array(build_setup("dongxu", duration=0.01, kp_scale=2.0).meta["kp"])
    np.testing.assert_allclose(k2, 2.0 * k1)


def test_a_priori_bounds_come_from_the_nominal_parameters_only():
    """ρ = 0.2 Σ_l ‖a0_l‖ over the links with mass (links merged into one body add up: the
    chassis carries base_link and both wheels), independent of the plant. Each link's a0_l is
    found here as the change of its body's vector when that link's mass (and inertia) is
    doubled. With every MASSES link × 1.4, Δa_k = 0.4 a0_k on the arm bodies: the truth lies
    twice outside the 20 % ball (max over bodies)."""
    nominal = load_paper_robot("dongxu")
    bodies = inertial_bodies(nominal)
    a0 = parameter_vector(nominal, bodies)
    norms = [np.linalg.norm(parameter_vector(nominal.with_parameters(masses={n: 2.0}), bodies)
                            - a0) for n in nominal.link_masses()]
    rho = 0.2 * sum(norms)
    inside = build_setup("dongxu", duration=0.01, bounds="a-priori")
    outside = build_setup("dongxu", duration=0.01, bounds="a-priori", plant_masses=1.4)
    assert inside.meta["rho"] == pytest.approx(rho, rel=1e-12)
    assert outside.meta["rho"] == pytest.approx(rho, rel=1e-12)
    assert outside.meta["parameter_bound_ratio"] == pytest.approx(2.0, rel=1e-9)
    # the default scenario plant (errors up to 20 %) lies on the 20 % ball, not outside
    assert inside.meta["parameter_bound_ratio"] <= 1.0 + 1e-9
    # friction bounds: the stated nominal × 1.2 (viscous 0.5; Coulomb 0.3 + disturbance 0.5)
    fr = build_setup("dongxu-friction", duration=0.01, bounds="a-priori")
    assert fr.meta["c1"] == pytest.approx(1.2 * 0.8) and fr.meta["c2"] == pytest.approx(0.6)
    # the truth-based default is different (1.1 × the true error): the option does something
    from mmrbd.scenarios.dongxu import MASSES

    truth = build_setup("dongxu", duration=0.01)
    da = (parameter_vector(nominal.with_parameters(masses=MASSES), bodies) - a0).reshape(-1, 10)
    assert truth.meta["rho"] == pytest.approx(1.1 * np.linalg.norm(da, axis=1).sum())
    assert truth.meta["rho"] != pytest.approx(rho, rel=1e-3)


@pytest.mark.parametrize("opts, match", [({"bounds": "oracle"}, "bounds"),
                                         ({"kp_scale": -1.0}, "kp_scale"),
                                         ({"kp_scale": float("inf")}, "kp_scale"),
                                         ({"rho_fraction": 0.0}, "rho_fraction"),
                                         ({"plant_masses": "heavy"}, "plant_masses"),
                                         ({"bounds": "a-priori", "form": "paper"}, "split")])
def test_bad_comparison_options_name_what_is_wrong(opts, match):
    with pytest.raises(ConfigurationError, match=match):
        build_setup("dongxu", duration=0.01, **opts)


# ------------------------------------------------------------------ scoring
def _result(t, err, tau):
    y = np.zeros((len(t), 2))
    return SimulationResult(t=t, q=np.zeros((len(t), 1)), nu=np.zeros((len(t), 1)), tau=tau,
                            input_names=("a", "b"), y=y, y_ref=-err, y_names=("x", "j"))


def test_score_uses_the_tail_window_only():
    """e(t) = (3, 4) g(t) → ‖e‖ = 5 |g|; g = 1 before 50 s, then 0.1 sin(t): closed form."""
    t = np.linspace(0.0, 60.0, 60001)
    g = np.where(t < 50.0, 1.0, 0.1 * np.sin(t))
    err = np.outer(g, [3.0, 4.0])
    tau = np.column_stack((np.where(t < 1.0, 7.0, 1.0), -2.0 * np.ones_like(t)))
    s = score(_result(t, err, tau), window=10.0)
    tail = t >= 50.0
    assert s["tail_max"] == pytest.approx(0.5 * np.abs(np.sin(t[tail])).max(), rel=1e-12)
    # RMS of 0.5 sin over [50, 60]: √(mean 0.25 sin²) from the integral
    mean_sin2 = (10.0 - (np.sin(120.0) - np.sin(100.0)) / 2.0) / 2.0 / 10.0
    assert s["tail_rms"] == pytest.approx(0.5 * math.sqrt(mean_sin2), rel=1e-3)
    assert s["peak_tau"] == {"a": 7.0, "b": 2.0}
    with pytest.raises(ConfigurationError, match="longer than the run"):
        score(_result(t, err, tau), window=61.0)
    with pytest.raises(ConfigurationError, match="window"):
        score(_result(t, err, tau), window=0.0)


def test_best_of_a_sweep_and_shared_limits():
    rows = [{"case": "a", "status": "ok", "tail_max": 0.3},
            {"case": "b", "status": "failed: ControllerError", },
            {"case": "c", "status": "ok", "tail_max": 0.1},
            {"case": "d", "status": "ok", "tail_max": float("nan")}]
    assert best(rows)["case"] == "c"
    with pytest.raises(ConfigurationError, match="no successful run"):
        best(rows[1:2])
    # a case may not change the comparison's shared options (e.g. turn saturation off)
    with pytest.raises(ConfigurationError, match="same limits"):
        run_case("x", "dongxu-ct", {"saturate": True}, saturate=False)


def test_run_case_scores_a_scenario_and_reports_failures():
    row = run_case("ct", "dongxu-ct", {"saturate": True, "duration": 0.04}, window=0.02,
                   kp_scale=2.0)
    assert row["status"] == "ok" and row["kp_scale"] == 2.0
    assert set(row["saturated_s"]) == set(load_paper_robot("dongxu").input_names)
    assert "| ct |" in markdown_table([row], ["joint1"], 0.02)

    def boom(**kw):
        from mmrbd.errors import ControllerError
        raise ControllerError("diverged")

    bad = run_case("bad", boom, {"duration": 1.0})
    assert bad["status"].startswith("failed: ControllerError")
    assert "—" in markdown_table([bad], ["joint1"])


def test_sliding_mode_baseline_runs_under_the_shared_limits():
    """The sliding-mode baseline goes through the protocol like CT: the shared ``saturate``
    reaches it (clipped at the URDF limits, the clipped time counted), its swept ``kp_scale``
    reaches the inner law's Kp, and its row records φ and the stated bound fraction."""
    from mmrbd.compare import BASELINE_SWEEPS
    from mmrbd.controllers.sliding_mode import sliding_mode_scenario

    def sm(**kw):
        return sliding_mode_scenario("dongxu", **kw)

    common = {"saturate": True, "duration": 0.04}
    row = run_case("sm", sm, common, window=0.02, kp_scale=4.0, phi=0.02)
    ct = run_case("ct", "dongxu-ct", common, window=0.02, kp_scale=4.0)
    assert row["status"] == "ok" and row["controller"] == "sliding-mode"
    assert row["phi"] == 0.02 and row["rho_fraction"] == 0.2 and row["kp_scale"] == 4.0
    lim = dict(zip(load_paper_robot("dongxu").input_names,
                   load_paper_robot("dongxu").input_limits))
    for n, v in row["peak_tau"].items():
        assert v <= lim[n] * (1 + 1e-12)
    # at kp×4 joint1's command exceeds its 50 N m limit: clipped, and counted
    assert row["peak_tau_cmd"]["joint1"] > lim["joint1"] and row["saturated_s"]["joint1"] > 0
    assert ct["peak_tau_cmd"]["joint1"] > lim["joint1"]
    assert BASELINE_SWEEPS["sliding-mode"][0] == "kp_scale"
    # at kp×8 Kp alone takes the sampled loop's margin: the layer's guard refuses, and the
    # protocol reports the setting as failed (it is never chosen as the best)
    stiff = run_case("sm8", sm, common, window=0.02, kp_scale=8.0)
    assert stiff["status"].startswith("failed: ControllerError") and "Kp" in stiff["status"]
    assert best([row, stiff])["case"] == "sm"


def test_install_law_keeps_the_setups_own_post_hook():
    """A saturated law installed on a setup that already has a ``post`` hook: both run, the
    setup's own first, and the saturation summary lands in the result's meta."""
    from types import SimpleNamespace

    from mmrbd.controllers.saturation import Saturated, install_law

    plant = SimpleNamespace(input_limits=np.array([1.0, 2.0]), input_names=("a", "b"))
    calls: list[str] = []
    setup = SimpleNamespace(plant=plant, controller=None,
                            post=lambda result: calls.append("own"))
    law = SimpleNamespace(log=None)
    install_law(setup, law, saturate=True)
    assert isinstance(setup.controller, Saturated)
    result = SimpleNamespace(t=np.array([0.0, 1.0]), meta={})
    setup.post(result)
    assert calls == ["own"] and "saturation" in result.meta
    setup2 = SimpleNamespace(plant=plant, controller=None, post=None)
    install_law(setup2, law, saturate=False)
    assert setup2.controller is law and setup2.post is None
