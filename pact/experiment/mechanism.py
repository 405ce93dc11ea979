"""``python -m pact.mechanism`` (or ``+exp=mechanism``): does the physics make stiffness matter?

The gate before any learning (issue 14): scripted followers only, no learned policy, on the same
partner seeds. Every follower (``mechanism.followers``) runs at every gain source
(``mechanism.gains``):

- followers: ``expert`` (correct, on time), ``late_<s>s`` (correct, acting <s> s after it
  detected the lead), ``wrong_<s>s`` (drives the wrong way for <s> s, then corrects), and the
  sanity checks ``hold`` / ``wrong``;
- gains: Table I ``low`` / ``medium`` / ``high``, or ``oracle``
  (``pact.experiment.agents.PhaseOracleGains``: low while the direction is being determined, high
  otherwise; privileged).

Per trial it measures the outcome and the costs that compliance may carry (``trial_metrics``);
``pact.reporting.mechanism`` turns them into the table, the premise checks and the plot.
Outputs (``pact.common.layout.mechanism_dir``): mechanism.json, mechanism.md, mechanism.png; the
report (``python -m pact.report``) includes the table and the plot when they exist.
"""

from __future__ import annotations

import logging
import multiprocessing
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from pact.common.errors import PactError
from pact.common.layout import (
    MECHANISM_MD_NAME,
    MECHANISM_NAME,
    MECHANISM_PLOT_NAME,
    mechanism_dir,
    multirun_job_dir,
)
from pact.common.results import TrialSpec
from pact.common.utils import (
    atomic_write_json,
    atomic_write_text,
    config_hash,
    git_commit,
    to_container,
)

log = logging.getLogger(__name__)
GAIN_SOURCES = ("low", "medium", "high", "oracle")
_FOLLOWER = re.compile(
    r"^(expert|hold|wrong)$|^(late|wrong|hold)_(\d+(?:\.\d+)?)s$|^misread_(\d+)cm$")


def parse_follower(name: str) -> tuple[str, dict[str, float]]:
    """'expert' | 'hold' | 'wrong' | 'late_0.5s' | 'wrong_0.5s' | 'hold_1s' | 'misread_15cm'
    -> (controller kind, plan). hold_<s>s: still until <s> s after the partner's onset, then
    the expert; misread_<n>cm: the expert, then a terminal misread returning <n> cm."""
    match = _FOLLOWER.match(str(name))
    if match is None:
        raise PactError(f"mechanism.followers: {name!r} is not expert, hold, wrong, "
                        "late_<seconds>s, wrong_<seconds>s, hold_<seconds>s or misread_<cm>cm")
    if match.group(1):
        return match.group(1), {}
    if match.group(4):
        return "terminal_misread", {"misread_return_m": int(match.group(4)) / 100.0}
    seconds = float(match.group(3))
    if match.group(2) == "late":
        return "expert", {"lateness_s": seconds}
    if match.group(2) == "hold":
        return "expert", {"still_after_onset_s": seconds}
    return "wrong_then_correct", {"wrong_for_s": seconds}


def conditions(cfg: DictConfig) -> list[dict[str, Any]]:
    """Every (follower, gains) pair, named 'follower@gains', checked."""
    out = []
    for follower in cfg.mechanism.followers:
        kind, plan = parse_follower(follower)
        for gains in cfg.mechanism.gains:
            if gains not in GAIN_SOURCES:
                raise PactError(f"mechanism.gains: {gains!r} is not one of {GAIN_SOURCES}")
            out.append({"name": f"{follower}@{gains}", "follower": str(follower),
                        "kind": kind, "plan": plan, "gains": str(gains)})
    return out


def trial_plan(cfg: DictConfig) -> list[TrialSpec]:
    """The paper's direction cycle; seeds disjoint from eval's and shared by every condition."""
    directions = list(cfg.mechanism.directions)
    total = int(cfg.mechanism.trials_per_direction) * len(directions)
    base = int(cfg.mechanism.seed_offset) + 1000 * int(cfg.seed)
    return [TrialSpec(i, directions[i % len(directions)], base + i) for i in range(total)]


# ----------------------------------------------------------------------------- one trial
def trial_metrics(trace: dict[str, np.ndarray], success_distance: float, obs_hz: float,
                  pad_position) -> dict[str, float]:
    """What compliance may cost, from a trial's trace (one row per 30 Hz step).

    The pad's deflection compares where the robot meant its pad to be (forward kinematics of the
    target it commanded for the previous step, reached at that step's end) with where the pad is
    at the start of this step:

    - pause_sag_mm: mean downward deflection while the lifted box is held still (PAUSE rows): the
      robot's share of carrying the box;
    - carry_deflection_mm: mean |deflection| over the lift, determination and transport rows;
    - time_to_target_s: from the partner's onset to the box's first reach of the success
      distance (NaN if never): ``sim.task.time_to_target_s``, the measures' own;
    - peak_partner_force_n: the largest force the partner's hand put on the box after the lift:
      ``pact.reporting.measures.peak_partner_force_n``, the measures' own (rows written before
      it was, ``peak_human_force_n``, took every row: ``pact.reporting.mechanism.metric``).
    success_distance: m along the trial's direction (``OutcomeTracker.success_distance``);
    pad_position: q (7,) -> pad-face centre (3,) m (the robot's forward kinematics).
    """
    from pact.reporting.measures import peak_partner_force_n
    from sim.task import Phase, time_to_target_s

    phase = trace["phase"].astype(int)
    commanded = np.array([pad_position(q) for q in trace["joint_target"][:-1]])
    actual = np.array([pad_position(q) for q in trace["joint_position"][1:]])
    deflection, rows = commanded - actual, phase[1:]
    pause = rows == int(Phase.PAUSE)
    carrying = np.isin(rows, (int(Phase.LIFT), int(Phase.DETERMINATION), int(Phase.TRANSPORT)))
    return {
        "pause_sag_mm": float(1000 * np.mean(deflection[pause, 2])) if pause.any() else np.nan,
        "carry_deflection_mm": (float(1000 * np.mean(np.linalg.norm(deflection[carrying], axis=1)))
                                if carrying.any() else np.nan),
        "time_to_target_s": time_to_target_s(phase, trace["box_displacement"], success_distance,
                                             obs_hz),
        "peak_partner_force_n": peak_partner_force_n(phase, trace["human_force"]),
    }


def run_condition_trial(job: dict[str, Any]) -> dict[str, Any]:
    """One (condition, trial): the episode runner with a scripted follower -> a JSON row."""
    from pact.control.recorder import EpisodeRecorder
    from pact.experiment.agents import PhaseOracleGains, ScriptedAgent
    from pact.experiment.trials import harness_episode

    condition, spec = job["condition"], TrialSpec(**job["spec"])
    recorder = EpisodeRecorder(frames=False)

    def make_agent(env):
        fixed = "high" if condition["gains"] == "oracle" else condition["gains"]
        agent = ScriptedAgent.at_fixed_gains(condition["kind"], env, fixed, **condition["plan"])
        return PhaseOracleGains(agent, env) if condition["gains"] == "oracle" else agent

    def measure(env):  # before the world closes: the robot's kinematics give the pad's path
        robot = env.world.robot
        return trial_metrics(recorder.trace_arrays(), env.tracker.success_distance, env.obs_hz,
                             lambda q: robot.pad_pose(np.asarray(q, dtype=float))[0])

    result, metrics = harness_episode(job["sim"], job["human"], spec, make_agent, recorder,
                                      inspect=measure)
    return {"condition": condition["name"], **result.to_json(), "metrics": metrics}


# ----------------------------------------------------------------------------- the stage
def output_dir_of(cfg: DictConfig) -> Path:
    return multirun_job_dir() or mechanism_dir(cfg)


def run(cfg: DictConfig) -> Path:
    from pact.reporting.mechanism import (
        mechanism_markdown,
        plot_mechanism,
        premise_checks,
        row_trial,
    )

    chosen = conditions(cfg)
    plan = trial_plan(cfg)
    sim_cfg, human_cfg = to_container(cfg.sim), to_container(cfg.human)
    jobs = [{"condition": c, "spec": vars(spec), "sim": sim_cfg, "human": human_cfg}
            for c in chosen for spec in plan]
    log.info("mechanism gate: %d conditions x %d trials on human=%s", len(chosen), len(plan),
             cfg.human.name)
    started = time.perf_counter()
    rows = []
    for done, row in enumerate(_map(jobs, int(cfg.mechanism.num_workers)), start=1):
        rows.append(row)
        if done % len(plan) == 0:
            print(f"[{done}/{len(jobs)}] {row['condition']} done", flush=True)
    by_condition = {c["name"]: [r for r in rows if r["condition"] == c["name"]] for c in chosen}
    trials = {name: [row_trial(r) for r in group] for name, group in by_condition.items()}
    checks = premise_checks(chosen, trials, by_condition)
    out_dir = output_dir_of(cfg)
    out_dir.mkdir(parents=True, exist_ok=True)
    result = {
        "human_model": str(cfg.human.name), "sim": str(cfg.sim.name),
        "directions": list(cfg.mechanism.directions),
        "trials_per_direction": int(cfg.mechanism.trials_per_direction),
        "conditions": chosen, "rows": rows, "checks": checks,
        "config_hash": config_hash(sim_cfg, human_cfg, to_container(cfg.mechanism)),
        "commit": git_commit(), "wall_s": time.perf_counter() - started,
    }
    atomic_write_json(out_dir / MECHANISM_NAME, result)
    markdown = mechanism_markdown(result)
    atomic_write_text(out_dir / MECHANISM_MD_NAME, markdown)
    plot_mechanism(result, out_dir / MECHANISM_PLOT_NAME)
    print(markdown)
    print(f"mechanism gate: {out_dir / MECHANISM_MD_NAME}")
    return out_dir


def _map(jobs: list[dict[str, Any]], workers: int):
    if workers <= 1:
        yield from map(run_condition_trial, jobs)
        return
    with multiprocessing.get_context("spawn").Pool(min(workers, len(jobs))) as pool:
        yield from pool.imap(run_condition_trial, jobs, chunksize=4)
