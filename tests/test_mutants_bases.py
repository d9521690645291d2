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


def test_null_space_dot_is_the_time_derivative():
    """Ṡ_b(q_b, ν_b) = d/dt S_b(q_b) along q̇_b = S_b ν_b (central differences)."""
    h = 1e-6
    for base, qb, nub in [
        (mmrbd.DifferentialDrive(wheel_radius=0.1, half_track=0.2), np.array([0.1, 0.2, 0.7]),
         np.array([1.3, -0.8])),
        (mmrbd.CarLike(wheelbase=0.6, wheel_radius=0.1), np.array([0.1, 0.2, 0.7, 0.3]),
         np.array([1.3, -0.8])),
    ]:
        qd = base.null_space(qb) @ nub
        want = (base.null_space(qb + h * qd) - base.null_space(qb - h * qd)) / (2 * h)
        np.testing.assert_allclose(base.null_space_dot(qb, nub), want, atol=1e-8)
        assert np.abs(want).max() > 0.1


def test_holonomic_blocks():
    """k = 0 (J_b is 0 × 3), S_b = I, B_b = I (the inputs are the generalized forces)."""
    base = mmrbd.Holonomic()
    qb = np.array([1.0, 2.0, 0.5])
    assert base.constraint_jacobian(qb).shape == (0, 3)
    np.testing.assert_array_equal(base.null_space(qb), np.eye(3))
    np.testing.assert_array_equal(base.input_matrix(qb), np.eye(3))


def test_wheel_signs_are_two_unit_signs():
    dd = mmrbd.DifferentialDriveWheels(wheel_radius=0.1, half_track=0.2, wheel_signs=(-1, -1),
                                       wheel_names=("jr", "jl"))
    assert dd.wheel_signs == (-1.0, -1.0) and all(type(s) is float for s in dd.wheel_signs)
    assert dd.coordinate_names == ("x", "y", "theta", "jr", "jl")
    for bad in [(1.0, 2.0), (1.0,), (1.0, -1.0, 1.0), (0.0, 1.0), (-2.0, 1.0)]:
        with pytest.raises(mmrbd.ModelError) as info:
            mmrbd.DifferentialDriveWheels(wheel_radius=0.1, half_track=0.2, wheel_signs=bad)
        assert str(info.value) == f"wheel_signs must be two of +1.0 / -1.0, got {bad}"


@pytest.mark.parametrize("name", ["wheel_radius", "half_length", "half_width", "roller_angle"])
def test_mecanum_names_a_non_positive_parameter(name):
    good = {"wheel_radius": 0.05, "half_length": 0.2, "half_width": 0.15, "roller_angle": 0.7}
    assert _message(mmrbd.Mecanum, **{**good, name: -1}) == (
        f"{name} must be finite and > 0, received -1.0")
    assert _message(mmrbd.Mecanum, **{**good, name: "x"}) == (
        f"{name} must be a real number, received 'x'")


def test_mecanum_stores_floats_and_the_standard_layout():
    """Wheels at (a, b), (a, −b), (−a, −b), (−a, b) with γ = −γ0, +γ0, −γ0, +γ0 (docstring);
    sideways to the left spins front-left and rear-right backwards (Modern Robotics Fig. 13.5),
    rates φ̇_i = a_i · (v_x − ω y_i, v_y + ω x_i) (13.5) at θ = 0."""
    R, a, b, g = 0.05, 0.3, 0.2, 0.6
    m = mmrbd.Mecanum(wheel_radius=np.int64(1), half_length=1, half_width=2, roller_angle=1,
                      wheel_names=["a", "b", "c", "d"])
    assert (m.wheel_radius, m.half_length, m.half_width, m.roller_angle, m.wheel_names) == (
        1.0, 1.0, 2.0, 1.0, ("a", "b", "c", "d"))
    assert all(type(x) is float for x in (m.wheel_radius, m.half_length, m.half_width,
                                          m.roller_angle))
    m = mmrbd.Mecanum(wheel_radius=R, half_length=a, half_width=b, roller_angle=g)
    pos = [(a, b), (a, -b), (-a, -b), (-a, b)]
    gam = [-g, g, -g, g]
    assert [w.position for w in m.wheels] == pos and [w.roller_angle for w in m.wheels] == gam
    assert m.input_names == m.wheel_names == tuple(w.name for w in m.wheels)
    vx, vy, om = 0.4, -0.3, 0.7
    want = [(vx - om * y + math.tan(gi) * (vy + om * x)) / R for (x, y), gi in zip(pos, gam)]
    np.testing.assert_allclose(m.wheel_rates(np.zeros(3), [vx, vy, om, 5.0]), want, atol=1e-12)
    left = m.wheel_rates(np.zeros(3), np.array([0.0, 1.0, 0.0]))
    assert left[0] < 0 and left[2] < 0 and left[1] > 0 and left[3] > 0


def test_mecanum_wheel_checks():
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.Mecanum(wheel_radius=0.05, half_length=0.2, half_width=0.1,
                      wheel_names=("a", "a", "b", "c"))
    assert str(info.value) == "wheel_names must be 4 distinct names, got ('a', 'a', 'b', 'c')"
    w3 = [mmrbd.OmniWheel((0.2 * math.cos(k * 2.1), 0.2 * math.sin(k * 2.1)), 0.0,
                          k * 2.1 + math.pi / 2, f"w{k}") for k in range(3)]
    kiwi = mmrbd.Mecanum(wheel_radius=0.05, wheels=w3)
    assert kiwi.wheels == tuple(w3) and kiwi.wheel_names == ("w0", "w1", "w2")
    two = w3[:2]
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.Mecanum(wheel_radius=0.05, wheels=two)
    assert str(info.value) == f"wheels must be ≥ 3 OmniWheel, got {tuple(two)!r}"
    bad = mmrbd.OmniWheel((math.nan, 0.0), 0.0, 0.0, "bad")
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.Mecanum(wheel_radius=0.05, wheels=[*w3[:2], bad])
    assert str(info.value) == ("wheel 'bad': position, roller_angle and heading must be finite "
                               f"numbers, got {bad!r}")
    edge = mmrbd.OmniWheel((0.0, -0.2), math.radians(85.0), 0.0, "edge")
    with pytest.raises(mmrbd.ConfigurationError, match="wheel 'edge': roller_angle must lie "
                       r"within ±85° \(±1.4835 rad\), got 1.48"):
        mmrbd.Mecanum(wheel_radius=0.05, wheels=[*w3[:2], edge])
    parallel = [mmrbd.OmniWheel((0.0, y), 0.0, 0.0, f"p{k}") for k, y in enumerate((-1, 0, 1))]
    with pytest.raises(mmrbd.ConfigurationError) as info:
        mmrbd.Mecanum(wheel_radius=0.05, wheels=parallel)
    assert str(info.value) == (
        "the wheels span 2 of the 3 planar motions (rank W = 2 < 3): the base cannot move in "
        "every direction; check positions, roller angles and headings")
