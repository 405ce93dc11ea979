"""A stand-in for ``sim.rollout.run_trial``: small deterministic random records, no physics.

Switched on by tests/fakes/fake_trials.py (the ``fake_trials_on`` fixture, or ``PACT_FAKE_TRIALS``).
Settings come from ``sim_cfg`` (so they are part of the store's config hash):
    fake_steps (T, default 420), fake_camera_hw ([H, W], default [48, 64]),
    fake_fail_prob (chance that a seed's trial fails, default 0),
    fake_always_fail (default false).
The environment variable FAKE_TRIAL_SLEEP (seconds per trial) slows it down for kill tests
without changing any bytes; FAKE_TRIAL_NOISE (pixel noise sigma, default 2) is for benchmarks;
FAKE_TRIAL_STEPS and FAKE_TRIAL_HW ("H,W") stand in for fake_steps / fake_camera_hw where the
real, typed sim config is composed (it refuses keys it does not know).
"""

from __future__ import annotations

import os
import time

import numpy as np

VECTOR_KEYS = {
    "external_torque": 7,
    "joint_position": 7,
    "joint_velocity": 7,
    "joint_target": 7,
    "stiffness": 7,
    "damping": 7,
    "box_pose": 7,
    "human_force": 3,
}


def synthetic_frames(rng: np.random.Generator, steps: int, height: int, width: int) -> np.ndarray:
    """(T, H, W, 3) uint8: a shaded desk with a box moving across it, plus sensor noise.

    Closer to a rendered scene than white noise, so PNG/JPEG sizes are meaningful.
    """
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float32)
    background = np.stack([80 + 60 * ys / height, 90 + 40 * xs / width, 110 + 0 * xs], axis=-1)
    frames = np.empty((steps, height, width, 3), dtype=np.uint8)
    start = rng.uniform(0.3, 0.5, size=2)
    velocity = rng.uniform(-0.3, 0.3, size=2) / max(steps, 1)
    box = max(2, height // 6)
    noise = float(os.environ.get("FAKE_TRIAL_NOISE", "2.0"))  # pixel noise sigma
    for t in range(steps):
        frame = background.copy()
        cy, cx = (start + velocity * t) * (height, width)
        y0, x0 = int(cy), int(cx)
        frame[y0 : y0 + box, x0 : x0 + box] = (200, 160, 60)
        frame += rng.normal(0.0, noise, size=frame.shape).astype(np.float32)
        frames[t] = np.clip(frame, 0, 255).astype(np.uint8)
    return frames


def run_trial(sim_cfg, human_cfg, direction, gains, seed, controller="expert", record=True,
              render=True):
    delay = float(os.environ.get("FAKE_TRIAL_SLEEP", "0"))
    if delay:
        time.sleep(delay)
    rng = np.random.default_rng(seed)
    steps = int(sim_cfg.get("fake_steps", os.environ.get("FAKE_TRIAL_STEPS", 420)))
    height, width = sim_cfg.get("fake_camera_hw", None) or [
        int(v) for v in os.environ.get("FAKE_TRIAL_HW", "48,64").split(",")]
    fails = bool(sim_cfg.get("fake_always_fail", False)) or rng.random() < float(
        sim_cfg.get("fake_fail_prob", 0.0)
    )
    meta = {
        "direction": direction,
        "stiffness_profile": "custom",
        "seed": seed,
        "human_model": str(human_cfg.get("name", "fake_human")),
        "success": not fails,
        "failure_reason": "torque_limit" if fails else None,
        "length": steps,
        "reflex_events": np.int64(0),
        "wall_time_s": time.perf_counter(),  # like sim.rollout: must stay out of the episode file
    }
    if fails:
        return {}, meta
    out = {key: rng.normal(size=(steps, d)).astype(np.float32) for key, d in VECTOR_KEYS.items()}
    # Smooth joint targets, like a real trajectory, so z-scores are meaningful.
    out["joint_target"] = np.cumsum(out["joint_target"] * 0.01, axis=0).astype(np.float32)
    out["stiffness"][:] = np.asarray(gains["K"], dtype=np.float32)
    out["damping"][:] = np.asarray(gains["D"], dtype=np.float32)
    out["phase"] = (np.arange(steps) * 4 // max(steps, 1)).astype(np.int8)
    out["image"] = synthetic_frames(rng, steps, int(height), int(width))
    return out, meta


def run_relabelled_trial(sim_cfg, human_cfg, direction, gains, seed, controller="expert",
                         record=True, render=True, *, dagger):
    """A stand-in for ``pact.experiment.dagger.run_relabelled_trial``: the fake
    trial, with what the policy commanded beside the labels and the driving policy in meta."""
    out, meta = run_trial(sim_cfg, human_cfg, direction, gains, seed, controller, record, render)
    if out:
        out["executed_target"] = out["joint_target"] + np.float32(0.01)
    meta.update(labels_valid=bool(meta["success"]), driving_policy=str(dagger["policy"]))
    return out, meta
