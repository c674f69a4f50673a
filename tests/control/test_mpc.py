"""The OSQP path/speed MPC alone, driving the simulator's vehicle model (no perception, no latency).

Signs: ISO 8855 (x forward, y left, yaw counter-clockwise); e_y > 0 is left of the path.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from fisheye_follow.control.mpc import FollowingMpc, LtvMpc, MpcConfig
from fisheye_follow.protocol import ACTUATOR_LIMITS, DT_S, EGO_CAR
from fisheye_follow.sim.path import wrap_angle
from fisheye_follow.sim.vehicle_dynamics import Command, VehicleDynamics, VehicleState


def drive(errors, start: VehicleState, kappa: float, v: float, duration_s: float, v_ref=None):
    """Close the loop on the true state: ``errors(state) -> (e_y, e_psi)`` of the reference path."""
    mpc = FollowingMpc(MpcConfig())
    n, dt = mpc.cfg.horizon, mpc.cfg.dt_s
    dyn = VehicleDynamics(EGO_CAR, replace(ACTUATOR_LIMITS, latency_frames=0), initial_state=start)
    u_prev = np.zeros(2)
    log = []
    for _ in range(int(round(duration_s / DT_S))):
        s = dyn.state
        e_y, e_psi = errors(s)
        vr = v if v_ref is None else v_ref
        x0 = [e_y, e_psi, s.steer_rad, 0.0, s.v_mps, s.accel_mps2]
        res = mpc.solve(x0, np.full(n, kappa), np.full(n, vr), vr * dt * np.arange(n + 1), np.full(n + 1, vr),
                        np.zeros(n), u_prev)
        assert res.ok, res.status
        # the rate-limit constraint keeps the steering lag linear (exact model)
        assert abs(res.steer_cmd_rad - s.steer_rad) <= ACTUATOR_LIMITS.steer_rate_max_radps * \
            ACTUATOR_LIMITS.lag_time_constant_s + 1e-3
        u_prev = np.array([res.steer_cmd_rad, res.accel_cmd_mps2])
        dyn.step(Command(res.accel_cmd_mps2, res.steer_cmd_rad))
        log.append((e_y, e_psi, res.steer_cmd_rad, s.v_mps, res.accel_cmd_mps2))
    return np.array(log), mpc


def straight_errors(s: VehicleState):
    return s.y_m, float(wrap_angle(s.yaw_rad))  # the path is the x axis, driven towards +x


@pytest.mark.parametrize("y0", [0.5, -0.8])
def test_straight_reference_with_lateral_offset_converges_without_overshoot(y0):
    log, mpc = drive(straight_errors, VehicleState(0.0, y0, 0.0, 5.0), 0.0, 5.0, 8.0)
    e_y, steer = log[:, 0], log[:, 2]
    # left of the path (e_y > 0) steers right first, and vice versa
    assert np.sign(steer[0]) == -np.sign(y0)
    t_conv = np.argmax(np.abs(e_y) < 0.1) * DT_S
    assert 0.0 < t_conv < 2.0
    assert (np.abs(e_y[int(2.0 / DT_S):]) < 0.1).all()
    overshoot = max(0.0, float((-np.sign(y0) * e_y).max()))
    assert overshoot < 0.05 * abs(y0) + 0.01  # at most a few centimetres past the path
    assert abs(e_y[-1]) < 0.01 and abs(log[-1, 1]) < 0.005
    assert np.median(mpc.solve_times_s) < 0.02


@pytest.mark.parametrize("radius", [20.0, -12.0])  # a left and a right circle
def test_constant_curvature_arc(radius):
    """The circle's centre is at (0, radius); the ego starts 0.3 m outside it, tangent to it."""
    kappa = 1.0 / radius
    r_abs = abs(radius)

    def errors(s: VehicleState):
        dx, dy = s.x_m, s.y_m - radius
        rho = math.hypot(dx, dy)
        # left of the path = inside a left circle, outside a right circle
        e_y = (r_abs - rho) * math.copysign(1.0, radius)
        psi_ref = math.atan2(dy, dx) + math.copysign(math.pi / 2, radius)
        return e_y, float(wrap_angle(s.yaw_rad - psi_ref))

    y_start = -0.3 * math.copysign(1.0, radius)  # outside the circle
    log, _ = drive(errors, VehicleState(0.0, y_start, 0.0, 4.0), kappa, 4.0, 10.0)
    e_y, steer = log[:, 0], log[:, 2]
    # starts 0.3 m outside: right of a left circle (e_y < 0), left of a right one (e_y > 0)
    assert abs(e_y[0] + 0.3 * math.copysign(1.0, radius)) < 1e-9
    assert (np.abs(e_y[int(2.5 / DT_S):]) < 0.1).all()
    assert np.abs(e_y[-60:]).max() < 0.01  # steady state on the arc
    steer_ff = math.atan(EGO_CAR.wheelbase_m * kappa)
    assert abs(np.mean(steer[-60:]) - steer_ff) < 0.005


def test_speed_tracking_respects_the_acceleration_limits():
    log, _ = drive(straight_errors, VehicleState(0.0, 0.0, 0.0, 2.0), 0.0, 2.0, 8.0, v_ref=6.0)
    accel_cmd, v = log[:, 4], log[:, 3]
    assert accel_cmd.max() <= ACTUATOR_LIMITS.accel_max_mps2
    assert accel_cmd.max() > 2.0  # uses the authority it has
    assert abs(v[-1] - 6.0) < 0.05


def test_ltv_mpc_bounds_and_warm_start():
    """A double integrator pushed to a far reference: the input bound is active, the warm start helps."""
    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    b = np.array([[0.005], [0.1]])
    n = 15
    qp = LtvMpc(2, 1, n, q=[1.0, 0.1], qf=[10.0, 1.0], r=[0.01], rd=[0.0], u_min=[-1.0], u_max=[1.0])
    args = (np.tile(a, (n, 1, 1)), np.tile(b, (n, 1, 1)), np.zeros((n, 2)),
            np.tile([10.0, 0.0], (n + 1, 1)), np.zeros((n, 1)), np.zeros(1))
    cold = qp.solve(np.zeros(2), *args)
    assert cold.ok and cold.u.max() <= 1.0 + 1e-3 and cold.u[0, 0] > 0.99
    # the predicted states obey the dynamics
    np.testing.assert_allclose(cold.x[1:], cold.x[:-1] @ a.T + cold.u @ b.T, atol=1e-3)
    warm = qp.solve(cold.x[1], *args)
    assert warm.ok and warm.iterations <= cold.iterations
