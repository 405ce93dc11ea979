"""Sensor and inference faults injected into the closed loop (``eval.faults``; off by default).

Each fault is drawn per observation step from the trial's own seeded generator, so a faulted run
is as reproducible as a clean one. The injector only corrupts what the runtime *sees*; the
runtime must keep the robot safe (finite, in-limit targets; low gains while faulted).

Keys of ``eval.faults`` (probabilities per 30 Hz step unless said otherwise):
    torque_nan        NaN in the external-torque estimate
    torque_inf        +Inf in the external-torque estimate
    torque_burst      start of a noise burst: ``burst_steps`` steps of N(0, ``burst_std``) N m
    black_frame       an all-black camera frame
    frozen_frame      the camera repeats its previous frame for ``frozen_steps`` steps
    dropped_frame     no frame at all (None)
    inference_error   the policy raises
    inference_nan     the policy returns NaN chunks
    inference_late    the result arrives ``late_steps`` observation steps late (drawn every
                      step, counted only for steps whose inference produced a result)
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

PROBABILITY_KEYS = ("torque_nan", "torque_inf", "torque_burst", "black_frame", "frozen_frame",
                    "dropped_frame", "inference_error", "inference_nan", "inference_late")
SETTING_DEFAULTS = {"burst_steps": 10, "burst_std": 15.0, "frozen_steps": 15, "late_steps": 3}


class InjectedInferenceError(RuntimeError):
    """What a faulted policy call raises."""


class FaultInjector:
    def __init__(self, faults: Mapping[str, Any] | None, seed: int):
        faults = dict(faults or {})
        unknown = sorted(set(faults) - set(PROBABILITY_KEYS) - set(SETTING_DEFAULTS))
        if unknown:
            raise ValueError(f"eval.faults: unknown keys {unknown}; known: "
                             f"{sorted((*PROBABILITY_KEYS, *SETTING_DEFAULTS))}")
        self.p = {k: float(faults.get(k, 0.0)) for k in PROBABILITY_KEYS}
        for key, value in self.p.items():
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"eval.faults.{key}={value}: a probability must be in [0, 1]")
        self.settings = {k: faults.get(k, v) for k, v in SETTING_DEFAULTS.items()}
        self.enabled = any(v > 0 for v in self.p.values())
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xFA17]))
        self.injected: Counter[str] = Counter()
        self._burst_left = 0
        self._frozen_left = 0
        self._last_frame: np.ndarray | None = None
        self._frozen_frame: np.ndarray | None = None
        self._late_drawn = False

    def _hit(self, key: str) -> bool:
        if self.p[key] > 0 and self.rng.random() < self.p[key]:
            self.injected[key] += 1
            return True
        return False

    def observation(self, image: np.ndarray | None, torque: np.ndarray
                    ) -> tuple[np.ndarray | None, np.ndarray]:
        """The (image, external_torque) the runtime sees at this step."""
        if not self.enabled:
            return image, torque
        torque = np.array(torque, dtype=np.float64)
        if self._burst_left == 0 and self._hit("torque_burst"):
            self._burst_left = int(self.settings["burst_steps"])
        if self._burst_left > 0:
            torque = torque + self.rng.normal(0.0, float(self.settings["burst_std"]), torque.shape)
            self._burst_left -= 1
        if self._hit("torque_nan"):
            torque[self.rng.integers(len(torque))] = np.nan
        if self._hit("torque_inf"):
            torque[self.rng.integers(len(torque))] = np.inf
        if image is not None:
            can_freeze = self._frozen_left == 0 and self._last_frame is not None
            if can_freeze and self._hit("frozen_frame"):
                self._frozen_left = int(self.settings["frozen_steps"])
                self._frozen_frame = self._last_frame
            self._last_frame = image
            if self._frozen_left > 0:
                image = self._frozen_frame
                self._frozen_left -= 1
            if self._hit("black_frame"):
                image = np.zeros_like(image)
            if self._hit("dropped_frame"):
                image = None
        return image, torque

    def wrap_sample_fn(self, sample_fn: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
        """The policy as the runtime calls it, raising or returning NaN when a fault is drawn."""
        if not (self.p["inference_error"] or self.p["inference_nan"]):
            return sample_fn

        def faulty(observation):
            if self._hit("inference_error"):
                raise InjectedInferenceError("injected inference fault")
            chunks = sample_fn(observation)
            if self._hit("inference_nan"):
                chunks = np.full_like(chunks, np.nan)
            return chunks

        return faulty

    def extra_delay_steps(self) -> int:
        """Extra delay (observation steps) for an inference at this step.

        Drawn at every step, so the fault stream does not depend on the inference schedule, but
        counted as injected only by :meth:`count_late`, once a usable result is actually late.
        """
        p = self.p["inference_late"]
        self._late_drawn = p > 0 and self.rng.random() < p
        return int(self.settings["late_steps"]) if self._late_drawn else 0

    def count_late(self, result_produced: bool) -> None:
        """Count this step's drawn delay if the step's inference produced a (now late) result."""
        if self._late_drawn and result_produced:
            self.injected["inference_late"] += 1
