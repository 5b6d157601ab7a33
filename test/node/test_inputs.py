"""The pure checks of received messages (strainbeam_ros.node.inputs): each
refuses with the kind docs/node.md "Rejected messages" names, and returns
what the core holds.  No solver, no ROS; the core's use of them (counting,
holding) is tested in test_sim.py and test_sim_flight.py."""

import numpy as np
import pytest

from strainbeam_ros.node.inputs import (Rejected, check_air_vector, check_airspeed,
                                        check_body_accel, check_body_frame, check_body_imu,
                                        check_flap, check_nodal_loads)
from strainbeam_ros.node.params import defaults

P = {**defaults(), "max_angular_velocity": 10.0, "max_specific_force": 100.0,
     "max_angular_acceleration": 50.0, "max_airspeed": 80.0}


def kind_of(fn, *args):
    with pytest.raises(Rejected) as e:
        fn(*args)
    return e.value.kind


def test_body_frame_rule():
    check_body_frame("", "base_link", "FLU")
    check_body_frame("/base_link", "base_link", "FLU")
    check_body_frame("base_link_frd", "base_link", "FRD")
    assert kind_of(check_body_frame, "base_link_frd", "base_link", "FLU") == "frame"
    assert kind_of(check_body_frame, "map", "base_link", "FRD") == "frame"


def test_body_imu_checks():
    w, f, q = check_body_imu([0, 0, 1.0], [0, 0, 9.81], [0, 0, 0, 0], "", P)
    assert q is None                                  # all zeros: no attitude
    assert np.array_equal(w, [0, 0, 1.0]) and np.array_equal(f, [0, 0, 9.81])
    _, _, q = check_body_imu([0, 0, 0], [0, 0, 9.81], [0, 0, 0, 1.0], "", P)
    assert np.array_equal(q, [0, 0, 0, 1.0])
    for args, kind in [(([np.nan, 0, 0], [0, 0, 9.81], None, ""), "non_finite"),
                       (([0, 0, 0], [0, 0, 9.81], [0, 0, np.inf, 1], ""), "non_finite"),
                       (([0, 0, 10.5], [0, 0, 9.81], None, ""), "range"),
                       (([0, 0, 0], [0, 0, 101.0], None, ""), "range"),
                       (([0, 0, 0], [0, 0, 9.81], [0, 0, 0, 1.2], ""), "range"),
                       (([0, 0, 0], [0, 0, 9.81], None, "map"), "frame")]:
        assert kind_of(check_body_imu, *args, P) == kind, args


def test_body_accel_checks():
    assert np.array_equal(check_body_accel([1.0, 0, 0], "", P), [1.0, 0, 0])
    assert kind_of(check_body_accel, [0, 0, 51.0], "", P) == "range"
    assert kind_of(check_body_accel, [0, np.nan, 0], "", P) == "non_finite"


def test_nodal_loads_checks():
    n = 3
    a = np.zeros((n, 6))
    a[1, 2] = 5.0
    got = check_nodal_loads(np.r_[7.0, a.ravel()], [n, 6], 1, n, 10.0, 1.0)
    assert np.array_equal(got, a)                     # data_offset skipped
    assert kind_of(check_nodal_loads, a.ravel(), [n, 5], 0, n, 10.0, 1.0) == "layout"
    big = a.copy()
    big[2, 0] = 11.0
    with pytest.raises(Rejected, match="node 2"):
        check_nodal_loads(big.ravel(), [n, 6], 0, n, 10.0, 1.0)
    big = a.copy()
    big[0, 5] = 1.5
    assert kind_of(check_nodal_loads, big.ravel(), [n, 6], 0, n, 10.0, 1.0) == "moment"
    big[0, 5] = np.inf
    assert kind_of(check_nodal_loads, big.ravel(), [n, 6], 0, n, 10.0, 1.0) == "non_finite"


def test_air_checks():
    # FRD components turned to FLU: y and z change sign
    v = check_air_vector([20.0, 1.0, 2.0], "", "gust", {**P, "body_axes": "FRD"})
    assert np.array_equal(v, [20.0, -1.0, -2.0])
    assert kind_of(check_air_vector, [81.0, 0, 0], "", "gust", P) == "range"
    assert kind_of(check_air_vector, [np.nan, 0, 0], "", "gust", P) == "non_finite"
    check_airspeed([5.0, 0, 0], 5.0)
    with pytest.raises(Rejected, match="below min_airspeed"):
        check_airspeed([4.9, 0, 0], 5.0)
    with pytest.raises(Rejected, match="the gust leaves"):
        check_airspeed([0.0, 0, 1.0], 5.0, gust=True)


def test_flap_checks():
    assert check_flap("aileron", 0.1, ["aileron"], 0.35) == 0.1
    assert kind_of(check_flap, "rudder", 0.1, ["aileron"], 0.35) == "unknown_target"
    assert kind_of(check_flap, "aileron", float("nan"), ["aileron"], 0.35) == "non_finite"
    assert kind_of(check_flap, "aileron", -0.4, ["aileron"], 0.35) == "range"
