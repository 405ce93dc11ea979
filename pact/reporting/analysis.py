"""The numbers behind the figures: latent variances, sampled chunks, sigma_norm per phase.

Kept apart from the plotting so each can be checked on small arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from pact.control.torque_change import torque_change
from sim.task import Phase


class ReportPolicy(Protocol):
    """What the report needs of a ``pact.model.Policy`` (tests pass a fake with these)."""

    chunk_size: int
    stats: Any  # NormStats: normalize_action((..., d_a)) -> (..., d_a)

    def sample(self, image: np.ndarray, torque: np.ndarray, num_samples: int = 10,
               generator: Any = None) -> np.ndarray: ...

    def predict_prior_posterior(self, images: np.ndarray, torques: np.ndarray,
                                actions: np.ndarray, is_pad: np.ndarray | None = None
                                ) -> dict[str, np.ndarray]: ...


def action_chunks(joint_target: np.ndarray, steps: np.ndarray, chunk_size: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """joint_target (T, d_a), steps (N,) -> chunks (N, k+1, d_a) and is_pad (N, k+1).

    The chunk at t is joint_target[t : t + k + 1]; past the end it repeats the last action and is
    marked as padding, exactly as the training loader does (pact/data/datamodule.py).
    """
    offsets = steps[:, None] + np.arange(chunk_size)[None, :]
    is_pad = offsets >= len(joint_target)
    return joint_target[np.minimum(offsets, len(joint_target) - 1)], is_pad


@dataclass
class LatentVariance:
    """Prior and posterior variance exp(logvar) of one validation sequence."""

    name: str
    steps: np.ndarray  # (N,)
    prior_variance: np.ndarray  # (N, d_z)
    posterior_variance: np.ndarray  # (N, d_z)
    determination_onset: int | None  # first step of the DETERMINATION phase, if any


def latent_variance(policy: ReportPolicy, record: dict[str, np.ndarray], name: str,
                    stride: int = 1) -> LatentVariance:
    """sigma^2_p and sigma^2_q per latent dimension at every ``stride``-th step of one episode.

    record: the episode arrays (``image`` (T, H, W, 3) uint8, ``external_torque`` (T, 7),
    ``joint_target`` (T, 7) rad, ``phase`` (T,)). The posterior sees the true future chunk.
    """
    length = len(record["joint_target"])
    steps = np.arange(0, length, max(1, int(stride)))
    actions, is_pad = action_chunks(np.asarray(record["joint_target"]), steps, policy.chunk_size)
    extra = {f"{key}s": value[steps] for key, value in _extra_inputs(policy, record).items()}
    out = policy.predict_prior_posterior(record["image"][steps], record["external_torque"][steps],
                                         actions, is_pad, **extra)
    return LatentVariance(
        name=name,
        steps=steps,
        prior_variance=np.exp(out["prior_logvar"]),
        posterior_variance=np.exp(out["posterior_logvar"]),
        determination_onset=phase_onset(record["phase"], Phase.DETERMINATION),
    )


def _extra_inputs(policy: ReportPolicy, record: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The inputs beyond image and tau_ext that this policy's tokens read, over the whole
    record: joint_position (T, 7) rad (model.joint_position_token), torque_change (T, 7) N m
    (model.torque_change_token, computed from the record's tau_ext as the loop does)."""
    config = getattr(policy, "config", None)
    extra = {}
    if getattr(config, "joint_position_token", False):
        extra["joint_position"] = np.asarray(record["joint_position"])
    if getattr(config, "torque_change_token", False):
        extra["torque_change"] = torque_change(np.asarray(record["external_torque"]))
    return extra


def phase_onset(phase: np.ndarray, which: Phase) -> int | None:
    hits = np.flatnonzero(np.asarray(phase) == int(which))
    return int(hits[0]) if len(hits) else None


@dataclass
class SampledChunks:
    """Prior samples decoded every ``every`` steps of one episode, in normalised action units."""

    name: str
    starts: np.ndarray  # (S,) the steps at which chunks were sampled
    chunks: np.ndarray  # (S, M, k+1, d_a) normalised
    ground_truth: np.ndarray  # (T, d_a) normalised joint_target


def sampled_chunks(policy: ReportPolicy, record: dict[str, np.ndarray], name: str,
                   every: int = 25, num_samples: int = 10, seed: int = 0) -> SampledChunks:
    """The paper's Fig. 5: M latents from the prior, decoded, every ``every`` steps."""
    import torch

    generator = torch.Generator().manual_seed(int(seed))
    length = len(record["joint_target"])
    starts = np.arange(0, length, max(1, int(every)))
    extra = _extra_inputs(policy, record)
    chunks = np.stack([
        policy.sample(record["image"][t], np.asarray(record["external_torque"][t]),
                      num_samples=num_samples, generator=generator,
                      **{key: value[t] for key, value in extra.items()})
        for t in starts
    ])
    ground_truth = policy.stats.normalize_action(np.asarray(record["joint_target"], np.float64))
    return SampledChunks(name=name, starts=starts, chunks=chunks, ground_truth=ground_truth)


PHASE_NAMES = [p.name for p in Phase]


@dataclass
class PhaseSigma:
    """sigma_norm pooled per task phase over many trials."""

    values: dict[str, np.ndarray]  # phase name -> every finite sigma_norm sample in that phase
    trials: int
    # phase name -> (B,) mean sigma_norm in B equal bins of normalised time within the phase
    profile: dict[str, np.ndarray]

    def mean(self, phase: str) -> float:
        v = self.values.get(phase)
        return float(np.mean(v)) if v is not None and len(v) else float("nan")


def sigma_by_phase(traces: list[dict[str, np.ndarray]], bins: int = 10) -> PhaseSigma:
    """Pool sigma_norm per phase; NaN (before the first inference) is left out.

    The profile places every step at its normalised time within its contiguous phase segment,
    (i + 0.5) / segment length, and averages per bin over all segments of all trials.
    """
    values: dict[str, list[np.ndarray]] = {name: [] for name in PHASE_NAMES}
    sums = {name: np.zeros(bins) for name in PHASE_NAMES}
    counts = {name: np.zeros(bins) for name in PHASE_NAMES}
    for trace in traces:
        sigma = np.asarray(trace["sigma_norm"], dtype=np.float64)
        phase = np.asarray(trace["phase"]).astype(int)
        for start, stop, value in phase_segments(phase):
            if value not in range(len(PHASE_NAMES)):
                continue
            name = PHASE_NAMES[value]
            segment = sigma[start:stop]
            where = (np.arange(stop - start) + 0.5) / (stop - start)
            finite = np.isfinite(segment)
            values[name].append(segment[finite])
            index = np.minimum((where[finite] * bins).astype(int), bins - 1)
            np.add.at(sums[name], index, segment[finite])
            np.add.at(counts[name], index, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        profile = {name: sums[name] / counts[name] for name in PHASE_NAMES}
    pooled = {name: np.concatenate(v) if v else np.zeros(0) for name, v in values.items()}
    return PhaseSigma(values=pooled, trials=len(traces), profile=profile)


def phase_segments(phase: np.ndarray) -> list[tuple[int, int, int]]:
    """(start, stop, value) of every run of equal values in ``phase``."""
    if len(phase) == 0:
        return []
    edges = np.flatnonzero(np.diff(phase)) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [len(phase)]])
    return [(int(a), int(b), int(phase[a])) for a, b in zip(starts, stops)]


# Phase starts worth a camera frame, most telling first (the bifurcation and its resolution).
KEY_PHASES = (Phase.DETERMINATION, Phase.TRANSPORT, Phase.LIFT, Phase.HOLD, Phase.PAUSE)


def key_steps(phase: np.ndarray, count: int = 6) -> list[int]:
    """Steps to show camera frames at: the first and last step, and phase starts.

    Deterministic and tied to the task, so the frames of different conditions are comparable;
    with fewer than all slots, phase starts are taken in ``KEY_PHASES`` order.
    """
    phase = np.asarray(phase).astype(int)
    steps = [0, len(phase) - 1]
    for which in KEY_PHASES:
        onset = phase_onset(phase, which)
        if onset is not None and onset not in steps and len(steps) < count:
            steps.append(onset)
    return sorted(set(steps))
