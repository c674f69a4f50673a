"""The expert closes the loop on a hand-built world: follows the lead's path, holds the gap, stops."""

from types import SimpleNamespace

import numpy as np
import pytest

from fisheye_follow.agents.expert import ExpertAgent
from fisheye_follow.protocol import EGO_CAR, FOLLOWING_POLICY, LEAD_CAR, N_WAYPOINTS
from fisheye_follow.sim.odometry import transform_points
from fisheye_follow.sim.path import Polyline
from fisheye_follow.sim.scene_types import GroundLayer, Primitives
from fisheye_follow.sim.simulation import SimConfig, Simulation
from fisheye_follow.sim.speed_profile import SpeedProfile


def l_turn_world(phases, v0=3.0, duration=24.0, radius=15.0):
    """60 m straight, a 90 degree left arc, 60 m straight; ego starts at the desired gap."""
    a = np.linspace(0, np.pi / 2, 200)
    pts = np.concatenate([np.stack([np.linspace(0, 60, 240), np.zeros(240)], 1),
                          np.stack([60 + radius * np.sin(a), radius - radius * np.cos(a)], 1),
                          np.stack([np.full(240, 60.0 + radius), np.linspace(radius, 80, 240)], 1)])
    route = Polyline.from_points(pts)
    lead_s = 20.0
    ego_s = lead_s - LEAD_CAR.rear_overhang_m - FOLLOWING_POLICY.desired_gap_m(v0) - EGO_CAR.front_bumper_x_m
    x, y = route.interpolate(ego_s)
    return SimpleNamespace(name="l_turn", seed=1, lead_route=route, lead_speed=SpeedProfile.from_dicts(phases, v0),
                           lead_start_s=lead_s, ego_start=(x, y, 0.0, v0), ground=GroundLayer(),
                           static_props=Primitives(), obstacle_footprints=[], road_users=[],
                           conditions=SimpleNamespace(time_of_day="day", rain=0.0), duration_s=duration)


def run(world, plan_every=0):
    sim = Simulation(world, config=SimConfig(render=False))
    agent = ExpertAgent()
    obs, done, infos, plans = sim.reset(), False, [], []
    while not done:
        cmd = agent.step(obs)
        if plan_every and sim.steps % plan_every == 0:
            plans.append((sim.steps, sim.ego.pose, agent.plan(obs.privileged)))
        obs, info, done = sim.step(cmd)
        infos.append(info)
    return sim, infos, plans


CRUISE_THEN_BRAKE = [{"speed_mps": 5, "accel_mps2": 1.0, "duration_s": 18},
                     {"speed_mps": 0, "accel_mps2": 6, "duration_s": 6}]


def test_expert_follows_path_and_gap_then_stops_safely():
    sim, infos, _ = run(l_turn_world(CRUISE_THEN_BRAKE))
    assert sim.collision is None
    after = [i for i in infos if i.t_s > 3.0]
    e_long = np.array([i.e_long_m for i in after])
    e_lat = np.array([i.e_lat_m for i in after])
    assert np.abs(e_long).mean() < 0.35 and np.abs(e_lat).mean() < 0.08 and np.abs(e_lat).max() < 0.3
    final = infos[-1]
    assert final.ego.v_mps < 0.05 and final.lead.v_mps < 0.05
    assert 2.5 < final.gap_m < 4.5  # post-braking distance


def test_stop_and_go_holds_then_restarts():
    phases = [{"speed_mps": 4, "duration_s": 8}, {"speed_mps": 0, "accel_mps2": 1.5, "duration_s": 6},
              {"speed_mps": 5.56, "accel_mps2": 2.5, "duration_s": 10}]
    sim, infos, _ = run(l_turn_world(phases, duration=26.0))
    assert sim.collision is None
    standing = [i for i in infos if 12.0 < i.t_s < 14.0]
    assert all(i.ego.v_mps < 0.05 for i in standing)
    assert all(abs(i.gap_m - FOLLOWING_POLICY.standstill_gap_m) < 0.8 for i in standing)
    assert infos[-1].ego.v_mps > 4.0  # followed the restart
    assert max(abs(i.e_long_m) for i in infos if i.t_s > 3) < 3.0


def test_plan_label_matches_the_executed_future():
    sim, infos, plans = run(l_turn_world(CRUISE_THEN_BRAKE[:1], duration=20.0), plan_every=40)
    poses = {round(i.t_s / 0.05): i.ego.pose for i in infos}
    errs = []
    for step, pose, plan in plans[1:]:
        assert plan.shape == (N_WAYPOINTS, 2)
        assert (np.diff(plan[:, 0]) >= -1e-6).all()  # driving forward
        for k in range(N_WAYPOINTS):
            future = poses.get(step + 6 * (k + 1))
            if future is None:
                continue
            planned_world = transform_points(pose, plan[k:k + 1])[0]
            errs.append(np.hypot(*(planned_world - np.array(future[:2]))))
    assert len(errs) > 20
    assert np.median(errs) < 0.3 and max(errs) < 1.0
