import math

import numpy as np
import pytest

from fisheye_follow.protocol import DT_S, EGO_CAR, LEAD_CAR
from fisheye_follow.sim.lead_driver import DrivenPath, LeadDriver
from fisheye_follow.sim.path import Polyline
from fisheye_follow.sim.speed_profile import SpeedPhase, SpeedProfile
from fisheye_follow.sim.vehicle_dynamics import VehicleState


def _s_curve_route(radius=20.0, heading=0.4, straight=40.0, step=0.5):
    """Straight, 90 deg left arc, straight, 90 deg right arc, straight; starts at the origin."""
    pts = [np.zeros(2)]
    h = heading

    def go_straight(length):
        nonlocal pts
        for d in np.arange(step, length + 1e-9, step):
            pts.append(start + d * np.array([math.cos(h), math.sin(h)]))

    def go_arc(turn):
        nonlocal h
        n = int(abs(turn) * radius / step)
        p0, h0 = pts[-1], h
        side = math.copysign(1.0, turn)
        centre = p0 + side * radius * np.array([-math.sin(h0), math.cos(h0)])
        for th in np.linspace(0, turn, n + 1)[1:]:
            hh = h0 + th
            pts.append(centre - side * radius * np.array([-math.sin(hh), math.cos(hh)]))
        h = h0 + turn

    start = pts[-1]
    go_straight(straight)
    go_arc(math.pi / 2)
    start = pts[-1]
    go_straight(straight)
    go_arc(-math.pi / 2)
    start = pts[-1]
    go_straight(straight)
    return Polyline.from_points(np.array(pts))


def _drive(lead, seconds):
    return [lead.step() for _ in range(int(round(seconds / lead.dt)))]


def test_tracks_straights_and_20m_curves_at_5mps():
    route = _s_curve_route()
    lead = LeadDriver(route, SpeedProfile([SpeedPhase(5.0, 1.0, 100.0)], initial_speed_mps=5.0), start_s=0.0)
    states = _drive(lead, 50.0)
    xy = np.array([s.xy for s in states])
    s, lat = route.project(xy)
    arc_len = 20.0 * math.pi / 2
    # arc-length windows of the pieces (the tracker may start reacting ~1.5 m before a curve)
    in_curve = ((s > 40.0 - 2.0) & (s < 40.0 + arc_len + 8.0)) | ((s > 80 + arc_len - 2) & (s < 80 + 2 * arc_len + 8))
    on_straight = ~in_curve & (s < route.length - 5.0)
    assert on_straight.sum() > 100 and in_curve.sum() > 100
    assert np.abs(lat[on_straight]).max() < 0.03
    assert np.abs(lat[in_curve]).max() < 0.05  # spec: < 0.15 m; measured ~0.02 m
    # steady state inside the arc: curvature feed-forward, essentially no error
    mid_arc = (s > 50.0) & (s < 40.0 + arc_len - 5.0)
    assert np.abs(lat[mid_arc]).max() < 0.02
    speeds = np.array([st.v_mps for st in states if st.v_mps > 0])
    assert np.abs(speeds[: int(30 / DT_S)] - 5.0).max() < 0.01


def test_follows_stop_and_go_profile_and_holds_still():
    route = Polyline.from_points([(0.0, 0.0), (3000.0, 0.0)])
    profile = SpeedProfile([SpeedPhase(5.0, 1.5, 10.0),  # up to 5 m/s, cruise
                            SpeedPhase(0.0, 6.0, 6.0),  # emergency stop at 6 m/s^2, stand
                            SpeedPhase(5.56, 2.5, 6.0),  # sudden acceleration 0 -> 20 km/h
                            SpeedPhase(0.0, 1.5, 10.0)])  # comfortable stop, stand
    lead = LeadDriver(route, profile, start_s=5.0)
    states = _drive(lead, profile.duration_s)
    t = DT_S * np.arange(1, len(states) + 1)
    v = np.array([s.v_mps for s in states])
    x = np.array([s.x_m for s in states])
    v_err = v - profile.speed_at(t)
    assert np.abs(v_err).max() < 0.3  # worst at the 6 m/s^2 step: the 0.15 s lag allows no better
    assert np.abs(v_err).mean() < 0.01
    assert np.abs(x - 5.0 - profile.distance_at(t)).max() < 0.1
    # the emergency stop really brakes at ~6 m/s^2
    a = np.array([s.accel_mps2 for s in states])
    assert -6.5 < a.min() < -5.5
    # standing phases: speed exactly 0, no creeping (it starts ~0.2 s early, to make up for the lag)
    for t0, t1 in ((11.5, 15.7), (profile.duration_s - 5.5, profile.duration_s)):
        stand = (t > t0) & (t < t1)
        assert np.all(v[stand] == 0.0)
        assert np.ptp(x[stand]) == 0.0
    assert np.all(v >= 0.0)
    assert np.all(np.diff(x) >= 0.0)


def test_stops_before_the_end_of_the_route():
    route = Polyline.from_points([(0.0, 0.0), (20.0, 0.0), (40.0, 10.0)])
    lead = LeadDriver(route, SpeedProfile([SpeedPhase(5.0, 1.5, 100.0)], initial_speed_mps=4.0), start_s=2.0)
    states = _drive(lead, 25.0)
    assert states[-1].v_mps == 0.0
    assert lead.route_s < route.length
    assert lead.route_s > route.length - 1.5
    assert states[-1] == states[-40]  # stopped and stays


def test_deterministic_and_reset():
    route = _s_curve_route()
    profile = SpeedProfile([SpeedPhase(4.0, 1.0, 30.0)])
    lead = LeadDriver(route, profile, start_s=10.0)
    first = _drive(lead, 10.0)
    assert lead.t == pytest.approx(10.0)
    lead.reset()
    assert lead.t == 0.0 and lead.route_s == 10.0
    assert _drive(lead, 10.0) == first
    assert _drive(LeadDriver(route, profile, start_s=10.0), 10.0) == first


def test_start_pose_on_route():
    route = _s_curve_route()
    lead = LeadDriver(route, SpeedProfile([SpeedPhase(3.0)], initial_speed_mps=3.0), start_s=55.0)
    st = lead.state
    s, lat = route.project(np.array(st.xy))
    assert s == pytest.approx(55.0, abs=0.01) and abs(lat) < 0.01
    assert st.v_mps == 3.0
    assert st.steer_rad == pytest.approx(math.atan(LEAD_CAR.wheelbase_m / 20.0), abs=0.01)  # inside the arc
    with pytest.raises(ValueError):
        LeadDriver(route, SpeedProfile([SpeedPhase(3.0)]), start_s=route.length + 1.0)


# -------------------------------------------------------------------- DrivenPath
def _circle_points(radius, theta_end, step):
    th = np.arange(0.0, theta_end + 1e-12, step / radius)
    return np.stack([radius * np.cos(th), radius * np.sin(th)], axis=1)


def test_gap_along_curved_path_hand_computed():
    r = 15.0
    path = DrivenPath()
    theta_lead = 1.2
    for p in _circle_points(r, theta_lead, 0.2):
        path.append(p)
    lead = VehicleState(r * math.cos(theta_lead), r * math.sin(theta_lead), theta_lead + math.pi / 2)
    theta_ego = 0.3
    ego = VehicleState(r * math.cos(theta_ego), r * math.sin(theta_ego), theta_ego + math.pi / 2)
    # the ego front bumper sits on the tangent, 3.6 m ahead: its projection on the circle is
    # atan(3.6 / r) further round; the lead's rear bumper is 0.85 m behind its rear axle
    s_bumper = r * (theta_ego + math.atan(EGO_CAR.front_bumper_x_m / r))
    expected = r * theta_lead - LEAD_CAR.rear_overhang_m - s_bumper
    assert path.gap_along_path(ego, lead, EGO_CAR, LEAD_CAR) == pytest.approx(expected, abs=0.005)
    # lateral error of a point 0.3 m outside the circle (to the right of counter-clockwise travel)
    s, lat = path.project((r + 0.3) * np.array([math.cos(0.5), math.sin(0.5)]), hint_s=r * 0.45)
    assert s == pytest.approx(r * 0.5, abs=0.005)
    assert lat == pytest.approx(-0.3, abs=0.002)


def test_gap_when_ego_is_behind_the_recorded_start():
    path = DrivenPath()
    for x in np.arange(0.0, 10.0, 0.25):
        path.append((x, 0.0))
    ego = VehicleState(-12.0, 0.1, 0.0)  # front bumper at -8.4, before the first point
    lead = VehicleState(9.75, 0.0, 0.0)
    assert path.gap_along_path(ego, lead) == pytest.approx(9.75 - 0.85 + 8.4, abs=1e-9)


def test_dedupes_tiny_moves_and_absolute_arc_length():
    path = DrivenPath(min_spacing_m=0.05)
    assert path.append((0.0, 0.0))
    assert not path.append((0.01, 0.0))  # the lead standing still (or crawling) adds nothing
    assert path.append((0.06, 0.0))
    assert path.append((0.06, 1.0))
    assert len(path) == 3 and path.s_end_m == pytest.approx(1.06)
    line = path.polyline()
    assert line.length == pytest.approx(1.06)
    np.testing.assert_allclose(path.interpolate(0.56), [0.06, 0.5])
    assert path.heading_at(0.5) == pytest.approx(math.pi / 2)


def test_memory_bounded_over_30_minutes():
    path = DrivenPath(max_length_m=300.0, min_spacing_m=0.05)
    v, steps = 5.0, int(30 * 60 / DT_S)
    hint = None
    for k in range(steps):  # a 9 km drive round a big circle, 0.25 m per step
        th = k * v * DT_S / 500.0
        path.append((500.0 * math.cos(th), 500.0 * math.sin(th)))
        if k % 50 == 0 and k > 0:  # a follower 10 m behind, projected with its running hint
            th_e = th - 10.0 / 500.0
            hint, lat = path.project((500.0 * math.cos(th_e), 500.0 * math.sin(th_e)), hint)
            assert lat == pytest.approx(0.0, abs=1e-3)
            assert hint == pytest.approx(path.s_end_m - 10.0, abs=0.01)
    assert path.s_end_m == pytest.approx(steps * v * DT_S - v * DT_S, rel=1e-6)
    kept = path.s_end_m - path.s_start_m
    assert 300.0 <= kept < 300.0 + 0.3
    assert len(path) < 1300  # ~300 m / 0.25 m
    assert path._capacity <= 2 * 300 / 0.05 + 16  # fixed buffer, never grows


def test_windowed_projection_stays_on_its_leg_of_a_hairpin():
    path = DrivenPath()
    for x in np.arange(0.0, 30.0, 0.25):  # out along y = 0
        path.append((x, 0.0))
    for th in np.linspace(-math.pi / 2, math.pi / 2, 40):  # turn round, radius 2
        path.append((30.0 + 2.0 * math.cos(th), 2.0 + 2.0 * math.sin(th)))
    for x in np.arange(30.0, 0.0, -0.25):  # back along y = 4
        path.append((x, 4.0))
    point = (10.0, 3.0)  # 3 m left of the outward leg, 1 m from the return leg
    s_win, lat_win = path.project(point, hint_s=9.5)
    assert s_win == pytest.approx(10.0, abs=1e-6) and lat_win == pytest.approx(3.0, abs=1e-6)
    s_all, lat_all = path.project(point)
    assert s_all > 40.0 and lat_all == pytest.approx(1.0, abs=1e-6)
    # a stale hint whose window misses the answer is widened rather than clamped
    s_far, _ = path.project((20.0, 0.2), hint_s=2.0)
    assert s_far == pytest.approx(20.0, abs=1e-6)


def test_lead_and_driven_path_together():
    route = _s_curve_route()
    lead = LeadDriver(route, SpeedProfile([SpeedPhase(5.0, 1.0, 60.0)], initial_speed_mps=5.0), start_s=0.0)
    path = DrivenPath(initial_points=[lead.state.xy])
    for _ in range(int(20.0 / DT_S)):
        path.append_state(lead.step())
    # the driven path hugs the route and its length matches the distance driven (~100 m)
    pts = path.points
    _, lat = route.project(pts)
    assert np.abs(lat).max() < 0.15
    assert path.s_end_m == pytest.approx(5.0 * 20.0, abs=0.3)


def test_a_hint_beyond_the_end_of_the_path_projects_onto_the_extended_end_segment():
    """An ego bumper that got level with the lead (no overlap: it passed beside it) leaves a hint
    beyond the driven path's last point; the window then starts past the end. That crashed the
    evaluation (argmin of an empty window) instead of measuring a negative gap."""
    path = DrivenPath()
    for x in np.arange(0.0, 20.0, 0.25):
        path.append((x, 0.0))
    end = path.s_end_m
    s, lat = path.project((end + 3.0, 0.5), hint_s=end + 10.0)
    assert s == pytest.approx(end + 3.0, abs=1e-6) and lat == pytest.approx(0.5, abs=1e-6)
    s_line, _ = Polyline.from_points([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]).project((5.0, 0.0), s_min=4.0, s_max=6.0)
    assert float(s_line) == pytest.approx(5.0)


def test_first_stop_is_when_the_profile_first_comes_to_rest_after_moving():
    go_stop = SpeedProfile([SpeedPhase(5.0, 1.0, 10.0), SpeedPhase(0.0, 2.5, 4.0), SpeedPhase(5.0, 1.0, 10.0),
                            SpeedPhase(0.0, 1.0, 10.0)])
    assert go_stop.first_stop_s() == pytest.approx(12.0)  # 10 s to 5 m/s and cruise, 2 s braking at 2.5
    # standing at the start is not a stop: the lead has not moved yet
    from_rest = SpeedProfile([SpeedPhase(0.0, 1.0, 3.0), SpeedPhase(4.0, 2.0, 5.0), SpeedPhase(0.0, 4.0, 2.0)])
    assert from_rest.first_stop_s() == pytest.approx(3.0 + 5.0 + 1.0)
    assert SpeedProfile([SpeedPhase(8.0, 1.0, 20.0)], initial_speed_mps=8.0).first_stop_s() is None
    assert SpeedProfile([SpeedPhase(0.5, 1.0, 5.0), SpeedPhase(0.0, 1.0, 5.0)]).first_stop_s() is None  # crawl
