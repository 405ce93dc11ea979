"""The typed config of the mechanism gate (``python -m pact.mechanism``, ``+exp=mechanism``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from pact.common import paper
from pact.config.stages import _at_least


@dataclass
class MechanismConfig:
    """Scripted followers x gain sources on shared partner seeds (``pact/experiment/mechanism.py``).

    Args:
        followers: ``expert`` (correct, on time), ``late_<s>s`` (correct, acting <s> s after the
            lead was detected), ``wrong_<s>s`` (wrong way for <s> s, then corrects), ``hold``,
            ``wrong``, ``hold_<s>s`` (still until <s> s after the partner's onset, then the
            expert), ``misread_<n>cm`` (the expert, then a terminal misread driving <n> cm
            back; after a rightward transport, backward). Issue 14's gate (the default):
            expert, late 0.5 s and 1 s, wrong for 0.5 s; harness v3's (issue 29):
            expert, misread_10cm, misread_20cm, hold_1s, hold_2s, wrong_1s.
        gains: Table I ``low`` / ``medium`` / ``high``, or ``oracle`` (low from the partner's
            direction onset until the transport starts, high otherwise; privileged).
        trials_per_direction: per condition (the issue asks for at least 8).
        directions: the evaluation cycle (paper order).
        seed_offset: partner seeds start here (+ 1000 x seed): disjoint from eval's 100000 and
            from the demonstrations' (SeedSequence-derived) seeds.
        num_workers: parallel trial processes (spawned); results do not depend on it.
    """

    followers: list[str] = field(default_factory=lambda: ["expert", "late_0.5s", "late_1.0s",
                                                          "wrong_0.5s"])
    gains: list[str] = field(default_factory=lambda: ["low", "medium", "high", "oracle"])
    trials_per_direction: int = 8
    directions: list[str] = field(default_factory=lambda: list(paper.DIRECTIONS))
    seed_offset: int = 300_000
    num_workers: int = 2

    def __post_init__(self) -> None:
        _at_least("mechanism", self, 1, "trials_per_direction")
        _at_least("mechanism", self, 0, "num_workers", "seed_offset")
