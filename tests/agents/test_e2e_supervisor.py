"""The e2e agent's safety supervisor: the camera-geometry range and when it brakes."""

import math

import numpy as np
import pytest
import torch

from fisheye_follow.agents.e2e import E2EAgent, SupervisorConfig
from fisheye_follow.agents.mask_range import mask_ground_range
from fisheye_follow.camera import default_rig
from fisheye_follow.model.network import FollowNet
from fisheye_follow.protocol import straight_gap_m
from fisheye_follow.runtime.engine import EngineOutput
from fisheye_follow.sim.vehicle_dynamics import Command


def test_ground_range_grows_towards_the_horizon_and_is_nan_above_it(tiny_config):
    cfg = tiny_config().model
    x = mask_ground_range(cfg)
    col = x[:, x.shape[1] // 2]
    below = col[np.isfinite(col)]
    assert np.isnan(col[0]) and below.size > 3
    assert np.all(np.diff(below) < 0)  # lower rows meet the road nearer
    raised = mask_ground_range(cfg, clearance_m=0.2)[:, x.shape[1] // 2]
    assert np.all(raised[np.isfinite(col)] < below)  # the plane under the bumper is met sooner


def _agent(tiny_config, **supervisor):
    """An agent on a seeded tiny network, with these supervisor fields (the rest the defaults)."""
    torch.manual_seed(0)
    return E2EAgent(FollowNet(tiny_config().model, default_rig()), supervisor=SupervisorConfig(**supervisor))


def _out(agent, row, lead_x=12.0, lead_v=4.0, cells=1):
    """The lead kept as ``cells`` cells of feature row ``row`` about the image's middle column."""
    keep = np.zeros(agent._ground_x.shape, bool)
    mid = keep.shape[1] // 2
    keep[row, mid - cells // 2:mid - cells // 2 + cells] = True
    return EngineOutput(np.zeros((10, 2)), np.array([lead_x, 0.0, 0.0]), lead_v, cells, keep=keep)


def test_geometric_range_overrules_a_network_that_sees_the_lead_too_far(tiny_config):
    agent = _agent(tiny_config)
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2]
    rows = np.flatnonzero(np.isfinite(col))
    near = rows[-1]  # the lowest row: the lead's bumper about a metre ahead
    cruise = Command(accel_mps2=0.5, steer_rad=0.0)
    # far and steady: the network's 12 m and a matching geometric range leave the plan alone
    far = rows[0]
    for k in range(10):
        assert agent._guard(cruise, _out(agent, far), v=4.0, t_s=0.05 * k).accel_mps2 == 0.5
    # the mask drops to the bottom of the image while the network still says 12 m: brake
    cmd = agent._guard(cruise, _out(agent, near), v=4.0, t_s=0.6)
    assert cmd.accel_mps2 <= -1.0 and agent.interventions["ttc_or_gap"] == 1
    assert agent.last_gap_m < 2.0


def test_closing_fast_on_the_geometric_range_brakes_before_the_gap_limit(tiny_config):
    agent = _agent(tiny_config)
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2]
    rows = np.flatnonzero(np.isfinite(col) & (col - 3.6 > 2.5) & (col - 3.6 < 12.0))
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)
    assert len(rows) >= 3
    # the lead's image moves down a row every 0.25 s: the range shrinks by metres per second while
    # the network still reports the lead at 15 m and as fast as the ego
    seq = [r for r in rows for _ in range(5)]
    cmds = [agent._guard(cruise, _out(agent, r, lead_x=15.0, lead_v=4.0), v=4.0, t_s=0.05 * i)
            for i, r in enumerate(seq)]
    assert agent._range_rate < -2.0
    assert cmds[-1].accel_mps2 < -1.0
    assert agent.last_gap_m > SupervisorConfig().min_gap_m  # the time-to-collision, not the gap, fired


def test_a_gap_below_the_headway_floor_is_braked_back_unless_it_opens(tiny_config):
    sup = SupervisorConfig()
    agent = _agent(tiny_config)
    agent._ground_x = None  # the network's pose only
    cruise = Command(accel_mps2=0.5, steer_rad=0.0)
    v = 5.0
    floor = sup.headway_gap_m + sup.min_headway_s * v  # 3.5 m at 5 m/s
    from fisheye_follow.protocol import EGO_CAR, LEAD_CAR

    def at_gap(gap, lead_v):
        x = gap + LEAD_CAR.rear_overhang_m + EGO_CAR.front_bumper_x_m
        return EngineOutput(np.zeros((10, 2)), np.array([x, 0.0, 0.0]), lead_v, 1)

    # 1 m inside the floor at the lead's speed (no time-to-collision): brake the deficit back
    cmd = agent._guard(cruise, at_gap(floor - 1.0, v), v=v)
    assert abs(cmd.accel_mps2 + sup.headway_decel_per_m * 1.0) < 1e-6
    # the same gap while the lead pulls away at 1 m/s: the gap opens by itself, plan untouched
    assert agent._guard(cruise, at_gap(floor - 1.0, v + 1.0), v=v).accel_mps2 == 0.5
    # above the floor: untouched
    assert agent._guard(cruise, at_gap(floor + 0.5, v), v=v).accel_mps2 == 0.5


def test_a_moderate_time_to_collision_brakes_gently_with_the_speed_matching_deceleration(tiny_config):
    sup = SupervisorConfig()
    agent = _agent(tiny_config)
    agent._ground_x = None
    from fisheye_follow.protocol import EGO_CAR, LEAD_CAR

    gap, v, v_lead = 7.0, 5.0, 3.0  # above the headway floor; closing at 1.9 m/s: TTC 3.7 s
    x = gap + LEAD_CAR.rear_overhang_m + EGO_CAR.front_bumper_x_m
    out = EngineOutput(np.zeros((10, 2)), np.array([x, 0.0, 0.0]), v_lead, 1)
    cmd = agent._guard(Command(accel_mps2=0.3, steer_rad=0.0), out, v=v - 0.1)
    closing = v - 0.1 - v_lead
    expected = -sup.soft_ttc_factor * closing * closing / (2 * (gap - 0.5))
    assert abs(cmd.accel_mps2 - expected) < 1e-9 and -1.0 < expected < 0  # gentle, not the hard tier
    # the same closing with more room (TTC above 4 s): the plan stays
    far = EngineOutput(np.zeros((10, 2)), np.array([x + 4.0, 0.0, 0.0]), v_lead, 1)
    assert agent._guard(Command(accel_mps2=0.3, steer_rad=0.0), far, v=v - 0.1).accel_mps2 == 0.3


def test_a_close_lead_whose_mask_collapses_counts_as_lost_and_is_braked_for_hard(tiny_config):
    sup = SupervisorConfig()
    agent = _agent(tiny_config)
    agent.last_gap_m = 1.5  # last seen close
    for k in range(10):
        assert not agent._vanishing(60, 0.05 * k, v=1.0)
    assert not agent._vanishing(30, 0.5, v=1.0)  # half the cells: still the lead
    assert agent._vanishing(int(60 * sup.lost_cells_fraction) - 2, 0.55, v=1.0)
    agent.last_gap_m = 10.0  # far away, a small mask is just a far lead
    assert not agent._vanishing(2, 0.6, v=1.0)


def test_losing_a_close_lead_stops_the_car_until_the_lead_is_seen_farther_away(tiny_config):
    from fisheye_follow.agents.base import Observation
    from fisheye_follow.sim.odometry import OdometryReading

    sup = SupervisorConfig()
    agent = _agent(tiny_config)
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2]
    rows = np.flatnonzero(np.isfinite(col))
    near, far = rows[-1], rows[0]
    n_far = int((sup.standstill_memory_s + 2.0) / 0.05)  # the capped gap needs a second to grow past the hold
    outputs = iter([_out(agent, near, lead_x=5.0, lead_v=0.0)] * 3 +
                   [EngineOutput(np.zeros((10, 2)), np.array([5.0, 0.0, 0.0]), 0.0, 0, keep=None)] * 3 +
                   [_out(agent, near, lead_x=5.0, lead_v=0.0)] * 2 + [_out(agent, far, lead_x=14.0, lead_v=3.0, cells=9)] * n_far)
    agent.engine.step = lambda *a, **k: next(outputs)
    agent.follower.command = lambda *a, **k: Command(accel_mps2=1.0, steer_rad=0.0)
    accels = []
    for k in range(8 + n_far):
        odo = OdometryReading(t=0.05 * k, pose_odom=(0.0, 0.0, 0.0), speed_mps=0.0, yaw_rate_radps=0.0)
        accels.append(agent.step(Observation(image=None, t_s=0.05 * k, odometry=odo)).accel_mps2)
    assert all(a < 0 for a in accels[3:8])  # lost close, then seen but still close: held
    # seen well ahead: the latch opens, but the gap estimate may grow only at gap_growth_mps (a far
    # estimate right after a close one is not believed at once), so the car waits a moment more
    assert accels[8] < 0
    assert accels[-1] == 1.0  # then the plan drives again


def test_a_car_that_lost_a_close_lead_goes_when_asked_once_a_small_lead_reads_far_on_both_estimates(tiny_config):
    """Session 18's hazard: at dusk the lead, 15 m ahead, never filled a whole mask again (0-8 cells)
    and the lost-close latch held the car for good. With ``lost_close_far_gap_m`` a small lead that
    the network and the geometric range both put that far ahead opens it; either reading close keeps it."""
    from fisheye_follow.agents.base import Observation
    from fisheye_follow.sim.odometry import OdometryReading

    def run(agent, last):
        rows = np.flatnonzero(np.isfinite(agent._ground_x[:, agent._ground_x.shape[1] // 2]))
        outputs = iter([_out(agent, rows[-1], lead_x=5.0, lead_v=0.0, cells=24)] * 3 +
                       [EngineOutput(np.zeros((10, 2)), np.array([5.0, 0.0, 0.0]), 0.0, 0, keep=None)] * 2 +
                       [last(agent, rows)] * 40)
        agent.engine.step = lambda *a, **k: next(outputs)
        agent.follower.command = lambda *a, **k: Command(accel_mps2=1.0, steer_rad=0.0)
        latched = []
        for k in range(45):
            v = 1.0 if k < 5 else 0.0  # rolling when the lead is lost, then stopped by the latch
            odo = OdometryReading(t=0.05 * k, pose_odom=(0.0, 0.0, 0.0), speed_mps=v, yaw_rate_radps=0.0)
            agent.step(Observation(image=None, t_s=0.05 * k, odometry=odo))
            latched.append(agent._lost_close)
        return latched

    far = SupervisorConfig().standstill_far_gap_m
    small_far = lambda agent, rows: _out(agent, rows[0], lead_x=16.0, lead_v=3.0, cells=3)
    small_near = lambda agent, rows: _out(agent, rows[-1], lead_x=16.0, lead_v=3.0, cells=3)
    short = lambda agent, rows: _out(agent, rows[0], lead_x=far + 1.0, lead_v=3.0, cells=3)
    agent = _agent(tiny_config, lost_close_far_gap_m=far + 2.0)
    latched = run(agent, small_far)
    assert agent.last_output is not None and agent._geo_of[2] >= far + 2.0
    # latched while lost; opened once the small lead counts as seen (not while its mask still reads as
    # collapsing against the last second's median), and open from then on
    assert latched[4] and False in latched[5:25]
    assert not any(latched[latched.index(False, 5):])
    assert all(run(_agent(tiny_config), small_far)[4:])  # off by default: held
    assert all(run(_agent(tiny_config, lost_close_far_gap_m=far + 2.0), small_near)[4:])  # the range reads close
    assert all(run(_agent(tiny_config, lost_close_far_gap_m=far + 2.0), short)[4:])  # the network reads short


def test_a_lead_pulling_away_from_a_standing_car_is_not_latched_as_lost_when_its_mask_shrinks(tiny_config):
    from fisheye_follow.agents.base import Observation
    from fisheye_follow.sim.odometry import OdometryReading

    agent = _agent(tiny_config)
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2]
    rows = np.flatnonzero(np.isfinite(col))
    near = rows[-2]

    def drive(agent, outputs, v):
        agent.engine.step = lambda *a, **k: outputs.pop(0)
        agent.follower.command = lambda *a, **k: Command(accel_mps2=1.0, steer_rad=0.0)
        for _ in range(len(outputs)):
            agent.clock_s = getattr(agent, "clock_s", 0.0) + 0.05
            odo = OdometryReading(t=agent.clock_s, pose_odom=(0.0, 0.0, 0.0), speed_mps=v, yaw_rate_radps=0.0)
            agent.step(Observation(image=None, t_s=agent.clock_s, odometry=odo))

    # standing close behind the lead (a mask of 24 cells), which then pulls away: for a frame its
    # mask keeps 4 cells (below a quarter of its median), then it is seen whole farther ahead
    drive(agent, [_out(agent, near, lead_x=5.5, lead_v=0.0, cells=24) for _ in range(20)], v=0.0)
    assert agent.last_gap_m < SupervisorConfig().lost_close_gap_m
    drive(agent, [_out(agent, near, lead_x=5.5, lead_v=1.0, cells=4)], v=0.0)
    assert not agent._lost_close and agent.interventions["lead_lost"] == 0
    # the same shrink while the car still rolls towards the lead: under the bonnet, latched
    moving = _agent(tiny_config)
    drive(moving, [_out(moving, near, lead_x=5.5, lead_v=0.0, cells=24) for _ in range(20)], v=1.0)
    drive(moving, [_out(moving, near, lead_x=5.5, lead_v=0.0, cells=4)], v=1.0)
    assert moving._lost_close and moving.interventions["lead_lost"] == 1


def test_a_gap_estimate_that_jumps_away_is_capped_and_a_car_standing_close_waits_for_the_lead_to_move(tiny_config):
    sup = SupervisorConfig()
    agent = _agent(tiny_config)
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2]
    rows = np.flatnonzero(np.isfinite(col))
    gap_of = lambda r: col[r] - 3.6  # noqa: E731  (about the ego's front bumper)
    near = rows[-1]
    go = Command(accel_mps2=1.0, steer_rad=0.0)
    # standing 1-2 m behind the lead
    for k in range(5):
        agent._guard(go, _out(agent, near, lead_x=5.0, lead_v=0.0), v=0.0, t_s=0.05 * k)
    assert agent.last_gap_m < 2.5
    # the lead's base vanishes under the bonnet; the network now reads 12 m: not believed
    no_base = EngineOutput(np.zeros((10, 2)), np.array([12.0, 0.0, 0.0]), 2.0, 30, keep=None)
    cmd = agent._guard(go, no_base, v=0.0, t_s=0.3)
    assert agent.last_gap_m < 2.5 + sup.gap_growth_mps * 0.1 + 1e-9 and cmd.accel_mps2 < 0
    for k in range(7, 200):  # seconds later, still no base on the road: the car keeps standing
        cmd = agent._guard(go, no_base, v=0.0, t_s=0.05 * k)
    assert cmd.accel_mps2 < 0
    # the lead moves off: its base shows on the road beyond the standstill gap, and the car may go
    off = next(r for r in rows[::-1] if gap_of(r) > sup.standstill_gap_m + 0.5)
    assert gap_of(off) < sup.standstill_far_gap_m
    # a fragment of three cells up there is no lead whose base shows (measured: a lead 1.6 m ahead
    # kept 4-12 cells far up its body): the car keeps standing
    for k in range(5):
        cmd = agent._guard(go, _out(agent, off, lead_x=12.0, lead_v=2.0, cells=3), v=0.0, t_s=10.0 + 0.05 * k)
        assert agent._standing_close and cmd.accel_mps2 < 0
    cmd = agent._guard(go, _out(agent, off, lead_x=12.0, lead_v=2.0, cells=9), v=0.0, t_s=10.3)
    assert not agent._standing_close and cmd.accel_mps2 == 1.0


def test_the_standstill_latch_does_not_set_again_before_the_car_has_moved(tiny_config):
    """A lead pulling away from a car standing close behind it: once released, the gap estimate
    (capped to grow 1 m/s) still reads close for a while, and the car is still standing. Setting the
    latch again then held the car for good when the lead's mask got too small to release it."""
    agent = _agent(tiny_config)
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2]
    rows = np.flatnonzero(np.isfinite(col))
    gap_of = lambda r: col[r] - 3.6  # noqa: E731
    near = rows[-1]
    off = next(r for r in rows[::-1] if gap_of(r) > agent.sup.standstill_gap_m + 1.0)
    go = Command(accel_mps2=1.0, steer_rad=0.0)
    for k in range(5):  # standing close behind a stopped lead
        agent._guard(go, _out(agent, near, lead_x=5.0, lead_v=0.0), v=0.0, t_s=0.05 * k)
    assert agent._standing_close
    agent._guard(go, _out(agent, off, lead_x=9.0, lead_v=2.0, cells=9), v=0.0, t_s=0.3)  # it moves off
    assert not agent._standing_close
    # the mask of the lead driving away shrinks below a whole lead while the capped estimate still
    # reads closer than the standstill gap and the car has not started yet: no new latch
    gaps = []
    for k in range(7, 80):
        cmd = agent._guard(go, _out(agent, off, lead_x=9.0, lead_v=2.0, cells=3), v=0.1, t_s=0.05 * k)
        gaps.append(agent.last_gap_m)
        assert not agent._standing_close
    assert min(gaps) < agent.sup.standstill_gap_m
    assert cmd.accel_mps2 == 1.0  # once the estimate has grown past the gap limits, the plan drives
    # once it has driven and comes to rest close behind the lead again, the latch holds it again
    agent._guard(go, _out(agent, off, lead_x=9.0, lead_v=2.0, cells=9), v=2.0, t_s=2.0)
    for k in range(5):
        cmd = agent._guard(go, _out(agent, near, lead_x=5.0, lead_v=0.0), v=0.0, t_s=2.05 + 0.05 * k)
    assert agent._standing_close and cmd.accel_mps2 < 0


def test_a_car_standing_close_goes_once_every_estimate_puts_a_small_lead_far_ahead(tiny_config):
    """A false close reading (measured: a shadow lifted as the lead, 0.06 m) latched the car at a
    standstill; the lead drove on, its mask shrank to a few cells far up the image, and with only the
    base test the car stood for good while the network read 12.7 m. A big mask with no base on the
    road (a lead hiding its base under the bonnet) keeps it standing: the test above."""
    agent = _agent(tiny_config)
    sup = agent.sup
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2]
    rows = np.flatnonzero(np.isfinite(col))
    near, far = rows[-1], rows[0]
    assert col[far] - 3.6 > sup.standstill_far_gap_m
    go = Command(accel_mps2=1.0, steer_rad=0.0)
    for k in range(5):
        agent._guard(go, _out(agent, near, lead_x=5.0, lead_v=0.0), v=0.0, t_s=0.05 * k)
    assert agent._standing_close
    small = _out(agent, far, lead_x=12.7, lead_v=3.0, cells=3)
    start = agent.last_gap_m
    t, released = 0.3, None
    while t < 20.0 and released is None:
        cmd = agent._guard(go, small, v=0.0, t_s=t)
        if not agent._standing_close:
            released = t
            assert cmd.accel_mps2 == 1.0
        else:
            assert cmd.accel_mps2 < 0 and agent.last_gap_m < sup.standstill_far_gap_m
        t += 0.05
    # it waits until the capped estimate has grown to the far gap, then lets the plan drive
    assert released is not None
    assert released >= 0.2 + (sup.standstill_far_gap_m - start) / sup.gap_growth_mps - 0.1
    # the network alone reading far is not enough while the geometric range still reads close
    held = _agent(tiny_config)
    for k in range(5):
        held._guard(go, _out(held, near, lead_x=5.0, lead_v=0.0), v=0.0, t_s=0.05 * k)
    for k in range(6, 400):
        cmd = held._guard(go, _out(held, near, lead_x=12.7, lead_v=3.0, cells=3), v=0.0, t_s=0.05 * k)
    assert held._standing_close and cmd.accel_mps2 < 0


def test_stray_mask_cells_do_not_set_the_geometric_range(tiny_config):
    """A stray kept cell at the lens's far side meets the road behind the car (measured: a gap of
    -24 m that stopped the car before a right-angle turn); a small second blob is not the lead either."""
    agent = _agent(tiny_config)
    gx = agent._ground_x
    mid = gx.shape[1] // 2
    col = gx[:, mid]
    rows = np.flatnonzero(np.isfinite(col) & (col - 3.6 > 3.0) & (col - 3.6 < 7.0))
    lead_row = rows[0]
    keep = np.zeros(gx.shape, bool)
    keep[lead_row - 2:lead_row + 1, mid - 3:mid + 4] = True  # the lead: a 3 x 7 blob
    clean = agent._geometric_gap(EngineOutput(np.zeros((10, 2)), np.array([9.0, 0, 0]), 4.0, int(keep.sum()),
                                              keep=keep.copy()), 0.0)
    assert abs(clean - (col[lead_row] - 3.6)) < 0.5
    behind = np.argwhere(np.isfinite(gx) & (gx < 0.0))
    assert behind.size  # the 216-degree lens does see the road behind the camera
    stray = keep.copy()
    stray[tuple(behind[0])] = True
    r, c = rows[-1] + 3, mid + 12  # a 2-cell blob on the road nearer than the lead
    assert np.isfinite(gx[r, c]) and gx[r, c] - 3.6 < clean - 0.5
    stray[r, c:c + 2] = True
    got = agent._geometric_gap(EngineOutput(np.zeros((10, 2)), np.array([9.0, 0, 0]), 4.0, int(stray.sum()),
                                            keep=stray), 0.05)
    assert got == clean


def test_the_finer_range_puts_a_lower_edge_between_two_feature_rows(tiny_config):
    """With ``range_substride`` the range comes from the mask logits upsampled: a lead whose logits
    are high on one row and a little below the threshold on the row under it has its lowest edge
    between the two rows, nearer than the row it was kept on, farther than the row under it."""
    agent = _agent(tiny_config, range_substride=2)
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2]
    row = np.flatnonzero(np.isfinite(col) & (col - 3.6 > 3.0))[-1]  # the nearest row at least 3 m out
    out = _out(agent, row, cells=3)
    logits = np.full(out.keep.shape, -4.0, np.float32)
    logits[out.keep] = 4.0
    mid = out.keep.shape[1] // 2
    logits[row + 1, mid - 1:mid + 2] = -0.5  # just below the threshold (logit 0)
    coarse = agent._geometric_gap(out, 0.0)
    fine = agent._geometric_gap(EngineOutput(out.waypoints, out.lead_pose, 4.0, 3, keep=out.keep,
                                             mask_logits=logits), 0.05)
    assert coarse == pytest.approx(col[row] - 3.6, abs=0.05)
    assert col[row + 1] - 3.6 < fine < coarse - 0.1
    assert agent._ground_x_fine.shape == (2 * out.keep.shape[0], 2 * out.keep.shape[1])


def test_the_upsampled_mask_of_a_single_cell_is_its_own_pixels_and_stays_near_the_kept_cells():
    from fisheye_follow.agents.mask_range import upsampled_mask

    keep = np.zeros((4, 5), bool)
    keep[1, 2] = True
    logits = np.where(keep, 3.0, -3.0).astype(np.float32)
    fine = upsampled_mask(logits, keep, (8, 10), 0.5)
    want = np.zeros((8, 10), bool)
    want[2:4, 4:6] = True
    assert np.array_equal(fine, want)
    # high logits far from every kept cell (outside the lens, say) are not part of the mask
    logits[3, 0] = 3.0
    assert np.array_equal(upsampled_mask(logits, keep, (8, 10), 0.5), want)


def test_a_rate_weighted_by_row_spacing_does_not_read_a_jump_from_a_far_row_as_speed(tiny_config):
    """A lead read on a far row (spanning metres of road) for 0.5 s, then on a near row: the plain
    line fit reads metres per second of closing, the fit weighted by one over each row's spacing far
    less, and a steady lead on the near row reads no rate either way."""
    from fisheye_follow.agents.mask_range import row_step

    def rate(weighted, seq):
        agent = _agent(tiny_config, range_rate_weighted=weighted)
        for i, r in enumerate(seq):
            agent._geometric_gap(_out(agent, r), 0.05 * i)
        return agent._range_rate

    agent = _agent(tiny_config)
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2] - 3.6
    rows = np.flatnonzero(np.isfinite(col))
    far, near = rows[0], rows[1]
    mid = agent._ground_x.shape[1] // 2
    step = {r: row_step(agent._ground_x, (r, mid)) for r in (far, near)}
    assert step[far] > 2 * step[near] and step[near] > 1.0
    assert step[near] == pytest.approx(col[far] - col[near]) and row_step(agent._ground_x, (0, mid)) == np.inf
    seq = [far] * 10 + [near] * 6
    assert rate(False, seq) < -5.0
    assert rate(False, seq) < 2 * rate(True, seq) < 0.0
    assert rate(True, [near] * 16) == pytest.approx(0.0, abs=1e-9)


def test_a_rate_fitted_to_near_readings_only_reads_no_speed_from_a_jump_off_a_far_row(tiny_config):
    """With ``range_rate_near_only`` a reading at or beyond ``geometric_max_m`` empties the rate's window:
    the jump from the far row to the near one is no closing, and a lead closing on near rows is."""
    probe = _agent(tiny_config)
    col = probe._ground_x[:, probe._ground_x.shape[1] // 2] - 3.6
    rows = np.flatnonzero(np.isfinite(col))
    far, near, nearer = rows[0], rows[1], rows[2]
    limit = 0.5 * (col[far] + col[near])  # the far row beyond it, the near ones within

    def rate(near_only, seq):
        agent = _agent(tiny_config, range_rate_near_only=near_only, geometric_max_m=limit)
        for i, r in enumerate(seq):
            agent._geometric_gap(_out(agent, r), 0.05 * i)
        return agent._range_rate

    jump = [far] * 10 + [near] * 12
    assert rate(False, jump) < -3.0
    assert rate(True, jump) == pytest.approx(0.0, abs=1e-9)
    closing = [near] * 10 + [nearer] * 10  # a real approach on rows within the limit
    assert rate(False, closing) < -1.0 and rate(True, closing) == pytest.approx(rate(False, closing))


def test_a_geometric_range_far_nearer_than_the_network_lead_is_left_out_when_asked(tiny_config):
    cruise = Command(accel_mps2=0.5, steer_rad=0.0)

    def last_cmd(fraction):
        agent = _agent(tiny_config, geometric_agree_fraction=fraction)
        rows = np.flatnonzero(np.isfinite(agent._ground_x[:, agent._ground_x.shape[1] // 2]))
        for k in range(10):  # the lead far ahead, the network and the geometric range agree
            agent._guard(cruise, _out(agent, rows[0], lead_x=12.0), v=4.0, t_s=0.05 * k)
        # a blob at the bottom of the image (a pedestrian beside the car) while the network still
        # sees its lead 12 m ahead
        cmd = agent._guard(cruise, _out(agent, rows[-1], lead_x=12.0), v=4.0, t_s=0.5)
        return agent, cmd

    agent, cmd = last_cmd(0.5)
    assert cmd.accel_mps2 == 0.5 and agent.last_gap_m > 7.0  # the network's gap
    agent, cmd = last_cmd(0.0)  # the default: the geometric range wins, and the car brakes
    assert cmd.accel_mps2 <= -1.0 and agent.last_gap_m < 2.0
    # a share below the two's ratio keeps the geometric range
    ratio = agent._geo_of[2] / straight_gap_m(12.0, 0.0)
    assert 0.0 < ratio < 0.5
    agent, _ = last_cmd(0.9 * ratio)
    assert agent.last_gap_m < 2.0
    agent, _ = last_cmd(1.1 * ratio)
    assert agent.last_gap_m > 7.0


def test_a_geometric_range_that_closes_in_step_by_step_is_kept_while_the_network_reads_far(tiny_config):
    # the shipped network read a lead 1-3 m ahead as 6-8 m: the range that shrank to it row by row
    # must stay in use, since each reading agrees with the gap used a step before
    agent = _agent(tiny_config, geometric_agree_fraction=0.5)
    col = agent._ground_x[:, agent._ground_x.shape[1] // 2]
    rows = [r for r in np.flatnonzero(np.isfinite(col)) if 0.8 < col[r] - 3.6 < 6.5]  # far to near
    assert len(rows) >= 3
    cruise = Command(accel_mps2=0.5, steer_rad=0.0)
    seq = [r for r in rows for _ in range(3)]
    for i, r in enumerate(seq):
        agent._guard(cruise, _out(agent, r, lead_x=11.0), v=2.0, t_s=0.05 * i)
        assert agent.last_gap_m == pytest.approx(agent._geo_of[2], abs=1e-9)
    assert agent.last_gap_m < 0.5 * straight_gap_m(11.0, 0.0)  # the network reads it twice as far


def _at_gap(gap_m, lead_v, lead_y_m=0.0):
    """The network's lead this bumper gap ahead (straight ahead unless ``lead_y_m`` says how far to the
    side) at this speed (no mask cells to range on)."""
    from fisheye_follow.protocol import EGO_CAR, LEAD_CAR

    x = gap_m + LEAD_CAR.rear_overhang_m + EGO_CAR.front_bumper_x_m
    return EngineOutput(np.zeros((10, 2)), np.array([x, lead_y_m, 0.0]), lead_v, 1)


def test_a_lead_whose_speed_falls_fast_is_stopped_behind_with_the_margin(tiny_config):
    gap, v, decel = 6.0, 5.0, 3.0
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)
    for on in (True, False):
        agent = _agent(tiny_config, lead_brake_mps2=1.5 if on else 0.0)
        agent._ground_x = None
        for k in range(9):  # the network's lead speed falls at 3 m/s^2 while its gap reads steady
            lead_v = v - decel * 0.05 * k
            cmd = agent._guard(cruise, _at_gap(gap, lead_v), v=v, t_s=0.05 * k)
        margin = agent.sup.lead_stop_margin_m
        stop = -v * v / (2 * (gap + lead_v * lead_v / (2 * decel) - margin))
        if on:
            assert stop < -1.0 and abs(cmd.accel_mps2 - stop) < 0.05  # the fitted rate is the 3 m/s^2
        else:
            assert cmd.accel_mps2 > stop + 1.0  # the TTC rules alone brake far less
    # a lead at a steady speed is not braked for
    agent = _agent(tiny_config, lead_brake_mps2=1.5)
    agent._ground_x = None
    for k in range(9):
        cmd = agent._guard(cruise, _at_gap(gap, v), v=v, t_s=0.05 * k)
    assert cmd.accel_mps2 == 0.0


def test_a_lead_speed_fall_must_last_the_hold_before_the_car_stops_behind_it(tiny_config):
    gap, v, decel, hold = 6.0, 5.0, 3.0, 0.15
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)

    def accels(hold_s, speeds):
        agent = _agent(tiny_config, lead_brake_mps2=1.5, lead_brake_hold_s=hold_s)
        agent._ground_x = None
        return [agent._guard(cruise, _at_gap(gap, s), v=v, t_s=0.05 * k).accel_mps2 for k, s in enumerate(speeds)]

    # a sustained fall at 3 m/s^2 after a steady second: braked for from the step the hold is over
    speeds = [v] * 20 + [v - decel * 0.05 * k for k in range(1, 15)]
    at_once, held = accels(0.0, speeds), accels(hold, speeds)
    first, steps = next(k for k, a in enumerate(at_once) if a < 0), round(hold / 0.05)
    assert all(a == 0.0 for a in at_once[:first]) and all(a < -1.0 for a in at_once[first:])
    assert all(a == 0.0 for a in held[:first + steps]) and all(a < -1.0 for a in held[first + steps:])
    # a dip of the network's speed that fires the line for fewer steps than the hold is not braked for
    dip = [v] * 20 + [v - 0.5, v - 1.0, v - 1.0, v - 0.5] + [v] * 10
    assert min(accels(0.0, dip)) < -1.0
    assert all(a == 0.0 for a in accels(hold, dip))


def test_a_lead_that_brakes_harder_than_the_hard_limit_is_stopped_behind_without_the_hold(tiny_config):
    gap, v, hold = 6.0, 5.0, 0.15
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)

    def first_brake(decel, hard_mps2):
        agent = _agent(tiny_config, lead_brake_mps2=1.5, lead_brake_hold_s=hold, lead_hard_brake_mps2=hard_mps2)
        agent._ground_x = None
        speeds = [v] * 20 + [max(v - decel * 0.05 * k, 0.0) for k in range(1, 30)]
        accels, urgent = [], []
        for k, s in enumerate(speeds):
            accels.append(agent._guard(cruise, _at_gap(gap, s), v=v, t_s=0.05 * k).accel_mps2)
            urgent.append(agent._urgent)
        first = next(k for k, a in enumerate(accels) if a < -1.0)
        assert urgent[first] is (hard_mps2 > 0 and decel > hard_mps2)  # (comfort_jerk_mps3 brakes it at once)
        return first

    # at 5 m/s^2 the line passes -3 a step or two after -1.5: the brake comes before the hold is over
    assert first_brake(5.0, 3.0) < first_brake(5.0, 0.0)
    assert first_brake(5.0, 0.0) - first_brake(5.0, 3.0) < round(hold / 0.05)
    # at 2.5 m/s^2 the line never falls below -3: the hold as before
    assert first_brake(2.5, 3.0) == first_brake(2.5, 0.0)


def test_the_hard_brake_test_asks_for_a_closing_gap_when_told(tiny_config):
    v, hold = 5.0, 0.15
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)

    def first_brake(gap_rate_mps, closing_mps):
        agent = _agent(tiny_config, lead_brake_mps2=1.5, lead_brake_hold_s=hold, lead_hard_brake_mps2=3.0,
                       lead_hard_brake_closing_mps=closing_mps)
        agent._ground_x = None
        for k in range(49):  # the speed falls at 5 m/s^2 after a steady second, the gap at this rate after it
            t = 0.05 * k
            gap = 8.0 + gap_rate_mps * max(t - 1.0, 0.0)
            speed = max(v - 5.0 * max(t - 1.0, 0.0), 0.0)
            if agent._guard(cruise, _at_gap(gap, speed), v=v, t_s=t).accel_mps2 < -1.0:
                return k, agent._urgent

    at_once, urgent = first_brake(0.0, 0.0)
    assert urgent  # the hard test alone: at once
    held, urgent = first_brake(0.0, 0.5)  # the gap holds: a misread speed, braked for only after the hold
    assert held > at_once and not urgent
    closing, urgent = first_brake(-3.0, 0.5)  # the gap shrinks too: at once
    assert urgent and closing < held


def test_the_hard_brake_test_asks_for_a_steady_lead_when_told(tiny_config):
    v, hold = 5.0, 0.15
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)

    def first_brake(jumps, steady_only):
        """(step, urgent) of the first brake: a steady second, then the speed falls at 5 m/s^2; with
        ``jumps`` the network's lead also jumps 0.8 m sideways every other step from then on."""
        agent = _agent(tiny_config, lead_brake_mps2=1.5, lead_brake_hold_s=hold, lead_hard_brake_mps2=3.0,
                       lead_steady_lateral_m=0.3, lead_hard_brake_steady=steady_only)
        agent._ground_x = None
        for k in range(49):
            t = 0.05 * k
            after = max(t - 1.0, 0.0)
            y = 0.8 * (k % 2) if jumps and after > 0 else 0.0
            if agent._guard(cruise, _at_gap(8.0, max(v - 5.0 * after, 0.0), y), v=v, t_s=t).accel_mps2 < -1.0:
                return k, agent._urgent

    at_once, urgent = first_brake(jumps=False, steady_only=True)
    assert urgent  # a lead that holds still: at once, as without the field
    assert first_brake(jumps=False, steady_only=False) == (at_once, True)
    assert first_brake(jumps=True, steady_only=False) == (at_once, True)  # (without it the jumps do not matter)
    held, urgent = first_brake(jumps=True, steady_only=True)  # one that jumps sideways: only after the hold
    assert held > at_once and not urgent


def test_a_falling_lead_whose_mask_grows_fast_is_braked_for_without_the_hold(tiny_config):
    v, hold = 5.0, 0.15
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)

    def run(loom_per_s, falls=True, grows=True):
        """(accels, urgent) per step: a steady second, then the network's speed falls at 2.5 m/s^2 (never
        past the hard limit's 3) and the gap closes at 2 m/s, the mask growing as a lead that near does."""
        agent = _agent(tiny_config, lead_brake_mps2=1.5, lead_brake_hold_s=hold, lead_hard_brake_mps2=3.0,
                       lead_hard_brake_closing_mps=0.5, lead_loom_per_s=loom_per_s)
        agent._ground_x = None
        accels, urgent = [], []
        for k in range(40):
            t = 0.05 * k
            after = max(t - 1.0, 0.0)
            gap = 8.0 - 2.0 * after
            speed = max(v - 2.5 * after, 0.0) if falls else v
            cells = round(40 * (8.0 / gap) ** 2) if grows else 40
            out = _at_gap(gap, speed)
            out = EngineOutput(out.waypoints, out.lead_pose, out.lead_speed_mps, cells)
            accels.append(agent._guard(cruise, out, v=v, t_s=t).accel_mps2)
            urgent.append(agent._urgent)
        return accels, urgent

    def first(accels):
        return next(k for k, a in enumerate(accels) if a < -1.0)

    held, urgent_held = run(0.0)
    loomed, urgent_loomed = run(0.3)
    assert first(loomed) < first(held) and urgent_loomed[first(loomed)] and not urgent_held[first(held)]
    # the growth only waives the hold: a lead that does not fall is braked for as without it ...
    assert run(0.3, falls=False) == run(0.0, falls=False)
    # ... and a falling lead whose mask holds still waits for the hold
    assert run(0.3, grows=False) == run(0.0, grows=False)
    # the slope is the looming rate, 2 x the closing speed over the gap: 0 while the gap holds, 4 / 7.4
    # per s at 1.5 s (its window 1.1-1.5 s, where the gap closes from 7.8 to 7.0 m); the trace records it
    agent = _agent(tiny_config, lead_loom_per_s=0.3)
    agent._ground_x = None
    for k in range(31):
        t = 0.05 * k
        gap = 8.0 - 2.0 * max(t - 1.0, 0.0)
        out = _at_gap(gap, v)
        agent._guard(cruise, EngineOutput(out.waypoints, out.lead_pose, v, round(40 * (8.0 / gap) ** 2)), v=v, t_s=t)
        if k == 20:
            assert agent._mask_growth == pytest.approx(0.0, abs=1e-9)
    assert agent._mask_growth == pytest.approx(4.0 / 7.4, abs=0.05)
    assert agent.supervisor_state()["mask_growth_per_s"] == agent._mask_growth


def test_while_the_velocity_head_warms_up_the_lead_is_taken_as_fast_as_the_car(tiny_config):
    from dataclasses import replace

    gap, v = 6.0, 5.0
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)
    for warmup in (True, False):
        agent = _agent(tiny_config, speed_warmup=warmup)
        agent._ground_x = None
        k = agent.engine.k_velocity
        # the first frames: the head compares frames 0..k-1 apart and reads the lead 5 m/s a share of it
        first = [agent._guard(cruise, replace(_at_gap(gap, v * n / k), velocity_frames=n), v=v, t_s=0.05 * n)
                 for n in range(k)]
        if warmup:
            assert all(c.accel_mps2 == 0.0 for c in first)
        else:
            assert first[0].accel_mps2 < -1.0  # read standing 6 m ahead at 5 m/s: a time-to-collision of 1.2 s
    # once the pair spans the interval, a lead that reads standing is braked for
    agent = _agent(tiny_config, speed_warmup=True)
    agent._ground_x = None
    k = agent.engine.k_velocity
    assert agent._guard(cruise, replace(_at_gap(gap, 0.0), velocity_frames=k), v=v, t_s=0.0).accel_mps2 < -1.0


def test_a_lead_that_slows_gently_for_long_is_stopped_behind_on_the_longer_line(tiny_config):
    gap, v, decel = 6.0, 5.0, 1.2  # the route's stops: gentler than lead_brake_mps2 over its short line
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)

    def accels(slowing_mps2, speeds):
        agent = _agent(tiny_config, lead_brake_mps2=2.0, lead_slowing_mps2=slowing_mps2, lead_slowing_window_s=1.0)
        agent._ground_x = None
        return agent, [agent._guard(cruise, _at_gap(gap, s), v=v, t_s=0.05 * k).accel_mps2
                       for k, s in enumerate(speeds)]

    speeds = [v] * 20 + [v - decel * 0.05 * k for k in range(1, 31)]
    _, off = accels(0.0, speeds)
    agent, on = accels(0.8, speeds)
    lead_v = speeds[-1]
    stop = -v * v / (2 * (gap + lead_v * lead_v / (2 * decel) - agent.sup.lead_stop_margin_m))
    assert stop < -1.0 and on[-1] == pytest.approx(stop, abs=0.05)  # on the fitted 1.2 m/s^2
    assert min(off) > stop + 1.0  # the short line never fires: the time-to-collision rules alone brake less
    assert all(a == 0.0 for a in on[:20] + off[:20])
    # a lead at a steady speed whose network speed scatters by 0.5 m/s is not braked for
    rng = np.random.default_rng(0)
    _, steady = accels(0.8, list(v + rng.uniform(-0.25, 0.25, 60)))
    assert all(a == 0.0 for a in steady)


def test_the_policy_blend_replaces_a_share_of_the_plan_by_the_gap_law_on_the_gap_and_its_rate(tiny_config):
    from fisheye_follow.control.longitudinal import gap_policy_accel
    from fisheye_follow.protocol import FOLLOWING_POLICY

    v, plan = 4.0, 0.2
    cruise = Command(accel_mps2=plan, steer_rad=0.0)
    want = FOLLOWING_POLICY.desired_gap_m(v)
    for shrink_mps in (0.0, 0.5):
        agent = _agent(tiny_config, policy_blend=0.5)
        agent._ground_x = None
        gaps = [want + 1.5 - shrink_mps * 0.05 * k for k in range(21)]
        for k, g in enumerate(gaps):  # the network's own lead speed reads 2 m/s fast: not the one used
            cmd = agent._guard(cruise, _at_gap(g, v + 2.0), v=v, t_s=0.05 * k)
        recent = [g for k, g in enumerate(gaps) if 0.05 * (20 - k) < agent.sup.estimate_window_s]
        law, _ = gap_policy_accel(float(np.mean(recent)), v, v - shrink_mps, 0.0)
        assert abs(cmd.accel_mps2 - (plan + 0.5 * (law - plan))) < 1e-6, shrink_mps
        assert (cmd.accel_mps2 > plan) == (shrink_mps == 0.0)  # a gap 1.5 m long and steady: close in


def test_the_blend_mixes_the_two_lead_speeds_and_pulling_away_takes_the_faster(tiny_config):
    from fisheye_follow.control.longitudinal import gap_policy_accel

    agent = _agent(tiny_config, policy_blend=1.0, pull_away_below_mps=2.0)
    agent._held = True  # the standstill hold has held the car

    def law(gap_m, v, lead_v):
        return gap_policy_accel(gap_m, v, lead_v, 0.0)[0]

    # standing, the network reads the lead pulling away at 0.8 m/s while its gap has hardly grown yet
    assert agent._blend_policy(0.0, 3.95, 0.8, 0.0, 0.1) == pytest.approx(law(3.95, 0.0, 0.8))
    assert law(3.95, 0.0, 0.8) > 0.5 > law(3.95, 0.0, 0.1)
    assert agent._blend_policy(0.0, 3.95, 0.8, 0.0, 1.2) == pytest.approx(law(3.95, 0.0, 1.2))  # the gap's
    assert agent._blend_policy(0.0, 6.0, 5.0, 3.0, 0.1) == pytest.approx(law(6.0, 3.0, 3.1))  # above: the gap's
    off = _agent(tiny_config, policy_blend=1.0)
    assert off._blend_policy(0.0, 3.95, 0.8, 0.0, 0.1) == pytest.approx(law(3.95, 0.0, 0.1))
    agent._held = False  # rolling into a stop, before the hold: the network's lagging speed is not taken
    assert agent._blend_policy(0.0, 3.95, 0.8, 0.2, 0.1) == pytest.approx(law(3.95, 0.2, 0.3))
    # a share of the network's own speed: the mix of the two
    mixed = _agent(tiny_config, policy_blend=1.0, blend_net_speed_share=0.25)
    assert mixed._blend_policy(0.0, 6.0, 5.0, 3.0, 0.2) == pytest.approx(law(6.0, 3.0, 0.75 * 3.2 + 0.25 * 5.0))


def test_the_calibrated_network_gap_is_the_one_the_rules_use(tiny_config):
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)
    for scale, offset in ((1.0, 0.0), (0.93, 0.08), (1.0, -0.4)):
        agent = _agent(tiny_config, net_gap_scale=scale, net_gap_offset_m=offset)
        agent._ground_x = None
        agent._guard(cruise, _at_gap(6.0, 5.0), v=5.0, t_s=0.0)
        assert agent.last_gap_m == pytest.approx(offset + scale * 6.0)
    # read 0.4 m nearer, a lead at 2.3 m is inside the 2 m gap limit (closing or not), and braked for
    raw = _agent(tiny_config)
    raw._ground_x = None
    near = _agent(tiny_config, net_gap_offset_m=-0.4)
    near._ground_x = None
    assert raw._guard(cruise, _at_gap(2.3, 1.0), v=1.0).accel_mps2 > -0.5
    assert near._guard(cruise, _at_gap(2.3, 1.0), v=1.0).accel_mps2 <= -1.0


def test_on_the_trail_the_network_distance_is_stretched_by_the_arc_over_the_chord(tiny_config):
    r, turn = 10.0, 2 * np.pi / 3  # the lead drove a third of a left circle from the standing car

    def stretch(phi_end, **sup):
        agent = _agent(tiny_config, **{"trail_blend": 1.0, "gap_on_trail": True, **sup})
        for k, phi in enumerate(np.linspace(0.0, phi_end, 60)):
            agent._trail.add(0.05 * k, (0.0, 0.0, 0.0), (r * np.sin(phi), r * (1 - np.cos(phi))))
        return agent._stretch_on_trail(agent._recent_trail((0.0, 0.0, 0.0)))

    assert stretch(turn) == pytest.approx(turn / (2 * np.sin(turn / 2)), rel=0.02)  # 1.21 (smoothing cuts in)
    assert stretch(turn, max_trail_stretch=1.1) == 1.1
    assert stretch(turn, gap_on_trail=False) == 1.0
    assert stretch(0.01) == pytest.approx(1.0, abs=1e-4)  # nearly straight
    # the stretched distance is the network's gap the rules use
    agent = _agent(tiny_config)
    agent._ground_x = None
    agent._trail_stretch = 1.2
    agent._guard(Command(0.0, 0.0), _at_gap(6.0, 5.0), v=5.0, t_s=0.0)
    from fisheye_follow.protocol import EGO_CAR, LEAD_CAR

    axle_m = 6.0 + LEAD_CAR.rear_overhang_m + EGO_CAR.front_bumper_x_m
    assert agent.last_gap_m == pytest.approx(1.2 * axle_m - LEAD_CAR.rear_overhang_m - EGO_CAR.front_bumper_x_m)


def test_braking_into_a_stop_is_tapered_where_the_gap_leaves_room_for_it(tiny_config):
    import math

    agent = _agent(tiny_config, stop_taper_per_s=2.0, stop_taper_floor_mps2=0.3, stop_taper_room_m=1.0)
    hard = Command(accel_mps2=-3.5, steer_rad=0.1)

    def comfort(v, gap_m):
        agent.last_gap_m = gap_m
        return agent._comfort(hard, v)

    assert comfort(1.0, 3.0) == Command(accel_mps2=-2.3, steer_rad=0.1)  # 0.3 + 2 * 1 m/s
    assert comfort(0.2, 3.0).accel_mps2 == pytest.approx(-0.7)
    assert comfort(2.0, 3.0) == hard  # the taper (-4.3) is harder than asked: as asked
    # braking on the taper from 1 m/s takes 0.35 m to rest: a gap of 1.3 m is too little for the room
    to_rest = 1.0 / 2.0 - 0.3 / 4.0 * math.log1p(2.0 / 0.3)
    assert to_rest == pytest.approx(0.347, abs=1e-3)
    assert comfort(1.0, 1.0 + to_rest + 0.01).accel_mps2 == pytest.approx(-2.3)
    assert comfort(1.0, 1.0 + to_rest - 0.01) == hard
    assert comfort(0.0, 3.0) == hard  # at rest: the brake holds as asked


def test_the_jerk_bounded_taper_brakes_on_its_curve_and_no_limit_holds_its_release_back(tiny_config):
    import math

    jerk, floor = 2.0, 0.3
    agent = _agent(tiny_config, stop_taper_jerk_mps3=jerk, stop_taper_floor_mps2=floor, stop_taper_room_m=1.0,
                   stop_taper_ahead_s=0.2, comfort_jerk_mps3=2.4, start_rise_mps3=2.4, start_rise_below_mps=2.0)
    # its distance to rest against a fine integration of dv/dt = -sqrt(f^2 + 2 J v) from 1.5 m/s
    v, x, dt = 1.5, 0.0, 1e-5
    while v > 0:
        x += v * dt
        v -= math.sqrt(floor * floor + 2 * jerk * v) * dt
    braking, to_rest = agent._stop_taper(1.5, 1.5)
    assert braking == pytest.approx(math.sqrt(0.09 + 6.0)) and to_rest == pytest.approx(x, rel=1e-3)
    assert agent._stop_taper(1.5, 0.5)[0] == pytest.approx(math.sqrt(0.09 + 2.0))  # (read at the speed ahead)
    assert agent._stop_taper(1.5, 0.5)[1] == to_rest
    hard = Command(accel_mps2=-3.0, steer_rad=0.1)
    agent._guard_dt, agent.last_gap_m = 0.05, 3.0

    def comfort(v, before_mps2, urgent=False):
        agent.last_cmd, agent._urgent = Command(before_mps2, 0.0), urgent
        return agent._comfort(hard, v).accel_mps2

    # moving at 1 m/s after -2.5 m/s^2: the curve at 1 - 0.2 * 2.5 = 0.5 m/s, a release of 0.95 m/s^2 in a
    # step that neither the comfort limit (0.12) nor the rise limit (0.12) holds back, urgent or not
    assert comfort(1.0, -2.5) == pytest.approx(-math.sqrt(0.09 + 2.0))
    assert comfort(1.0, -2.5, urgent=True) == pytest.approx(-math.sqrt(0.09 + 2.0))
    assert comfort(0.4, -1.0) == pytest.approx(-math.sqrt(0.09 + 0.8))  # (0.4 - 0.2 = 0.2 m/s ahead)
    assert comfort(0.1, -1.0) == pytest.approx(-floor)  # at rest ahead: the floor
    assert comfort(1.0, -2.5) == pytest.approx(-math.sqrt(0.09 + 2.0))
    agent.last_gap_m = 1.0 + to_rest - 0.01  # no room for the taper from 1.5 m/s: limited as asked
    assert comfort(1.5, -2.5) == pytest.approx(-2.62)
    # the rise limit counts from the brake while the car rolls (above 0.05 m/s), not from 0
    agent.last_gap_m = 3.0
    agent.last_cmd = Command(-1.0, 0.0)
    assert agent._comfort(Command(0.9, 0.0), 0.1).accel_mps2 == pytest.approx(-0.88)
    assert agent._comfort(Command(0.9, 0.0), 0.0).accel_mps2 == pytest.approx(0.12)


def test_pulling_away_the_command_rises_at_most_the_limit_from_zero(tiny_config):
    agent = _agent(tiny_config, start_rise_mps3=2.5, start_rise_below_mps=2.0)
    agent._guard_dt, agent.last_cmd = 0.05, Command(accel_mps2=-1.0, steer_rad=0.0)
    go = Command(accel_mps2=0.9, steer_rad=0.0)
    assert agent._comfort(go, 0.0).accel_mps2 == pytest.approx(0.125)  # at rest: from 0, not from -1
    assert agent._comfort(go, 1.0).accel_mps2 == pytest.approx(-0.875)  # rolling: from the brake
    assert agent._comfort(go, 2.5) == go  # above the speed: as asked
    assert agent._comfort(Command(-2.0, 0.0), 0.0).accel_mps2 == -2.0  # braking harder: never held back
    agent._guard_dt = None  # the first step
    assert agent._comfort(go, 0.0) == go


def test_a_moving_car_s_command_changes_at_most_the_comfort_jerk_unless_braking_is_urgent(tiny_config):
    agent = _agent(tiny_config, comfort_jerk_mps3=2.4)
    agent._guard_dt, agent.last_cmd = 0.05, Command(accel_mps2=-1.0, steer_rad=0.0)
    brake, go = Command(accel_mps2=-3.0, steer_rad=0.1), Command(accel_mps2=1.0, steer_rad=0.1)
    assert agent._comfort(brake, 5.0) == Command(accel_mps2=pytest.approx(-1.12), steer_rad=0.1)
    assert agent._comfort(go, 5.0).accel_mps2 == pytest.approx(-0.88)
    assert agent._comfort(Command(-1.05, 0.1), 5.0).accel_mps2 == -1.05  # within the step: as asked
    agent._urgent = True  # the gap, the time-to-collision or a braking lead: braked at once ...
    assert agent._comfort(brake, 5.0) == brake
    assert agent._comfort(go, 5.0).accel_mps2 == pytest.approx(-0.88)  # ... a rise still limited ...
    agent._urgent = False
    assert agent._comfort(go, 5.0) == go  # ... and the step after, as asked (a blip is not released slowly)
    assert agent._comfort(brake, 5.0).accel_mps2 == pytest.approx(-1.12)  # then limited again
    assert agent._comfort(brake, 0.0) == brake  # at rest the command moves nothing
    agent._guard_dt = None  # the first step
    assert agent._comfort(brake, 5.0) == brake
    # through the rules: a lead 1.5 m ahead (below min_gap_m) is braked for at once, one 3 m ahead (below
    # the headway floor, a time-to-collision of 3 s) on the limit
    for gap_m, urgent in ((1.5, True), (3.0, False)):
        agent = _agent(tiny_config, comfort_jerk_mps3=2.4)
        agent._ground_x = None
        agent.last_cmd = Command(0.0, 0.0)
        agent._guard(Command(0.0, 0.0), _at_gap(gap_m + 0.05, 4.0), v=5.0, t_s=0.0)
        a = agent._comfort(agent._guard(Command(0.0, 0.0), _at_gap(gap_m, 4.0), v=5.0, t_s=0.05), 5.0).accel_mps2
        assert agent._urgent is urgent
        assert (a < -1.0) if urgent else (a == pytest.approx(-0.12))


def test_a_brake_a_rule_set_is_released_at_the_release_rate_until_the_command_is_back_on_the_asked(tiny_config):
    agent = _agent(tiny_config, comfort_jerk_mps3=2.4, comfort_release_mps3=10.0)
    agent._guard_dt = 0.05
    go = Command(accel_mps2=1.0, steer_rad=0.0)

    def comfort(asked_mps2, before_mps2, braked=False):
        agent.last_cmd, agent._braked = Command(before_mps2, 0.0), braked
        return agent._comfort(Command(asked_mps2, 0.0), 5.0).accel_mps2

    assert comfort(1.0, -3.0) == pytest.approx(-2.88)  # no rule braked yet: the comfort limit
    assert comfort(-3.0, -3.0, braked=True) == -3.0  # a rule brakes ...
    assert comfort(1.0, -3.0) == pytest.approx(-2.5)  # ... then the brake is released at 10 m/s^3 ...
    assert comfort(1.0, -2.5) == pytest.approx(-2.0)  # ... step after step ...
    assert comfort(-1.9, -2.0) == -1.9  # ... until the command is as asked ...
    assert comfort(1.0, -1.9) == pytest.approx(-1.78)  # ... and then the comfort limit again
    assert comfort(-3.0, -3.0, braked=True) == -3.0
    assert comfort(-4.0, -3.0) == pytest.approx(-3.12)  # asked to brake harder: the comfort limit, and the
    assert comfort(1.0, -3.12) == pytest.approx(-3.0)  # release is over
    agent._urgent = True  # a brake set at once is released so too
    assert comfort(-7.0, -3.0) == -7.0
    agent._urgent = False
    assert comfort(-2.0, -7.0) == -2.0  # (the step after: as asked)
    assert comfort(1.0, -2.0) == pytest.approx(-1.5)
    assert comfort(-3.0, -3.0, braked=True) == -3.0  # a rule brakes the car to rest: at rest the latch ends,
    agent.last_cmd = Command(-3.0, 0.0)
    agent._comfort(Command(-3.0, 0.0), 0.1)
    assert comfort(1.0, -3.0) == pytest.approx(-2.88)  # and moving again, the comfort limit
    plain = _agent(tiny_config, comfort_jerk_mps3=2.4)  # without the field: released at the comfort limit
    plain._guard_dt, plain.last_cmd, plain._braked = 0.05, Command(-3.0, 0.0), True
    plain._comfort(Command(-3.0, 0.0), 5.0)
    plain._braked = False
    assert plain._comfort(go, 5.0).accel_mps2 == pytest.approx(-2.88)


def test_with_a_release_threshold_only_a_brake_that_went_that_hard_is_released_fast(tiny_config):
    agent = _agent(tiny_config, comfort_jerk_mps3=2.4, comfort_release_mps3=10.0, comfort_release_from_mps2=3.5)
    agent._guard_dt = 0.05

    def comfort(asked_mps2, before_mps2, braked=False, v=5.0):
        agent.last_cmd, agent._braked = Command(before_mps2, 0.0), braked
        return agent._comfort(Command(asked_mps2, 0.0), v).accel_mps2

    assert comfort(-2.5, -2.5, braked=True) == -2.5  # a rule brakes at 2.5 m/s^2, gentler than 3.5 ...
    assert comfort(1.0, -2.5) == pytest.approx(-2.38)  # ... and is released at the comfort limit
    assert comfort(1.0, -2.38) == pytest.approx(-2.26)
    assert comfort(-4.0, -3.5, braked=True) == pytest.approx(-3.62)  # harder than 3.5 (on the limit) ...
    assert comfort(1.0, -3.62) == pytest.approx(-3.12)  # ... at the release rate
    assert comfort(-2.0, -3.12) == pytest.approx(-2.62)
    assert comfort(-2.0, -2.62) == pytest.approx(-2.12)
    assert comfort(-2.0, -2.12) == -2.0  # back on the asked: the release is over ...
    assert comfort(-2.5, -2.0, braked=True) == pytest.approx(-2.12)
    assert comfort(1.0, -2.12) == pytest.approx(-2.0)  # ... and a later gentle brake is slow again
    assert comfort(-4.0, -4.0, braked=True) == -4.0
    agent.last_cmd = Command(-4.0, 0.0)
    agent._comfort(Command(-4.0, 0.0), 0.1)  # at rest the brake is spent
    assert agent._release_low_mps2 == 0.0


def test_the_gap_integral_adds_the_gain_times_the_integrated_gap_error_within_its_bound(tiny_config):
    from fisheye_follow.protocol import FOLLOWING_POLICY

    v, gain, dt = 4.0, 0.05, 0.05
    cruise = Command(accel_mps2=0.05, steer_rad=0.0)
    want = FOLLOWING_POLICY.desired_gap_m(v)

    def accels(gap_m, steps, speed=v, **sup):
        agent = _agent(tiny_config, **{"gap_integral_gain": gain, **sup})
        agent._ground_x = None
        return [agent._guard(cruise, _at_gap(gap_m, speed), v=speed, t_s=dt * k).accel_mps2 for k in range(steps)]

    # 0.4 m inside d*: the command falls by gain * 0.4 m per second, from the plan's
    inside = accels(want - 0.4, 41)
    assert inside[0] == pytest.approx(0.05)
    assert inside[-1] == pytest.approx(0.05 - gain * 0.4 * 40 * dt, abs=1e-9)
    # held within its bound
    assert accels(want - 0.4, 41, gap_integral_max_mps2=0.02)[-1] == pytest.approx(0.03, abs=1e-9)
    # not taken on far from d* (a transient), nor below 1 m/s
    assert accels(want + 2.0, 41)[-1] == pytest.approx(accels(want + 2.0, 41, gap_integral_gain=0.0)[-1])
    slow_want = FOLLOWING_POLICY.desired_gap_m(0.5)
    assert accels(slow_want - 0.4, 41, speed=0.5)[-1] == pytest.approx(0.05)
    # nor while a rule brakes: closing in at 2 m/s near d*, the time-to-collision rule brakes
    agent = _agent(tiny_config, gap_integral_gain=gain)
    agent._ground_x = None
    for k in range(20):
        agent._guard(cruise, _at_gap(want - 0.4, v - 2.0), v=v, t_s=dt * k)
    assert agent._braked and agent._gap_integral_ms == pytest.approx(0.0)


def test_a_lead_that_reads_standing_is_stopped_behind_with_the_margin(tiny_config):
    gap, v = 9.0, 4.0
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)
    for standing_mps, lead_v in [(0.5, 0.2), (0.5, 1.0), (0.0, 0.2)]:
        agent = _agent(tiny_config, lead_standing_mps=standing_mps, lead_stop_margin_m=5.0)
        agent._ground_x = None
        for k in range(12):
            cmd = agent._guard(cruise, _at_gap(gap, lead_v), v=v, t_s=0.05 * k)
        stop = -v * v / (2 * (gap - 5.0))  # 2 m/s^2
        if standing_mps > 0 and lead_v < standing_mps:
            assert abs(cmd.accel_mps2 - stop) < 1e-9 and stop < -1.0
        else:  # a lead that moves, or the rule off: the TTC rules' gentler braking alone
            assert cmd.accel_mps2 > stop + 0.5, (standing_mps, lead_v)


# the gap, time-to-collision and headway rules quiet, so that the stop-behind rule alone sets the command
_OTHER_RULES_QUIET = dict(min_gap_m=1.0, min_ttc_s=0.1, soft_ttc_s=0.1, headway_gap_m=0.0)


def test_the_stop_behind_a_standing_lead_keeps_a_share_of_the_way_as_braking_distance(tiny_config):
    gap, v = 3.0, 4.0  # inside the margin: without the share, the hardest braking there is
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)
    got = {}
    for share in (0.0, 0.5):
        agent = _agent(tiny_config, lead_standing_mps=0.5, lead_stop_margin_m=4.5, lead_stop_room_share=share,
                       **_OTHER_RULES_QUIET)
        agent._ground_x = None
        for k in range(12):
            got[share] = agent._guard(cruise, _at_gap(gap, 0.2), v=v, t_s=0.05 * k).accel_mps2
    assert got[0.0] == -7.0  # the actuator's limit
    assert abs(got[0.5] - (-v * v / (2 * 0.5 * gap))) < 1e-9  # -5.3 m/s^2: half the way to the lead


def test_a_lead_whose_pose_holds_still_is_stopped_behind_with_the_whole_margin(tiny_config):
    gap, v = 3.0, 4.0  # as above: inside the margin, a standing lead
    cruise = Command(accel_mps2=0.0, steer_rad=0.0)
    got, used = {}, {}
    for jump_m in (0.0, 0.1, 0.8):  # the network's lateral lead position alternates by +-jump_m
        agent = _agent(tiny_config, lead_standing_mps=0.5, lead_stop_margin_m=4.5, lead_stop_room_share=0.5,
                       lead_steady_lateral_m=0.3, **_OTHER_RULES_QUIET)
        agent._ground_x = None
        for k in range(12):
            out = _at_gap(gap, 0.2, lead_y_m=jump_m * (-1) ** k)
            got[jump_m] = agent._guard(cruise, out, v=v, t_s=0.05 * k).accel_mps2
        used[jump_m] = agent.last_gap_m
    assert got[0.0] == got[0.1] == -7.0  # a steady pose: the whole margin, as with no share
    assert abs(got[0.8] - (-v * v / (2 * 0.5 * used[0.8]))) < 1e-9  # a jumping one: half the way
    assert got[0.8] > -6.0


def test_a_car_at_a_crawl_behind_a_standing_lead_stops_gently_and_stays(tiny_config):
    hold = dict(lead_standing_mps=0.5, standstill_hold_gap_m=5.0, standstill_hold_mps2=0.3)

    def last(plan_mps2, gap_m=4.0, lead_v=0.2, v=0.1, **sup):
        agent = _agent(tiny_config, **{**hold, **sup})
        agent._ground_x = None
        for k in range(12):
            cmd = agent._guard(Command(plan_mps2, 0.0), _at_gap(gap_m, lead_v), v=v, t_s=0.05 * k)
        return cmd.accel_mps2

    assert last(0.4) == pytest.approx(-0.3)  # the plan would creep closer: held
    assert last(0.4, v=0.0) == pytest.approx(-0.3)
    assert last(-1.2) == pytest.approx(-0.3)  # rolling: stopped on the gentle braking, not the plan's
    assert last(0.4, standstill_hold_gap_m=0.0) == pytest.approx(0.4)  # off
    assert last(0.4, lead_v=0.8) == pytest.approx(0.4)  # the lead reads moving off: the plan
    assert last(0.4, gap_m=5.5) == pytest.approx(0.4)  # farther back than the hold's gap: the plan
    assert last(0.4, v=0.5) > 0.0  # above STANDING_MPS the hold does not act
    close = last(-1.2, gap_m=1.8)  # below min_gap_m: the rules' harder braking stands
    assert close <= -1.2
    # the hold marks the car as held (for pull_away_below_mps) until it is that fast again
    agent = _agent(tiny_config, **hold, pull_away_below_mps=2.0)
    agent._ground_x = None
    for k, v in enumerate([0.1] * 12 + [1.5, 2.5]):
        agent._guard(Command(0.4, 0.0), _at_gap(4.0, 0.2 if k < 12 else 1.0), v=v, t_s=0.05 * k)
        assert agent._held == (k < 13), k  # held at 0.1 m/s, still at 1.5, no more at 2.5


def test_pulling_away_the_gap_law_alone_drives_and_feeds_the_lead_s_rising_speed_forward(tiny_config):
    from fisheye_follow.control.longitudinal import gap_policy_accel

    pull = dict(policy_blend=0.75, pull_away_below_mps=2.0)
    plan = -1.7  # a plan that asks for braking behind a lead that starts

    def law(lead_accel):
        return gap_policy_accel(4.2, 0.0, 0.6, lead_accel)[0]

    agent = _agent(tiny_config, **pull, pull_away_blend=1.0, pull_away_lead_accel=True)
    agent._held = True
    assert agent._blend_policy(plan, 4.2, 0.6, 0.0, 0.1, 1.0) == pytest.approx(law(1.0))
    assert law(1.0) > law(0.0) + 0.5
    assert agent._blend_policy(plan, 4.2, 0.6, 0.0, 0.1, -0.4) == pytest.approx(law(0.0))  # not negative
    assert agent._blend_policy(plan, 4.2, 0.6, 0.0, 0.1, None) == pytest.approx(law(0.0))
    # half way to pull_away_below_mps both aids are half gone: no step where the pull-away ends
    half = gap_policy_accel(4.2, 1.0, 1.1, 0.5)[0]
    assert agent._blend_policy(plan, 4.2, 0.6, 1.0, 0.1, 1.0) == pytest.approx(plan + 0.875 * (half - plan))
    agent._held = False  # not pulling away after the hold: the usual share, no feed-forward
    assert agent._blend_policy(plan, 4.2, 0.6, 0.0, 0.6, 1.0) == pytest.approx(plan + 0.75 * (law(0.0) - plan))
    old = _agent(tiny_config, **pull)  # off: the usual share and no feed-forward after the hold too
    old._held = True
    assert old._blend_policy(plan, 4.2, 0.6, 0.0, 0.1, 1.0) == pytest.approx(plan + 0.75 * (law(0.0) - plan))


def test_a_lead_speed_rising_faster_than_the_limit_is_fed_forward_at_any_speed(tiny_config):
    from fisheye_follow.control.longitudinal import gap_policy_accel

    plan, gap, v, rate = 0.2, 7.0, 4.0, 0.5  # the lead 0.5 m/s faster than the car (the network gap's rate)

    def blended(lead_accel):
        return plan + 0.75 * (gap_policy_accel(gap, v, v + rate, lead_accel)[0] - plan)

    agent = _agent(tiny_config, policy_blend=0.75, lead_rise_ff_mps2=0.7)
    assert agent._blend_policy(plan, gap, v + rate, v, rate, 1.5) == pytest.approx(blended(1.5))
    assert blended(1.5) > blended(0.0) + 0.8
    assert agent._blend_policy(plan, gap, v + rate, v, rate, 0.6) == pytest.approx(blended(0.0))  # within the scatter
    assert agent._blend_policy(plan, gap, v + rate, v, rate, None) == pytest.approx(blended(0.0))
    off = _agent(tiny_config, policy_blend=0.75)
    assert off._blend_policy(plan, gap, v + rate, v, rate, 1.5) == pytest.approx(blended(0.0))
    # the lines are fitted for it: the slope reaches the blend with no other field asking for them
    agent._guard(Command(0.0, 0.0), _at_gap(gap, 4.0), v=v, t_s=0.0)
    for k in range(1, 12):
        agent._guard(Command(0.0, 0.0), _at_gap(gap, 4.0 + 1.5 * 0.05 * k), v=v, t_s=0.05 * k)
    assert agent._lead_speed_lines(4.0 + 1.5 * 0.6, 0.6)[1] == pytest.approx(1.5)


def test_a_smaller_rise_is_fed_forward_while_the_network_gap_opens(tiny_config):
    from fisheye_follow.control.longitudinal import gap_policy_accel

    plan, gap, v = 0.2, 6.0, 3.0

    def blended(rate, lead_accel):
        return plan + 0.75 * (gap_policy_accel(gap, v, v + rate, lead_accel)[0] - plan)

    agent = _agent(tiny_config, policy_blend=0.75, lead_rise_ff_mps2=0.7, lead_rise_ff_opening_mps2=0.4,
                   lead_rise_ff_opening_rate_mps=0.2)
    # a lead speeding up pulls away: its rise counts from 0.4 once the gap opens faster than 0.2 m/s
    assert agent._blend_policy(plan, gap, v + 0.5, v, 0.5, 0.5) == pytest.approx(blended(0.5, 0.5))
    assert blended(0.5, 0.5) == pytest.approx(blended(0.5, 0.0) + 0.75 * 0.8 * 0.5)  # the law feeds 0.8 of it
    # the same rise while the gap holds is the speed's scatter; from 0.7 on it counts as before
    assert agent._blend_policy(plan, gap, v + 0.1, v, 0.1, 0.5) == pytest.approx(blended(0.1, 0.0))
    assert agent._blend_policy(plan, gap, v + 0.1, v, 0.1, 1.0) == pytest.approx(blended(0.1, 1.0))
    assert agent._blend_policy(plan, gap, v, v, None, 0.5) == pytest.approx(
        plan + 0.75 * (gap_policy_accel(gap, v, v, 0.0)[0] - plan))  # the gap's rate not known yet: no
    # on its own (lead_rise_ff_mps2 off) it feeds forward only while the gap opens
    alone = _agent(tiny_config, policy_blend=0.75, lead_rise_ff_opening_mps2=0.4, lead_rise_ff_opening_rate_mps=0.2)
    assert alone._blend_policy(plan, gap, v + 0.5, v, 0.5, 0.5) == pytest.approx(blended(0.5, 0.5))
    assert alone._blend_policy(plan, gap, v + 0.1, v, 0.1, 1.0) == pytest.approx(blended(0.1, 0.0))
    # and its line is fitted for it alone
    alone._guard(Command(0.0, 0.0), _at_gap(gap, 3.0), v=v, t_s=0.0)
    for k in range(1, 12):
        alone._guard(Command(0.0, 0.0), _at_gap(gap, 3.0 + 0.5 * 0.05 * k), v=v, t_s=0.05 * k)
    assert alone._lead_speed_lines(3.0 + 0.5 * 0.6, 0.6)[1] == pytest.approx(0.5)


def test_with_the_lead_turned_far_from_the_car_the_blend_takes_the_slower_speed_reading(tiny_config):
    from fisheye_follow.protocol import EGO_CAR, LEAD_CAR

    v = 4.0  # the network's gap reads opening at 0.5 m/s: the lead at 4.5 m/s by the gap's rate

    def last_command(agent, yaw_deg, lead_v=3.0):
        agent._ground_x = None
        for k in range(12):
            x = 7.0 + 0.5 * 0.05 * k + LEAD_CAR.rear_overhang_m + EGO_CAR.front_bumper_x_m
            out = EngineOutput(np.zeros((10, 2)), np.array([x, 0.0, math.radians(yaw_deg)]), lead_v, 1)
            a = agent._guard(Command(0.0, 0.0), out, v=v, t_s=0.05 * k).accel_mps2
        assert agent._net_gap_rate == pytest.approx(0.5)
        return a

    rule = dict(policy_blend=0.75, turn_net_speed_yaw_deg=15.0)
    off = last_command(_agent(tiny_config, policy_blend=0.75), 30.0)
    assert last_command(_agent(tiny_config, **rule), 10.0) == pytest.approx(off)  # not turned that far
    # turned: the lead's speed is the network's slower 3.0 m/s, not 4.0 + 0.5: the law's speed term 0.9 x 1.5 lower
    assert last_command(_agent(tiny_config, **rule), 30.0) == pytest.approx(off - 0.75 * 0.9 * 1.5, abs=1e-6)
    assert last_command(_agent(tiny_config, **rule), -30.0) == pytest.approx(off - 0.75 * 0.9 * 1.5, abs=1e-6)
    # a network speed faster than the gap's rate says is left out: the turned lead's speed reads fast
    fast_off = last_command(_agent(tiny_config, policy_blend=0.75), 30.0, lead_v=5.0)
    assert last_command(_agent(tiny_config, **rule), 30.0, lead_v=5.0) == pytest.approx(fast_off)


def test_a_lead_speed_falling_faster_than_the_limit_is_fed_forward_too(tiny_config):
    from fisheye_follow.control.longitudinal import gap_policy_accel

    plan, gap, v, rate = 0.0, 6.9, 5.5, -0.3  # cruising at d*, the lead 0.3 m/s slower (the gap's rate)

    def blended(lead_accel, lead_v=v + rate):
        return plan + 0.75 * (gap_policy_accel(gap, v, lead_v, lead_accel)[0] - plan)

    agent = _agent(tiny_config, policy_blend=0.75, lead_fall_ff_mps2=0.7)
    assert agent._blend_policy(plan, gap, v + rate, v, rate, -1.0) == pytest.approx(blended(-1.0))
    assert blended(-1.0) < blended(0.0) - 0.5  # it brakes sooner behind a lead slowing into a stop
    assert agent._blend_policy(plan, gap, v + rate, v, rate, -0.6) == pytest.approx(blended(0.0))  # scatter
    assert agent._blend_policy(plan, gap, v + rate, v, rate, 1.0) == pytest.approx(blended(0.0))  # a rise: no
    off = _agent(tiny_config, policy_blend=0.75)
    assert off._blend_policy(plan, gap, v + rate, v, rate, -1.0) == pytest.approx(blended(0.0))
    both = _agent(tiny_config, policy_blend=0.75, lead_fall_ff_mps2=0.7, lead_rise_ff_mps2=0.7)
    assert both._blend_policy(plan, gap, v + rate, v, rate, 1.0) == pytest.approx(blended(1.0))
    assert both._blend_policy(plan, gap, v + rate, v, rate, -1.0) == pytest.approx(blended(-1.0))
    # faded: whole while the car is as fast as the lead or faster, half when 0.25 m/s slower, gone at 0.5
    faded = _agent(tiny_config, policy_blend=0.75, lead_fall_ff_mps2=0.7, lead_fall_ff_fade_mps=0.5)
    assert faded._blend_policy(plan, gap, v + rate, v, rate, -1.0) == pytest.approx(blended(-1.0))
    assert faded._blend_policy(plan, gap, v + 0.25, v, 0.25, -1.0) == pytest.approx(blended(-0.5, v + 0.25))
    assert faded._blend_policy(plan, gap, v + 0.6, v, 0.6, -1.0) == pytest.approx(blended(0.0, v + 0.6))
    # the slow line is fitted for it alone
    agent._guard(Command(0.0, 0.0), _at_gap(gap, 5.0), v=v, t_s=0.0)
    for k in range(1, 12):
        agent._guard(Command(0.0, 0.0), _at_gap(gap, 5.0 - 1.2 * 0.05 * k), v=v, t_s=0.05 * k)
    assert agent._lead_speed_lines(5.0 - 1.2 * 0.6, 0.6)[1] == pytest.approx(-1.2)


def test_the_standstill_hold_lets_go_once_the_lead_s_speed_rises_on_its_line(tiny_config):
    hold = dict(lead_standing_mps=0.5, standstill_hold_gap_m=5.0, standstill_hold_mps2=0.3,
                lead_slowing_window_s=1.0, **_OTHER_RULES_QUIET)
    # the network's speed of a standing lead scatters about 0.2 m/s for 1.5 s, then the lead starts
    # at 1 m/s^2; its speed averaged over 0.5 s passes 0.5 m/s only about 0.55 s later
    t = 0.05 * np.arange(50)
    speed = np.where(t < 1.5, 0.2 + 0.1 * (-1) ** np.arange(50), 0.2 + 1.0 * (t - 1.5))
    released = {}
    for start in (0.0, 0.3):
        agent = _agent(tiny_config, **hold, lead_start_mps2=start)
        agent._ground_x = None
        got = [agent._guard(Command(0.4, 0.0), _at_gap(4.0, s), v=0.0, t_s=tk).accel_mps2
               for tk, s in zip(t, speed)]
        assert all(a == pytest.approx(-0.3) for a, tk in zip(got, t) if tk < 1.5)  # standing: held
        released[start] = next(tk for a, tk in zip(got, t) if tk >= 1.5 and a > 0.0)
    assert released[0.3] < released[0.0] - 0.15
    assert 1.5 < released[0.3] < 1.9, released


def test_the_mask_bearing_is_the_mean_azimuth_of_the_largest_blob_and_on_bearing_keeps_the_distance(tiny_config):
    from fisheye_follow.agents.mask_range import blob_bearing, cell_azimuths, on_bearing

    az, cam_xy = cell_azimuths(tiny_config().model)
    rows = np.flatnonzero(np.isfinite(az).all(1))
    r, mid = rows[len(rows) // 2], az.shape[1] // 2
    assert abs(az[r, mid]) < np.radians(10) and az[r, mid - 4] > az[r, mid] > az[r, mid + 4]  # + is left
    keep = np.zeros(az.shape, bool)
    keep[r:r + 2, mid - 6:mid - 3] = True  # the lead, left of the axis
    keep[r, mid + 5] = True  # a stray cell
    assert blob_bearing(keep, az) == pytest.approx(float(az[r:r + 2, mid - 6:mid - 3].mean()))
    assert blob_bearing(np.zeros_like(keep), az) is None
    x, y = on_bearing((10.0, 0.0), 0.3, cam_xy)
    assert np.hypot(x - cam_xy[0], y - cam_xy[1]) == pytest.approx(np.hypot(10.0 - cam_xy[0], cam_xy[1]))
    assert np.arctan2(y - cam_xy[1], x - cam_xy[0]) == pytest.approx(0.3)


def _lead_seen_at(agent, lead_xy, v=4.0, net_y_m=None):
    """The lead at ``lead_xy`` (ego frame): a mask cell at its bearing and the network's pose there (or
    ``net_y_m`` to the side), and a plan straight ahead at ``v``."""
    az = agent._azimuth
    want = np.arctan2(lead_xy[1] - agent._camera_xy[1], lead_xy[0] - agent._camera_xy[0])
    r, c = np.unravel_index(np.nanargmin(np.abs(az - want)), az.shape)
    keep = np.zeros(az.shape, bool)
    keep[r, c] = True
    plan = np.stack([v * 0.3 * np.arange(1, 11), np.zeros(10)], 1)
    y = lead_xy[1] if net_y_m is None else net_y_m
    return EngineOutput(plan, np.array([lead_xy[0], y, 0.0]), v, 1, keep=keep)


def _drive_behind(agent, out, seconds=3.5, v=4.0, dt=0.05):
    """Steps ``agent`` on ``out`` each step while odometry moves it along y = 0 at ``v``; the last
    command and the path it steered on."""
    from fisheye_follow.agents.base import Observation
    from fisheye_follow.sim.odometry import OdometryReading

    agent.engine.step = lambda *a, **kw: out
    for k in range(int(round(seconds / dt))):
        odo = OdometryReading(t=dt * k, pose_odom=(v * dt * k, 0.0, 0.0), speed_mps=v, yaw_rate_radps=0.0)
        cmd = agent.step(Observation(image=None, t_s=dt * k, odometry=odo))
    return cmd, agent.last_steer_path


def test_the_trail_blend_steers_onto_the_path_the_lead_drove_where_the_plan_runs_beside_it(tiny_config):
    """The plan runs straight ahead, 1 m right of the line the lead drives (seen 10 m ahead for 3.5 s:
    its trail reaches back past the car). The plan's own steering stays straight; the trail's steers
    the car left onto the lead's line, where the mask's bearing puts it when the mask is trusted at
    every angle (the network's pose reads the lead 0.4 m to the left)."""
    agent = _agent(tiny_config)
    cmd, path = _drive_behind(agent, _lead_seen_at(agent, (10.0, 1.0), net_y_m=0.4))
    assert path is None and cmd.steer_rad == pytest.approx(0.0, abs=1e-9)
    agent = _agent(tiny_config, trail_blend=1.0, trail_mask_bearing_deg=0.0)
    cmd, path = _drive_behind(agent, _lead_seen_at(agent, (10.0, 1.0), net_y_m=0.4))
    assert path[0, 0] == pytest.approx(0.0, abs=0.3)
    assert 0.8 < path[0, 1] < 1.2 and np.all(np.abs(path[:, 1] - path[0, 1]) < 0.3)
    assert cmd.steer_rad > 0.05


def test_near_the_axis_the_trail_takes_the_networks_bearing_and_off_it_the_masks(tiny_config):
    """A lead 2 degrees off the axis joins the trail on the network's bearing (there the mask's blob
    may hold a parked car beside the lead); one 30 degrees off on the mask's (there the network's bearing
    fell 10-35 degrees short)."""
    for lead, net_y, want_y in (((10.0, 0.3), -0.5, -0.5), ((8.0, 5.0), 3.5, 5.0)):
        agent = _agent(tiny_config, trail_blend=1.0, trail_mask_bearing_deg=10.0)
        out = _lead_seen_at(agent, lead, net_y_m=net_y)
        _drive_behind(agent, out, seconds=0.5)
        head = agent._trail.trail_ego((4.0 * 0.45, 0.0, 0.0))[0]  # the lead now, in the last step's frame
        cam = agent._camera_xy
        r = np.hypot(lead[0] - cam[0], net_y - cam[1])
        want = np.arctan2(want_y - cam[1], lead[0] - cam[0])
        got = np.arctan2(head[1] - cam[1], head[0] - cam[0])
        assert np.hypot(head[0] - cam[0], head[1] - cam[1]) == pytest.approx(r, abs=0.05)
        assert abs(got - want) < np.radians(3.5)  # the mask's cell is the nearest to the lead's bearing


def _trail_head_after_a_jump(agent, jump_s, v=4.0, dt=0.05):
    """Steps ``agent`` behind a lead seen 10 m ahead on y = 0 for 2 s, then ``jump_s`` seconds of it read
    3 m to the left, then 0.5 s on y = 0 again; the trail's head (ego frame) at the end of the jump and at
    the end."""
    from fisheye_follow.agents.base import Observation
    from fisheye_follow.sim.odometry import OdometryReading

    on, off = _lead_seen_at(agent, (10.0, 0.0)), _lead_seen_at(agent, (10.0, 3.0))
    heads, last_off, n = [], int(round((2.0 + jump_s) / dt)) - 1, int(round((2.5 + jump_s) / dt))
    for k in range(n):
        t = dt * k
        agent.engine.step = lambda *a, out=(off if 2.0 <= t and k <= last_off else on), **kw: out
        pose = (v * t, 0.0, 0.0)
        agent.step(Observation(image=None, t_s=t,
                               odometry=OdometryReading(t=t, pose_odom=pose, speed_mps=v, yaw_rate_radps=0.0)))
        if k in (last_off, n - 1):
            heads.append(agent._trail.trail_ego(pose)[0])
    return heads


def test_the_trail_gate_leaves_a_sideways_jump_out_and_follows_one_that_lasts(tiny_config):
    """A lead read 3 m aside for 0.6 s (a car cannot jump sideways) pulls the trail's head aside without
    the gate and is left out with it; read there for longer than trail_gate_reset_s it is taken for the
    lead, and the trail starts again from it (and the way back is a jump in its turn)."""
    free = _agent(tiny_config, trail_blend=1.0, trail_mask_bearing_deg=10.0)
    assert _trail_head_after_a_jump(free, 0.6)[0][1] > 2.0
    gated = _agent(tiny_config, trail_blend=1.0, trail_mask_bearing_deg=10.0, trail_gate_m=1.5)
    during, after = _trail_head_after_a_jump(gated, 0.6)
    assert abs(during[1]) < 0.3 and abs(after[1]) < 0.3
    assert gated.interventions["trail_gate"] == 12
    gated = _agent(tiny_config, trail_blend=1.0, trail_mask_bearing_deg=10.0, trail_gate_m=1.5,
                   trail_gate_reset_s=1.0)
    during, after = _trail_head_after_a_jump(gated, 1.5)
    # 1 s of it left out, then the trail restarts there; the 0.5 s back on y = 0 is the next jump
    assert during[1] > 2.5 and after[1] > 2.5 and gated.interventions["trail_gate"] == 20 + 10


def test_a_geometric_range_far_off_the_axis_is_left_out_when_asked(tiny_config):
    gx_agent = _agent(tiny_config)
    az = gx_agent._azimuth
    gx = gx_agent._ground_x
    r = int(np.flatnonzero(np.isfinite(gx[:, gx.shape[1] // 2]))[0]) + 1
    off = np.flatnonzero(np.isfinite(gx[r]) & (np.abs(az[r]) > np.radians(20)) & (gx[r] > 4.0))
    assert off.size
    keep = np.zeros(gx.shape, bool)
    keep[r, off[0]] = True
    out = EngineOutput(np.zeros((10, 2)), np.array([9.0, 0, 0]), 4.0, 1, keep=keep)
    assert gx_agent._geometric_gap(out, 0.0) == pytest.approx(gx[r, off[0]] - 3.6, abs=0.01)
    gated = _agent(tiny_config, geometric_max_bearing_deg=10.0)
    assert gated._geometric_gap(out, 0.0) is None
    keep[:] = False
    on_axis = int(np.nanargmin(np.abs(az[r])))
    keep[r, on_axis] = True
    assert gated._geometric_gap(EngineOutput(np.zeros((10, 2)), np.array([9.0, 0, 0]), 4.0, 1, keep=keep),
                                0.0) == pytest.approx(gx[r, on_axis] - 3.6, abs=0.01)


def test_the_trace_state_holds_the_lead_speed_lines_and_the_command_asked_before_the_comfort_limit(tiny_config):
    """A lead pulling away at 4 m/s whose network speed rises 1.5 m/s^2: both lines read that slope; the gap
    law asks more than the comfort limit lets the command rise in a step, and the state shows both."""
    from fisheye_follow.agents.base import Observation
    from fisheye_follow.sim.odometry import OdometryReading

    agent = _agent(tiny_config, policy_blend=1.0, lead_brake_mps2=3.0, lead_slowing_mps2=0.8,
                   comfort_jerk_mps3=0.5)
    agent._ground_x = None  # the network's pose only
    v, dt = 4.0, 0.05
    cmds = []
    for k in range(30):
        t = dt * k
        agent.engine.step = lambda *a, t=t, **kw: _lead_seen_at(agent, (8.0 + 4.0 * t, 0.0), v=4.0 + 1.5 * t)
        cmds.append(agent.step(Observation(image=None, t_s=t, odometry=OdometryReading(t=t, pose_odom=(v * t, 0.0, 0.0),
                                                                         speed_mps=v, yaw_rate_radps=0.0))).accel_mps2)
    state = agent.supervisor_state()
    assert state["lead_line_short_mps2"] == pytest.approx(1.5, abs=1e-6)
    assert state["lead_line_long_mps2"] == pytest.approx(1.5, abs=1e-6)
    assert state["asked_mps2"] > state["accel_mps2"] + 0.2  # the law asks more ...
    assert state["accel_mps2"] == cmds[-1] == pytest.approx(cmds[-2] + 0.5 * dt)  # ... than the limit lets through
    free = _agent(tiny_config)  # no line is fitted where no rule reads it
    free._ground_x = None
    free.engine.step = lambda *a, **kw: _lead_seen_at(free, (12.0, 0.0))
    free.step(Observation(image=None, t_s=0.0, odometry=OdometryReading(t=0.0, pose_odom=(0.0, 0.0, 0.0),
                                                                      speed_mps=v, yaw_rate_radps=0.0)))
    assert free.supervisor_state()["lead_line_short_mps2"] is None


def _rising_lead_commands(agent, steps, v=4.0, rise_mps2=2.5, until_s=None, pull_mps=4.0, warm_s=0.0, dt=0.05):
    """The commands of ``agent`` stepped behind a lead pulling away at ``pull_mps`` (8 m ahead at first)
    whose network speed rises from the car's ``v`` at ``rise_mps2`` until ``until_s`` (for ever: None) and
    holds after; the velocity head has all its frames from ``warm_s`` on."""
    from dataclasses import replace

    from fisheye_follow.agents.base import Observation
    from fisheye_follow.sim.odometry import OdometryReading

    agent._ground_x = None  # the network's pose only
    cmds = []
    for k in range(steps):
        t = dt * k
        lead_v = v + rise_mps2 * (t if until_s is None else min(t, until_s))
        out = replace(_lead_seen_at(agent, (8.0 + pull_mps * t, 0.0), v=lead_v),
                      velocity_frames=agent.engine.k_keep if t >= warm_s - 1e-9 else 1)
        agent.engine.step = lambda *a, out=out, **kw: out
        odo = OdometryReading(t=t, pose_odom=(v * t, 0.0, 0.0), speed_mps=v, yaw_rate_radps=0.0)
        cmds.append(agent.step(Observation(image=None, t_s=t, odometry=odo)).accel_mps2)
    return np.array(cmds)


def test_a_surging_lead_lets_the_command_rise_at_the_surge_jerk_until_it_is_back_on_the_one_asked(tiny_config):
    """The gap law asks more and more behind a lead pulling away: at comfort_jerk_mps3 the command rises
    0.5 m/s^3; once the lead's speed line rises faster than lead_surge_mps2, and the velocity head has had
    all its frames for a whole line, it rises at surge_jerk_mps3, and keeps that rate after the lead's
    speed holds (the line falls below the threshold) until it meets the command asked; a lead speeding
    up more gently than the threshold leaves the comfort limit."""
    fields = dict(policy_blend=1.0, lead_slowing_mps2=0.8, comfort_jerk_mps3=0.5)
    surge_fields = dict(lead_surge_mps2=1.5, surge_jerk_mps3=1.5, **fields)
    dt = 0.05
    base = _rising_lead_commands(_agent(tiny_config, **fields), 40)
    np.testing.assert_allclose(np.diff(base[1:]), 0.5 * dt, atol=1e-9)  # held to the comfort limit throughout
    for warm_s, first in ((0.0, 19), (0.5, 29)):  # whole for 1 s (the line's window) at 1.0 and at 1.5 s
        surge_agent = _agent(tiny_config, **surge_fields)
        surge = _rising_lead_commands(surge_agent, 40, warm_s=warm_s)
        rate = np.diff(surge) / dt
        assert int(np.flatnonzero(rate > 0.5 + 1e-6)[0]) == first
        np.testing.assert_allclose(rate[first:], 1.5, atol=1e-6)
        assert surge_agent.interventions["surge"] == len(surge) - 1 - first  # every step of its faster rise
    gentle = _rising_lead_commands(_agent(tiny_config, **surge_fields), 40, rise_mps2=1.0)
    np.testing.assert_allclose(np.diff(gentle[1:]), 0.5 * dt, atol=1e-9)
    # the lead's speed rises for 1.4 s and holds: by 2.4 s its line is flat, and the command still rises
    # at the surge's rate, up to the one asked (3 m/s^2, the actuator's limit)
    held_agent = _agent(tiny_config, **surge_fields)
    held = _rising_lead_commands(held_agent, 49, until_s=1.4)
    assert abs(held_agent.supervisor_state()["lead_line_long_mps2"]) < 0.1 and held_agent._surging
    np.testing.assert_allclose(np.diff(held[19:]) / dt, 1.5, atol=1e-6)
    held_agent = _agent(tiny_config, **surge_fields)
    held = _rising_lead_commands(held_agent, 80, until_s=1.4)
    assert held[-1] == held_agent._asked_mps2 == pytest.approx(3.0) and not held_agent._surging


def test_the_surge_also_lifts_the_pull_away_rise_limit(tiny_config):
    """Below start_rise_below_mps the command rises at start_rise_mps3; behind a surging lead at
    surge_jerk_mps3 there too (the rise fed forward asks 2 m/s^2 more once the 1-s line is half full, the
    surge once the line is whole)."""
    fields = dict(policy_blend=1.0, lead_slowing_mps2=0.8, lead_rise_ff_mps2=0.7, start_rise_mps3=0.5)
    slow = _rising_lead_commands(_agent(tiny_config, **fields), 30, v=1.0, pull_mps=1.0)
    agent = _agent(tiny_config, lead_surge_mps2=1.5, surge_jerk_mps3=2.0, **fields)
    fast = _rising_lead_commands(agent, 30, v=1.0, pull_mps=1.0)
    np.testing.assert_allclose(np.diff(slow[9:]), 0.5 * 0.05, atol=1e-9)
    np.testing.assert_allclose(np.diff(fast[9:19]), 0.5 * 0.05, atol=1e-9)
    np.testing.assert_allclose(np.diff(fast[19:]), 2.0 * 0.05, atol=1e-9)
    assert agent.interventions["surge"] == 10


def _lateral_accel(steer_rad, v):
    from fisheye_follow.protocol import EGO_CAR
    return v * v * np.tan(steer_rad) / EGO_CAR.wheelbase_m


def test_the_steering_moves_at_most_so_fast_that_the_lateral_acceleration_changes_at_the_lateral_jerk(tiny_config):
    agent = _agent(tiny_config, lateral_jerk_mps3=2.0)
    agent._step_dt, agent.last_cmd = 0.05, Command(accel_mps2=0.0, steer_rad=0.02)
    swerve = Command(accel_mps2=0.4, steer_rad=-0.3)
    held = agent._steer_comfort(swerve, 4.0)
    assert held.accel_mps2 == 0.4  # the longitudinal command is not touched
    assert _lateral_accel(held.steer_rad, 4.0) - _lateral_accel(0.02, 4.0) == pytest.approx(-2.0 * 0.05)
    assert agent.interventions["lateral"] == 1
    faster = agent._steer_comfort(swerve, 8.0)  # at twice the speed a quarter of the steering
    assert 0.02 - faster.steer_rad == pytest.approx(0.25 * (0.02 - held.steer_rad), rel=0.01)
    within = Command(accel_mps2=0.4, steer_rad=0.025)
    assert agent._steer_comfort(within, 4.0) == within and agent.interventions["lateral"] == 2
    assert agent._steer_comfort(swerve, 0.2) == swerve  # at rest the steering asks no lateral acceleration
    agent._step_dt = None  # the first step
    assert agent._steer_comfort(swerve, 4.0) == swerve
    off = _agent(tiny_config)
    off._step_dt, off.last_cmd = 0.05, Command(accel_mps2=0.0, steer_rad=0.02)
    assert off._steer_comfort(swerve, 4.0) == swerve and off.interventions["lateral"] == 0


def test_a_step_in_the_planned_steering_is_ramped_at_the_lateral_jerk_through_the_agent_s_step(tiny_config):
    """A follower whose steering steps from 0 to -0.2 rad while the car cruises at 4 m/s: with the field the
    commanded lateral acceleration changes by at most 2 m/s^3 * 0.05 s a step until it gets there."""
    from fisheye_follow.agents.base import Observation
    from fisheye_follow.sim.odometry import OdometryReading

    def steering(agent, n=40, v=4.0, dt=0.05):
        agent._ground_x = None  # the network's pose only
        out = []
        for k in range(n):
            t = dt * k
            agent.engine.step = lambda *a, **kw: _lead_seen_at(agent, (4.0 + 0.5 * v + 3.6, 0.0), v=v)
            agent.follower.command = lambda *a, k=k, **kw: Command(accel_mps2=0.0, steer_rad=0.0 if k < 10 else -0.2)
            out.append(agent.step(Observation(image=None, t_s=t, odometry=OdometryReading(
                t=t, pose_odom=(v * t, 0.0, 0.0), speed_mps=v, yaw_rate_radps=0.0))).steer_rad)
        return np.array(out)

    free, ramped = steering(_agent(tiny_config)), steering(limited := _agent(tiny_config, lateral_jerk_mps3=2.0))
    assert free[10] == -0.2  # without the field: as the follower asks
    steps = np.diff(_lateral_accel(ramped, 4.0))
    assert np.all(steps >= -2.0 * 0.05 - 1e-9) and steps.min() == pytest.approx(-0.1)
    assert ramped[9] == 0.0 and ramped[-1] == pytest.approx(-0.2)  # ramped from the step on, then as asked
    ramping = int(np.sum(ramped[10:] > -0.2 + 1e-9))
    assert ramping == int(np.ceil(-_lateral_accel(-0.2, 4.0) / 0.1)) - 1  # every step but the last held back
    assert limited.interventions["lateral"] == ramping


def test_the_car_steers_on_the_trail_averaged_along_its_length_with_trail_smooth_m(tiny_config):
    """A trail that steps 0.4 m sideways 5 m ahead: the steer path follows the step at once without the
    field, and with it eases across, the same 3 m of averaging as the control function."""
    from fisheye_follow.control.pure_pursuit import points_along_path, smoothed_path

    x = np.arange(0.0, 12.01, 0.5)
    trail = np.stack([x, np.where(x < 5.0, 0.0, -0.4)], 1)  # oldest first, the lead at its end
    plan = np.stack([0.9 * np.arange(1, 11), np.zeros(10)], 1)
    dist = 0.9 * np.arange(1, 11)
    raw = _agent(tiny_config, trail_blend=1.0)._steer_path(plan, trail)
    smooth = _agent(tiny_config, trail_blend=1.0, trail_smooth_m=3.0)._steer_path(plan, trail)
    np.testing.assert_allclose(raw, points_along_path(trail, dist))
    np.testing.assert_allclose(smooth, points_along_path(smoothed_path(trail, 3.0), dist))
    k = int(np.argmax(np.abs(np.diff(raw[:, 1]))))  # the segment of the step
    assert abs(raw[k + 1, 1] - raw[k, 1]) > 0.3 and abs(smooth[k + 1, 1] - smooth[k, 1]) < 0.2
    assert smooth[-1, 1] == pytest.approx(-0.4)  # past the window, on the trail again


def test_lift_blob_largest_has_the_agents_network_lift_the_largest_blob_alone(tiny_config):
    """``lift_blob`` is the engine's: with ``"largest"`` the agent's network lifts only the mask's largest
    blob."""
    from fisheye_follow.agents.base import Observation
    from fisheye_follow.model.mask_blob import keep_largest_blob, largest_blob
    from fisheye_follow.sim.odometry import OdometryReading

    assert _agent(tiny_config).engine.keep_filter is None
    agent = _agent(tiny_config, lift_blob="largest")
    assert agent.engine.keep_filter is keep_largest_blob
    net = agent.engine.backend.net
    rng = np.random.default_rng(0)
    images = [rng.integers(0, 255, (96, 128, 3)).astype(np.uint8) for _ in range(3)]
    with torch.no_grad():  # the random head's logits centred on the threshold: about half the cells kept
        x = torch.from_numpy(images[0]).permute(2, 0, 1).float()[None] / 255
        net.mask_head[-1].bias -= net.encode_frame(x)["mask_logits"][0][net.cell_valid].median()
    lifted = []
    real = agent.engine.backend.encode

    def encode(image, keep_filter=None):
        out = real(image, keep_filter)
        lifted.append((net.mask_keep(out["mask_logits"])[0].numpy(), out["keep"][0].numpy()))
        return out

    agent.engine.backend.encode = encode
    for k, image in enumerate(images):
        odo = OdometryReading(t=0.05 * k, pose_odom=(0.2 * k, 0.0, 0.0), speed_mps=4.0, yaw_rate_radps=0.0)
        agent.step(Observation(image=image, t_s=0.05 * k, odometry=odo))
    assert len(lifted) == 3 and agent.interventions["second_blob"] == 3
    for whole, kept in lifted:
        assert kept.sum() < whole.sum()  # the mask held more than one blob
        np.testing.assert_array_equal(kept, largest_blob(whole))
