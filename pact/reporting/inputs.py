"""Reading the other stages' outputs, checked, with errors that name the file and the key.

The formats are the contracts of docs/architecture.md: ``results.json`` and
``traces/trial_NNN.npz`` (eval), ``calibration.json`` (calibrate), ``manifest.json`` (collect).
A file that is absent is the caller's business (the report lists it as missing); a file that is
there but malformed is a :class:`~pact.config.cli.PactError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pact.common.errors import PactError
from pact.common.layout import RESULTS_NAME
from pact.common.results import Calibration, EvalResults, TrialResult, fail
from pact.common.utils import read_json

# The three conditions of the paper's Table II, in its row order.
CONDITIONS = ("proposed", "ablation", "factr")
CONDITION_LABELS = {"proposed": "Proposed", "ablation": "Ablation", "factr": "FACTR"}

# Trace arrays the report draws (docs/architecture.md); the others are optional.
TRACE_REQUIRED = ("step", "phase", "external_torque", "sigma_norm", "alpha", "human_force")


@dataclass
class EvalRun:
    """One eval run (one condition): its results.json, checked."""

    exp_name: str
    path: Path  # the results.json
    data: dict[str, Any] = field(repr=False)
    trials: list[TrialResult]

    @property
    def directory(self) -> Path:
        return self.path.parent

    def trace_path(self, trial: TrialResult) -> Path | None:
        return None if trial.trace is None else self.directory / trial.trace


def load_results(path: Path) -> EvalRun:
    """Load ``results.json`` (``pact.common.results.EvalResults``); PactError names file and key."""
    path = Path(path)
    data = read_json(path, RESULTS_NAME)
    results = EvalResults.from_json(data, path)
    return EvalRun(exp_name=results.exp_name, path=path, data=data, trials=results.trials)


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
            raise fail(path, key, "is missing from the trace")
    length = len(arrays["step"])
    expected_width = {"external_torque": 7, "human_force": 3}
    for key, value in arrays.items():
        if value.ndim == 0 or len(value) != length:
            raise fail(path, key, f"has {value.shape} rows, expected {length} like 'step'")
        if key in expected_width and (value.ndim != 2 or value.shape[1] < expected_width[key]):
            raise fail(path, key, f"has shape {value.shape}, expected ({length}, "
                                   f"{expected_width[key]})")
    frames = arrays.get("frames")
    if frames is not None and (frames.ndim != 4 or frames.shape[3] != 3
                               or frames.dtype != np.uint8):
        raise fail(path, "frames",
                    f"must be (T, h, w, 3) uint8, got {frames.shape} {frames.dtype}")
    return arrays


def load_calibration_file(path: Path) -> Calibration:
    """``calibration.json`` (pact.calibrate), checked (``pact.common.results.Calibration``)."""
    path = Path(path)
    return Calibration.from_json(read_json(path, "calibration.json"), path)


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
