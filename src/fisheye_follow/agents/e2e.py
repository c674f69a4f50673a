"""The camera-only end-to-end agent: streaming network -> waypoints -> controller, with a supervisor.

It sees only images, timestamps and odometry. The safety supervisor (beyond the paper, reported
separately so the network's own performance stays visible) brakes when the lead's gap or
time-to-collision falls below its limits (below ``soft_ttc_s`` gently, with the deceleration that
matches the speeds in the gap left; below ``min_gap_m`` enough to stop before the lead as if it
stood), or the gap below a speed-dependent floor (``headway_gap_m +
min_headway_s * v``) without opening, and slows the car to a stop when the lead is lost (no
mask cells, or the engine reports a fault) for longer than ``lost_after_s`` — at once and hard
when the lead was last seen close. A car stopped close behind the lead, or one that lost a close
lead, waits until a whole lead (``release_cells_fraction`` of the mask cells) shows its base on
the road far enough ahead (the standing car also when every estimate puts a lead with less than a
whole mask ``standstill_far_gap_m`` ahead; the one that lost it, when asked, at
``lost_close_far_gap_m``).

The gap is the smaller of two estimates: the network's lead pose, and a camera-geometry range —
the ray of every lifted mask cell meets the flat road at some distance, and the nearest of those
is under the lead's lowest edge (corrected for that edge's height, ``lead_clearance_m``), taken
from the mask's largest connected blob and only where the road is met ahead of the bumper. The
closing speed is the largest of the ego speed minus the network's lead speed, the shrink rate of
the network's gap and that of the geometric range (lines fitted over the last
``range_rate_window_s``; the geometric range only within ``geometric_max_m``). The
network's metric estimates degrade when the lead comes closer than the training data ever had
it (measured: a stopped lead at 3.9 m read as 5.4 m and 3 m/s); the geometric range does not.
With ``geometric_agree_fraction`` set, a geometric range that is less than that share of both the
network's gap and the gap used a step before is taken for something else the mask lifted (a
pedestrian, a zebra crossing) and left out.

Two longitudinal aids, off by default and on in the shipped file's settings: ``policy_blend``
replaces a share of the plan's acceleration by the following policy's gap law on these estimates
(the network's plan holds the lead's speed but not the gap), and a lead whose estimated speed falls
fast (``lead_brake_mps2``, for ``lead_brake_hold_s``) or reads standing (``lead_standing_mps``) is
stopped behind with ``lead_stop_margin_m`` to spare, as the expert does (braking over at least
``lead_stop_room_share`` of the way, so that a gap read short does not stand the car; with
``lead_steady_lateral_m``, only while the lead's lateral position scatters). A car held at rest behind a
standing lead (``standstill_hold_gap_m``) pulls away on the gap law alone (``pull_away_blend``), with the
rise of the network's lead speed fed forward (``pull_away_lead_accel``), once that rise or the lead's
averaged speed says the lead has started (``lead_start_mps2``). With ``lead_rise_ff_mps2`` that rise is
fed forward at any speed once it is clearly more than noise (with ``lead_rise_ff_opening_mps2`` a smaller
rise while the network's gap opens); with ``turn_net_speed_yaw_deg`` the lead's speed of a lead turned far
from the car's heading is the slower of the two readings; with ``lead_hard_brake_mps2`` a lead whose
speed falls hard is braked for without the hold; with ``speed_warmup`` the lead is taken as fast as the
car until the velocity head compares frames its whole interval apart (the first half second).

Comfort, off by default: with ``comfort_jerk_mps3`` the command of a moving car changes at most that fast
(the expert's jerk limit), except that the gap, the time-to-collision or a hard-braking lead brake it at once
(and the step after, it is as asked); with ``comfort_release_mps3`` a brake a rule set is released faster,
and with ``stop_taper_jerk_mps3`` the car brakes into a stop on a jerk-bounded curve. With
``lateral_jerk_mps3`` the steering moves at most so fast that the lateral acceleration it asks changes at
that rate.

A lateral aid, off by default and on in the shipped file's settings: with ``trail_blend`` the car
steers on the path the lead drove as the agent saw it (the lead's positions kept in the odometry
frame: the network's distance, on the network's bearing near the axis and the mask's off it), not
on the plan's path, which runs parallel to the lead's path and cuts the turns. With ``trail_gate_m``
a position that jumps off the trail's recent line is left out of it (a lead cannot jump sideways); with
``trail_smooth_m`` the trail is averaged along its length before the car steers on it.

A perception aid, off by default: ``lift_blob`` (the engine's setting) has the network lift only one of
the mask's blobs into the BEV, the largest or the one tracked from frame to frame, not a stray second
blob beside the lead's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from ..control.longitudinal import gap_policy_accel, jerk_limited
from ..control.pure_pursuit import arc_length_to_end, points_along_path, smoothed_path
from ..control.waypoint_follower import WaypointFollower
from ..model.mask_blob import LIFT_BLOB_MODES, largest_blob
from ..protocol import ACTUATOR_LIMITS, EGO_CAR, FOLLOWING_POLICY, STANDING_MPS, straight_gap_m
from ..runtime.engine import EngineOutput, StreamingEngine
from ..sim.vehicle_dynamics import Command
from .base import Observation
from .mask_range import (blob_bearing, cell_azimuths, mask_ground_range, nearest_ground_cell, on_bearing, row_step,
                         upsampled_mask)
from .planner import LeadTrail, PlannerConfig

ROLLING_MPS = 0.05  # above this the car still rolls (the taper and the lost-lead braking act; below: at rest)


@dataclass(frozen=True)
class SupervisorConfig:
    enabled: bool = True
    min_gap_m: float = 2.0
    min_ttc_s: float = 1.5  # below: brake at least 1 m/s^2, harder if matching speeds needs it
    soft_ttc_s: float = 4.0  # below: brake early and gently, the deceleration that matches speeds ...
    soft_ttc_factor: float = 1.5  # ... times this (the lead may keep slowing)
    headway_gap_m: float = 2.0  # below this + min_headway_s * v and not opening: brake the deficit back
    min_headway_s: float = 0.5
    headway_decel_per_m: float = 2.0  # m/s^2 of braking per metre below that floor
    lost_after_s: float = 0.5
    lost_decel_mps2: float = 2.5
    lost_close_gap_m: float = 4.0  # lost while last seen this close: brake at once, hard
    lost_close_decel_mps2: float = 6.0
    lost_close_far_gap_m: float = 0.0  # >0: the lost-close latch also opens on a lead with less than a whole
    # mask whose network gap and geometric range both read at least this far. A lead 15 m ahead keeps 0-8
    # cells: with the whole-mask test alone a car that lost a close lead at dusk stood for good while the
    # lead drove on. The range must read far too: the network read a lead under the bonnet 6-8 m away. 0: off
    range_rate_window_s: float = 1.0  # the geometric range's rate: a line fitted over this window (the
    # range moves in steps of a feature row, up to 1.8 m at 4-6 m: a shorter fit reads those steps as speed)
    standstill_gap_m: float = 3.5  # a (nearly) standing ego closer than this waits until the lead's base
    # is seen on the road beyond it (a lead right in front hides its base under the bonnet, and the
    # network's estimates of what is left of it read metres too far)
    release_cells_fraction: float = 0.008  # the two latches open only on a mask of at least this share of
    # the feature cells (20 of the default 40 x 64; a lead 3-6 m ahead keeps 30-70)
    standstill_far_gap_m: float = 7.0  # the standstill latch also opens once every gap estimate (the
    # capped one too) puts a lead with less than a whole mask this far ahead (a lead right in front,
    # its base hidden under the bonnet, keeps a whole mask)
    standstill_memory_s: float = 3.0  # the gap estimates kept for the cap below
    gap_growth_mps: float = 1.0  # the gap may grow at most this fast: an estimate that jumps farther is capped
    lost_cells_fraction: float = 0.25  # a close lead whose mask shrinks below this share of its
    # median over the last second counts as lost (it leaves the image under the bonnet)
    lead_clearance_m: float = 0.2  # height of a car's lowest visible edge (bumper, sills) above the road
    geometric_max_m: float = 8.0  # the geometric range is used up to here: farther, a feature row spans
    # metres of road and its rate is noise (it braked a car that was 9 m too far behind)
    geometric_agree_fraction: float = 0.0  # >0: the geometric range is used only when it is at least this
    # share of both the network's gap and the gap used a step before (a blob that appears far nearer than
    # the lead is not the lead: a pedestrian beside the car, a zebra crossing at dusk, each stopped a car
    # 9-14 m behind). The gap used before keeps a real lead that closes in: a network that reads a close
    # lead metres too far (the shipped one read 6-8 m at 1-3 m) would otherwise have it left out; 0: always used
    lift_blob: str = "all"  # the mask's cells the network lifts into the BEV (StreamingEngine's lift_blob):
    # "largest" 8-connected blob, the "tracked" one (overlapping the cells lifted the frame before), or
    # "all" kept cells, as the network was trained. At dusk a second blob on a lit building face was pooled
    # with the lead and pulled the network's gap to 2.8 m for 5.3 (dusk seed 0, session 38)
    range_substride: int = 0  # >0: range on the mask logits bilinearly upsampled to cells of this many
    # pixels (the rows of the feature stride are 1.8 m apart at 4-6 m); 0: on the feature cells
    geometric_max_bearing_deg: float = 0.0  # >0: the geometric range is used only for a mask whose largest
    # blob lies within this angle of the car's axis (seen obliquely, the base nearest the car is the lead's
    # corner: 27-28 degrees off the axis in the roundabout it read 4.1 m for a gap of 6.5-6.9 m, and
    # braked the car behind the lead). 0: at any bearing
    range_rate_weighted: bool = False  # the geometric range's line fit weighs each reading by one over the
    # spacing of its row (a far row spans metres of road: a jump from it to a near row is not a speed)
    range_rate_near_only: bool = False  # the geometric range's rate is fitted only to readings nearer than
    # geometric_max_m, where the range is used (a reading there or farther empties the window): a lead
    # read on rows at 10.3, 5.7 and 3.9 m while 4.9-5.1 m ahead gave 5.4 m/s of closing for 2.0, a
    # time-to-collision of 0.73 s and a brake at once (accel_0_20 seed 0, session 31)
    policy_blend: float = 0.0  # >0: this share of the plan's acceleration is replaced by the following
    # policy's gap law (the expert's, control.longitudinal.gap_policy_accel) on the gap used (averaged over
    # estimate_window_s) and the lead's speed (the ego's plus the rate of the network's gap): gap feedback
    # and speed-matching damping. The plan matches the lead's speed but hardly corrects the gap (it closed
    # to 4.1 m behind a lead at 3.5 m/s, d* 5.75 m, and held it there) and swings after every stop. 0: off
    blend_net_speed_share: float = 0.0  # >0: the policy blend's lead speed is this share the network's own
    # (averaged over estimate_window_s) and the rest the ego's plus the rate of the network's gap. In
    # steady cruise that rate scattered by 0.34 m/s about the truth (the network's gap jumps by 0.5 m
    # for a few steps: +1.2 m/s for half a second and a command of +0.9 m/s^2), the network's averaged
    # speed by 0.21 m/s; but the network's speed lags a lead that brakes (0.69 m/s fast on average
    # while the lead slowed, route seed 0, session 22; the rate: 0.01). Measured, not shipped: a share of
    # 0.25-0.5 took route seed 0 from 24 jerk events to 21-23, but its avg e_long from 0.39 m to 0.41-0.46
    # and accel_0_20's max e_long from 4.64 m to 4.79 (session 23). 0: the rate alone
    pull_away_below_mps: float = 0.0  # >0: with standstill_hold_gap_m, once the hold has held the car and
    # until it is this fast again, the policy blend takes the lead's speed as the larger of its two
    # estimates, the network's own (averaged over estimate_window_s) and the ego's plus the rate of the
    # network's gap. Pulling away behind a lead that starts, the gap's rate (a line over
    # range_rate_window_s) rose a second late, and the car stood until the gap used had grown past d*(0):
    # it rolled 1.35-1.8 s after the lead (accel_0_20 and the route's starts, session 22). Only after
    # the hold: the network's speed of a lead that has just stopped lags by 0.5 s, and the car rolling
    # into the stop pulled away on it at +0.8 to +1 m/s^2 (route seed 0). 0: off
    pull_away_blend: float = 0.0  # >0 (with policy_blend on): in the same pull-away (held, and below
    # pull_away_below_mps) the policy blend replaces this share of the plan's acceleration instead of
    # policy_blend's (1: the gap law alone), fading linearly back to policy_blend's share at
    # pull_away_below_mps (the feed-forward below too: a step there from +3.0 to +2.2 m/s^2 was an
    # uncomfortable jerk event, accel_0_20 seed 2).
    # After the hold let go the command stayed 0.55-0.7 m/s^2 below the gap law's (+0.54 to +1.08) for
    # 0.5 s: the plan's quarter of it and the gap integral's term added -0.4 m/s^2, and the car rolled
    # 1.5 s after the lead (route seed 0, session 27's trace). 0: policy_blend's share
    pull_away_lead_accel: bool = False  # (with policy_blend on) in the same pull-away the gap law feeds the lead's
    # acceleration forward as the slope (at least 0) of the network's lead speed on a line over
    # lead_slowing_window_s (the law's k_accel_ff of it), as the expert's law does with the true one
    lead_rise_ff_mps2: float = 0.0  # >0 (with policy_blend on): at any speed, a network lead speed rising on
    # its lead_slowing_window_s line faster than this is fed forward to the gap law as the lead's acceleration
    # (the law's k_accel_ff of it). Behind a lead that sped up from 10 to 20 km/h at 2.5 m/s^2 the command
    # was +1.1 m/s^2 a second after the lead's start and the gap grew 2.3 m beyond d* (accel_10_20 seed 1,
    # session 29); in cruise the line's slope scatters by 0.23 m/s^2 and passed 0.7 in 61 of 5,217 steps
    # (route seed 0). 0: off
    lead_rise_ff_opening_mps2: float = 0.0  # >0: while the network's gap also opens faster than
    # lead_rise_ff_opening_rate_mps (its line over range_rate_window_s), a rise faster than this (below
    # lead_rise_ff_mps2) is fed forward already: a lead that speeds up pulls away, a scatter of its speed
    # does not. At 0.4 for every rise accel_10_20's max e_long fell from 1.50 to 1.27 m, but the route's
    # rose from 1.60 to 2.12 with 18 jerk events for 12 (seeds 0-2, session 43). At 0.4 while the gap opens
    # faster than 0.2 m/s: 1.34 m, the route's 1.75 (seed 2 2.23 against 1.50). Measured, not shipped
    # (BENCHMARKS.md, "The lead's speed in a turn"). 0: off
    lead_rise_ff_opening_rate_mps: float = 0.3
    turn_net_speed_yaw_deg: float = 0.0  # >0: while the network reads the lead turned more than this from the
    # car's heading, the policy blend takes the lead's speed as the slower of the ego's plus the rate of the
    # network's gap and the network's own (averaged over estimate_window_s). As the lead came out of a
    # right-angle turn the network read its range 0.7-1.6 m long (its yaw stopped near 48 degrees for a true
    # 66, then lagged it), the gap used grew from 5.4 to 6.2 m while the true one shrank from 5.5 to 4.8 m
    # (80.5-81.75 s), and the car came 1.74 m inside d*; the network's speed of the lead read 3.3-3.9 m/s for 3.5 (route
    # seed 0, session 43). The network's speed alone took that out, but in the U-turn it read the turning lead
    # 0.3 m/s fast where the gap's rate was right, and the car closed in (avg e_long 0.50 m against 0.31,
    # seeds 0-2; the roundabout 0.27 against 0.22). The slower of the two: the route's max 1.51 m against 1.60
    # (seed 0 1.50 against 1.88), the U-turn as without, the roundabout 0.30 / 0.81 m against 0.22 / 0.68.
    # Measured, not shipped (configs/supervisor/turn_speed.yaml; BENCHMARKS.md, "The lead's speed in a
    # turn"). 0: off
    lead_fall_ff_mps2: float = 0.0  # >0 (with policy_blend on): the same for a network lead speed falling on
    # that line faster than this: fed forward to the gap law as the lead's (negative) acceleration. Behind
    # the route's leads slowing at 1.2 m/s^2 into a stop the command was -0.2 m/s^2 for a second after the
    # lead began to slow and the car came 1.57 m inside d* (route seed 0 at 230.5 s, session 38). At 0.7
    # the car braked sooner (1.17 m inside there) but went on braking once it was slower than the lead and
    # beyond d*, stood 0.9 m beyond d*, and then lagged the lead's start (+1.75 m): route seeds 0-1 e_long
    # 0.34 / 1.75 and 0.33 / 1.89 m against 0.28 / 1.57 and 0.31 / 1.42. Measured, not shipped
    # (configs/supervisor/fall_ff.yaml; BENCHMARKS.md, "The lead's fall fed forward"). 0: off
    lead_fall_ff_fade_mps: float = 0.0  # >0: the fall's feed-forward fades out linearly as the car gets
    # slower than the lead's speed (the law's), gone when this much slower. At 0.5: route seeds 0-1 0.34 /
    # 1.49 and 0.30 / 1.88 m, no better (fall_ff_fade.yaml); 0: no fade
    lead_start_mps2: float = 0.0  # >0: the standstill hold also lets go once that slope is above this
    # (a lead that starts): on route seed 0's trace the 1-s slope of a standing lead's network speed stayed
    # within 0.22 m/s^2 (202 steps, both stops) and passed 0.3 0.3-0.55 s after the lead started, while the
    # averaged speed passed 0.5 m/s 0.70-0.75 s after it. 0: off
    speed_warmup: bool = False  # the network's lead speed is taken as the ego's while the velocity head has
    # compared frames fewer than its interval apart (the first 0.5 s of a run: it reads the speed that share
    # of the truth, 0.4-0.6 m/s for a lead at 4-5 m/s at the first frame), and the time-to-collision rule
    # braked at -7 m/s^2 and the gap law at -2.5 m/s^2 behind a lead that kept its speed: two uncomfortable
    # jerk events at the start of every run, and on the route a gap 2.1 m beyond d* at 2 s (seed 0). False: off
    estimate_window_s: float = 0.5  # the gap used and the network's lead speed averaged over this, for the
    # policy blend and the standing-lead test
    net_gap_scale: float = 1.0  # the network's gap is read as net_gap_offset_m + this * its straight gap:
    net_gap_offset_m: float = 0.0  # a calibration (fisheye-follow calibrate-gap fits it on held-out training
    # scenarios). By day the shipped network reads the gap 0.2-0.4 m long at 5-8 m, and the car, holding
    # what it read at d*, followed that much too close; at night it reads it true (session 21: a day
    # calibration put the car 0.38 m too far back on the night route). 1 and 0: as the network reads it
    gap_on_trail: bool = False  # with trail_blend: the network's distance to the lead is stretched by the
    # lead's trail, by its arc length from the car's projection to the lead over the straight distance (at
    # most max_trail_stretch). The metric's gap runs along the lead's path: in the roundabout it was 7.5 m
    # while the straight line the car held at d* was 6.3 m (route seed 0)
    max_trail_stretch: float = 1.5
    stop_taper_per_s: float = 0.0  # >0: the car brakes into a stop at most stop_taper_floor_mps2 + this * v
    # (m/s^2), where braking so to rest leaves stop_taper_room_m of the gap: at rest the car's deceleration
    # drops to 0 at once, and the -3.5 to -4 m/s^2 it stopped on were an uncomfortable jerk event at every
    # stop (route seed 0). 0: off
    stop_taper_floor_mps2: float = 0.3
    stop_taper_room_m: float = 1.0
    stop_taper_jerk_mps3: float = 0.0  # >0: the taper (on even with stop_taper_per_s at 0) brakes at most
    # sqrt(stop_taper_floor_mps2^2 + 2 * this * v), the braking that, released at this jerk, is down to the
    # floor as the car comes to rest; neither comfort_jerk_mps3 nor start_rise_mps3 holds back its release,
    # and the rise limit counts from the brake until the car is at rest (0.05 m/s), not from 0 below
    # STANDING_MPS. The linear taper asks for a release of 2 m/s^3 per m/s^2 of braking, the limits held it
    # back, and the car came to rest on -2.4 to -2.7 m/s^2 (route_night seed 0, session 30; route seed 0,
    # session 29: -0.9 and -1.8), an uncomfortable jerk event at each stop. It acts at any speed where its room
    # test passes, and read ahead it brakes less than that test assumes: from 5 m/s the PBD fell to 1.82 m
    # (2.88 without it; session 30, smooth_stop.yaml). 0: the linear taper
    stop_taper_ahead_s: float = 0.35  # the jerk-bounded taper reads its curve at the speed this much later at
    # the last command's braking: the odometry's speed is a frame old and the actuator lags 0.15 s; on the
    # curve at the measured speed the car still came to rest on -1.5 to -1.9 m/s^2, at 0.2 s ahead on -0.66
    # (route seed 0), at 0.35 s on -0.36 and -0.09 with no event (route and route_night seed 0, the first
    # stop, session 30)
    start_rise_mps3: float = 0.0  # >0: below start_rise_below_mps the command rises at most this fast, from
    # 0 at rest (a standing car's brake is released at once): the car pulled away on a step from -1 to
    # +0.9 m/s^2, an uncomfortable jerk event at every start. 0: off
    start_rise_below_mps: float = 2.0
    comfort_jerk_mps3: float = 0.0  # >0: a moving car's command changes at most this fast (m/s^3), both ways
    # (control.longitudinal.jerk_limited, as the expert's command at its GapControllerGains.comfort_jerk_mps3),
    # except that it brakes harder at once when the gap is below min_gap_m, the time-to-collision below
    # min_ttc_s or the lead brakes harder than lead_hard_brake_mps2, and is as asked the step after:
    # released at the limit, a two-step brake on a misread lead speed slowed the car from 3.8 to 1.0 m/s
    # and it lost the lead in the roundabout (seed 2, session 29; braking at once also for the
    # lead_brake_mps2 line after its hold brought back the brake pulses of the route's stops). Through the
    # actuator's 0.15-s lag a step of the command by more than 0.4 m/s^2 is an uncomfortable jerk event:
    # behind a lead slowing at 1.2 m/s^2 to a stop the rules and the gap law asked -1.7, -4.0, -3.0, -2.1
    # m/s^2 in four steps, and each of the route's two stops was 6-7 events (route seed 0, session 27's
    # trace: 14 of its 23). 0: off
    comfort_release_mps3: float = 0.0  # >0: once a rule has braked the car (or braked it at once), the
    # command rises back towards the one asked at most this fast (m/s^3) instead of comfort_jerk_mps3, until
    # it is back on it or the car is at rest (below STANDING_MPS): released at 2.4 m/s^3 from a -7 m/s^2
    # brake that a misread lead speed set, the car slowed from 3.9 to 1.4 m/s behind a lead at 3.5 m/s and
    # fell 6.5 m behind (route_night seed 0, session 29). 0: at comfort_jerk_mps3
    comfort_release_from_mps2: float = 0.0  # >0: comfort_release_mps3 only for a brake that went at least this
    # hard (m/s^2); a gentler one is released at comfort_jerk_mps3. With the refitted velocity head (session
    # 35) the stop-behind rule's brake of 2-3 m/s^2 into the route's first stop relented by up to 0.56
    # m/s^2 a step as the head's reading scattered, and released at 10 m/s^3 that was one to three jerk events
    # at each stop (route seeds 0 and 2; in their first 70 s one event each at 3.5, two and four without).
    # 0: every brake a rule set
    lead_surge_mps2: float = 0.0  # >0: while a network lead speed rises on its lead_slowing_window_s line
    # faster than this (a lead that surges away), and until the command is back on the one asked, the
    # command rises at up to surge_jerk_mps3 instead of comfort_jerk_mps3 and start_rise_mps3. Behind the
    # lead speeding up from 10 to 20 km/h at 2.5 m/s^2 the gap law asked +2.4 m/s^2 0.4-0.6 s before the
    # command at 2.4 m/s^3 got there, and the gap grew 1.49 / 1.84 / 1.92 m beyond d* (accel_10_20 seeds
    # 0-2, session 36; with comfort_jerk_mps3 at 5 throughout 1.12 / 1.41 / 1.61). Only once the velocity
    # head has had all its frames for a whole line (at the start the line runs from the warm-up's speed,
    # the car's, to the head's, and passed 2.7 m/s^2 on route seed 0 at 1.3 s). At 2 m/s^2 (surge.yaml) from
    # 10 km/h 1.57 m, from rest 2.47 (1.75, 2.76 without), one jerk event a start; but the line also passed 2
    # on the route's pull-aways and where the head's reading scattered at dusk, night and in rain (UJ/km route
    # 3.9 against 3.4, dusk 7.1 against 4.6; the Intel Xeon of session 36). 0: off
    surge_jerk_mps3: float = 5.0
    lateral_jerk_mps3: float = 0.0  # >0: the steering command moves at most so fast that the lateral
    # acceleration it asks at the car's speed, v^2 tan(steer) / wheelbase, changes by no more than this per
    # second (no limit at rest): against the steering's step at the trail's kink trail_smooth_m describes. At
    # 2 m/s^3 (lateral.yaml, session 37) the route's UJ fell from 3.4 to 2.1/km, but the limit lags the
    # pure-pursuit loop: in the dusk route's roundabout (seed 0) the steering overshot to -0.53 rad, the car
    # swung 2.7 m off the lead's path, lost it and hit a car. Not shipped (trail_smooth_m takes the kink out
    # instead). 0: off
    gap_integral_gain: float = 0.0  # >0: m/s^2 added per metre-second of the averaged gap used beyond
    # d*(v): integral gap feedback, which the proportional blend lacks. The plan asks for a little
    # acceleration at a steady gap, and the blend balanced it 0.19 m inside d* (route seed 0, the lead
    # cruising). It integrates only while the car moves (above 1 m/s), the gap is within
    # gap_integral_band_m of d*, and no rule braked the step before; 0: off
    gap_integral_band_m: float = 1.5
    gap_integral_max_mps2: float = 0.3  # the integral's share of the command is kept within this
    lead_brake_mps2: float = 0.0  # >0: a lead whose network speed falls faster than this (a line over
    # lead_brake_window_s) is taken to keep braking so, and the car brakes to stop lead_stop_margin_m
    # behind where it will stand (the expert's rule, on estimates): the plan and the TTC rules, which take
    # the lead's speed as it is, began braking 0.7 s after a lead at 5 m/s did. 0: off
    lead_brake_window_s: float = 0.4
    lead_brake_hold_s: float = 0.0  # >0: the lead counts as braking only once that fall has lasted this long
    # without a break (0: at once). The network's speed of a lead cruising at 3.5 m/s scatters by 0.5 m/s
    # (4.44 to 3.46 m/s in 0.3 s), and the line fired for 1-3 steps at a time: brake pulses of -1.7 to
    # -2.9 m/s^2. A hold of 0.15 s took route seed 0 from 25 jerk events to 16
    lead_hard_brake_mps2: float = 0.0  # >0: a fall of the lead_brake_window_s line faster than this counts at
    # once, without lead_brake_hold_s. Behind a lead that braked from 5 m/s at 6 m/s^2 the line passed -2.5
    # at 15.55 s, -3.4 at 15.60 and -4.3 at 15.65, and the hold put the brake at 15.70 s, 0.8 s after the
    # lead's, where each 0.05 s costs the car 0.25 m of the gap it stops at (brake_5 seed 0, session 29);
    # on route seed 0's trace the line of a lead slowing at 1.2 m/s^2 never fell below -3 (5,880 steps). 0: off
    lead_hard_brake_closing_mps: float = 0.0  # >0: the hard test counts only while the network's gap also
    # shrinks faster than this (its line over range_rate_window_s): in the roundabout the network's speed of a
    # lead at a steady 4 m/s fell from 3.8 to 2.9 m/s in 0.25 s while its gap held (its rate -0.07 m/s), the
    # test fired, and the car braked at -3.6 m/s^2 and fell 5.6 m behind d* (seed 2, session 29); behind the
    # lead braking from 5 m/s the rate was -0.52 to -0.90 m/s when the line passed -2.5 to -4.3. 0: off
    lead_hard_brake_steady: bool = False  # the hard test counts only while the lead's pose holds still
    # (lead_steady_lateral_m): a car cannot jump sideways. On route seed 2 at 281 s a second blob beside
    # the lead pulled the network's lead 1.0 m sideways and up to 1.9 m nearer for 0.25 s, the refitted
    # velocity head's speed fell from 5.5 to 3.7 m/s and the hard test braked the car at -4.2 m/s^2 for
    # three steps behind a lead cruising at 5.5 m/s (session 35); the lateral scatter was 0.35-0.37 m
    # there, 0.02-0.04 m behind the leads braking from 3.5 and 5 m/s. With lead_steady_lateral_m at 0 no
    # lead counts as steady, and the hard test never passes
    lead_loom_per_s: float = 0.0  # >0: the hard test also passes, whatever lead_hard_brake_mps2 says, for a
    # lead whose network speed falls faster than lead_brake_mps2 (and gap closes, the same gate) while its
    # mask grows faster than this: the slope (1/s) of ln(lifted mask cells) on a line over
    # lead_brake_window_s. A lead closing at c m/s from d m grows its image at 2c/d per second (looming),
    # seen in the mask before the network's speed has fallen: behind a lead braking from 5 m/s at 14.9 s
    # the slope passed 0.8 at 15.50 s and the speed line -2 at 15.55, while the hard test fired at
    # 15.65, where each 0.05 s costs the car 0.25 m of the gap it stops at (brake_5 seed 0, session 33's
    # replay). The mask grows as fast behind a lead that slows gently while the car closes in (the
    # route's stops, 0.84-0.89 at 1.4 m/s of closing from 5.5 m), so the growth alone does not tell a
    # hard brake: it only waives the hold for a lead that already falls. The last slope is kept through a
    # step without cells. At 0.6 over near_range_rate.yaml the car stopped 3.00 m behind the lead braking
    # from 5 m/s (PBD over seeds 0-2; 2.88 without), but it also braked at once, and jerked, into the
    # route's stops, where the network's line of the slowing lead passes -2 too: 4.1 jerk events/km on the
    # route (3.0; route seed 1 at 64.2 s; at 0.4, seed 0 at 65.35 and 230.25 s, a step from -1.8 to -4.8
    # m/s^2). Not shipped (session 33). 0: off
    lead_slowing_mps2: float = 0.0  # >0: a second, slower test of the same kind: a lead whose network speed
    # falls faster than this on a line over lead_slowing_window_s (for lead_brake_hold_s) is taken to keep
    # slowing so. A lead that slows gently to a stop (1.2 m/s^2 at the route's stops) hardly ever crossed
    # lead_brake_mps2, and the car, on the plan and the gap law with the network's late lead speed, stood
    # 1.9 m behind it (d* 4 m). Alone this changes little (the room share holds its braking to half the
    # way); with lead_steady_lateral_m the car stood 3.3-4.3 m behind it (route seed 0, session 22).
    # In cruise it fires too, but then mostly asks less than the rule's 1 m/s^2:
    # offline, on route seed 0's trace, it braked harder than the command in 10 of the 5,880 steps where
    # the lead kept its speed (-1.0 to -1.7 m/s^2, right after the lead had slowed). 0: off
    lead_slowing_window_s: float = 1.0
    lead_standing_mps: float = 0.0  # >0: a lead whose network speed (averaged over estimate_window_s) is
    # below this is taken to stand, and the car brakes to stop lead_stop_margin_m behind it. 0: off
    lead_stop_margin_m: float = 3.5  # the gap aimed for behind a braking or standing lead
    standstill_hold_gap_m: float = 0.0  # >0: a car below STANDING_MPS whose gap used (averaged over
    # estimate_window_s) is below this, behind a lead that stands (its averaged network speed below
    # lead_standing_mps), brakes at standstill_hold_mps2 and no harder unless the gap is below min_gap_m:
    # it stops gently and stays. The network reads a standing lead at 0.1-0.9 m/s, the plan and the gap
    # law crept the standing car 0.5 m closer in two moves of +0.4 m/s^2, and each stop at the end of
    # those, on -0.6 to -1 m/s^2, was an uncomfortable jerk event (route seed 0, session 22). 0: off
    standstill_hold_mps2: float = 0.3
    lead_stop_room_share: float = 0.0  # ... but the braking distance is at least this share of the way to
    # where the lead will stand: on the dusk route the network read the gap 2.3 m short for a second (it
    # lifted a standing car with the lead), the margin asked for -7 m/s^2, and the car stood while the
    # lead drove away (lost at 1.22 km)
    lead_steady_lateral_m: float = 0.0  # >0: the room share applies only while the network's lateral lead
    # position scatters more than this (its standard deviation over estimate_window_s); a lead whose pose
    # holds still is stopped behind with the whole margin. A car cannot jump sideways: in the braking
    # scenarios the scatter stayed within 0.05 m, while out of the dusk turn, where the network read the
    # gap 2.3 m short, the lead's lateral position jumped by up to 2.0 m from one step to the next
    # (a scatter of 0.3-0.8 m from the first short reading on). 0: the room share always applies
    trail_blend: float = 0.0  # >0: the car steers on a path moved this share of the way from the plan onto
    # the lead's trail, each waypoint at its arc length along the trail from the car's projection on it.
    # The trail keeps the lead's positions in the odometry frame (smoothed as the multi-stage planner's
    # input is): the network's distance to the lead, off the axis on the bearing of the mask's largest blob
    # (the camera model's rays; 30-70 degrees off the axis the network's own bearing read 10-35 degrees too
    # near it, and a trail of it lost the lead in the roundabout). The plan runs parallel to the lead's path
    # and cuts turns (up to 1.7 m inside the roundabout). 0: off
    trail_smooth_m: float = 0.0  # >0: the trail the car steers on is averaged over this much of its length
    # (control.pure_pursuit.smoothed_path: a spatial filter, no lag). Where the lead had stood at a stop its
    # trail kinks sideways as the network's lateral reading drifts once the lead drives off and its range
    # grows (0.42 and 0.24 m within half a metre, route seeds 0 and 1 at the second stop); the car reaches
    # the kink 3.5 m later at 4 m/s, and pure pursuit, 2.7 m ahead of the pose 0.2 s on, stepped the
    # steering from 0 to -0.30 rad in 0.15 s: 4.3 m/s^3, two lateral jerk events (the expert's lateral
    # jerk on the route is at most 2.3 m/s^3, session 37). At 3 m (trail_smooth.yaml, shipped since
    # session 37) the route's UJ fell from 3.4 to 1.4/km, the roundabout's from 6.3 to 0. 0: the kept
    # points as they are
    trail_mask_bearing_deg: float = 10.0  # the trail's positions take the network's own bearing of the lead
    # within half this angle of the axis, the mask's beyond it, and a linear mix between: near the axis the
    # network's bearing is within 1 degree, while the mask's largest blob can take in a parked car beside
    # the lead (in narrow, 20 cm beside its path, it pulled the bearing 4-10 degrees aside; the car hit it)
    trail_agree_deg: float = 0.0  # >0: where the network's bearing counts (the mix above), a position whose
    # mask bearing differs from it by more than this is left out of the trail. 0: all kept
    trail_gate_m: float = 0.0  # >0: a position farther than this from where the trail's line fit puts the
    # lead now is left out of the trail, until positions have been left out for trail_gate_reset_s without a
    # break (then the trail starts again from the new one). A lead cannot jump sideways: out of a right turn
    # in the rain, full13 (session 25) read the lead 3-5 m to the left of where it was for 0.7 s (the mask
    # split into two blobs, and the network's pose and the largest blob went to the other); the trail took
    # those positions in, the car steered to the limit both ways, drove in circles and hit an obstacle. 0: off
    trail_gate_reset_s: float = 1.0


def supervisor_config(supervisor, checkpoint=None) -> "SupervisorConfig":
    """The supervisor an agent runs with. ``supervisor``: a :class:`SupervisorConfig` (as it is);
    ``False`` (off); ``True`` (the settings ``checkpoint`` was released with, see
    :func:`checkpoint_supervisor`; the defaults without a checkpoint); or a mapping of fields that
    replace those settings (e.g. from :func:`read_supervisor_fields`)."""
    if isinstance(supervisor, SupervisorConfig):
        return supervisor
    if supervisor is False:
        return SupervisorConfig(enabled=False)
    base = checkpoint_supervisor(checkpoint) if checkpoint is not None else SupervisorConfig()
    return base if supervisor is True else replace(base, **supervisor)


def _supervisor_fields(data, where: str) -> dict:
    """``data`` checked as a mapping of :class:`SupervisorConfig` fields (``enabled`` aside), each
    of its field's type; errors name ``where``."""
    from ..errors import FisheyeFollowError

    names = {f.name for f in fields(SupervisorConfig)} - {"enabled"}
    if not isinstance(data, dict) or set(data) - names:
        raise FisheyeFollowError(f"supervisor config {where}: expected a mapping of {sorted(names)}; "
                                 f"unknown: {sorted(set(data) - names) if isinstance(data, dict) else data!r}")
    out = {}
    for k, v in data.items():
        kind = type(getattr(SupervisorConfig(), k))
        if kind is bool:
            ok, what = isinstance(v, bool), "true or false"
        elif kind is str:  # lift_blob, the one choice
            ok, what = v in LIFT_BLOB_MODES, f"one of {', '.join(LIFT_BLOB_MODES)}"
        else:
            ok = not isinstance(v, bool) and isinstance(v, (int, float)) and (kind is not int or v == int(v))
            what = "an integer" if kind is int else "a number"
        if not ok:
            raise FisheyeFollowError(f"supervisor config {where}: {k} must be {what}, got {v!r}")
        out[k] = kind(v)
    return out


def read_supervisor_fields(path) -> dict:
    """The :class:`SupervisorConfig` fields of a YAML mapping, e.g. ``headway_gap_m: 4.0``; unknown
    fields and non-numbers are errors."""
    from pathlib import Path

    import yaml

    from ..errors import FisheyeFollowError

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise FisheyeFollowError(f"supervisor config {path}: {exc}") from exc
    return _supervisor_fields(data, str(path))


def load_supervisor_config(path) -> SupervisorConfig:
    """A YAML file's fields over the defaults (see :func:`read_supervisor_fields`)."""
    return SupervisorConfig(**read_supervisor_fields(path))


def checkpoint_supervisor(checkpoint) -> SupervisorConfig:
    """The supervisor settings a released checkpoint was measured with (``release
    --supervisor-config``), over the defaults; the defaults for a checkpoint that records none."""
    from ..model.train import read_checkpoint

    data = read_checkpoint(checkpoint, mmap=True).get("supervisor", {})
    return SupervisorConfig(**_supervisor_fields(data, f"of {checkpoint}"))


def supervisor_changes(sup: SupervisorConfig) -> dict:
    """The fields of ``sup`` that differ from the defaults (``enabled`` aside)."""
    default = SupervisorConfig()
    return {f.name: getattr(sup, f.name) for f in fields(sup)
            if f.name != "enabled" and getattr(sup, f.name) != getattr(default, f.name)}


class E2EAgent:
    privileged = False

    def __init__(self, net, name: str = "e2e", device="cpu", amp_dtype=None,
                 supervisor: SupervisorConfig = SupervisorConfig()):
        """``net``: a FollowNet or a streaming-engine backend (see :class:`StreamingEngine`)."""
        self.name = name
        self.engine = StreamingEngine(net, device, amp_dtype, lift_blob=supervisor.lift_blob)
        if supervisor.enabled and not self.engine.cfg.use_mask:
            from ..errors import FisheyeFollowError

            raise FisheyeFollowError("the supervisor ranges and tracks the lead by the mask that the network "
                                     "lifts, and a network without the semantic mask lifts every cell: run it "
                                     "with --no-supervisor")
        self.follower = WaypointFollower()
        self.sup = supervisor
        self._ground_x = mask_ground_range(self.engine.cfg, supervisor.lead_clearance_m)
        sub = supervisor.range_substride
        self._ground_x_fine = (mask_ground_range(self.engine.cfg, supervisor.lead_clearance_m, stride=sub)
                               if sub else None)
        hf, wf = self.engine.cfg.feature_size
        self._n_cells = hf * wf
        self._azimuth, self._camera_xy = cell_azimuths(self.engine.cfg)
        self._trail = LeadTrail(PlannerConfig())  # for trail_blend
        self.reset()

    def reset(self) -> None:
        self.engine.reset()
        self._trail.reset()
        self.last_seen_t: float | None = None
        self.last_cmd = Command(0.0, 0.0)
        self.interventions = {"ttc_or_gap": 0, "lead_lost": 0, "fault": 0, "trail_gate": 0, "surge": 0,
                              "lateral": 0, "second_blob": 0}  # second_blob: steps lift_blob left a blob out
        self.last_output: EngineOutput | None = None
        self.last_steer_path: np.ndarray | None = None  # (M, 2) ego frame, with trail_blend (pictures, traces)
        self.last_gap_m: float | None = None
        self._ranges: list[tuple[float, float, float]] = []  # (t_s, geometric gap, fit weight) over the rate window
        self._range_rate = 0.0  # d(gap)/dt (m/s; negative: closing)
        self._geo_of: tuple = (None, None, None)  # (output, t_s, its geometric gap) of the last call
        self._bearing_of: tuple = (None, None, None)  # (output, t_s, its mask bearing) of the last call
        self._cells: list[tuple[float, int]] = []  # (t_s, lifted mask cells) over the last second
        self._net_gaps: list[tuple[float, float, float]] = []  # (t_s, the network's gap, 1) over the rate window
        self._lead_speeds: list[tuple[float, float, float]] = []  # (t_s, the network's lead speed, 1)
        self._lead_speeds_slow: list[tuple[float, float, float]] = []  # the same, for lead_slowing_mps2
        self._log_cells: list[tuple[float, float, float]] = []  # (t_s, ln lifted mask cells, 1), lead_loom_per_s
        self._mask_growth: float | None = None  # their line's slope (1/s), the last one measured
        self._braking_since: float | None = None  # when the lead's speed line began to fall fast
        self._trail_stretch = 1.0  # gap_on_trail's stretch of the network's distance this step
        self._trail_jumped_since: float | None = None  # trail_gate_m: since when positions are left out
        self._guard_t: float | None = None  # the last step that went through the supervisor's rules ...
        self._guard_dt: float | None = None  # ... and the time since the one before it (None: the first)
        self._gap_integral_ms = 0.0  # the time integral of the gap beyond d* (m s), for gap_integral_gain
        self._braked = False  # a rule braked the last guarded step
        self._urgent = False  # the last guarded step's gap, time-to-collision or hard-braking lead: brake at once
        self._was_urgent = False  # ... and the step's before
        self._release_low_mps2 = 0.0  # the hardest command since _releasing was set (0 while not)
        self._releasing = False  # comfort_release_mps3: a rule braked, and the command is not back on the asked
        self._hard_braking = False  # the lead's speed line fell faster than lead_hard_brake_mps2 (the last step)
        self._net_gap_rate: float | None = None  # the network gap's rate this step (m/s; negative: closing)
        self._lead_lines: tuple = (None, None)  # this step's _lead_speed_lines (m/s^2), for traces
        self._asked_mps2: float | None = None  # this step's guarded command before _comfort (m/s^2), for traces
        self._surging = False  # lead_surge_mps2: the lead surges away, or the command has not caught up since
        self._step_t: float | None = None  # the last step's time, and the time since the one before it (s) ...
        self._step_dt: float | None = None  # ... for lateral_jerk_mps3 (None: the first step)
        self._speed_whole_since: float | None = None  # since when the velocity head has had all its frames
        self._recent: list[tuple[float, float, float, float]] = []  # (t_s, gap used, lead speed, lateral
        # lead position) over estimate_window_s
        self._gaps: list[tuple[float, float]] = []  # (t_s, gap used) over the standstill memory
        self._standing_close = False  # latched: stopped close behind the lead
        self._held = False  # the standstill hold held the car since it was last pull_away_below_mps fast
        self._standstill_armed = True  # the latch sets only when the car has come to rest since its last release
        self._lost_close = False  # latched when a close lead is lost: stop until it is seen well ahead

    def step(self, obs: Observation) -> Command:
        odo = obs.odometry
        out = self.engine.step(obs.image, obs.t_s, odo.pose_odom, (odo.speed_mps, odo.yaw_rate_radps))
        self.last_output = out
        self.interventions["second_blob"] += out.dropped_cells > 0
        self._asked_mps2, self._lead_lines = None, (None, None)  # (set again where the rules run)
        self._step_dt = None if self._step_t is None else obs.t_s - self._step_t
        self._step_t = obs.t_s
        v = float(odo.speed_mps) if np.isfinite(odo.speed_mps) else 0.0
        yaw_rate = float(odo.yaw_rate_radps) if np.isfinite(odo.yaw_rate_radps) else 0.0
        self._extend_trail(out, obs)
        trail = self._recent_trail(odo.pose_odom)
        self._trail_stretch = self._stretch_on_trail(trail)
        waypoints = self._waypoints(out, obs)
        seen = waypoints is not None and out.mask_cells > 0 and not self._vanishing(out.mask_cells, obs.t_s, v)
        if seen:
            self.last_seen_t = obs.t_s
        if waypoints is None:
            self.interventions["fault"] += 1
            return self._slow_down(v)
        self.last_steer_path = self._steer_path(waypoints, trail)
        cmd = self.follower.command(waypoints, v, yaw_rate, self.last_steer_path)
        if self.sup.enabled:
            lost_for = obs.t_s - (self.last_seen_t if self.last_seen_t is not None else obs.t_s)
            close = self.last_gap_m is not None and self.last_gap_m < self.sup.lost_close_gap_m
            if not seen and close and v >= STANDING_MPS:
                # a lead cannot go under the bonnet of a standing car: one that pulls away from it
                # loses mask cells as it goes (measured: 4 of 45 for a frame), and latching here
                # held the car 2 s while the lead drove off; the standstill latch guards it instead
                self._lost_close = True
            if self._lost_close and seen:  # released once the lead is seen whole and its base not close
                geo = self._geometric_gap(out, obs.t_s)  # (or, when asked, small and far ahead)
                based = self._whole(out) and geo is not None and geo >= self.sup.lost_close_gap_m
                self._lost_close = not (based or self._far_small_lead(out, geo))
            if self._lost_close or (not seen and lost_for > self.sup.lost_after_s):
                self.interventions["lead_lost"] += 1
                return self._slow_down(v, self.sup.lost_close_decel_mps2 if self._lost_close else
                                       self.sup.lost_decel_mps2)
            cmd = self._guard(cmd, out, v, obs.t_s)
            self._asked_mps2 = cmd.accel_mps2
            cmd = self._steer_comfort(self._comfort(cmd, v), v)
        self.last_cmd = cmd
        return cmd

    def supervisor_state(self) -> dict:
        """What the supervisor held after the last step (for traces): the mask's largest blob (cells, and
        its ``(row, col)`` that meets the road nearest), the gap it used and the geometric one (m, None
        where there was none this step), the geometric range's rate and the network gap's (m/s, negative:
        closing; None while not known), the mask's
        growth (1/s, with ``lead_loom_per_s``), the slopes of the network's lead speed on its two lines
        (``lead_brake_window_s`` and ``lead_slowing_window_s``, m/s^2; None where not fitted), its two
        latches, the command its rules asked before the comfort limits and the command it gave."""
        out = self.last_output
        geo = self._geo_of[2] if self._geo_of[0] is out and out is not None else None
        blob = largest_blob(out.keep) if out is not None and out.keep is not None else None
        cell = None if blob is None or self._ground_x is None else nearest_ground_cell(blob, self._ground_x)
        return {"blob_cells": 0 if blob is None else int(blob.sum()),
                "blob_cell": None if cell is None else [int(c) for c in cell],
                "gap_used_m": self.last_gap_m, "geometric_gap_m": geo, "range_rate_mps": self._range_rate,
                "net_gap_rate_mps": self._net_gap_rate,
                "mask_growth_per_s": self._mask_growth,
                "lead_line_short_mps2": self._lead_lines[0], "lead_line_long_mps2": self._lead_lines[1],
                "asked_mps2": self._asked_mps2,
                "lost_close": self._lost_close, "standing_close": self._standing_close,
                "accel_mps2": self.last_cmd.accel_mps2, "steer_rad": self.last_cmd.steer_rad}

    def _extend_trail(self, out: EngineOutput, obs: Observation) -> None:
        """With ``trail_blend``, a lead seen this step joins the trail: the network's distance to it, on
        the network's bearing near the axis and the mask's off it (``trail_mask_bearing_deg``)."""
        if not self.sup.enabled or self.sup.trail_blend <= 0.0 or out.lead_pose is None or out.mask_cells == 0:
            return
        mask_bearing = self._mask_bearing(out, obs.t_s)
        if mask_bearing is None:
            return
        x, y = float(out.lead_pose[0]), float(out.lead_pose[1])
        own = math.atan2(y - self._camera_xy[1], x - self._camera_xy[0])
        half = 0.5 * math.radians(self.sup.trail_mask_bearing_deg)
        w = min(max((abs(own) - half) / half, 0.0), 1.0) if half > 0 else 1.0
        agree = self.sup.trail_agree_deg
        if agree > 0.0 and w < 1.0 and abs(mask_bearing - own) > math.radians(agree):
            return
        lead_xy = on_bearing((x, y), (1.0 - w) * own + w * mask_bearing, self._camera_xy)
        if self._trail_jump(obs.t_s, obs.odometry.pose_odom, lead_xy):
            return
        self._trail.add(obs.t_s, obs.odometry.pose_odom, lead_xy)

    def _trail_jump(self, t_s: float, odom_pose, lead_xy) -> bool:
        """With ``trail_gate_m``: whether ``lead_xy`` (ego frame of ``odom_pose``) is farther than that from
        where the trail's line fit puts the lead at ``t_s``, and positions have been left out for less
        than ``trail_gate_reset_s``; after that long the trail is reset and the position starts it anew."""
        gate = self.sup.trail_gate_m
        off = self._trail.off_fit_m(t_s, odom_pose, lead_xy) if gate > 0.0 else None
        if off is None or off <= gate:
            self._trail_jumped_since = None
            return False
        if self._trail_jumped_since is None:
            self._trail_jumped_since = t_s
        if t_s - self._trail_jumped_since < self.sup.trail_gate_reset_s:
            self.interventions["trail_gate"] += 1
            return True
        self._trail.reset()
        self._trail_jumped_since = None
        return False

    def _mask_bearing(self, out: EngineOutput, t_s: float) -> float | None:
        """The bearing (rad) of the largest blob of ``out``'s mask, None without one; computed once per
        step (the trail and the geometric range's bearing limit both ask for it)."""
        if self._bearing_of[0] is not out or self._bearing_of[1] != t_s:
            ok = out.keep is not None and out.keep.shape == self._azimuth.shape
            self._bearing_of = (out, t_s, blob_bearing(out.keep, self._azimuth) if ok else None)
        return self._bearing_of[2]

    def _steer_path(self, waypoints: np.ndarray, trail: np.ndarray | None) -> np.ndarray | None:
        """The path to steer on with ``trail_blend`` (``(1 + K, 2)`` ego frame) from the plan and the
        :meth:`_recent_trail`; None without it (the plan's)."""
        if trail is None:
            return None
        b = self.sup.trail_blend
        plan = np.concatenate([np.zeros((1, 2)), np.asarray(waypoints, np.float64)])
        dist = np.cumsum(np.hypot(*np.diff(plan, axis=0).T))
        return (1.0 - b) * plan + b * points_along_path(smoothed_path(trail, self.sup.trail_smooth_m), dist)

    def _recent_trail(self, odom_pose) -> np.ndarray | None:
        """With ``trail_blend``, the trail in the ego frame, oldest first ``(M, 2)``, back from the lead no
        farther than twice its distance and 5 m along it (no loop that comes back near the car); None
        without it, or before the lead joined the trail."""
        if not self.sup.enabled or self.sup.trail_blend <= 0.0 or len(self._trail) == 0:
            return None
        trail = self._trail.trail_ego(odom_pose)  # head (the lead now) first
        head_m = float(np.hypot(*trail[0]))
        seg = np.hypot(*np.diff(trail, axis=0).T)
        n = 1 + int(np.searchsorted(np.cumsum(seg), 2.0 * head_m + 5.0))
        return trail[:n][::-1]

    def _stretch_on_trail(self, trail: np.ndarray | None) -> float:
        """With ``gap_on_trail``: the :meth:`_recent_trail`'s arc length from the car's projection to the
        lead over the straight distance to it, within 1 and ``max_trail_stretch``; 1 otherwise."""
        if not self.sup.gap_on_trail or trail is None:
            return 1.0
        chord = float(np.hypot(*trail[-1]))
        if chord < 1.0:
            return 1.0
        return min(max(arc_length_to_end(trail) / chord, 1.0), self.sup.max_trail_stretch)

    def _waypoints(self, out: EngineOutput, obs: Observation) -> np.ndarray | None:
        """The plan to follow, None on a fault (the multi-stage agent plans here from the explicit outputs)."""
        return out.waypoints

    def _vanishing(self, cells: int, t_s: float, v: float) -> bool:
        """A lead last seen close whose mask collapses (it leaves the image below the bonnet) while
        the car moves (``v`` m/s: a standing car's lead cannot go under its bonnet)."""
        self._cells = [c for c in self._cells if t_s - 1.0 <= c[0] < t_s] + [(t_s, int(cells))]
        close = self.last_gap_m is not None and self.last_gap_m < self.sup.lost_close_gap_m
        recent = float(np.median([c[1] for c in self._cells]))
        return (close and v >= STANDING_MPS and len(self._cells) >= 5
                and cells < self.sup.lost_cells_fraction * recent)

    def _whole(self, out: EngineOutput) -> bool:
        """Enough of a lead kept to trust its lowest cells as its base: a lead right in front leaves
        fragments of a few cells (measured: 4-12 of 2,560), whose lowest row meets the road metres
        beyond the real bumper and released a car standing 1.6 m behind a stopped lead."""
        return out.mask_cells >= self.sup.release_cells_fraction * self._n_cells

    def _network_gap(self, out: EngineOutput) -> float:
        """The network's bumper gap (m) to its lead, on the straight line (stretched along the trail with
        ``gap_on_trail``), calibrated (``net_gap_scale``, ``net_gap_offset_m``)."""
        x, y = float(out.lead_pose[0]), float(out.lead_pose[1])
        raw = straight_gap_m(x * self._trail_stretch, y * self._trail_stretch)
        return self.sup.net_gap_offset_m + self.sup.net_gap_scale * raw

    def _far_small_lead(self, out: EngineOutput, geo: float | None) -> bool:
        """With ``lost_close_far_gap_m``: a lead with less than a whole mask that the network and the
        geometric range ``geo`` (m) both put at least that far ahead."""
        far = self.sup.lost_close_far_gap_m
        return (far > 0.0 and geo is not None and geo >= far and not self._whole(out)
                and self._network_gap(out) >= far)

    def _velocity_head_warming(self, out: EngineOutput) -> bool:
        """Whether the velocity head has not had all its frames yet (the engine's ``k_keep``)."""
        return out.velocity_frames < self.engine.k_keep

    def _surges(self, out: EngineOutput, t_s: float, slow_a: float | None) -> bool:
        """With ``lead_surge_mps2``: whether the network's lead speed rises faster than that on its
        ``lead_slowing_window_s`` line (``slow_a``), the velocity head having had all its frames for a
        whole line."""
        if self._velocity_head_warming(out):
            self._speed_whole_since = None
        elif self._speed_whole_since is None:
            self._speed_whole_since = t_s
        whole = (self._speed_whole_since is not None
                 and t_s - self._speed_whole_since >= self.sup.lead_slowing_window_s - 1e-9)
        return whole and slow_a is not None and slow_a > self.sup.lead_surge_mps2

    def _lead_speed(self, out: EngineOutput, v: float) -> float:
        """The network's lead speed (m/s, at least 0); the ego's ``v`` while the velocity head warms up
        (``speed_warmup``)."""
        if self.sup.speed_warmup and self._velocity_head_warming(out):
            return v
        return max(float(out.lead_speed_mps), 0.0)

    def _slow_down(self, v: float, decel_mps2: float | None = None) -> Command:
        self._surging = False
        a = -(decel_mps2 or self.sup.lost_decel_mps2) if v > ROLLING_MPS else -1.0
        self.last_cmd = Command(accel_mps2=a, steer_rad=self.last_cmd.steer_rad)
        return self.last_cmd

    def _geometric_gap(self, out: EngineOutput, t_s: float) -> float | None:
        """Bumper gap from where the lifted mask meets the road; updates the smoothed range rate.
        Computed once per step (the lost-lead release and the guard both ask for it)."""
        if self._geo_of[0] is out and self._geo_of[1] == t_s:
            return self._geo_of[2]
        gap = self._measure_geometric_gap(out, t_s)
        self._geo_of = (out, t_s, gap)
        return gap

    def _measure_geometric_gap(self, out: EngineOutput, t_s: float) -> float | None:
        if out.keep is None or self._ground_x is None or out.keep.shape != self._ground_x.shape:
            return None
        mask, grid = out.keep, self._ground_x
        max_bearing = np.radians(self.sup.geometric_max_bearing_deg)
        bearing = self._mask_bearing(out, t_s) if max_bearing > 0.0 else 0.0
        off_axis = bearing is None or abs(bearing) > max_bearing > 0.0
        if not off_axis and self._ground_x_fine is not None and out.mask_logits is not None:
            grid = self._ground_x_fine  # (upsampled only where it is used)
            mask = upsampled_mask(out.mask_logits, out.keep, grid.shape, self.engine.cfg.mask_threshold)
        cell = None if off_axis else nearest_ground_cell(mask, grid)
        gap = None if cell is None else float(grid[cell]) - EGO_CAR.front_bumper_x_m
        if gap is None or (self.sup.range_rate_near_only and gap >= self.sup.geometric_max_m):
            self._ranges.clear()  # no reading, or one the rate is not fitted to: no rate
            self._range_rate = 0.0
            return gap
        weight = 1.0 / min(max(row_step(grid, cell), 0.05), 50.0) if self.sup.range_rate_weighted else 1.0
        self._ranges, rate = _windowed_rate(self._ranges, t_s, gap, self.sup.range_rate_window_s, weight)
        if rate is not None:
            self._range_rate = rate
        return gap

    def _guard(self, cmd: Command, out: EngineOutput, v: float, t_s: float = 0.0) -> Command:
        """Brake if the gap or the time-to-collision is below the limits."""
        self._guard_dt = None if self._guard_t is None else t_s - self._guard_t
        self._guard_t = t_s
        y = float(out.lead_pose[1])
        gap = self._network_gap(out)
        lead_v = self._lead_speed(out, v)
        closing = v - lead_v
        # the network's lead speed lags a slowing lead by about a second; the rate of its own gap
        # estimate (a line over the window) does not
        self._net_gaps, net_gap_rate = _windowed_rate(self._net_gaps, t_s, gap, self.sup.range_rate_window_s)
        self._net_gap_rate = net_gap_rate
        if net_gap_rate is not None:
            closing = max(closing, -net_gap_rate)
        geo = self._geometric_gap(out, t_s)
        before = gap if self.last_gap_m is None else min(gap, self.last_gap_m)
        if geo is not None and geo < self.sup.geometric_agree_fraction * before:
            geo = None  # not the lead's base: it jumped nearer than the network's lead and the last gap
        if geo is not None and geo < self.sup.geometric_max_m:
            gap = min(gap, geo)
            closing = max(closing, -self._range_rate)
        # an estimate that jumps away faster than a gap can open is capped (the mask's lowest row
        # moves, a close lead's base disappears): the gap is at most the recent ones plus the growth
        self._gaps = [g for g in self._gaps if t_s - self.sup.standstill_memory_s <= g[0] < t_s]
        if self._gaps:
            gap = min(gap, min(g + self.sup.gap_growth_mps * (t_s - tg) for tg, g in self._gaps))
        self._gaps.append((t_s, gap))
        self.last_gap_m = gap
        ttc = gap / closing if closing > 0.1 else np.inf
        self._recent = [x for x in self._recent if t_s - x[0] < self.sup.estimate_window_s]
        self._recent.append((t_s, gap, lead_v, y))
        recent = np.array([x[1:] for x in self._recent])
        gap_mean, lead_mean = (float(m) for m in recent[:, :2].mean(axis=0))
        steady = self.sup.lead_steady_lateral_m > 0 and float(recent[:, 2].std()) <= self.sup.lead_steady_lateral_m
        lead_a, slow_a = self._lead_lines = self._lead_speed_lines(lead_v, t_s)
        self._measure_mask_growth(out.mask_cells, t_s)
        starting = self.sup.lead_start_mps2 > 0 and slow_a is not None and slow_a > self.sup.lead_start_mps2
        if self.sup.lead_surge_mps2 > 0 and self._surges(out, t_s, slow_a):
            self._surging = True  # (until _comfort sees the command back on the one asked)
        turning = self.sup.turn_net_speed_yaw_deg > 0 and abs(float(out.lead_pose[2])) > math.radians(
            self.sup.turn_net_speed_yaw_deg)
        plan = a = self._blend_policy(cmd.accel_mps2, gap_mean, lead_mean, v, net_gap_rate, slow_a, turning) + \
            self._gap_integral(gap_mean, v)
        a = min(a, self._stop_behind(gap, lead_v, lead_mean, v, t_s, steady, lead_a, slow_a))
        room = max(gap - 0.5, 0.1)  # braking distance left, with half a metre to spare
        need = -closing * closing / (2 * room) if closing > 0 else -1.5
        self._urgent = gap < self.sup.min_gap_m or ttc < self.sup.min_ttc_s or self._hard_braking
        if gap < self.sup.min_gap_m:  # this close, stop before the lead as if it stood (its speed reads
            # late, and nearer than about 2 m its base is under the bonnet: the range cannot shrink further)
            a = min(a, need, -v * v / (2 * room), -1.0)
        elif ttc < self.sup.min_ttc_s:
            a = min(a, need, -1.0)
        elif ttc < self.sup.soft_ttc_s:
            a = min(a, self.sup.soft_ttc_factor * need)
        floor = self.sup.headway_gap_m + self.sup.min_headway_s * v
        if gap < floor and closing > -0.3:  # too close for the speed, and the gap is not opening
            a = min(a, -self.sup.headway_decel_per_m * (floor - gap))
        if v >= STANDING_MPS:
            self._standstill_armed = True
        if self._standstill_armed and v < STANDING_MPS and gap < self.sup.standstill_gap_m:
            self._standing_close = True
        based = geo is not None and geo >= self.sup.standstill_gap_m and self._whole(out)
        far = (gap >= self.sup.standstill_far_gap_m and (geo is None or geo >= self.sup.standstill_far_gap_m)
               and not self._whole(out))
        if self._standing_close and (based or far):
            # the lead has moved off: its base is on the road beyond, or a lead too small for a whole
            # mask is far ahead (a shadow lifted as the lead read 0.06 m, and with the first test
            # alone the car stood for good while the network read 12.7 m). The capped gap still
            # reads close for a second or two while the lead pulls away and the car has not moved: a
            # latch that set again then held the car for good once a lead at dusk or night was too
            # far for a whole mask (measured: stopped at the route's first stop, all weather variants)
            self._standing_close = False
            self._standstill_armed = False
        if self._standing_close:
            a = min(a, -1.0)  # standing close behind the lead: wait until it moves off
        if v >= self.sup.pull_away_below_mps:
            self._held = False
        if (self.sup.standstill_hold_gap_m > 0 and v < STANDING_MPS and gap_mean < self.sup.standstill_hold_gap_m
                and lead_mean < self.sup.lead_standing_mps and not starting):
            hold = -self.sup.standstill_hold_mps2  # (stops from 0.3 m/s within 0.15 m)
            a = hold if gap >= self.sup.min_gap_m else min(a, hold)
            self._held = True
        a = max(ACTUATOR_LIMITS.accel_min_mps2, a)
        self._braked = a < plan
        if self._braked:
            self.interventions["ttc_or_gap"] += 1
        return Command(accel_mps2=a, steer_rad=cmd.steer_rad)

    def _blend_policy(self, plan_mps2: float, gap_mean_m: float, lead_mean_mps: float, v: float,
                      net_gap_rate: float | None, lead_rise_mps2: float | None = None, turning: bool = False) -> float:
        """The plan's acceleration with ``policy_blend`` of it replaced by the gap law's, on the gap used
        averaged over ``estimate_window_s`` and the lead's speed taken as the ego's plus the rate of the
        network's gap, mixed with ``blend_net_speed_share`` of the averaged network lead speed (that speed
        alone while the rate is not known yet; the faster of the two below ``pull_away_below_mps`` once the
        standstill hold has held the car; then also ``pull_away_blend`` and ``pull_away_lead_accel``, with
        ``lead_rise_mps2`` the slope of the network's lead speed over ``lead_slowing_window_s``, which
        ``lead_rise_ff_mps2`` feeds forward at any speed (beyond ``lead_rise_ff_opening_mps2`` already while
        the gap opens), and a fall beyond ``lead_fall_ff_mps2`` too). ``turning``: the lead is turned beyond
        ``turn_net_speed_yaw_deg``, and its speed is the slower of that and the network's averaged one."""
        if self.sup.policy_blend <= 0:
            return plan_mps2
        # the lead's speed as the ego's plus the rate of the network's gap: the network's own lead speed
        # lagged 2 s behind a lead that sped up out of a right-angle turn (3.8 m/s for 5.5)
        w = self.sup.blend_net_speed_share
        lead_speed = lead_mean_mps if net_gap_rate is None else (1.0 - w) * (v + net_gap_rate) + w * lead_mean_mps
        if turning:  # (turn_net_speed_yaw_deg) the lead turned far from the car's heading: the slower reading
            lead_speed = min(lead_speed, lead_mean_mps)
        share, lead_accel = self.sup.policy_blend, 0.0
        if self._held and v < self.sup.pull_away_below_mps:
            lead_speed = max(lead_speed, lead_mean_mps)
            fade = 1.0 - v / self.sup.pull_away_below_mps  # the pull-away's own aids: whole at rest, none at the end
            if self.sup.pull_away_blend > 0:
                share += fade * (self.sup.pull_away_blend - share)
            if self.sup.pull_away_lead_accel and lead_rise_mps2 is not None:
                lead_accel = fade * max(lead_rise_mps2, 0.0)
        rise_ff = self.sup.lead_rise_ff_mps2
        opening = self.sup.lead_rise_ff_opening_mps2
        if opening > 0 and net_gap_rate is not None and net_gap_rate > self.sup.lead_rise_ff_opening_rate_mps:
            rise_ff = opening if rise_ff <= 0 else min(rise_ff, opening)
        if rise_ff > 0 and lead_rise_mps2 is not None and lead_rise_mps2 > rise_ff:
            lead_accel = max(lead_accel, lead_rise_mps2)
        fall_ff = self.sup.lead_fall_ff_mps2
        if fall_ff > 0 and lead_rise_mps2 is not None and lead_rise_mps2 < -fall_ff:
            # faded out as the car gets slower than the lead: it has braked ahead of the lead enough
            fade = self.sup.lead_fall_ff_fade_mps
            share_ff = 1.0 if fade <= 0 else min(max(1.0 + (v - lead_speed) / fade, 0.0), 1.0)
            lead_accel = min(lead_accel, share_ff * lead_rise_mps2)
        law, _ = gap_policy_accel(gap_mean_m, v, lead_speed, lead_accel)
        return plan_mps2 + share * (law - plan_mps2)

    def _comfort(self, cmd: Command, v: float) -> Command:
        """The command just guarded, braking tapered into a stop (``stop_taper_per_s``, or jerk-bounded with
        ``stop_taper_jerk_mps3``, whose release no limit holds back), its rise limited when pulling away
        (``start_rise_mps3``) and its change while moving (``comfort_jerk_mps3``; a brake a rule set released at
        ``comfort_release_mps3``; a rise behind a surging lead at ``surge_jerk_mps3``)."""
        a, on_jerk_taper = cmd.accel_mps2, False  # (the jerk-bounded taper set the command)
        taper = self._stop_taper(v, max(v + min(self.last_cmd.accel_mps2, 0.0) * self.sup.stop_taper_ahead_s, 0.0))
        if taper is not None and a < -taper[0] and v > ROLLING_MPS and self.last_gap_m is not None:
            if taper[1] <= self.last_gap_m - self.sup.stop_taper_room_m:
                a, on_jerk_taper = -taper[0], self.sup.stop_taper_jerk_mps3 > 0
        rise, wanted, lifted = self.sup.start_rise_mps3, a, False
        surge = self.sup.surge_jerk_mps3 if self._surging else 0.0  # (the rise only)
        if rise > 0 and v < self.sup.start_rise_below_mps and self._guard_dt is not None and not on_jerk_taper:
            # (from the brake while the car moves; with the jerk-bounded taper, until it is at rest)
            moving = v >= STANDING_MPS or (self.sup.stop_taper_jerk_mps3 > 0 and v > ROLLING_MPS)
            before = self.last_cmd.accel_mps2 if moving else max(self.last_cmd.accel_mps2, 0.0)
            a = min(a, before + max(rise, surge) * self._guard_dt)
            lifted = a > before + rise * self._guard_dt + 1e-9  # (the surge let it rise faster)
        jerk = self.sup.comfort_jerk_mps3
        if jerk > 0 and v >= STANDING_MPS and self._guard_dt is not None:
            before, asked = self.last_cmd.accel_mps2, a
            limited = jerk_limited(before, a, self._guard_dt, jerk)
            lifted_to = jerk_limited(before, a, self._guard_dt, surge) if surge > jerk and a > before else limited
            if on_jerk_taper and a > before:
                pass  # the jerk-bounded taper's release: bounded by its own curve
            elif self._urgent:
                a = min(a, lifted_to)  # braking harder at once
            elif not self._was_urgent:  # (the step after: as asked, not a slow release of a brake a blip set)
                release = self.sup.comfort_release_mps3
                hard_enough = self._release_low_mps2 <= -self.sup.comfort_release_from_mps2
                a = jerk_limited(before, a, self._guard_dt, release) if (
                    self._releasing and release > 0 and a > before and hard_enough) else lifted_to
                self._releasing = self._releasing and a < asked
            lifted = lifted or (a == lifted_to and lifted_to > limited + 1e-9)
            self._releasing = self._releasing or self._braked or self._urgent
            self._release_low_mps2 = min(self._release_low_mps2, a) if self._releasing else 0.0
        elif v < STANDING_MPS:
            self._releasing = False  # (at rest the brake is spent: pulling away is not its release)
            self._release_low_mps2 = 0.0
        self._was_urgent = self._urgent
        if lifted:
            self.interventions["surge"] += 1  # a step the surge let rise faster than the limits would
        self._surging = self._surging and a < wanted - 1e-9
        return cmd if a == cmd.accel_mps2 else Command(accel_mps2=a, steer_rad=cmd.steer_rad)

    def _steer_comfort(self, cmd: Command, v: float) -> Command:
        """With ``lateral_jerk_mps3``: the steering moved from the last command's no farther than lets the
        lateral acceleration it asks at ``v`` (m/s) change at that rate; each step it holds back counts as a
        ``lateral`` intervention."""
        jerk, dt = self.sup.lateral_jerk_mps3, self._step_dt
        if jerk <= 0.0 or dt is None or dt <= 0.0 or v < STANDING_MPS:
            return cmd
        k = EGO_CAR.wheelbase_m / (v * v)  # tan(steer) per m/s^2 of lateral acceleration
        before = math.tan(self.last_cmd.steer_rad)
        step = jerk * dt * k
        wanted = math.tan(cmd.steer_rad)
        if abs(wanted - before) <= step:
            return cmd
        self.interventions["lateral"] += 1
        steer = math.atan(before + math.copysign(step, wanted - before))
        return Command(accel_mps2=cmd.accel_mps2, steer_rad=steer)

    def _stop_taper(self, v: float, v_ahead: float) -> tuple[float, float] | None:
        """The stop taper's braking at ``v`` (m/s^2, positive) and the distance braking on it takes to rest
        (m): jerk-bounded (``stop_taper_jerk_mps3``, its braking read at ``v_ahead``) or linear
        (``stop_taper_per_s``); None when off."""
        k, jerk, f = self.sup.stop_taper_per_s, self.sup.stop_taper_jerk_mps3, self.sup.stop_taper_floor_mps2
        if jerk > 0:  # dv/dt = -sqrt(u), u = f^2 + 2 J v: x = [2/3 u^1.5 - 2 f^2 u^0.5] / (4 J^2), from f^2 to u(v)
            u = f * f + 2.0 * jerk * v
            to_rest_m = (2.0 / 3.0 * (u ** 1.5 - f ** 3) - 2.0 * f * f * (math.sqrt(u) - f)) / (4.0 * jerk * jerk)
            return math.sqrt(f * f + 2.0 * jerk * v_ahead), to_rest_m
        if k > 0:
            return f + k * v, v / k - f / (k * k) * math.log1p(k * v / f)
        return None

    def _gap_integral(self, gap_mean_m: float, v: float) -> float:
        """The integral term of ``gap_integral_gain`` (m/s^2): the gain times the time integral of
        ``gap_mean_m - d*(v)``, taken on while the car moves, the gap is near d* and the step before was
        not braked by a rule, and kept within ``gap_integral_max_mps2``."""
        if self.sup.gap_integral_gain <= 0:
            return 0.0
        err = gap_mean_m - FOLLOWING_POLICY.desired_gap_m(v)
        if self._guard_dt is not None and v > 1.0 and abs(err) < self.sup.gap_integral_band_m and not self._braked:
            bound = self.sup.gap_integral_max_mps2 / self.sup.gap_integral_gain
            self._gap_integral_ms = float(np.clip(self._gap_integral_ms + err * self._guard_dt, -bound, bound))
        return self.sup.gap_integral_gain * self._gap_integral_ms

    def _lead_speed_lines(self, lead_v: float, t_s: float) -> tuple[float | None, float | None]:
        """The slopes (m/s^2) of the network's lead speed ``lead_v`` on lines over ``lead_brake_window_s``
        and ``lead_slowing_window_s``, each fitted only where it is used (every step of the hot path); None
        where not, or while the window is not half full."""
        lead_a = slow_a = None
        if self.sup.lead_brake_mps2 > 0:
            self._lead_speeds, lead_a = _windowed_rate(self._lead_speeds, t_s, lead_v, self.sup.lead_brake_window_s)
        if (self.sup.lead_slowing_mps2 > 0 or self.sup.pull_away_lead_accel or self.sup.lead_start_mps2 > 0
                or self.sup.lead_rise_ff_mps2 > 0 or self.sup.lead_rise_ff_opening_mps2 > 0
                or self.sup.lead_fall_ff_mps2 > 0):
            self._lead_speeds_slow, slow_a = _windowed_rate(self._lead_speeds_slow, t_s, lead_v,
                                                            self.sup.lead_slowing_window_s)
        return lead_a, slow_a

    def _measure_mask_growth(self, cells: int, t_s: float) -> None:
        """With ``lead_loom_per_s``: the slope (1/s) of ln(lifted mask ``cells``) on a line over
        ``lead_brake_window_s`` into ``_mask_growth`` (None while the window is not half full); a step
        without cells keeps the last one."""
        if self.sup.lead_loom_per_s > 0 and cells > 0:
            self._log_cells, self._mask_growth = _windowed_rate(self._log_cells, t_s, math.log(cells),
                                                                self.sup.lead_brake_window_s)

    def _stop_behind(self, gap: float, lead_v: float, lead_mean_mps: float, v: float, t_s: float,
                     steady: bool, lead_a: float | None, slow_a: float | None) -> float:
        """The deceleration that stops the car ``lead_stop_margin_m`` behind where a braking lead will
        stand (its network speed ``lead_v`` has fallen faster than ``lead_brake_mps2``, or on the longer
        line faster than ``lead_slowing_mps2``, for ``lead_brake_hold_s`` — at once when faster than
        ``lead_hard_brake_mps2`` or, falling, its mask grows faster than ``lead_loom_per_s``, which also
        marks the step urgent — and keeps falling so) or behind a
        standing lead (its averaged speed below ``lead_standing_mps``); +inf when neither, or when it is
        gentler than 1 m/s^2.
        ``steady``: the lead's pose holds still, and the braking distance is not kept to
        ``lead_stop_room_share`` of the way. ``lead_a``, ``slow_a``: from :meth:`_lead_speed_lines`."""
        falling = lead_a is not None and lead_a < -self.sup.lead_brake_mps2
        hard = falling and self.sup.lead_hard_brake_mps2 > 0 and lead_a < -self.sup.lead_hard_brake_mps2
        if falling and not hard and self.sup.lead_loom_per_s > 0 and self._mask_growth is not None:
            hard = self._mask_growth > self.sup.lead_loom_per_s
        closing_min = self.sup.lead_hard_brake_closing_mps
        if hard and closing_min > 0:
            hard = self._net_gap_rate is not None and self._net_gap_rate < -closing_min
        if hard and self.sup.lead_hard_brake_steady:
            hard = steady
        if self.sup.lead_slowing_mps2 > 0:
            if not falling and slow_a is not None and slow_a < -self.sup.lead_slowing_mps2:
                falling, lead_a = True, slow_a
        if not falling:
            self._braking_since = None
        elif self._braking_since is None:
            self._braking_since = t_s
        braking = falling and (hard or t_s - self._braking_since >= self.sup.lead_brake_hold_s - 1e-9)
        self._hard_braking = hard
        standing = lead_mean_mps < self.sup.lead_standing_mps
        if not (braking or standing) or v <= 0.1:
            return np.inf
        ahead_m = gap + (lead_v * lead_v / (2.0 * -lead_a) if braking else 0.0)  # to where the lead stands
        share = 0.0 if steady else self.sup.lead_stop_room_share
        room_m = max(ahead_m - self.sup.lead_stop_margin_m, share * ahead_m, 0.05)
        stop = -v * v / (2.0 * room_m)
        return stop if stop < -1.0 else np.inf


def _windowed_rate(samples: list[tuple[float, float, float]], t_s: float, value: float, window_s: float,
                   weight: float = 1.0):
    """Append ``(t_s, value, weight)``, drop samples older than ``window_s``; returns the kept samples and
    the slope (units/s) of a line fitted through them, each residual times its weight (one over the
    sample's uncertainty), None while they span less than half the window."""
    kept = [x for x in samples if t_s - window_s <= x[0] < t_s] + [(t_s, value, weight)]
    t = np.array([x[0] for x in kept])
    if t[-1] - t[0] < 0.5 * window_s:
        return kept, None
    w = np.array([x[2] for x in kept])
    return kept, float(np.polyfit(t - t[-1], [x[1] for x in kept], 1, w=w)[0])


def load_e2e_agent(checkpoint, name: str = "e2e", device="cpu", supervisor=True, backend: str = "torch",
                   onnx_dir=None) -> E2EAgent:
    """The agent of a checkpoint. ``backend``: ``torch`` (fp32 on the CPU: at batch 1 bf16 autocast
    measured slower there, BENCHMARKS.md; autocast on CUDA) or ``onnxruntime``: the ONNX export in
    ``onnx_dir`` (exported there first when it holds none; a temporary directory when None), on the
    CPU whatever ``device`` says. ``supervisor``: as for :func:`supervisor_config` (``True``: the
    checkpoint's own settings)."""
    sup = supervisor_config(supervisor, checkpoint)
    if backend == "onnxruntime":
        from ..runtime.export import OrtBackend, ensure_onnx

        return E2EAgent(OrtBackend(ensure_onnx(checkpoint, onnx_dir)), name=name, supervisor=sup)
    if backend != "torch":
        from ..errors import FisheyeFollowError

        raise FisheyeFollowError(f"unknown backend {backend!r}; known: torch, onnxruntime")
    from ..model.train import autocast_dtype, load_checkpoint

    import torch

    net, ckpt = load_checkpoint(checkpoint, device)
    dev = torch.device(device)
    amp = autocast_dtype("auto", dev) if dev.type == "cuda" else None
    return E2EAgent(net, name=name, device=device, amp_dtype=amp, supervisor=sup)
