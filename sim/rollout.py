"""One trial of a scripted controller in the transport env, and the expert evaluation.

`run_trial` is what the collector (pact.collect) calls; `run_expert_eval` is what
`python -m pact.eval +exp=expert` calls. Configs come in as plain dicts (OmegaConf.to_container
of conf/sim and conf/human), so sim/ never needs Hydra.
"""

from __future__ import annotations

import time

import numpy as np

from sim.env import TransportEnv
from sim.expert import CONTROLLERS, ScriptedController
from sim.scene import World, require
from sim.task import DIRECTIONS, resolve_gains


def run_trial(
    sim_cfg: dict,
    human_cfg: dict,
    direction: str,
    gains,
    seed: int,
    controller: str = "expert",
    record: bool = True,
    render: bool = True,
) -> tuple[dict[str, np.ndarray], dict]:
    """Run one trial; returns (record, meta).

    gains: a profile name ("low", "medium", "high", "fixed_high", ...) or dict(K=(7,), D=(7,)).
    record: the episode table of docs/architecture.md, one row per 30 Hz step ({} when
        record=False; no "image" key when render=False).
    meta: direction, stiffness_profile, seed, human_model, controller, success, failure_reason,
        box_displacement (m along the instructed direction at the end), box_perpendicular (m),
        peak_abs_external_torque (7,) list, duration_s (simulated), wall_time_s, length (steps),
        human_params (the partner drawn for this trial).
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller={controller!r}: expected one of {CONTROLLERS}")
    if direction not in DIRECTIONS:
        raise ValueError(f"direction={direction!r}: expected one of {DIRECTIONS}")
    profile_name, _, _ = resolve_gains(gains)
    started = time.perf_counter()
    env = TransportEnv(sim_cfg, human_cfg, render=render)
    try:
        obs, info = env.reset(seed=int(seed),
                              options={"direction": direction, "gains": gains, "record": record})
        policy = ScriptedController(controller, env.world.robot, sim_cfg, env.box_start)
        terminated = truncated = False
        while not (terminated or truncated):
            action = policy.act(env.time, obs["joint_position"].astype(float),
                                obs["external_torque"].astype(float))
            obs, _, terminated, truncated, info = env.step(action)
        along, perpendicular = info["box_displacement"]
        meta = {
            "direction": direction,
            "stiffness_profile": profile_name,
            "seed": int(seed),
            "human_model": str(require(human_cfg, "name", "human")),
            "controller": controller,
            "success": bool(env.success),
            "failure_reason": env.failure_reason,
            "box_displacement": float(along),
            "box_perpendicular": float(perpendicular),
            "peak_abs_external_torque": env.world.robot.peak_external_torque.astype(float).tolist(),
            "duration_s": float(env.time),
            "wall_time_s": time.perf_counter() - started,
            "length": int(env.step_index),
            "committed_direction": policy.committed_direction,
            "human_params": env.human_params.as_dict(),
        }
        arrays = env.recorder.arrays() if env.recorder is not None else {}
    finally:
        env.close()
    return arrays, meta


def run_expert_eval(
    sim_cfg: dict,
    human_cfg: dict,
    controller: str,
    gains,
    trials_per_direction: int,
    seed: int,
    directions=("right", "forward", "left", "backward"),
    render: bool = False,
    progress=None,
) -> dict:
    """Trials in the paper's right-forward-left-backward cycle; seed of trial i is seed + i.

    Returns {"controller", "stiffness_profile", "human_model", "trials": [...],
    "success_rate_by_direction": {...}, "success_rate": average, "failure_reasons": {...}}.
    progress: optional callable(done, total, trial_meta).
    """
    profile_name, _, _ = resolve_gains(gains)
    total = trials_per_direction * len(directions)
    trials = []
    for index in range(total):
        direction = directions[index % len(directions)]
        _, meta = run_trial(sim_cfg, human_cfg, direction, gains, seed + index, controller,
                            record=False, render=render)
        trial = {key: meta[key] for key in (
            "direction", "seed", "success", "failure_reason", "box_displacement",
            "box_perpendicular", "peak_abs_external_torque", "duration_s", "wall_time_s")}
        trials.append(trial)
        if progress is not None:
            progress(index + 1, total, trial)
    by_direction = {}
    for direction in directions:
        outcomes = [t["success"] for t in trials if t["direction"] == direction]
        by_direction[direction] = float(np.mean(outcomes)) if outcomes else float("nan")
    reasons: dict[str, int] = {}
    for t in trials:
        if t["failure_reason"] is not None:
            reasons[t["failure_reason"]] = reasons.get(t["failure_reason"], 0) + 1
    return {
        "controller": controller,
        "stiffness_profile": profile_name,
        "human_model": str(require(human_cfg, "name", "human")),
        "trials_per_direction": trials_per_direction,
        "seed": seed,
        "trials": trials,
        "success_rate_by_direction": by_direction,
        "success_rate": float(np.mean([t["success"] for t in trials])) if trials else float("nan"),
        "failure_reasons": reasons,
    }


def _load_default_configs() -> tuple[dict, dict]:
    from pathlib import Path

    import yaml

    root = Path(__file__).resolve().parents[1]
    sim_cfg = yaml.safe_load((root / "conf" / "sim" / "default.yaml").read_text())
    human_cfg = yaml.safe_load((root / "conf" / "human" / "v1.yaml").read_text())
    return sim_cfg, human_cfg


def benchmark(sim_cfg: dict, human_cfg: dict, seed: int = 0) -> dict:
    """Ticks per second with box, pad and palm in contact; frames per second per renderer."""
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    env.reset(seed=seed, options={"direction": "left", "gains": "high"})
    policy = ScriptedController("expert", env.world.robot, sim_cfg, env.box_start)
    obs = env._obs
    lift_end_step = int(env.task.schedule.lift_end * env.obs_hz) + 1
    while env.step_index < lift_end_step:  # run to the lifted, squeezed state
        action = policy.act(env.time, obs["joint_position"].astype(float),
                            obs["external_torque"].astype(float))
        obs, *_ = env.step(action)
    world = env.world
    q_hold = env.previous_target
    K, D = env._fixed_K, env._fixed_D
    ticks = 2000
    started = time.perf_counter()
    for _ in range(ticks):
        world.tick(q_hold, K, D)
    ticks_per_s = ticks / (time.perf_counter() - started)
    contacts_ok = world.box_state().position[2] > world.box_rest_position()[2] + 0.1
    env.close()

    frames = {}
    for renderer in ("tiny", "egl"):
        for width, height in ((640, 480), (128, 128)):
            cfg = dict(sim_cfg, camera=dict(sim_cfg["camera"], renderer=renderer, width=width,
                                            height=height))
            try:
                world = World(cfg, render=True)
            except RuntimeError as error:  # EGL unavailable
                frames[f"{renderer}_{width}x{height}"] = f"unavailable: {error}"
                continue
            world.render()  # warm-up (EGL context, textures)
            count = 10
            started = time.perf_counter()
            for _ in range(count):
                world.render()
            frames[f"{renderer}_{width}x{height}"] = count / (time.perf_counter() - started)
            world.close()
    return {"ticks_per_s_in_contact": ticks_per_s, "box_lifted_during_bench": bool(contacts_ok),
            "frames_per_s": frames}


def main(argv: list[str] | None = None) -> None:
    """`python -m sim.rollout --check` (the issue's acceptance run) or `--bench`."""
    import argparse
    import json

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--check", action="store_true",
                        help="expert at low and high, hold and wrong at high, N per direction")
    parser.add_argument("--bench", action="store_true", help="ticks/s and frames/s")
    parser.add_argument("--controller", default="expert", choices=CONTROLLERS)
    parser.add_argument("--gains", default="high")
    parser.add_argument("--trials", type=int, default=8, help="trials per direction")
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--out", default=None, help="write the results as JSON here")
    args = parser.parse_args(argv)
    sim_cfg, human_cfg = _load_default_configs()
    if args.bench:
        print(json.dumps(benchmark(sim_cfg, human_cfg), indent=1))
        return
    runs = ([("expert", "low"), ("expert", "high"), ("hold", "high"), ("wrong", "high")]
            if args.check else [(args.controller, args.gains)])
    results = {}
    for controller, gains in runs:
        result = run_expert_eval(sim_cfg, human_cfg, controller, gains, args.trials, args.seed)
        reasons: dict[str, dict[str, int]] = {}
        for trial in result["trials"]:
            per = reasons.setdefault(trial["direction"], {})
            key = str(trial["failure_reason"] or "success")
            per[key] = per.get(key, 0) + 1
        print(f"{controller:6s} {gains:6s} success {result['success_rate']:.3f} "
              f"by direction {result['success_rate_by_direction']} outcomes {reasons}", flush=True)
        results[f"{controller}_{gains}"] = result
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(results, handle, indent=1)


if __name__ == "__main__":
    main()
