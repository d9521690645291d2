"""The bases' constructors: what they store (floats, tuples) and what they refuse, with the exact
message (the message is the contract: it names the parameter and shows what was received), and
the stored parameters reaching the formulas (the docstrings' closed forms of B_b, J_b, S_b)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mmrbd

GOOD_DD = {"wheel_radius": 0.1, "half_track": 0.2}
GOOD_CAR = {"wheelbase": 0.5, "wheel_radius": 0.12, "steering_inertia": 0.05}


def _message(cls, **kwargs):
    with pytest.raises(mmrbd.ConfigurationError) as info:
        cls(**kwargs)
    return str(info.value)


@pytest.mark.parametrize("cls, good, name", [
    (mmrbd.DifferentialDrive, GOOD_DD, "wheel_radius"),
    (mmrbd.DifferentialDrive, GOOD_DD, "half_track"),
    (mmrbd.DifferentialDriveWheels, GOOD_DD, "wheel_radius"),
    (mmrbd.DifferentialDriveWheels, GOOD_DD, "half_track"),
    (mmrbd.CarLike, GOOD_CAR, "wheelbase"),
    (mmrbd.CarLike, GOOD_CAR, "wheel_radius"),
    (mmrbd.CarLike, GOOD_CAR, "steering_inertia"),
])
@pytest.mark.parametrize("bad, shown", [(-1, "-1.0"), (0.0, "0.0"), (math.inf, "inf"),
                                        (math.nan, "nan")])
def test_a_non_positive_parameter_is_named(cls, good, name, bad, shown):
    want = f"{name} must be finite and > 0, received {shown}"
    assert _message(cls, **{**good, name: bad}) == want


@pytest.mark.parametrize("cls, good, name", [
    (mmrbd.DifferentialDrive, GOOD_DD, "wheel_radius"),
    (mmrbd.DifferentialDrive, GOOD_DD, "half_track"),
    (mmrbd.CarLike, GOOD_CAR, "wheelbase"),
    (mmrbd.CarLike, GOOD_CAR, "wheel_radius"),
    (mmrbd.CarLike, GOOD_CAR, "steering_inertia"),
])
def test_a_non_number_is_named(cls, good, name):
    assert _message(cls, **{**good, name: "big"}) == f"{name} must be a real number, received 'big'"


def test_differential_drive_stores_floats_and_tuples():
    dd = mmrbd.DifferentialDrive(wheel_radius=np.int64(2), half_track=3,
                                 axle_midpoint=np.array([1, -4]), wheel_names=["r", "l"])
    assert (dd.wheel_radius, dd.half_track, dd.axle_midpoint, dd.wheel_names) == (
        2.0, 3.0, (1.0, -4.0), ("r", "l"))
    assert type(dd.wheel_radius) is float and type(dd.half_track) is float
    assert all(type(c) is float for c in dd.axle_midpoint)
    assert dd.input_names == ("r", "l")
    hash(dd)  # frozen, and hashable once lists became tuples


def test_differential_drive_parameters_reach_the_formulas():
    """B_b = (1/R) [[cos θ, cos θ], [sin θ, sin θ], [b, −b]]; wheel rates (v ± b ω)/R."""
    R, b, th = 0.25, 0.4, 0.6
    dd = mmrbd.DifferentialDrive(wheel_radius=R, half_track=b)
    B = np.zeros((3, 2))
    dd.fill_input_matrix(np.array([0.0, 0.0, th]), B)
    c, s = math.cos(th), math.sin(th)
    np.testing.assert_allclose(B, np.array([[c, c], [s, s], [b, -b]]) / R, atol=1e-15)
    np.testing.assert_allclose(dd.wheel_rates(np.array([1.0, 2.0])),
                               [(1.0 + b * 2.0) / R, (1.0 - b * 2.0) / R], atol=1e-14)


def test_car_like_stores_floats_and_tuples():
    car = mmrbd.CarLike(wheelbase=np.int64(2), wheel_radius=1, steering_inertia=3,
                        axle_midpoint=[np.float32(0.5), 7])
    assert (car.wheelbase, car.wheel_radius, car.steering_inertia, car.axle_midpoint) == (
        2.0, 1.0, 3.0, (0.5, 7.0))
    assert all(type(x) is float for x in (car.wheelbase, car.wheel_radius,
                                          car.steering_inertia, *car.axle_midpoint))
    assert mmrbd.CarLike(wheelbase=1.0, wheel_radius=1.0).steering_inertia == 0.05
    hash(car)


def test_car_like_parameters_reach_the_formulas():
    """J_b S_b = 0, θ̇ = v tan φ / L, B_b = [[cos θ/R, 0], [sin θ/R, 0], [0, 0], [0, 1]]."""
    L, R, th, ph = 0.8, 0.3, 0.4, -0.3
    car = mmrbd.CarLike(wheelbase=L, wheel_radius=R)
    qb = np.array([1.0, 2.0, th, ph])
    S, Sd = np.zeros((4, 2)), np.zeros((4, 2))
    car.fill_null_space(qb, np.array([1.5, 0.7]), S, Sd)
    np.testing.assert_allclose(car.constraint_jacobian(qb) @ S, 0, atol=1e-14)
    assert S[2, 0] == pytest.approx(math.tan(ph) / L, rel=1e-14)
    B = np.zeros((4, 2))
    car.fill_input_matrix(qb, B)
    np.testing.assert_allclose(B, [[math.cos(th) / R, 0], [math.sin(th) / R, 0], [0, 0], [0, 1]],
                               atol=1e-15)
    assert car.input_names == ("drive", "steering")
