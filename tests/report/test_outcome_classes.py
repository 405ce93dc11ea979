"""Harness v4's report columns (issue 41): grip loss apart, and the unintended-motion
sensitivity read from the same trials, paired against the reference run."""

from __future__ import annotations

import types

from pact.common.results import TrialResult
from pact.reporting import outcome_classes


def _trial(seed: int, outcome_at: dict[str, str]) -> TrialResult:
    reason = None if outcome_at["0.03"] == "success" else outcome_at["0.03"]
    return TrialResult(index=seed, direction="right", seed=seed, success=reason is None,
                       failure_reason=reason,
                       details={outcome_classes.OUTCOMES_KEY: dict(outcome_at)})


def _run(name: str, condition: str, trials: list[TrialResult]):
    return types.SimpleNamespace(name=name, overrides={"exp": condition},
                                 run=types.SimpleNamespace(trials=trials))


OK = {"0.03": "success", "0.05": "success", "0.1": "success"}
BACK_4CM = {"0.03": "unintended_motion", "0.05": "success", "0.1": "success"}
DROP = {"0.03": "drop", "0.05": "drop", "0.1": "drop"}


def test_grip_loss_is_counted_apart_and_the_thresholds_are_read_from_the_same_trials():
    proposed = _run("v3/proposed", "proposed", [_trial(1, OK), _trial(2, OK), _trial(3, DROP)])
    ablation = _run("v3/ablation", "ablation", [_trial(1, BACK_4CM), _trial(2, OK),
                                                 _trial(3, BACK_4CM)])
    runs = [proposed, ablation]
    assert outcome_classes.class_counts(proposed.run.trials) == {"robot": 0, "grip_loss": 1}
    assert outcome_classes.class_counts(ablation.run.trials) == {"robot": 2, "grip_loss": 0}
    assert outcome_classes.thresholds(runs) == ["0.03", "0.05", "0.1"]
    cells = outcome_classes.sensitivity(runs, ["exp"], "proposed")
    assert cells["v3/ablation"]["0.03"]["successes"] == 1
    assert cells["v3/ablation"]["0.05"]["successes"] == 3  # the 4 cm returns pass at 5 cm
    paired = cells["v3/ablation"]["0.03"]["paired"]  # seed 1: only Proposed; seed 3: neither
    assert (paired["only_reference"], paired["only_this"], paired["pairs"]) == (1, 0, 3)
    assert cells["v3/proposed"]["0.03"]["paired"] is None  # the reference itself
    pooled = outcome_classes.pooled(runs, cells)
    assert pooled["ablation"]["failure_classes"] == {"robot": 2, "grip_loss": 0}
    assert pooled["ablation"]["successes_by_unintended_m"]["0.1"]["successes"] == 3
    assert outcome_classes.sensitivity_text(cells["v3/ablation"]) == \
        "3 cm 1/3, 5 cm 3/3, 10 cm 3/3"
    rows = outcome_classes.trial_rows(proposed)
    assert rows[2]["failure_class"] == "grip_loss" and rows[0]["failure_class"] is None


def test_results_without_the_record_have_no_sensitivity_columns():
    plain = TrialResult(index=0, direction="left", seed=5, success=True, failure_reason=None)
    run = _run("v3/proposed", "proposed", [plain])
    assert outcome_classes.thresholds([run]) == []
    assert outcome_classes.sensitivity([run], ["exp"], "proposed") == {}
    assert "outcome_by_unintended_m" not in outcome_classes.trial_rows(run)[0]
