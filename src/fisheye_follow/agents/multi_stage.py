"""The multi-stage baseline: perception network -> explicit lead state -> separately trained planner.

Stage 1 (perception) is a :class:`~fisheye_follow.model.network.FollowNet` run by the streaming
engine; only its explicit outputs are used: the lead pose ``(x, y, yaw)`` in the current ego frame
and the lead speed (a ``perception_only`` network has nothing else; an e2e network's own waypoints
are ignored). Stage 2 (:mod:`fisheye_follow.agents.planner`) keeps the perceived lead positions in
the odometry frame as a trail and plans the 10 waypoints from the trail, the lead pose and speed and
the ego's odometry speed and yaw rate; it never sees image features. The controller
(:class:`WaypointFollower`) and the safety supervisor are the e2e agent's (this class only replaces
where its plan comes from).

Non-privileged: it reads only the image, the timestamp and the odometry of an observation.
"""

from __future__ import annotations

import math

import numpy as np

from ..runtime.engine import EngineOutput
from .base import Observation
from .e2e import E2EAgent, SupervisorConfig, supervisor_config
from .planner import LeadTrail, PlannerNet, load_planner


class MultiStageAgent(E2EAgent):
    privileged = False

    def __init__(self, perception_net, planner: PlannerNet, name: str = "multi-stage", device="cpu",
                 amp_dtype=None, supervisor: SupervisorConfig = SupervisorConfig()):
        """``perception_net``: a FollowNet or a streaming-engine backend; ``planner``: a trained
        :class:`PlannerNet` (runs on the CPU)."""
        self.planner = planner.eval().cpu()
        self.trail = LeadTrail(planner.cfg)
        super().__init__(perception_net, name=name, device=device, amp_dtype=amp_dtype, supervisor=supervisor)

    def reset(self) -> None:
        super().reset()
        self.trail.reset()
        self.last_features: np.ndarray | None = None
        self.last_plan: np.ndarray | None = None

    def _waypoints(self, out: EngineOutput, obs: Observation) -> np.ndarray | None:
        """Plan from the perception's explicit outputs; None on a perception fault."""
        if out.lead_pose is None or out.lead_speed_mps is None:
            return None
        odo = obs.odometry
        if out.mask_cells > 0:  # the lead is seen: its position joins the trail
            self.trail.add(obs.t_s, odo.pose_odom, out.lead_pose[:2])
        v = float(odo.speed_mps) if math.isfinite(odo.speed_mps) else 0.0
        w = float(odo.yaw_rate_radps) if math.isfinite(odo.yaw_rate_radps) else 0.0
        feats = self.trail.features(odo.pose_odom, out.lead_pose, self._lead_speed(out, v), v, w)
        self.last_features = feats
        if not np.isfinite(feats).all():
            return None
        plan = self.planner.plan(feats)
        if not np.isfinite(plan).all():
            return None
        self.last_plan = plan
        return plan


def load_multi_stage_agent(perception_checkpoint, planner_path=None, name: str = "multi-stage", device="cpu",
                           supervisor=True, backend: str = "torch", onnx_dir=None) -> MultiStageAgent:
    """The agent of a perception checkpoint (a ``perception_only`` FollowNet, or any FollowNet, of
    which only the lead pose and speed are used) and a planner file (default: the shipped
    ``agents/data/multi_stage_planner.pt``). ``backend`` as for :func:`~.e2e.load_e2e_agent`."""
    from ..errors import FisheyeFollowError

    planner, _ = load_planner(planner_path)
    sup = supervisor_config(supervisor, perception_checkpoint)
    if backend == "onnxruntime":
        from ..runtime.export import OrtBackend, ensure_onnx

        return MultiStageAgent(OrtBackend(ensure_onnx(perception_checkpoint, onnx_dir)), planner, name=name,
                               supervisor=sup)
    if backend != "torch":
        raise FisheyeFollowError(f"unknown backend {backend!r}; known: torch, onnxruntime")
    import torch

    from ..model.train import autocast_dtype, load_checkpoint

    net, _ = load_checkpoint(perception_checkpoint, device)
    amp = autocast_dtype("auto", torch.device(device))
    return MultiStageAgent(net, planner, name=name, device=device, amp_dtype=amp, supervisor=sup)
