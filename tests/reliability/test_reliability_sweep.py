"""The robustness sweep: a Hydra multirun over partner models, reflex thresholds and fault
settings runs every job in its own directory with its own results.json, and
``python -m pact.report sweep=<dir>`` aggregates them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import yaml
from reliability_utils import FAST_SIM, compose, run_pact

THRESHOLDS = ("[20,20,18,18,16,14,12]", "[30,30,27,27,24,21,18]")


def multirun_dir(output_dir: Path) -> Path:
    (sweep,) = (output_dir / "multirun" / "eval").iterdir()
    return sweep


def job_results(sweep: Path, pattern: str = "*/results.json") -> dict[str, tuple[dict, dict]]:
    """job directory (relative to the sweep) -> (results.json, its .hydra/config.yaml)."""
    jobs = {}
    for results in sorted(sweep.glob(pattern)):
        config = yaml.safe_load((results.parent / ".hydra" / "config.yaml").read_text())
        jobs[str(results.parent.relative_to(sweep))] = (json.loads(results.read_text()), config)
    return jobs


def signals_subdir() -> str:
    """The ``hydra.sweep.subdir=...`` override the sweep jobs pass (jobs/sweep_lib.sh's
    run_sweep; tested here as written)."""
    script = (Path(__file__).resolve().parents[2] / "jobs" / "sweep_lib.sh").read_text()
    match = re.search(r"'(hydra\.sweep\.subdir=[^']+)'", script)
    assert match, "jobs/sweep_lib.sh no longer sets hydra.sweep.subdir"
    return match.group(1)


def report(sweep: Path, output_dir: Path) -> dict:
    result = run_pact("report", f"sweep={sweep}", "logger=none", f"paths.output_dir={output_dir}")
    assert result.returncode == 0, result.stderr[-3000:]
    out = output_dir / "report" / f"sweep_{sweep.name}"
    assert (out / "sweep.md").is_file() and (out / "sweep.png").is_file()
    return json.loads((out / "sweep.json").read_text())


def test_partner_and_reflex_threshold_sweep_runs_and_aggregates(tmp_path: Path):
    result = run_pact(
        "eval", "-m", "+exp=expert", "preset=smoke", "human=v1,gentle,firm",
        f"sim.robot.reflex_thresholds={','.join(THRESHOLDS)}", "eval.trials_per_direction=1",
        "eval.directions=[right]", "eval.num_workers=1", "eval.render=false", "logger=none",
        f"paths.output_dir={tmp_path}", timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    sweep = multirun_dir(tmp_path)
    jobs = job_results(sweep)
    assert len(jobs) == 6 and len({p.parent for p in sweep.glob("*/results.json")}) == 6
    settings = {(r["human_model"], tuple(c["sim"]["robot"]["reflex_thresholds"]))
                for r, c in jobs.values()}
    assert {h for h, _ in settings} == {"v1", "gentle", "firm"} and len(settings) == 6
    for results, config in jobs.values():
        assert config["human"]["name"] == results["human_model"]
        assert len(results["trials"]) == 1
    # The partner models differ where their files say, so trials really met other partners.
    hashes = {r["config_hash"] for r, _ in jobs.values()}
    assert len(hashes) == 6

    aggregated = report(sweep, tmp_path)
    assert aggregated["swept_keys"] == ["human", "sim.robot.reflex_thresholds"]
    assert len(aggregated["runs"]) == 6 and not aggregated["failed"]


def test_fault_setting_sweep_of_a_learned_policy(tiny_policy_dir: Path, tmp_path: Path):
    result = run_pact(
        "eval", "-m", "+exp=proposed", "preset=smoke", f"policy={tiny_policy_dir}",
        "eval=default,faults_light,faults_heavy", "eval.trials_per_direction=1",
        "eval.directions=[right,left]", "eval.num_workers=1", "eval.render=false",
        "logger=none", *FAST_SIM, "sim.episode_steps=150", f"paths.output_dir={tmp_path}",
        timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    jobs = job_results(multirun_dir(tmp_path))
    by_setting = {config["eval"]["name"]: results for results, config in jobs.values()}
    assert set(by_setting) == {"default", "faults_light", "faults_heavy"}
    assert by_setting["default"]["faults"] == {}
    for name in ("faults_light", "faults_heavy"):
        overlay = compose(["preset=smoke", "+exp=proposed", f"eval={name}"])
        assert by_setting[name]["faults"] == dict(overlay.eval.faults)
        assert by_setting[name]["controller"]["safety"]["late_after_steps"] == 2
    injected = {name: sum(sum(t["faults_injected"].values()) for t in r["trials"])
                for name, r in by_setting.items()}
    assert injected["default"] == 0 < injected["faults_light"] < injected["faults_heavy"]
    aggregated = report(multirun_dir(tmp_path), tmp_path)
    assert aggregated["swept_keys"] == ["eval"]


def test_signal_comparison_multirun_over_partner_populations(tiny_policy_dir: Path,
                                                             tmp_path: Path):
    """Issue 17's shape at smoke size: conditions x v2 populations in one multirun laid out as
    jobs/signals.sh lays it out (<population>/<condition>/), every run paired against the
    reference condition of its own population."""
    import shutil

    policy = tmp_path / "policy"
    shutil.copytree(tiny_policy_dir, policy)
    (policy / "calibration_external_torque_closed_loop.json").write_text(json.dumps(
        {"sigma_min": 0.5, "sigma_max": 3.0, "mode": "closed_loop"}))
    result = run_pact(
        "eval", "-m", "human=v2,v2_hesitant", "+exp=proposed,force", "preset=smoke",
        signals_subdir(),
        f"policy={policy}", "eval.trials_per_direction=1", "eval.directions=[right,left]",
        "eval.num_workers=1", "eval.render=false", "logger=none", *FAST_SIM,
        "sim.episode_steps=150", f"paths.output_dir={tmp_path}", timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    sweep = multirun_dir(tmp_path)
    jobs = job_results(sweep, "*/*/results.json")
    assert set(jobs) == {f"{h}/{e}" for e in ("proposed", "force") for h in ("v2", "v2_hesitant")}
    for name, (results, config) in jobs.items():
        assert name == f"{results['human_model']}/{config['exp_name']}"
        signal = "external_torque" if config["exp_name"] == "force" else "action_deviation"
        assert results["controller"]["signal"] == signal
        if signal == "external_torque":  # its own thresholds, not the CVAE's
            assert results["calibration"] == {"sigma_min": 0.5, "sigma_max": 3.0}
        assert config["human"]["distributions"]["pause_s"] == (
            [2.0, 3.0] if results["human_model"] == "v2_hesitant" else [1.0, 3.0])
    result = run_pact("report", f"sweep={sweep}", "logger=none", "report.reference=proposed",
                      f"paths.output_dir={tmp_path}")
    assert result.returncode == 0, result.stderr[-3000:]
    out = tmp_path / "report" / f"sweep_{sweep.name}"
    aggregated = json.loads((out / "sweep.json").read_text())
    assert aggregated["swept_keys"] == ["human", "exp"] and aggregated["reference"] == "proposed"
    paired = {r["name"]: r["paired_vs_reference"] for r in aggregated["runs"]}
    for name, test in paired.items():
        if "force" in name:  # paired with proposed of the same population, seed for seed
            assert test["pairs"] == 2 and "proposed" in test["reference"]
            assert ("hesitant" in test["reference"]) == ("hesitant" in name)
    assert (out / "sweep_by_condition.png").is_file()
