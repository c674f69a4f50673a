"""DAgger roll-outs: the trained network drives, the expert labels every frame and takes over near trouble.

Behaviour cloning only shows the network the states the expert visits. Driving closed loop, the
network drifts to states the expert never reaches (measured: it closes in on the lead, and below
~3.5 m, where the expert's data has almost no frames, its lead pose reads metres too far). A DAgger
roll-out records exactly those states: the executed command is the network's (the camera-only
agent without its supervisor), the recorded label is still the expert's clean plan from the state
reached, as in every other episode.

So that an episode neither ends in a collision after a few seconds nor leaves the road, the expert
takes the wheel (on true state) when the gap falls below ``takeover_gap_m``, the time to collision
below ``takeover_ttc_s``, or the lateral offset exceeds ``takeover_lat_m``, and gives it back after
at least ``handback_after_s`` once the gap is back within ``handback_gap_margin_m`` of the policy's
gap and nothing is closing. Frames driven by the expert are recorded too: they are the recovery.
``command_executed`` says who drove each frame (equal to ``command_expert`` while the expert does).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..protocol import FOLLOWING_POLICY
from ..sim.vehicle_dynamics import Command


@dataclass(frozen=True)
class TakeoverConfig:
    takeover_gap_m: float = 2.0
    takeover_ttc_s: float = 1.2
    takeover_lat_m: float = 1.5
    handback_after_s: float = 2.0
    handback_gap_margin_m: float = 1.0


def time_to_collision_s(gap_m: float, v_ego_mps: float, v_lead_mps: float) -> float:
    """Seconds until the gap closes at the current speeds; inf when it is not closing."""
    closing = v_ego_mps - v_lead_mps
    return gap_m / closing if closing > 1e-6 else math.inf


class PolicyDriver:
    """Who drives a DAgger step: the network's agent, or the expert while it has taken over.

    ``agent`` is a non-privileged agent (``reset``, ``step(obs)``), run every control step on an
    observation with the privileged block removed, also while the expert drives, so its history
    (sampler queue, temporal state) stays that of one continuous drive.
    """

    def __init__(self, agent, cfg: TakeoverConfig = TakeoverConfig()):
        self.agent, self.cfg = agent, cfg
        self.reset()

    def reset(self, expert_first_s: float | None = None) -> None:
        """``expert_first_s``: the expert drives from this time until its hand-back rule gives the
        network the wheel (an episode that starts mid-scenario: the network's history fills first)."""
        self.agent.reset()
        self.expert_since_s: float | None = expert_first_s  # time the expert took over; None: the network drives
        self.takeovers = 0
        self.steps_network = 0
        self.steps_expert = 0

    @property
    def expert_driving(self) -> bool:
        return self.expert_since_s is not None

    def command(self, obs, info, expert_cmd: Command) -> Command:
        """The command to execute at this step; ``info`` is the simulator's ground truth of the last step."""
        net_cmd = self.agent.step(dataclasses.replace(obs, privileged=None))
        self._update_takeover(obs.t_s, info)
        if self.expert_driving:
            self.steps_expert += 1
            return expert_cmd
        self.steps_network += 1
        return net_cmd

    def _update_takeover(self, t_s: float, info) -> None:
        c = self.cfg
        ttc = time_to_collision_s(info.gap_m, info.ego.v_mps, info.lead.v_mps)
        trouble = info.gap_m < c.takeover_gap_m or ttc < c.takeover_ttc_s or abs(info.e_lat_m) > c.takeover_lat_m
        if trouble:
            if self.expert_since_s is None:
                self.takeovers += 1
                self.expert_since_s = t_s
            return
        if self.expert_since_s is None:
            return
        settled = (t_s - self.expert_since_s >= c.handback_after_s
                   and info.gap_m >= FOLLOWING_POLICY.desired_gap_m(info.ego.v_mps) - c.handback_gap_margin_m
                   and info.ego.v_mps <= info.lead.v_mps + 0.3
                   and abs(info.e_lat_m) < 0.5 * c.takeover_lat_m)
        if settled:
            self.expert_since_s = None
