"""Longitudinal control: holding the gap policy behind a lead (the expert's and the rule planner's law)."""

from __future__ import annotations

from dataclasses import dataclass

from ..protocol import ACTUATOR_LIMITS, FOLLOWING_POLICY, FollowingPolicy


@dataclass(frozen=True)
class GapControllerGains:
    k_gap: float = 0.30  # 1/s^2: acceleration per metre of gap error
    k_speed: float = 0.90  # 1/s: acceleration per m/s of speed difference
    k_accel_ff: float = 0.8  # share of the lead's acceleration fed forward
    comfort_jerk_mps3: float = 2.4  # the command's rate limit unless braking for safety
    comfort_decel_mps2: float = 3.0  # braking beyond this only when the kinematics demand it
    safety_margin_m: float = 3.5  # gap aimed for at the end of a hard stop
    min_gap_m: float = 2.0  # gap below which closing in is braked away at any cost


def gap_policy_accel(gap_m: float, v_ego: float, v_lead: float, a_lead: float,
                     policy: FollowingPolicy = FOLLOWING_POLICY, gains: GapControllerGains = GapControllerGains()
                     ) -> tuple[float, bool]:
    """Desired acceleration (m/s^2) to hold ``gap = d*(v_ego)``; also whether it is a safety brake.

    Linear gap/speed feedback plus lead-acceleration feed-forward, bounded by the kinematic
    deceleration needed to stop ``safety_margin_m`` behind a lead that keeps braking at ``a_lead``.
    """
    err = gap_m - policy.desired_gap_m(v_ego)
    a = gains.k_gap * err + gains.k_speed * (v_lead - v_ego) + gains.k_accel_ff * a_lead
    a = max(min(a, ACTUATOR_LIMITS.accel_max_mps2), -gains.comfort_decel_mps2)
    safety = False
    if v_ego > 0.1:
        if a_lead < -0.5:
            # the lead brakes: stop behind the point where it will stand, keeping the margin
            lead_stop = v_lead * v_lead / (2.0 * -a_lead)
            needed = -v_ego * v_ego / (2.0 * max(gap_m + lead_stop - gains.safety_margin_m, 0.05))
        elif v_ego > v_lead:
            # closing in on a lead that does not brake: match its speed before the minimum gap
            closing = v_ego - v_lead
            needed = -closing * closing / (2.0 * max(gap_m - gains.min_gap_m, 0.05))
        else:
            needed = 0.0
        if needed < a - 1e-9 and needed < -1.0:
            a, safety = needed, True
    if v_lead < 0.05 and v_ego < 0.3 and err < 1.0:
        a = min(a, -1.0)  # hold the car at standstill behind a stopped lead
    a = max(min(a, ACTUATOR_LIMITS.accel_max_mps2), ACTUATOR_LIMITS.accel_min_mps2)
    return a, safety


def jerk_limited(previous_accel: float, target_accel: float, dt_s: float, jerk_mps3: float) -> float:
    """Move from the previous command towards the target at most ``jerk * dt``."""
    step = jerk_mps3 * dt_s
    return previous_accel + max(-step, min(step, target_accel - previous_accel))


def advance_gap(v_mps: float, v_lead_mps: float, a_lead_mps2: float, gap_m: float, accel_mps2: float,
                dt_s: float, lead_accel_fade: float) -> tuple[float, float, float, float, float]:
    """One ``dt_s`` step of a gap roll-out: the ego at ``accel_mps2``, the lead at its acceleration
    fading by ``lead_accel_fade`` per step (both stop at 0 m/s). Returns the new ``(v_mps,
    v_lead_mps, a_lead_mps2, gap_m)`` and the distance the ego drove (m)."""
    v_new = max(0.0, v_mps + accel_mps2 * dt_s)
    ds = 0.5 * (v_mps + v_new) * dt_s
    v_lead_new = max(0.0, v_lead_mps + a_lead_mps2 * dt_s)
    gap = gap_m + 0.5 * (v_lead_mps + v_lead_new) * dt_s - ds
    a_lead = 0.0 if v_lead_new == 0.0 else a_lead_mps2 * lead_accel_fade
    return v_new, v_lead_new, a_lead, gap, ds
