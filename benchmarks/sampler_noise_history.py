"""How far back the training sampler's history reaches for each correlation time of the label noise.

The training path picks each sample's history with the network's sampler on the labelled lead positions
plus noise (``train.lead_position_noise_m``); the streaming engine picks it on the network's own estimates.
For the first ``--episodes`` held-out episodes of ``--data`` this prints the mean age (frames back, over
the history frames of every frame after the first ``--skip``) of the history the sampler picks on the labels
with the noise drawn afresh each frame (correlation time 0, how every shipped network was trained), with
noise of longer correlation times (``train.lead_position_noise_corr_s``), and on the labels without noise.
``benchmarks/engine_pose_bias.py`` prints the engine's on the same episodes.

    .venv/bin/python benchmarks/sampler_noise_history.py --data data/ds_pose --episodes 12
"""

from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--episodes", type=int, default=12, help="the first N test-split episodes")
    ap.add_argument("--noise-m", type=float, default=0.2)
    ap.add_argument("--corr-s", type=float, nargs="+", default=[0.0, 0.25, 0.5, 1.0, 2.0, 4.0])
    ap.add_argument("--skip", type=int, default=20, help="frames left out at each episode's start")
    args = ap.parse_args()
    from fisheye_follow.data.episode_store import EpisodeReader, list_episodes, read_episode_meta
    from fisheye_follow.model.config import Config, frames_back
    from fisheye_follow.model.train_data import lead_xy_odom, noisy_lead_xy_odom
    from fisheye_follow.sampling import make_sampler, sample_episode

    m = Config().model
    paths = [p for p in list_episodes(args.data) if read_episode_meta(p)["split"] == "test"][:args.episodes]
    rows = [(f"{c:g} s", c) for c in args.corr_s] + [("no noise", None)]
    print(f"{args.data}: {len(paths)} episodes; sampler {m.sampler}, N {m.n_history}, sigma {m.sampler_sigma_m} m")
    print("| label noise, correlation time | history age (frames back, mean) |")
    print("|---|---|")
    for label, corr in rows:
        ages = []
        for i, p in enumerate(paths):
            with EpisodeReader(p) as r:
                v = r.vectors()
            dt = float(read_episode_meta(p)["dt_s"])
            sampler = make_sampler(m.sampler, m.n_history, m.sampler_sigma_m,
                                   frames_back(m.fixed_interval_s, dt, at_least=1))
            if corr is None:  # the labels themselves (the noise's 3 % of the range left out too)
                rel = v["lead_pose_ego"][:, :2]
                xy = lead_xy_odom(v["odom_pose"], rel)
                dist = np.linalg.norm(rel, axis=1)
            else:
                xy, dist = noisy_lead_xy_odom(v, args.noise_m, np.random.default_rng(i), corr, dt)
            hist = np.array([h.frame_ids for h in sample_episode(sampler, xy, dist)])
            ages.append((np.arange(len(hist))[:, None] - hist)[args.skip:].mean(1))
        print(f"| {label} | {np.concatenate(ages).mean():.1f} |")


if __name__ == "__main__":
    main()
