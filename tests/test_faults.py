"""Faults: stuck/weakened actuators, impulses, a payload change mid-run, and noise."""

from __future__ import annotations

import numpy as np
import pytest

import mmrbd
from mmrbd.faults import Impulse, Noise, Payload, Stuck, Weakened, parse_fault, with_payload


def test_stuck_and_weakened_actuators_change_the_applied_input():
    res = mmrbd.run_scenario("dongxu-ct-nominal", duration=2.0,
                             faults=[Stuck("joint3", 1.0), Weakened("wheel_right", 1.0, 0.5)])
    k = res.t >= 1.0
    assert np.ptp(res.tau[k, 4]) == 0.0  # joint3 held
    assert np.ptp(res.tau[~k, 4]) > 0.0
    assert res.meta["faults"]


def test_payload_is_a_real_plant_change(dongxu):
    heavy = with_payload(dongxu, Payload(at=0.0, mass=0.5))
    assert sum(heavy.link_masses().values()) == pytest.approx(
        sum(dongxu.link_masses().values()) + 0.5)
    q = np.array([0, 0, 0, 0.2, -0.3, 0.5])
    assert not np.allclose(heavy.gravity(q), dongxu.gravity(q))
    # the run switches plants at t = 1 s and keeps going with the same controller state
    res = mmrbd.run_scenario("dongxu-ct-nominal", duration=2.0, faults=[Payload(1.0, 0.5)])
    assert res.t[-1] == pytest.approx(2.0) and len(res) == 2001
    assert np.all(np.diff(res.t) > 0)


def test_impulse_and_noise():
    clean = mmrbd.run_scenario("dongxu-ct-nominal", duration=1.0)
    hit = mmrbd.run_scenario("dongxu-ct-nominal", duration=1.0,
                             faults=[Impulse(0.5, 0.05, (30.0, 0, 0, 0, 0, 0)), Noise(1e-3)])
    assert np.abs(hit.q[-1] - clean.q[-1]).max() > 1e-4


def test_parse_fault(dongxu):
    assert parse_fault("stuck:joint3@12", dongxu) == Stuck("joint3", 12.0)
    assert parse_fault("weak:wheel_left@3*0.3", dongxu) == Weakened("wheel_left", 3.0, 0.3)
    assert parse_fault("payload:0.5@10", dongxu) == Payload(10.0, 0.5, None)
    imp = parse_fault("impulse:x=20@5+0.2", dongxu)
    assert imp.force[0] == 20.0 and imp.duration == 0.2
    with pytest.raises(mmrbd.ConfigurationError, match="cannot parse fault"):
        parse_fault("melt:everything", dongxu)
    with pytest.raises(mmrbd.UnknownNameError, match="unknown input 'elbow'"):
        mmrbd.run_scenario("dongxu-ct-nominal", duration=0.1, faults=[Stuck("elbow", 0.0)])
