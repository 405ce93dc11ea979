"""Reading the other stages' outputs, checked, with errors that name the file and the key.

The formats are the contracts of docs/architecture.md: ``results.json`` and
``traces/trial_NNN.npz`` (eval), ``calibration.json`` (calibrate), ``manifest.json`` (collect).
A file that is absent is the caller's business (the report lists it as missing); a file that is
there but malformed is a :class:`~pact.cli.PactError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pact.cli import PactError
from pact.utils import read_json

# The three conditions of the paper's Table II, in its row order.
CONDITIONS = ("proposed", "ablation", "factr")
CONDITION_LABELS = {"proposed": "Proposed", "ablation": "Ablation", "factr": "FACTR"}

# Trace arrays the report draws (docs/architecture.md); the others are optional.
TRACE_REQUIRED = ("step", "phase", "external_torque", "sigma_norm", "alpha", "human_force")


@dataclass
class Trial:
    """One row of ``results.json["trials"]``."""

    index: int
    direction: str
    seed: int | None
    success: bool
    failure_reason: str | None
    peak_abs_external_torque: list[float] | None
    trace: str | None
    raw: dict[str, Any] = field(repr=False, default_factory=dict)


@dataclass
class EvalRun:
    """One eval run (one condition): its results.json, checked."""

    exp_name: str
    path: Path  # the results.json
    data: dict[str, Any] = field(repr=False)
    trials: list[Trial]

    @property
    def directory(self) -> Path:
        return self.path.parent

    def trace_path(self, trial: Trial) -> Path | None:
        return None if trial.trace is None else self.directory / trial.trace


def _fail(path: Path, key: str, problem: str) -> PactError:
    return PactError(f"{path}: key '{key}' {problem}")


def _require(mapping: dict[str, Any], key: str, types: tuple[type, ...], path: Path,
             where: str = "", optional: bool = False) -> Any:
    name = f"{where}{key}"
    if key not in mapping:
        if optional:
            return None
        raise _fail(path, name, "is missing")
    value = mapping[key]
    if value is None and optional:
        return None
    # bool is an int subclass: never accept True where a count or a float is expected.
    if isinstance(value, bool) and bool not in types:
        raise _fail(path, name, f"must be {_type_names(types)}, got {value!r}")
    if not isinstance(value, types):
        raise _fail(path, name, f"must be {_type_names(types)}, got {value!r}")
    return value


def _type_names(types: tuple[type, ...]) -> str:
    return " or ".join(t.__name__ for t in types)


def load_results(path: Path) -> EvalRun:
    """Load ``results.json``; PactError names the file and key at fault."""
    path = Path(path)
    data = read_json(path, "results.json")
    if not isinstance(data, dict):
        raise PactError(f"{path}: results.json must be a JSON object, got {type(data).__name__}")
    exp_name = _require(data, "exp_name", (str,), path)
    raw_trials = _require(data, "trials", (list,), path)
    trials = []
    for i, raw in enumerate(raw_trials):
        where = f"trials[{i}]."
        if not isinstance(raw, dict):
            raise _fail(path, f"trials[{i}]", f"must be an object, got {raw!r}")
        peak = _require(raw, "peak_abs_external_torque", (list,), path, where, optional=True)
        if peak is not None and not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in peak
        ):
            raise _fail(path, f"{where}peak_abs_external_torque", f"must be numbers, got {peak!r}")
        trials.append(Trial(
            index=_require(raw, "index", (int,), path, where),
            direction=_require(raw, "direction", (str,), path, where),
            seed=_require(raw, "seed", (int,), path, where, optional=True),
            success=_require(raw, "success", (bool,), path, where),
            failure_reason=_require(raw, "failure_reason", (str,), path, where, optional=True),
            peak_abs_external_torque=peak,
            trace=_require(raw, "trace", (str,), path, where, optional=True),
            raw=raw,
        ))
    if not trials:
        raise _fail(path, "trials", "is empty: the eval run recorded no trial")
    latency = _require(data, "inference_latency_ms", (dict,), path, optional=True)
    if latency is not None:
        for key in ("median", "p90"):
            _require(latency, key, (int, float), path, "inference_latency_ms.", optional=True)
    for key in ("human_model", "config_hash", "commit"):
        _require(data, key, (str,), path, optional=True)
    _require(data, "seed", (int,), path, optional=True)
    _check_by_direction(data, trials, path)
    return EvalRun(exp_name=exp_name, path=path, data=data, trials=trials)


def _check_by_direction(data: dict[str, Any], trials: list[Trial], path: Path) -> None:
    """``by_direction`` (if present) must agree with the trials it summarises."""
    by_direction = _require(data, "by_direction", (dict,), path, optional=True)
    if by_direction is None:
        return
    for direction, summary in by_direction.items():
        where = f"by_direction.{direction}."
        if not isinstance(summary, dict):
            raise _fail(path, f"by_direction.{direction}", f"must be an object, got {summary!r}")
        rows = [t for t in trials if t.direction == direction]
        counted = {"successes": sum(t.success for t in rows), "trials": len(rows)}
        for key, expected in counted.items():
            value = _require(summary, key, (int,), path, where)
            if value != expected:
                raise _fail(path, f"{where}{key}",
                            f"is {value} but the trials list gives {expected}")


def load_trace(path: Path) -> dict[str, np.ndarray]:
    """A trial trace ``traces/trial_NNN.npz`` as a dict of arrays, with lengths checked.

    ``frames`` is only loaded when present (the first trial of each direction carries them).
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except FileNotFoundError:
        raise PactError(f"trace not found: {path}") from None
    except (OSError, ValueError) as err:
        raise PactError(f"{path}: not a readable .npz trace ({err})") from None
    for key in TRACE_REQUIRED:
        if key not in arrays:
            raise _fail(path, key, "is missing from the trace")
    length = len(arrays["step"])
    expected_width = {"external_torque": 7, "human_force": 3}
    for key, value in arrays.items():
        if value.ndim == 0 or len(value) != length:
            raise _fail(path, key, f"has {value.shape} rows, expected {length} like 'step'")
        if key in expected_width and (value.ndim != 2 or value.shape[1] < expected_width[key]):
            raise _fail(path, key, f"has shape {value.shape}, expected ({length}, "
                                   f"{expected_width[key]})")
    frames = arrays.get("frames")
    if frames is not None and (frames.ndim != 4 or frames.shape[3] != 3
                               or frames.dtype != np.uint8):
        raise _fail(path, "frames",
                    f"must be (T, h, w, 3) uint8, got {frames.shape} {frames.dtype}")
    return arrays


def load_calibration_file(path: Path) -> dict[str, Any]:
    """``calibration.json`` (pact.calibrate): thresholds, margins, per-episode sigma_EMA."""
    path = Path(path)
    data = read_json(path, "calibration.json")
    if not isinstance(data, dict):
        raise PactError(f"{path}: calibration.json must be a JSON object")
    for key in ("sigma_min", "sigma_max"):
        value = _require(data, key, (int, float), path)
        if not math.isfinite(value):
            raise _fail(path, key, f"must be finite, got {value!r}")
    for key in ("min_margin", "max_margin"):
        _require(data, key, (int, float), path, optional=True)
    traces = _require(data, "traces", (dict,), path, optional=True) or {}
    for name, values in traces.items():
        if not isinstance(values, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values
        ):
            raise _fail(path, f"traces.{name}", "must be a list of numbers")
    paper = _require(data, "paper", (dict,), path, optional=True)
    if paper is not None:
        for key in ("sigma_min", "sigma_max"):
            _require(paper, key, (int, float), path, "paper.", optional=True)
    return data


def read_provenance(path: Path) -> dict[str, str] | None:
    """``config_hash`` and ``commit`` recorded in a stage's JSON output (None if no such file).

    Looks at the top level and under a ``provenance`` object (either layout is accepted).
    """
    path = Path(path)
    if not path.is_file():
        return None
    data = read_json(path, path.name)
    if not isinstance(data, dict):
        return {"config_hash": "not recorded", "commit": "not recorded"}
    nested = data.get("provenance") if isinstance(data.get("provenance"), dict) else {}
    return {
        key: str(data.get(key, nested.get(key, "not recorded")))
        for key in ("config_hash", "commit")
    }
