"""Typed artefacts of a trial and of an eval run, with JSON round-trips and one summariser.

``TrialResult`` is what the episode runner returns and what ``trials/trial_NNN.json`` and the
``trials`` of ``results.json`` hold; ``EvalResults`` is ``results.json``; ``summarise`` is the only
place where success counts, Wilson intervals and failure causes are computed. Every writer
(eval, the benchmarks) and every reader (the report, sweeps) goes through these types, so a
malformed file fails once, naming the file and the key. Plain Python and NumPy.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from pact.common.errors import PactError


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial rate (z = 1.96: 95 %).

    (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), with p = successes / n.
    Unlike the normal approximation it stays inside [0, 1] and is not zero-width at 0/n or n/n,
    which matters at the 5-15 trials per direction of the paper's protocol.
    """
    if trials < 1:
        raise ValueError(f"wilson_interval: trials must be >= 1, got {trials}")
    if not 0 <= successes <= trials:
        raise ValueError(f"wilson_interval: successes={successes} outside 0..{trials}")
    n = float(trials)
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denominator
    half_width = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denominator
    # Clamp rounding noise at the ends (0/n and n/n give exactly 0 and 1 in exact arithmetic).
    return max(0.0, centre - half_width), min(1.0, centre + half_width)


# ----------------------------------------------------------------------------- checked reading
def fail(path: Path | str, key: str, problem: str) -> PactError:
    return PactError(f"{path}: key '{key}' {problem}")


def require(mapping: dict[str, Any], key: str, types: tuple[type, ...], path: Path | str,
            where: str = "", optional: bool = False) -> Any:
    """``mapping[key]`` of one of ``types``; PactError names the file and the dotted key."""
    name = f"{where}{key}"
    if key not in mapping:
        if optional:
            return None
        raise fail(path, name, "is missing")
    value = mapping[key]
    if value is None and optional:
        return None
    # bool is an int subclass: never accept True where a count or a float is expected.
    if (isinstance(value, bool) and bool not in types) or not isinstance(value, types):
        names = " or ".join(t.__name__ for t in types)
        raise fail(path, name, f"must be {names}, got {value!r}")
    return value


def _float(value: int | float | None) -> float:
    """A JSON number, or NaN where it was absent (0.0 stays 0.0)."""
    return math.nan if value is None else float(value)


def _numbers(value: Any, path: Path | str, key: str) -> list[float] | None:
    if value is None:
        return None
    if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise fail(path, key, f"must be a list of numbers, got {value!r}")
    return [float(v) for v in value]


# ----------------------------------------------------------------------------- one trial
@dataclass(frozen=True)
class TrialSpec:
    """One planned trial: its place in the protocol and the partner seed it meets."""

    index: int
    direction: str
    seed: int


@dataclass
class TrialResult:
    """The outcome of one trial (docs/architecture.md, ``results.json``)."""

    index: int
    direction: str
    seed: int | None
    success: bool | None  # None: not judged (a replayed or a real-robot episode)
    failure_reason: str | None  # None on success
    box_displacement: float = math.nan  # m along the instructed direction, at the end
    box_perpendicular: float = math.nan  # m across it
    box_displacement_xyz: list[float] | None = None  # m, end minus start, world frame
    peak_abs_external_torque: list[float] | None = None  # (7,) N m over the trial
    duration_s: float = math.nan  # simulated (or robot) time
    steps: int = 0  # 30 Hz steps run
    events: dict[str, int] = field(default_factory=dict)  # the runtime's event counts
    faults_injected: dict[str, int] = field(default_factory=dict)
    latencies_ms: list[float] = field(default_factory=list)  # one per inference
    details: dict[str, Any] = field(default_factory=dict)  # agent / robot extras (partner draw)
    config_hash: str | None = None  # of the eval that ran it
    trace: str | None = None  # traces/trial_NNN.npz, relative to the run directory

    @classmethod
    def from_outcome(cls, spec: TrialSpec, outcome: dict[str, Any],
                     agent_summary: dict[str, Any]) -> TrialResult:
        """From the robot's ``outcome()`` and the agent's ``summary()`` at the episode's end."""
        details = {**outcome.get("details", {}), **agent_summary.get("details", {})}
        known = {f.name for f in fields(cls)} - {"details"}
        values = {k: v for k, v in {**outcome, **agent_summary}.items() if k in known}
        return cls(index=spec.index, direction=spec.direction, seed=spec.seed,
                   **values, details=details)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: Any, path: Path | str, where: str = "") -> TrialResult:
        """A checked TrialResult from its JSON object; PactError names file and key."""
        if not isinstance(data, dict):
            raise fail(path, where.rstrip(".") or "trial", f"must be an object, got {data!r}")
        number = (int, float)
        return cls(
            index=require(data, "index", (int,), path, where),
            direction=require(data, "direction", (str,), path, where),
            seed=require(data, "seed", (int,), path, where, optional=True),
            success=require(data, "success", (bool,), path, where),
            failure_reason=require(data, "failure_reason", (str,), path, where, optional=True),
            box_displacement=_float(require(data, "box_displacement", number, path, where,
                                            optional=True)),
            box_perpendicular=_float(require(data, "box_perpendicular", number, path, where,
                                             optional=True)),
            box_displacement_xyz=_numbers(data.get("box_displacement_xyz"), path,
                                          f"{where}box_displacement_xyz"),
            peak_abs_external_torque=_numbers(data.get("peak_abs_external_torque"), path,
                                              f"{where}peak_abs_external_torque"),
            duration_s=_float(require(data, "duration_s", number, path, where, optional=True)),
            steps=int(require(data, "steps", (int,), path, where, optional=True) or 0),
            events=dict(require(data, "events", (dict,), path, where, optional=True) or {}),
            faults_injected=dict(require(data, "faults_injected", (dict,), path, where,
                                         optional=True) or {}),
            latencies_ms=_numbers(data.get("latencies_ms"), path, f"{where}latencies_ms") or [],
            details=_details(require(data, "details", (dict,), path, where, optional=True)),
            config_hash=require(data, "config_hash", (str,), path, where, optional=True),
            trace=require(data, "trace", (str,), path, where, optional=True),
        )


# details key -> its name in results written before it was renamed: the harness's first reach,
# s after the trial's start (sim.env), was details["time_to_target_s"], the name the measures'
# time from the partner's onset (details["measures"]["time_to_target_s"]) has
LEGACY_DETAIL_KEYS = {"first_reach_at_s": "time_to_target_s"}


def _details(details: dict[str, Any] | None) -> dict[str, Any]:
    """A trial's details, former names (``LEGACY_DETAIL_KEYS``) read under their current ones."""
    out = dict(details or {})
    for current, former in LEGACY_DETAIL_KEYS.items():
        if former in out and current not in out:
            out[current] = out.pop(former)
    return out


# ----------------------------------------------------------------------------- summaries
@dataclass
class Count:
    """Successes out of trials, with the Wilson 95 % interval."""

    successes: int
    trials: int

    @property
    def rate(self) -> float:
        return self.successes / self.trials if self.trials else math.nan

    @property
    def wilson95(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.trials) if self.trials else (math.nan,) * 2

    def fraction(self) -> str:
        return f"{self.successes}/{self.trials}"

    def to_json(self) -> dict[str, Any]:
        return {"successes": self.successes, "trials": self.trials, "rate": self.rate,
                "wilson95": list(self.wilson95)}


@dataclass
class Summary:
    """Success per direction and overall, failure causes, peak torque and inference latency."""

    by_direction: dict[str, Count]
    average: Count
    failure_reasons: dict[str, int]
    events: dict[str, int]
    mean_peak_torque: float | None  # mean over trials of max_j peak |tau_ext_j| (N m)
    inference_latency_ms: dict[str, Any]


def summarise(trials: list[TrialResult], directions: list[str] | None = None) -> Summary:
    """The one summariser: counts per direction (in ``directions`` order, else first seen)."""
    order = list(directions) if directions else list(dict.fromkeys(t.direction for t in trials))
    by_direction = {d: Count(0, 0) for d in order}
    for trial in trials:
        count = by_direction.setdefault(trial.direction, Count(0, 0))
        count.trials += 1
        count.successes += int(bool(trial.success))
    peaks = [max(t.peak_abs_external_torque) for t in trials if t.peak_abs_external_torque]
    latencies = [x for t in trials for x in t.latencies_ms]
    return Summary(
        by_direction=by_direction,
        average=Count(sum(int(bool(t.success)) for t in trials), len(trials)),
        failure_reasons=dict(Counter(t.failure_reason or "unspecified" for t in trials
                                     if not t.success)),
        events=dict(sum((Counter(t.events) for t in trials), Counter())),
        mean_peak_torque=float(np.mean(peaks)) if peaks else None,
        inference_latency_ms={
            "median": float(np.median(latencies)) if latencies else None,
            "p90": float(np.percentile(latencies, 90)) if latencies else None,
            "count": len(latencies),
        },
    )


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value from the discordant pairs of a paired comparison.

    only_a: pairs where only A succeeded; only_b: only B. Under H0 each discordant pair is a fair
    coin: p = min(1, 2 P[Bin(n, 1/2) <= min(a, b)]), n = a + b (1.0 when n = 0).
    """
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(only_a, only_b) + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def paired_discordance(a: list[TrialResult], b: list[TrialResult], outcome=None
                       ) -> tuple[int, int, int]:
    """(only A, only B, pairs) of an outcome over trials paired by seed (default: success)."""
    outcome = outcome or (lambda t: bool(t.success))
    by_seed = {t.seed: t for t in b}
    pairs = [(x, by_seed[x.seed]) for x in a if x.seed in by_seed]
    only_a = sum(outcome(x) and not outcome(y) for x, y in pairs)
    only_b = sum(outcome(y) and not outcome(x) for x, y in pairs)
    return only_a, only_b, len(pairs)


# ----------------------------------------------------------------------------- results.json
@dataclass
class EvalResults:
    """One eval run (``results.json``): what ran, its trials and their summary."""

    exp_name: str
    trials: list[TrialResult]
    directions: list[str]
    meta: dict[str, Any] = field(default_factory=dict)  # preset, policy, controller, hashes...

    def summary(self) -> Summary:
        return summarise(self.trials, self.directions)

    def to_json(self) -> dict[str, Any]:
        summary = self.summary()
        return {
            "exp_name": self.exp_name, **self.meta,
            "directions": self.directions,
            "trials": [t.to_json() for t in self.trials],
            "by_direction": {d: c.to_json() for d, c in summary.by_direction.items()},
            "average": summary.average.to_json(),
            "failure_reasons": summary.failure_reasons,
            "events": summary.events,
            "inference_latency_ms": summary.inference_latency_ms,
        }

    @classmethod
    def from_json(cls, data: Any, path: Path | str) -> EvalResults:
        """Checked: every trial, and ``by_direction`` agrees with the trials it summarises."""
        if not isinstance(data, dict):
            raise PactError(f"{path}: results.json must be a JSON object, got "
                            f"{type(data).__name__}")
        exp_name = require(data, "exp_name", (str,), path)
        raw = require(data, "trials", (list,), path)
        trials = [TrialResult.from_json(t, path, f"trials[{i}].") for i, t in enumerate(raw)]
        if not trials:
            raise fail(path, "trials", "is empty: the eval run recorded no trial")
        latency = require(data, "inference_latency_ms", (dict,), path, optional=True)
        for key in ("median", "p90"):
            if latency is not None:
                require(latency, key, (int, float), path, "inference_latency_ms.", optional=True)
        for key in ("human_model", "config_hash", "commit"):
            require(data, key, (str,), path, optional=True)
        require(data, "seed", (int,), path, optional=True)
        directions = data.get("directions") or list(dict.fromkeys(t.direction for t in trials))
        results = cls(exp_name, trials, list(directions), meta={
            k: v for k, v in data.items() if k not in _DERIVED and k not in ("exp_name",
                                                                            "directions")})
        _check_by_direction(data, results.summary(), path)
        return results


_DERIVED = ("trials", "by_direction", "average", "failure_reasons", "events",
            "inference_latency_ms")


def _check_by_direction(data: dict[str, Any], summary: Summary, path: Path | str) -> None:
    by_direction = require(data, "by_direction", (dict,), path, optional=True)
    for direction, block in (by_direction or {}).items():
        where = f"by_direction.{direction}."
        if not isinstance(block, dict):
            raise fail(path, f"by_direction.{direction}", f"must be an object, got {block!r}")
        count = summary.by_direction.get(direction, Count(0, 0))
        for key, actual in (("successes", count.successes), ("trials", count.trials)):
            stated = require(block, key, (int,), path, where)
            if stated != actual:
                raise fail(path, f"{where}{key}",
                           f"is {stated} but the trials list gives {actual}")


# ----------------------------------------------------------------------------- calibration.json
@dataclass
class Calibration:
    """``calibration.json`` beside a policy: the thresholds and the sigma_EMA traces behind them.

    sigma_min = mean of per-trial minima x (1 - min_margin); sigma_max likewise with the maxima
    (``pact.control.deviation.calibrate_thresholds``).
    """

    sigma_min: float
    sigma_max: float
    min_margin: float | None = None
    max_margin: float | None = None
    mode: str = "offline"  # offline: replayed validation demonstrations (the paper's mode)
    traces: dict[str, list[float]] = field(default_factory=dict)  # sigma_EMA per inference
    paper: dict[str, float] | None = None  # the paper's thresholds, for the report
    meta: dict[str, Any] = field(default_factory=dict)  # dataset, config_hash, commit, ...

    def to_json(self) -> dict[str, Any]:
        return {
            "sigma_min": self.sigma_min, "sigma_max": self.sigma_max,
            "min_margin": self.min_margin, "max_margin": self.max_margin, "mode": self.mode,
            "per_trial_min": {k: min(v) for k, v in self.traces.items() if v},
            "per_trial_max": {k: max(v) for k, v in self.traces.items() if v},
            "episodes": list(self.traces), "traces": self.traces, "paper": self.paper,
            **self.meta,
        }

    @classmethod
    def from_json(cls, data: Any, path: Path | str) -> Calibration:
        """Checked: finite 0 <= sigma_min < sigma_max, numeric margins and traces."""
        if not isinstance(data, dict):
            raise PactError(f"{path}: calibration.json must be a JSON object")
        number = (int, float)
        sigma_min = float(require(data, "sigma_min", number, path))
        sigma_max = float(require(data, "sigma_max", number, path))
        if not (math.isfinite(sigma_min) and math.isfinite(sigma_max)
                and sigma_max > sigma_min >= 0):
            raise PactError(f"{path}: sigma_min={sigma_min}, sigma_max={sigma_max} are not a "
                            "valid range (need 0 <= sigma_min < sigma_max)")
        traces = require(data, "traces", (dict,), path, optional=True) or {}
        for name, values in traces.items():
            _numbers(values, path, f"traces.{name}")
        paper = require(data, "paper", (dict,), path, optional=True)
        for key in ("sigma_min", "sigma_max"):
            if paper is not None:
                require(paper, key, number, path, "paper.", optional=True)
        derived = ("per_trial_min", "per_trial_max", "episodes")
        return cls(
            sigma_min=sigma_min, sigma_max=sigma_max,
            min_margin=require(data, "min_margin", number, path, optional=True),
            max_margin=require(data, "max_margin", number, path, optional=True),
            mode=require(data, "mode", (str,), path, optional=True) or "offline",
            traces={k: [float(x) for x in v] for k, v in traces.items()},
            paper=paper,
            meta={k: v for k, v in data.items()
                  if k not in {f.name for f in fields(cls)} and k not in derived},
        )
