"""Monte Carlo sweeps on Dask: the local cluster gives the serial table, failures are rows,
and a seed reproduces its sample."""

from __future__ import annotations

import pytest

import mmrbd
from mmrbd.sweep import Perturbation, run_sample, sweep


def test_local_cluster_equals_serial():
    pert = Perturbation(mass_spread=0.1, friction=0.2, disturbance=0.5, initial_state=0.01)
    kw = dict(samples=4, perturb=pert, seed=7, duration=0.3, progress=False)
    serial = sweep("dongxu-ct-nominal", client="serial", **kw)
    local = sweep("dongxu-ct-nominal", workers=2, **kw)
    assert local.summary["workers"] == 2
    strip = ("wall_time",)
    for a, b in zip(serial.rows, local.rows):
        assert {k: v for k, v in a.items() if k not in strip} == \
            {k: v for k, v in b.items() if k not in strip}
    assert len({r["seed"] for r in serial.rows}) == 4


def test_failing_sample_is_recorded_not_fatal(tmp_path):
    """A sample past its wall-time budget (here: any) is a row with its reason."""
    res = sweep("gpi", samples=3, perturb=Perturbation(mass_spread=0.0), seed=1,
                duration=0.05, client="serial", progress=False, budget_s=1e-9, out=tmp_path)
    assert res.summary["samples"] == 3 and res.summary["completed"] == 0
    assert all("wall-time budget" in r["reason"] for r in res.rows)
    assert (tmp_path / "samples.csv").read_text().count("\n") == 4
    assert (tmp_path / "summary.json").is_file()


def test_seed_reproduces_a_sample():
    res = sweep("dongxu-ct-nominal", samples=2, seed=3, duration=0.3, client="serial",
                progress=False, perturb=Perturbation(mass_spread=0.2, initial_state=0.02))
    row = res.rows[1]
    again = run_sample("dongxu-ct-nominal", row["seed"], Perturbation(mass_spread=0.2,
                       initial_state=0.02), duration=0.3, index=1)
    assert again["final_error"] == row["final_error"]
    assert again["max_mass_error"] == row["max_mass_error"]


def test_unknown_scenario():
    with pytest.raises(mmrbd.UnknownNameError):
        sweep("nope", samples=1, client="serial", progress=False)


def test_reused_setup_gives_the_rows_of_fresh_builds():
    """Samples that start from copies of one per-process build give exactly the rows of fresh
    builds (the URDFs parsed per sample), in any order, the first build's sample included."""
    pert = Perturbation(mass_spread=0.1, friction=0.2, disturbance=0.5, initial_state=0.01)
    strip = ("wall_time",)
    for name in ("dongxu", "gpi"):
        fresh = {s: run_sample(name, s, pert, duration=0.1, reuse_setup=False) for s in (1, 2)}
        for s in (1, 2, 1):
            again = run_sample(name, s, pert, duration=0.1, reuse_setup=True)
            assert again["success"] and fresh[s]["success"]
            assert {k: v for k, v in again.items() if k not in strip} == \
                {k: v for k, v in fresh[s].items() if k not in strip}
