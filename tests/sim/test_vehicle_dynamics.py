import math

import numpy as np
import pytest

from fisheye_follow.protocol import ACTUATOR_LIMITS, DT_S, EGO_CAR, ActuatorLimits
from fisheye_follow.sim.vehicle_dynamics import Command, VehicleDynamics, VehicleState, rate_limited_lag

TAU = ACTUATOR_LIMITS.lag_time_constant_s


def _run(dyn, commands):
    return [dyn.step(c) for c in commands]


def test_latency_one_frame_then_first_order_accel_lag():
    dyn = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, VehicleState(0.0, 0.0, 0.0, v_mps=5.0))
    states = _run(dyn, [Command(2.0, 0.0)] * 40)
    # the first period still runs the command that was pending at reset (hold: 0 m/s^2)
    assert states[0].accel_mps2 == 0.0
    assert states[0].v_mps == pytest.approx(5.0)
    for k, s in enumerate(states[1:], start=1):
        t_acting = k * DT_S  # time since the command started to act
        assert s.accel_mps2 == pytest.approx(2.0 * (1.0 - math.exp(-t_acting / TAU)), abs=1e-9)
        # speed is the integral of the lagged acceleration
        v_expected = 5.0 + 2.0 * (t_acting - TAU * (1.0 - math.exp(-t_acting / TAU)))
        assert s.v_mps == pytest.approx(v_expected, abs=1e-9)


def test_latency_is_configurable():
    limits = ActuatorLimits(latency_frames=3)
    dyn = VehicleDynamics(EGO_CAR, limits, DT_S)
    states = _run(dyn, [Command(1.0, 0.0)] * 5)
    assert [s.accel_mps2 for s in states[:3]] == [0.0, 0.0, 0.0]
    assert states[3].accel_mps2 > 0.0
    assert dyn.applied_command == Command(1.0, 0.0)
    assert len(dyn.pending_commands) == 3


def test_zero_latency_acts_immediately():
    dyn = VehicleDynamics(EGO_CAR, ActuatorLimits(latency_frames=0), DT_S)
    s = dyn.step(Command(1.0, 0.0))
    assert s.accel_mps2 == pytest.approx(1.0 - math.exp(-DT_S / TAU))


def test_small_steering_step_follows_first_order_lag():
    dyn = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, VehicleState(0, 0, 0, v_mps=3.0))
    target = 0.08  # initial rate 0.08 / 0.15 = 0.53 rad/s, below the 0.7 rad/s limit
    states = _run(dyn, [Command(0.0, target)] * 20)
    assert states[0].steer_rad == 0.0
    for k, s in enumerate(states[1:], start=1):
        assert s.steer_rad == pytest.approx(target * (1 - math.exp(-k * DT_S / TAU)), abs=1e-9)


def test_large_steering_step_respects_rate_limit():
    dyn = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, VehicleState(0, 0, 0, v_mps=3.0))
    states = _run(dyn, [Command(0.0, 0.6)] * 10 + [Command(0.0, -0.6)] * 40)
    steer = np.array([0.0] + [s.steer_rad for s in states])
    rates = np.abs(np.diff(steer)) / DT_S
    assert rates.max() <= ACTUATOR_LIMITS.steer_rate_max_radps + 1e-9
    assert rates.max() == pytest.approx(ACTUATOR_LIMITS.steer_rate_max_radps)  # it is the binding limit
    assert steer[-1] == pytest.approx(-0.6, abs=0.01)


def test_command_limits_clip():
    dyn = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, VehicleState(0, 0, 0, v_mps=20.0))
    states = _run(dyn, [Command(-50.0, 2.0)] * 60)
    assert min(s.accel_mps2 for s in states) >= ACTUATOR_LIMITS.accel_min_mps2 - 1e-12
    assert max(abs(s.steer_rad) for s in states) <= ACTUATOR_LIMITS.steer_max_rad + 1e-12
    assert dyn.applied_command == Command(ACTUATOR_LIMITS.accel_min_mps2, ACTUATOR_LIMITS.steer_max_rad)
    dyn.reset(VehicleState(0, 0, 0))
    states = _run(dyn, [Command(50.0, 0.0)] * 60)
    assert max(s.accel_mps2 for s in states) <= ACTUATOR_LIMITS.accel_max_mps2 + 1e-12
    assert states[-1].accel_mps2 == pytest.approx(ACTUATOR_LIMITS.accel_max_mps2, abs=1e-3)


@pytest.mark.parametrize("steer", [0.05, 0.2, -0.35])
def test_constant_steer_drives_circle_of_bicycle_radius(steer):
    start = VehicleState(1.0, -2.0, 0.3, v_mps=4.0, steer_rad=steer)
    dyn = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, start)
    xy = np.array([s.xy for s in _run(dyn, [Command(0.0, steer)] * 200)])
    radius = EGO_CAR.wheelbase_m / math.tan(abs(steer))
    # centre of the circle: to the left (steer > 0) or right of the start pose
    side = math.copysign(1.0, steer)
    centre = np.array([1.0 - side * radius * math.sin(0.3), -2.0 + side * radius * math.cos(0.3)])
    np.testing.assert_allclose(np.linalg.norm(xy - centre, axis=1), radius, rtol=1e-9)
    # arc length equals speed times time
    yaw_end = dyn.state.yaw_rad
    assert abs(yaw_end - 0.3) * radius == pytest.approx(4.0 * 200 * DT_S, rel=1e-9)
    assert dyn.yaw_rate_radps() == pytest.approx(4.0 * math.tan(steer) / EGO_CAR.wheelbase_m)


def test_straight_line_exact():
    dyn = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, VehicleState(0, 0, math.pi / 2, v_mps=2.0))
    s = _run(dyn, [Command(0.0, 0.0)] * 100)[-1]
    assert (s.x_m, s.y_m) == pytest.approx((0.0, 10.0), abs=1e-9)


def test_braking_stops_and_never_reverses():
    dyn = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, VehicleState(0, 0, 0, v_mps=5.0))
    states = _run(dyn, [Command(-7.0, 0.0)] * 60)
    v = np.array([s.v_mps for s in states])
    x = np.array([s.x_m for s in states])
    assert v.min() >= 0.0
    assert np.all(np.diff(x) >= -1e-12)  # never moves backwards
    assert v[-1] == 0.0 and states[-1].accel_mps2 == 0.0  # stopped: no acceleration reported
    stop_x = x[-1]
    # braking distance: more than v^2 / (2 * 7) because of the latency and lag, but not much more
    assert 25 / 14 < stop_x < 25 / 14 + 5.0 * (DT_S + TAU) + 0.05
    # releasing the brake with a small positive command starts moving once the lag has caught up
    states = _run(dyn, [Command(0.5, 0.0)] * 40)
    assert states[-1].v_mps > 0.0 and states[-1].x_m > stop_x


def test_step_is_deterministic_and_predict_matches():
    commands = [Command(math.sin(0.1 * k), 0.3 * math.cos(0.07 * k)) for k in range(100)]
    a = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, VehicleState(0, 0, 0, v_mps=3.0))
    b = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, VehicleState(0, 0, 0, v_mps=3.0))
    for c in commands:
        before = a.state
        predicted = a.predict()  # pending command runs one period
        assert a.state == before  # predict does not change the car
        sa, sb = a.step(c), b.step(c)
        assert sa == sb
        assert sa == predicted


def test_rate_limited_lag_exact_pieces():
    # linear part only
    assert rate_limited_lag(0.0, 1.0, 0.15, 0.7, 0.1) == pytest.approx(0.07)
    # linear until the error is 0.7 * 0.15 = 0.105, then exponential
    t_lin = (1.0 - 0.105) / 0.7
    got = rate_limited_lag(0.0, 1.0, 0.15, 0.7, t_lin + 0.15)
    assert got == pytest.approx(1.0 - 0.105 * math.exp(-1.0))
    # no rate limit active, symmetric
    assert rate_limited_lag(0.0, -0.01, 0.15, 0.7, 0.15) == pytest.approx(-0.01 * (1 - math.exp(-1)))


def test_negative_speed_rejected():
    with pytest.raises(ValueError):
        VehicleDynamics(EGO_CAR).reset(VehicleState(0, 0, 0, v_mps=-1.0))
