"""Collection speed: expert episodes per minute and bytes per episode file.

Each episode goes through ``pact.experiment.collection.record_episode``, the collector's own worker
function: the expert trial with the camera at 30 Hz (re-seeded when the expert fails), validation,
encoding at ``data.store_image_size`` with the store's image codec, and the write of the episode
file (into a temporary directory, deleted afterwards). Figures are for one worker process;
``data.num_workers`` processes run side by side.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from pact.benchmarks.timing import summarise


def bench_collection(data: dict[str, Any], sim_cfg: dict, human_cfg: dict, seed: int,
                     episodes: int) -> dict[str, Any]:
    from pact.experiment.collection import EpisodeJob, EpisodePlan, profile_gains, record_episode

    directions = list(data["directions"])
    stiffness = list(data["stiffness_profiles"])
    seconds, trial_seconds, sizes, attempts = [], [], [], []
    with tempfile.TemporaryDirectory(prefix="pact-bench-collect-") as store:
        for i in range(episodes):
            profile = stiffness[i % len(stiffness)]
            plan = EpisodePlan(profile, directions[i % len(directions)], i, "train")
            job = EpisodeJob(
                plan=plan, store_dir=store, kind="demonstration",
                controller=str(data["controller"]), sim_cfg=sim_cfg, human_cfg=human_cfg,
                gains=profile_gains(data, profile), base_seed=seed,
                max_reseeds=int(data["max_reseeds"]), config_hash="bench",
                store_image_size=data["store_image_size"], image_codec=str(data["image_codec"]),
                jpeg_quality=int(data["jpeg_quality"]),
                png_compression=int(data["png_compression"]),
            )
            result = record_episode(job)
            seconds.append(result.seconds)
            trial_seconds.append(sum(float(v.get("wall_time_s", 0.0))
                                     for v in result.trial_wall_clock.values()))
            sizes.append(Path(result.tmp_path).stat().st_size)
            attempts.append(result.attempts)
            os.unlink(result.tmp_path)
    episode = summarise(seconds, scale=1.0, unit="s")
    return {
        "episodes": episodes, "attempts": attempts,
        "seconds_per_episode": episode,
        "episodes_per_minute": 60.0 / episode["median"],
        "trial_seconds": summarise(trial_seconds, scale=1.0, unit="s"),
        # what is not the trial: validation, resize, image encoding, zip, write + fsync
        "encode_write_seconds": summarise(
            list(np.subtract(seconds, trial_seconds)), scale=1.0, unit="s"),
        "bytes_per_episode": {"median": float(np.median(sizes)), "min": int(min(sizes)),
                              "max": int(max(sizes)), "n": len(sizes), "unit": "B"},
        "store_image_size": data["store_image_size"], "image_codec": data["image_codec"],
    }
