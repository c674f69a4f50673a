"""The behaviour-cloning dataset: schema, HDF5 episode store, checker, PyTorch clip loader, summary.

``docs/dataset.md`` describes the format. The storage API imports no torch; ``ClipDataset``,
``clip_collate``, ``loader_throughput`` (torch) and ``dataset_summary``, ``write_sample_sheet``
(matplotlib) are imported on first use.
"""

from .episode_store import (EpisodeReader, clean_partial, episode_exists, episode_path, list_episodes,
                            read_episode_meta, read_manifest, split_for, write_episode, write_manifest)
from .schema import (IMAGE_FIELDS, SCHEMA_VERSION, VECTOR_FIELDS, BrokenEpisodeError, EpisodeRecord, FieldSpec)

_LAZY = {  # imported on first use (keeps `python -m fisheye_follow.data.check` free of a runpy warning)
    "CheckReport": "check", "check_dataset": "check", "check_episode": "check",
    "ClipDataset": "clips", "clip_collate": "clips", "loader_throughput": "clips", "SKY_DEPTH_M": "clips",
    "dataset_summary": "show", "write_sample_sheet": "show", "rig_from_camera_dict": "show",
}

__all__ = [
    "SCHEMA_VERSION", "EpisodeRecord", "FieldSpec", "IMAGE_FIELDS", "VECTOR_FIELDS", "BrokenEpisodeError",
    "write_episode", "read_episode_meta", "EpisodeReader", "list_episodes", "episode_exists", "episode_path",
    "clean_partial", "split_for", "write_manifest", "read_manifest", "check_dataset", "check_episode",
    "CheckReport", *_LAZY,
]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
