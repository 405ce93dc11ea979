"""The outcome measures (issue 29) on synthetic traces with known answers, and their paired
statistics against hand-computed values; the time to target and the peak partner force, one
definition each, read alike by every table that shows them."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from pact.common.results import TrialResult
from pact.experiment.mechanism import trial_metrics
from pact.reporting.comparison import median_time_to_target_of_successes
from pact.reporting.measure_tests import (
    condition_measures,
    measures_table,
    paired_measure,
    wilcoxon_signed_rank,
)
from pact.reporting.measures import fig5_series, trial_measures
from pact.reporting.mechanism import mechanism_markdown, metric
from sim.task import Phase, first_reach_row, partner_onset_row, time_to_target_s

HZ = 30.0


def _trace(rows: int = 60) -> dict[str, np.ndarray]:
    """20 rows of pause, 20 of determination, 20 of transport; the box moves +y at 0.3 m/s
    during the transport; the partner pushes +y 5 N throughout."""
    phase = np.array([Phase.PAUSE] * 20 + [Phase.DETERMINATION] * 20 + [Phase.TRANSPORT] * 20)
    box = np.zeros((rows, 3))
    box[40:, 1] = 0.01 * np.arange(1, 21)  # 1 cm per 33 ms step
    torque = np.zeros((rows, 7))
    torque[:, 1] = 2.0  # joint 2: 2 N m throughout ...
    torque[45, 3] = -6.0  # ... and one spike of 6 N m on joint 4
    force = np.zeros((rows, 3))
    force[:, 1] = 5.0
    return {"phase": phase.astype(np.int8), "external_torque": torque, "human_force": force,
            "box_position": box, "box_displacement": box[:, 1],
            "joint_position": np.zeros((rows, 7))}


def _measures(trace, pad=None):
    return trial_measures(trace, np.array([0.0, 1.0, 0.0]), 0.15, HZ,
                          pad or (lambda q: np.zeros(3)))


def test_measures_of_a_follower_that_assists():
    m = _measures(_trace())
    assert m["peak_tau_ext_nm"] == 6.0
    # RMS over joints 2, 4, 6: 2 N m on one of three joints, one 6 N m sample on another
    assert m["rms_tau_ext_nm"] == pytest.approx(math.sqrt((4.0 * 60 + 36.0) / 180))
    assert m["rms_tau_ext_hold_nm"] != m["rms_tau_ext_hold_nm"]  # NaN: no hold rows
    assert m["peak_partner_force_n"] == 5.0
    assert m["mean_partner_force_determination_n"] == 5.0
    assert m["partner_work_j"] == pytest.approx(5.0 * 0.20)  # 5 N along 20 cm
    assert m["resisted_work_j"] == 0.0 and m["conflict_time_s"] == 0.0
    assert m["time_to_target_s"] == pytest.approx((54 - 20) / HZ)  # 15 cm at row 54
    assert m["final_position_error_m"] == pytest.approx(0.0)
    assert m["path_deviation_m"] == pytest.approx(0.0)
    assert m["pad_jerk_rms"] == 0.0


def test_measures_of_a_robot_that_drives_against_its_partner():
    trace = _trace()
    trace["box_position"][:, 1] *= -1.0  # the robot carries the box the other way
    trace["box_displacement"] = trace["box_position"][:, 1]
    m = _measures(trace)
    assert m["partner_work_j"] == pytest.approx(-1.0)
    assert m["resisted_work_j"] == pytest.approx(1.0)
    assert m["conflict_time_s"] == pytest.approx(20 / HZ)  # every moving row: 5 N > 2 N
    assert m["time_to_target_s"] != m["time_to_target_s"]  # never reached: NaN
    assert m["final_position_error_m"] == pytest.approx(0.35)  # 20 cm behind + 15 cm short


def test_pad_jerk_of_a_constant_acceleration_is_zero_and_of_a_kink_is_not():
    trace = _trace()
    steps = np.arange(60, dtype=float)
    trace["joint_position"][:, 0] = 0.5 * (steps / HZ) ** 2  # the "pad" = q_1 on x
    smooth = _measures(trace, lambda q: np.array([q[0], 0.0, 0.0]))["pad_jerk_rms"]
    assert smooth == pytest.approx(0.0, abs=1e-6)
    trace["joint_position"][30:, 0] += 0.001
    assert _measures(trace, lambda q: np.array([q[0], 0.0, 0.0]))["pad_jerk_rms"] > 1.0


def test_fig5_series_is_aligned_at_the_onset():
    series = fig5_series(_trace(), HZ, before_s=0.5, after_s=1.5)
    t = np.asarray(series["t_s"])
    values = np.asarray(series["abs_tau_ext"])
    assert t[15] == 0.0 and values.shape == (60, 3)
    assert values[15 + 25, 1] == 6.0  # the spike at row 45 = onset (row 20) + 25 rows
    assert np.isnan(values[-1]).all()  # past the trial's end (row 5 + 59 = 64 > 59)
    no_onset = _trace()
    no_onset["phase"][:] = Phase.PAUSE
    assert fig5_series(no_onset, HZ) is None


def test_wilcoxon_matches_the_normal_approximation_by_hand():
    # ten positive differences: W+ = 55, mean 27.5, var 10 * 11 * 21 / 24 = 96.25
    test = wilcoxon_signed_rank(np.arange(1.0, 11.0))
    assert test["w_plus"] == 55.0 and test["rank_biserial"] == 1.0
    assert test["p"] == pytest.approx(math.erfc(27.5 / math.sqrt(96.25) / math.sqrt(2)))
    # zeros dropped, ties share their average rank, a symmetric set has p = 1
    test = wilcoxon_signed_rank(np.array([0.0, 1.0, -1.0, 2.0, -2.0]))
    assert test["n"] == 4 and test["w_plus"] == test["w_minus"] == 5.0 and test["p"] == 1.0


def test_paired_measure_reports_the_difference_and_its_interval():
    reference = np.linspace(1.0, 2.0, 30)
    stats = paired_measure(list(zip(reference + 0.5 + 0.01 * np.sin(np.arange(30)), reference,
                                    strict=True)))
    assert stats["pairs"] == 30
    assert stats["mean_difference"] == pytest.approx(0.5, abs=0.01)
    assert stats["ci95"][0] < 0.5 < stats["ci95"][1] or stats["ci95"][0] > 0.45
    assert stats["wilcoxon_p"] < 1e-5 and stats["cohen_dz"] > 10
    assert paired_measure([(1.0, 2.0)]) is None


# ------------------------------------------- one time to target, the same in every table (issue)
def _reach_leave_return() -> dict[str, np.ndarray]:
    """The box first at 15 cm at row 54, carried back to 12 cm (rows 55-57), back at 16 cm from
    row 58 to the end: its first reach (row 54) and the reach that held (row 58) differ."""
    trace = _trace()
    trace["box_position"][55:58, 1] = 0.12
    trace["box_position"][58:, 1] = 0.16
    trace["box_displacement"] = trace["box_position"][:, 1]
    return trace


def _gate_metrics(trace):
    """The mechanism gate's metrics of a trace (pact.experiment.mechanism.trial_metrics)."""
    return trial_metrics({"joint_target": np.zeros((len(trace["phase"]), 7)), **trace}, 0.15, HZ,
                         lambda q: np.zeros(3))


def test_time_to_target_is_the_first_reach_after_the_onset_in_every_table():
    trace = _reach_leave_return()
    first = (54 - 20) / HZ  # onset: the first DETERMINATION row, 20; first reach: row 54
    assert partner_onset_row(trace["phase"]) == 20
    assert first_reach_row(trace["box_displacement"], trace["phase"], 0.15) == 54  # not 58
    assert time_to_target_s(trace["phase"], trace["box_displacement"], 0.15, HZ) == first
    measures = _measures(trace)  # a results.json trial's details["measures"]
    assert measures["time_to_target_s"] == first
    metrics = _gate_metrics(trace)  # the mechanism gate's
    assert metrics["time_to_target_s"] == first
    assert metrics["peak_partner_force_n"] == measures["peak_partner_force_n"] == 5.0

    trials = [TrialResult(i, "left", 100 + i, True, None, details={"measures": measures})
              for i in range(3)]
    run = SimpleNamespace(name="a", run=SimpleNamespace(trials=trials))
    assert median_time_to_target_of_successes(run) == first  # the sweep table's median
    pooled = condition_measures([run], {}, lambda r: "proposed")  # the claim's / sweep's
    assert pooled["proposed"]["quartiles"]["time_to_target_s"] == [first] * 3
    _, rows = measures_table(pooled, "proposed")
    assert [r[2] for r in rows if r[1].startswith("time to target")] == [f"{first:.3g} "
                                                                         f"[{first:.3g}, "
                                                                         f"{first:.3g}]"]
    rows = [{"condition": "expert@low", "metrics": metrics,
             **TrialResult(0, "left", 7, True, None).to_json()}]
    text = mechanism_markdown({"human_model": "v3", "sim": "v3", "directions": ["left"],
                               "trials_per_direction": 1, "rows": rows, "checks": {},
                               "conditions": [{"name": "expert@low"}]})
    header, _, row = [line for line in text.splitlines() if line.startswith("|")][:3]
    cells = dict(zip([c.strip() for c in header.split("|")], [c.strip() for c in row.split("|")]))
    assert cells["time to target (onset to first reach) (s)"] == f"{first:.1f}"


def test_time_to_target_when_the_box_moves_before_the_partner_leads():
    trace = _trace()
    trace["phase"][20:40] = Phase.TRANSPORT  # already moving at the onset: no DETERMINATION row
    measures = _measures(trace)
    metrics = _gate_metrics(trace)
    assert measures["time_to_target_s"] == metrics["time_to_target_s"] == (54 - 20) / HZ
    trace = _trace()
    trace["box_displacement"] = np.where(np.arange(60) >= 10, 0.2, 0.0)  # there before the onset
    assert np.isnan(_measures(trace)["time_to_target_s"])
    assert np.isnan(_gate_metrics(trace)["time_to_target_s"])


def test_the_peak_partner_force_leaves_out_the_lift_in_both_tables():
    trace = _trace()
    trace["phase"][:5] = Phase.LIFT
    trace["human_force"][2] = [0.0, 0.0, 30.0]  # the partner lifting its side: not counted
    assert _measures(trace)["peak_partner_force_n"] == 5.0
    assert _gate_metrics(trace)["peak_partner_force_n"] == 5.0


def test_records_from_before_the_rename_keep_their_meaning():
    # details["time_to_target_s"] was the harness's first reach, s after the trial's start
    old = TrialResult.from_json({"index": 0, "direction": "left", "seed": 1, "success": True,
                                 "failure_reason": None,
                                 "details": {"time_to_target_s": 9.6}}, "results.json")
    assert old.details == {"first_reach_at_s": 9.6}
    run = SimpleNamespace(run=SimpleNamespace(trials=[old]))
    assert median_time_to_target_of_successes(run) is None  # never taken for a time to target
    # mechanism rows wrote the peak partner force as peak_human_force_n
    assert metric({"metrics": {"peak_human_force_n": 12.5}}, "peak_partner_force_n") == 12.5
    assert np.isnan(metric({"metrics": {}}, "peak_partner_force_n"))
