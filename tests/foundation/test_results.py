"""The typed artefacts (pact.common.results): JSON round-trips, checked reading, the one
summariser."""

from __future__ import annotations

import json
import math

import pytest

from pact.common.errors import PactError
from pact.common.results import (
    Calibration,
    EvalResults,
    TrialResult,
    TrialSpec,
    summarise,
    wilson_interval,
)


def _trial(index: int, direction: str, success: bool, reason: str | None = None,
           **extra) -> TrialResult:
    return TrialResult(index=index, direction=direction, seed=100 + index, success=success,
                       failure_reason=reason, peak_abs_external_torque=[1.0 * index] * 7,
                       **extra)


def test_trial_result_round_trips_through_json_including_zero_and_nan():
    trial = _trial(3, "left", False, "drop", box_displacement=0.0, box_perpendicular=-0.0,
                   duration_s=12.5, steps=375, events={"inference": 94},
                   latencies_ms=[30.0, 31.5], details={"committed_direction": "left"})
    data = json.loads(json.dumps(trial.to_json()))
    back = TrialResult.from_json(data, "trial.json")
    assert back.box_displacement == 0.0  # not mistaken for "absent"
    assert back == trial
    absent = TrialResult.from_json({"index": 0, "direction": "right", "seed": 1,
                                    "success": True, "failure_reason": None}, "t.json")
    assert math.isnan(absent.box_displacement) and absent.events == {}


def test_from_outcome_merges_the_robot_and_the_agent():
    outcome = {"success": True, "failure_reason": None, "box_displacement": 0.21, "steps": 420,
               "details": {"human_model": "v1"}, "unknown_extra": 1}
    agent = {"events": {"dispatch": 35}, "details": {"committed_direction": "right"}}
    trial = TrialResult.from_outcome(TrialSpec(7, "right", 99), outcome, agent)
    assert (trial.index, trial.direction, trial.seed, trial.steps) == (7, "right", 99, 420)
    assert trial.details == {"human_model": "v1", "committed_direction": "right"}
    assert trial.events == {"dispatch": 35}


@pytest.mark.parametrize(("mutate", "named"), [
    (lambda d: d["trials"][1].pop("success"), "trials[1].success"),
    (lambda d: d["trials"][0].__setitem__("seed", "x"), "trials[0].seed"),
    (lambda d: d["trials"][0].__setitem__("peak_abs_external_torque", ["a"]),
     "trials[0].peak_abs_external_torque"),
    (lambda d: d["by_direction"]["left"].__setitem__("successes", 2),
     "by_direction.left.successes"),
    (lambda d: d.__setitem__("trials", []), "trials"),
])
def test_eval_results_reading_names_the_file_and_the_key(mutate, named):
    results = EvalResults("proposed", [_trial(0, "right", True), _trial(1, "left", False,
                                                                          "drop")],
                          ["right", "left"], meta={"seed": 0})
    data = json.loads(json.dumps(results.to_json()))
    back = EvalResults.from_json(data, "r.json")
    assert json.dumps(back.to_json()) == json.dumps(results.to_json())  # NaN-safe equality
    mutate(data)
    with pytest.raises(PactError, match=rf"r\.json: key '{named}'".replace("[", r"\[")
                       .replace("]", r"\]")):
        EvalResults.from_json(data, "r.json")


def test_summarise_counts_directions_failures_and_latency():
    trials = [_trial(0, "right", True, latencies_ms=[10.0, 30.0]),
              _trial(1, "forward", False, "drop"), _trial(2, "right", False, "torque_limit"),
              _trial(3, "forward", False, None)]
    summary = summarise(trials, ["forward", "right", "left"])
    assert list(summary.by_direction) == ["forward", "right", "left"]
    assert summary.by_direction["right"].fraction() == "1/2"
    assert summary.by_direction["left"].trials == 0 and math.isnan(
        summary.by_direction["left"].rate)
    assert summary.average.fraction() == "1/4"
    assert summary.average.wilson95 == wilson_interval(1, 4)
    assert summary.failure_reasons == {"drop": 1, "torque_limit": 1, "unspecified": 1}
    assert summary.inference_latency_ms == {"median": 20.0, "p90": 28.0, "count": 2}
    assert summary.mean_peak_torque == pytest.approx((0 + 1 + 2 + 3) / 4)


def test_calibration_round_trips_and_refuses_an_inverted_range():
    calibration = Calibration(0.05, 0.2, 0.1, 0.4, traces={"a.zip": [0.1, 0.3], "b": [0.2]},
                              paper={"sigma_min": 0.061, "sigma_max": 0.216},
                              meta={"config_hash": "abc"})
    data = json.loads(json.dumps(calibration.to_json()))
    assert data["per_trial_max"] == {"a.zip": 0.3, "b": 0.2} and data["config_hash"] == "abc"
    assert Calibration.from_json(data, "c.json") == calibration
    data["sigma_max"] = 0.01
    with pytest.raises(PactError, match="c.json: .*not a valid range"):
        Calibration.from_json(data, "c.json")
