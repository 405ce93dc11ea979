"""The report stage on synthetic pipeline outputs: table, figures, videos, missing and bad input."""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

import report_fakes as fakes  # noqa: E402

from pact.common.errors import PactError  # noqa: E402
from pact.reporting import (  # noqa: E402
    build,
    build_report,
    tables,
    wilson_interval,
)
from pact.reporting.analysis import key_steps, sigma_by_phase  # noqa: E402
from pact.reporting.figures import DPI  # noqa: E402
from pact.reporting.inputs import load_results  # noqa: E402
from pact.reporting.markdown import find_table, parse_tables, render_table  # noqa: E402

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("test_report_build")

torch.set_num_threads(1)


@pytest.fixture
def fake_inputs(monkeypatch):
    policy = fakes.FakePolicy()
    monkeypatch.setattr(build, "load_policy", lambda path: policy)
    monkeypatch.setattr(build, "load_episode", fakes.fake_load_episode)
    return policy


@pytest.fixture(scope="module")
def full_report(tmp_path_factory):
    """One full build shared by the read-only checks (figures are the slow part)."""
    root = tmp_path_factory.mktemp("full")
    fakes.write_all(root)
    policy = fakes.FakePolicy()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(build, "load_policy", lambda path: policy)
        mp.setattr(build, "load_episode", fakes.fake_load_episode)
        report = build_report(fakes.make_cfg(root))
    return root, report, policy


# ------------------------------------------------------------------------------ utilities


@pytest.mark.parametrize("k, n, lo, hi", [
    (14, 15, 0.7018, 0.9881),   # paper Proposed, forward
    (15, 15, 0.7961, 1.0),
    (0, 10, 0.0, 0.2775),
    (5, 10, 0.2366, 0.7634),
    (57, 60, 0.8630, 0.9829),   # paper Proposed, all directions
])
def test_wilson_interval_hand_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=5e-4)


def test_wilson_interval_rejects_bad_counts():
    with pytest.raises(ValueError):
        wilson_interval(3, 0)
    with pytest.raises(ValueError):
        wilson_interval(6, 5)


def test_markdown_table_round_trip():
    text = "intro\n\n" + render_table(["A", "B|C"], [["1/2", "x|y"], ["3", ""]]) + "\n\nend"
    [table] = parse_tables(text)
    assert table == [{"A": "1/2", "B|C": "x|y"}, {"A": "3", "B|C": ""}]
    assert find_table(text, "A", ["B|C"]) == table


def test_sigma_by_phase_pools_and_skips_nan():
    phase = np.array([1, 1, 3, 3, 3, 3], np.int8)
    sigma = np.array([np.nan, 0.2, 0.5, 0.7, 0.9, 1.1])
    data = sigma_by_phase([{"phase": phase, "sigma_norm": sigma}], bins=2)
    assert data.values["LIFT"].tolist() == [0.2]
    assert data.mean("DETERMINATION") == pytest.approx(0.8)
    assert data.profile["DETERMINATION"] == pytest.approx([0.6, 1.0])
    assert np.isnan(data.mean("HOLD"))
    assert key_steps(fakes.PHASES) == [0, 10, 30, 40, 55, 59]
    assert key_steps(fakes.PHASES, count=4) == [0, 30, 40, 59]


# ---------------------------------------------------------------------------- full report


def _png_shape(path: Path) -> tuple[int, int]:
    image = cv2.imread(str(path))
    assert image is not None, path
    return image.shape[:2]


def test_report_figures_exist_with_their_sizes(full_report):
    root, report, policy = full_report
    out = report.parent
    expected = {  # (height, width) = figsize x DPI, no tight cropping
        "latent_variance.png": (10 * DPI, 20 * DPI),
        "sampled_chunks.png": (round(10.4 * DPI), 14 * DPI),
        "sigma_vs_phase.png": (5 * DPI, 15 * DPI),
        "calibration.png": (5 * DPI, 10 * DPI),
        **{f"trial_traces_{d}.png": (14 * DPI, round(3 * 5.5 * DPI))
           for d in fakes.DIRECTIONS_CYCLE},
    }
    for name, shape in expected.items():
        path = out / name
        assert path.stat().st_size > 10_000, name
        assert _png_shape(path) == shape, name
    # Fig. 4 used every validation episode (3), each every 3rd of 60 steps.
    assert policy.calls == [20, 20, 20]
    text = report.read_text()
    for name in expected:
        assert f"]({name})" in text, name


def test_report_table_matches_results_json(full_report):
    root, report, _ = full_report
    text = report.read_text()
    table = find_table(text, "Method", ["Source", "Forward", "Avg. rate"])
    assert [c for c in table[0]][2:6] == ["Forward", "Backward", "Left", "Right"]
    for exp, label in (("proposed", "Proposed"), ("ablation", "Ablation"), ("factr", "FACTR")):
        results = json.loads((root / "runs" / "unit" / f"eval_{exp}" / "results.json").read_text())
        [row] = [r for r in table if r["Method"] == label and r["Source"] == "sim"]
        for direction in fakes.DIRECTIONS_CYCLE:
            trials = [t for t in results["trials"] if t["direction"] == direction]
            wins = sum(t["success"] for t in trials)
            assert row[direction.capitalize()] == f"{wins}/{len(trials)}"
        total = sum(t["success"] for t in results["trials"])
        assert float(row["Avg. rate"]) == pytest.approx(total / len(results["trials"]), abs=0.005)
        lo, hi = wilson_interval(total, len(results["trials"]))
        assert row["Avg. Wilson 95 %"] == f"[{lo:.2f}, {hi:.2f}]"
        [paper] = [r for r in table if r["Method"] == label and r["Source"] == "paper"]
        assert paper["Forward"] == {"proposed": "14/15", "ablation": "10/15",
                                    "factr": "4/15"}[exp]
    assert "The simulation reproduces the paper's ordering" in text
    outcomes = {exp: {t["seed"]: t["success"] for t in json.loads(
        (root / "runs" / "unit" / f"eval_{exp}" / "results.json").read_text())["trials"]}
        for exp in ("proposed", "ablation")}
    only_p = sum(v and not outcomes["ablation"][k] for k, v in outcomes["proposed"].items())
    only_a = sum(v and not outcomes["proposed"][k] for k, v in outcomes["ablation"].items())
    n = only_p + only_a  # the exact McNemar p by hand: 2 P[Bin(n, 1/2) <= min]
    p = min(1.0, 2 * sum(math.comb(n, i) for i in range(min(only_p, only_a) + 1)) / 2 ** n)
    assert (f"Proposed vs Ablation: {only_p} vs {only_a} of {len(outcomes['proposed'])} paired "
            f"trials, p = {p:.3g}") in text
    failures = find_table(text, "Method", ["Failures"])
    assert {r["Method"]: r["torque_limit"] for r in failures} == {
        "Proposed": "1", "Ablation": "3", "FACTR": "7"}
    summary = json.loads((report.parent / "report.json").read_text())
    assert summary["paper_ordering_reproduced"] is True
    assert summary["conditions"]["factr"]["by_direction"]["forward"]["successes"] == 0


def test_report_sections_calibration_phase_provenance(full_report):
    root, report, _ = full_report
    text = report.read_text()
    calibration = {r["Quantity"]: r for r in find_table(text, "Quantity")}
    assert calibration["sigma_min"]["simulation"] == "0.0500"
    assert calibration["sigma_max"]["paper"] == "0.216"
    latency = {r["Method"]: r for r in find_table(text, "Method", ["median (ms)"])}
    assert latency["Ablation"]["median (ms)"] == "41.0" and latency["FACTR"]["p90 (ms)"] == "57.0"
    phases = {r["Phase"]: r for r in find_table(text, "Phase")}
    assert float(phases["determination"]["mean sigma_norm"]) > 0.7
    assert float(phases["pause"]["mean sigma_norm"]) < 0.3
    assert "sigma_norm rises at direction determination" in text
    provenance = {r["Stage"]: r for r in find_table(text, "Stage", ["config_hash"])}
    assert provenance["eval_factr"]["config_hash"] == "hash-factr"
    assert provenance["calibrate"]["commit"] == "c1"
    assert provenance["collect"]["config_hash"] == "hash-data"
    assert provenance["train_factr"]["config_hash"] == "missing"
    assert "met the same partner seeds" in text
    assert "Missing inputs" not in text
    # The csv logger got the average rates.
    metrics = (root / "logs" / "report" / "metrics.csv").read_text()
    assert "report/proposed/avg_rate" in metrics


def test_report_videos_have_every_frame(full_report):
    _, report, _ = full_report
    videos = sorted((report.parent / "videos").iterdir())
    assert len(videos) == 3 * len(fakes.DIRECTIONS_CYCLE)
    for path in videos:
        assert path.suffix == ".mp4"
        capture = cv2.VideoCapture(str(path))
        frames = 0
        while True:
            ok, frame = capture.read()
            if not ok:
                break
            frames += 1
            shape = frame.shape
        capture.release()
        assert frames == fakes.STEPS, path
        assert shape[0] > 240 and shape[1] == 320  # 48x64 camera scaled to 240 high + panel
    assert "](videos/proposed_forward.mp4)" in report.read_text()


# ------------------------------------------------------------------------ missing and bad


def test_missing_inputs_are_listed_not_fatal(tmp_path, fake_inputs):
    fakes.write_eval_run(tmp_path, "proposed")
    fakes.write_eval_run(tmp_path, "ablation", seed=1)
    fakes.write_manifest(tmp_path)  # no calibration, no policy, no factr eval
    report = build_report(fakes.make_cfg(tmp_path, logger_kind="none", video=False))
    text = report.read_text()
    missing = text.split("## Missing inputs")[1].split("##")[0]
    assert "eval factr" in missing and "calibration" in missing and "CVAE policy" in missing
    table = find_table(text, "Method", ["Source"])
    [factr] = [r for r in table if r["Method"] == "FACTR" and r["Source"] == "sim"]
    assert factr["Forward"] == "missing"
    assert "cannot be checked: missing condition(s) FACTR" in text
    assert "Proposed (0.92) > Ablation (0.75), which agrees" in text
    out = report.parent
    assert not (out / "latent_variance.png").exists()
    assert _png_shape(out / "trial_traces_forward.png")[1] == round(2 * 5.5 * DPI)
    assert not (out / "videos").exists()


def test_report_is_stale_when_an_input_changes_under_the_same_config_hash(tmp_path,
                                                                          fake_inputs):
    """An eval extended by more trials keeps its config hash; the report must still rebuild."""
    from pact.reporting.stage import up_to_date

    path = fakes.write_eval_run(tmp_path, "proposed")
    cfg = fakes.make_cfg(tmp_path, logger_kind="none", video=False)
    build_report(cfg)
    assert up_to_date(cfg)
    results = json.loads(path.read_text())
    results["inference_latency_ms"]["median"] += 1.0  # a re-run eval: new content, same hash
    path.write_text(json.dumps(results))
    assert not up_to_date(cfg)
    build_report(cfg)
    assert up_to_date(cfg)


def test_no_eval_at_all_still_writes_a_report(tmp_path, fake_inputs):
    report = build_report(fakes.make_cfg(tmp_path, logger_kind="none"))
    text = report.read_text()
    assert "No eval run was found" in text and "dataset:" in text


def test_malformed_results_names_file_and_key(tmp_path, fake_inputs):
    path = fakes.write_eval_run(tmp_path, "proposed")
    data = json.loads(path.read_text())
    data["trials"][4]["success"] = "yes"
    path.write_text(json.dumps(data))
    with pytest.raises(PactError, match=re.escape(f"{path}: key 'trials[4].success'")):
        build_report(fakes.make_cfg(tmp_path, logger_kind="none"))

    data["trials"][4]["success"] = True
    data["trials"][11]["success"] = True  # a failed backward trial: by_direction now disagrees
    path.write_text(json.dumps(data))
    with pytest.raises(PactError, match=r"by_direction\.backward\.successes' is 2 but the tria"):
        build_report(fakes.make_cfg(tmp_path, logger_kind="none"))

    path.write_text("{not json")
    with pytest.raises(PactError, match=re.escape(str(path))):
        build_report(fakes.make_cfg(tmp_path, logger_kind="none"))


def test_trace_missing_a_key_is_an_error(tmp_path, fake_inputs):
    fakes.write_eval_run(tmp_path, "proposed")
    trace_path = tmp_path / "runs" / "unit" / "eval_proposed" / "traces" / "trial_000.npz"
    arrays = dict(np.load(trace_path))
    del arrays["alpha"]
    np.savez(trace_path, **arrays)
    with pytest.raises(PactError, match=re.escape(f"{trace_path}: key 'alpha' is missing")):
        build_report(fakes.make_cfg(tmp_path, logger_kind="none"))


def test_ordering_not_reproduced_is_said(tmp_path, monkeypatch):
    monkeypatch.setitem(fakes.SUCCESSES, "ablation",
                        {"right": 3, "forward": 3, "left": 3, "backward": 3})
    summaries = {exp: tables.summarise_run(load_results(fakes.write_eval_run(tmp_path, exp)))
                 for exp in ("proposed", "ablation", "factr")}
    reproduced, text = tables.ordering_statement(summaries)
    assert reproduced is False
    assert "does not reproduce the paper's ordering" in text
    assert "Ablation (1.00) >= Proposed (0.92) >= FACTR (0.42)" in text
    assert "FACTR is below Proposed in 3 of 4 directions (forward, left, right;" in text


def test_video_falls_back_to_mjpg_avi(tmp_path, monkeypatch):
    from pact.reporting import video

    real_writer = cv2.VideoWriter
    mp4v = cv2.VideoWriter_fourcc(*"mp4v")

    def no_mp4(path, fourcc, fps, size):
        return real_writer(path, cv2.VideoWriter_fourcc(*"XXXX") if fourcc == mp4v else fourcc,
                           fps, size)

    monkeypatch.setattr(video.cv2, "VideoWriter", no_mp4)
    trace = fakes.make_trace(np.random.default_rng(0), True, with_frames=True)
    with pytest.warns(RuntimeWarning, match="MJPG"):
        path = video.write_trial_video(trace, tmp_path / "clip", "test", stride=2, height=96)
    assert path.suffix == ".avi"
    capture = cv2.VideoCapture(str(path))
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == fakes.STEPS // 2
    capture.release()


def test_figure_data_from_a_real_tiny_policy(tmp_path):
    """latent_variance and sampled_chunks run on pact.model's Policy, not only on the fake."""
    from pact.data.stats import NormStats
    from pact.model import ModelConfig, PolicyNet, ViTConfig, load_policy, save_policy
    from pact.reporting.analysis import latent_variance, sampled_chunks

    torch.manual_seed(0)
    config = ModelConfig(image_size=32, vit=ViTConfig(patch_size=16, width=32, depth=1, heads=2),
                         d_model=32, n_heads=2, n_encoder_layers=1, n_decoder_layers=1,
                         dim_feedforward=64, chunk_size=fakes.CHUNK, latent_dim=fakes.LATENT,
                         posterior_layers=1, posterior_heads=2, prior_layers=2)
    stats = NormStats(np.zeros(7), np.ones(7), np.zeros(7), np.ones(7))
    policy = load_policy(save_policy(PolicyNet(config), stats, tmp_path / "policy"))
    record, _ = fakes.fake_load_episode(Path("low_forward_001.zip"))

    variance = latent_variance(policy, record, "ep", stride=20)
    assert variance.steps.tolist() == [0, 20, 40]
    assert variance.prior_variance.shape == variance.posterior_variance.shape == (3, fakes.LATENT)
    assert (variance.prior_variance > 0).all() and variance.determination_onset == 30

    first = sampled_chunks(policy, record, "ep", every=25, num_samples=3, seed=7)
    again = sampled_chunks(policy, record, "ep", every=25, num_samples=3, seed=7)
    assert first.chunks.shape == (3, 3, fakes.CHUNK, 7)
    np.testing.assert_array_equal(first.chunks, again.chunks)  # seeded: the figure is stable
    assert first.chunks[0].std(axis=0).mean() > 0  # different latents give different chunks
    np.testing.assert_allclose(first.ground_truth, record["joint_target"], rtol=1e-6)
