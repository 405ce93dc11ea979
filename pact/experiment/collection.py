"""`python -m pact.collect`: record the scripted expert's demonstrations into an episode store.

The paper's design: 4 directions x {low, high} stiffness x 15 trials (420 steps at 30 Hz each),
split 100 train / 20 val by the paper's manual stratification (pact.data.split). Presets scale
``data.trials_per_condition`` and keep every condition.

What a run guarantees:
- Same seed, same bytes. Each trial's seed comes from ``seed`` and the trial's identity
  (stiffness, direction, trial index, attempt) through NumPy's SeedSequence, so it does not depend
  on the order or the number of worker processes; episode files are written deterministically
  (pact.data.episode_file) and the manifest holds no timings.
- Only successful expert trials become demonstrations: a failed trial is re-run with its next
  attempt seed (up to ``data.max_reseeds`` times) and every failure is listed in the manifest.
- ``data.dagger.policy=<dir>`` records DAgger rollouts instead (pact.experiment.dagger): the policy
  drives, the expert labels, fresh partner seeds per round; a rollout is kept with its outcome,
  success or failure, when the expert read the partner's direction (else it is re-run, as above).
- Resumable and atomic, and it never silently overwrites data (pact.data.store holds the store
  while a run adds to it): an interrupt loses at most the episodes in progress, a re-run
  collects only what is missing (a deleted episode comes back byte-identical) and writes nothing
  when nothing is, and a damaged or unknown file stops the run unless ``data.repair=true`` moves
  it aside (``<file>.corrupt``). A store made with a different collection config is refused:
  collect into another ``data.name``.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from pact.data.episode_file import (
    DatasetError,
    encode_episode,
    to_jsonable,
    validate_record,
)
from pact.data.manifest import (
    MANIFEST_NAME,
    EpisodePlan,
    build_manifest,
    read_manifest,
    store_dir_of,
)
from pact.data.store import CollectionError, open_store
from pact.experiment import trials
from pact.experiment.collection_plan import (  # noqa: F401  (re-exported: the verb's planning API)
    COLLECTION_KEYS,
    collection_config,
    hash_config,
    plan_episodes,
    profile_gains,
    trial_seed,
)

log = logging.getLogger("pact.collect")

def is_wall_clock_key(key: str) -> bool:
    """Meta fields that measure wall-clock time (run_trial's ``wall_time_s``) differ on every run;
    they go to timings.json, never into an episode file, so same seed still means same bytes."""
    return key.startswith("wall_") or "_wall_" in key


# --------------------------------------------------------------------------------------------
# One episode: run attempts until the expert succeeds, write the file under a temporary name.


def trial_function(kind: str) -> Callable[..., tuple[dict, dict]]:
    """The harness trial a job runs: ``demonstration`` (the scripted expert,
    ``pact.experiment.trials.run_scripted_trial``) or ``dagger`` (a policy rollout the expert
    relabels, ``pact.experiment.dagger.run_relabelled_trial``). Looked up on its module at call
    time, so a test can replace it there (tests/fakes/fake_trials.py)."""
    if kind == "dagger":
        from pact.experiment import dagger

        return dagger.run_relabelled_trial
    if kind != "demonstration":
        raise ValueError(f"collection job kind {kind!r}: expected demonstration or dagger")
    return trials.run_scripted_trial


@dataclass(frozen=True)
class EpisodeJob:
    """Everything a worker process needs to record one episode (picklable, plain values)."""

    plan: EpisodePlan
    store_dir: str
    kind: str  # demonstration | dagger (trial_function)
    controller: str
    sim_cfg: dict
    human_cfg: dict
    gains: dict
    base_seed: int
    max_reseeds: int
    config_hash: str
    store_image_size: int | None
    image_codec: str
    jpeg_quality: int
    png_compression: int
    seed_key: str = ""  # the name trial seeds derive from (default: the plan's stiffness)
    trial_options: dict = field(default_factory=dict)  # extra keyword arguments of the trial
    accept_key: str = "success"  # the meta flag that keeps an attempt (DAgger: the labels')
    parent_pid: int = field(default_factory=os.getpid)


@dataclass(frozen=True)
class EpisodeResult:
    plan: EpisodePlan
    tmp_path: str
    seconds: float
    attempts: int
    trial_wall_clock: dict[str, Any]  # seed -> run_trial's wall-clock fields, for timings.json


def record_episode(job: EpisodeJob) -> EpisodeResult:
    """Run the expert until it succeeds; write the episode to a temporary file in the store."""
    started = time.perf_counter()
    trial_fn = trial_function(job.kind)
    plan = job.plan
    failures: list[dict[str, Any]] = []
    wall_clock: dict[str, Any] = {}
    for attempt in range(job.max_reseeds + 1):
        seed = trial_seed(job.base_seed, job.seed_key or plan.stiffness, plan.direction,
                          plan.trial_index, attempt)
        record, meta = trial_fn(
            sim_cfg=job.sim_cfg,
            human_cfg=job.human_cfg,
            direction=plan.direction,
            gains=job.gains,
            seed=seed,
            controller=job.controller,
            record=True,
            render=True,
            **job.trial_options,
        )
        wall_clock[str(seed)] = {k: v for k, v in meta.items() if is_wall_clock_key(k)}
        meta = {k: v for k, v in meta.items() if not is_wall_clock_key(k)}
        if bool(meta.get(job.accept_key)):
            break
        reason = (meta.get("failure_reason") if job.accept_key == "success"
                  else meta.get("rejected_because"))
        failures.append({"seed": seed, "reason": str(reason or "unknown")})
    else:
        reasons = sorted({f["reason"] for f in failures})
        who = "the expert failed" if job.accept_key == "success" else (
            "no attempt had valid expert labels in")
        raise CollectionError(
            f"{plan.stiffness}/{plan.direction} trial {plan.trial_index}: {who} all "
            f"{len(failures)} attempts (reasons: {reasons}); raise data.max_reseeds or check the "
            "simulator and expert settings"
        )
    where = f"{plan.stiffness}/{plan.direction} trial {plan.trial_index} (seed {seed})"
    record = validate_record(record, where)
    length = int(record["image"].shape[0])
    if "length" in meta and int(meta["length"]) != length:
        raise ValueError(f"{where}: meta length {meta['length']} but the record has {length} steps")
    if meta.get("direction", plan.direction) != plan.direction:
        raise ValueError(f"{where}: run_trial reports direction {meta['direction']!r}")
    episode_meta = {
        **to_jsonable(meta),
        "direction": plan.direction,
        "stiffness_profile": plan.stiffness,  # run_trial only sees gains, not the profile's name
        "seed": seed,
        "human_model": str(meta.get("human_model", "unknown")),
        "success": bool(meta.get("success")),  # always True for the expert's demonstrations
        "failure_reason": meta.get("failure_reason"),
        "length": length,
        "trial_index": plan.trial_index,
        "split": plan.split,
        "gains": job.gains,
        "config_hash": job.config_hash,
        "collection": {"attempts": len(failures) + 1, "failures": failures},
    }
    data = encode_episode(
        record,
        episode_meta,
        store_image_size=job.store_image_size,
        image_codec=job.image_codec,
        jpeg_quality=job.jpeg_quality,
        png_compression=job.png_compression,
    )
    if os.getppid() != job.parent_pid and os.getpid() != job.parent_pid:
        os._exit(1)  # the collector was killed: leave no stray temporary file behind
    tmp_path = Path(job.store_dir) / f".{plan.file}.tmp-{os.getpid()}"
    with open(tmp_path, "wb") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())
    seconds = time.perf_counter() - started
    return EpisodeResult(plan, str(tmp_path), seconds, len(failures) + 1, to_jsonable(wall_clock))


# --------------------------------------------------------------------------------------------
# The run: record what the store lacks (pact.data.store keeps the store and its manifest).


def _progress(enabled: bool):
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("[bold]collect[/bold] {task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
        disable=not enabled,
    )


def _run_jobs(jobs: list[EpisodeJob], num_workers: int) -> Iterator[EpisodeResult]:
    """Results in completion order; each job is a pure function, so order never changes bytes."""
    if num_workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            yield record_episode(job)
        return
    context = multiprocessing.get_context("spawn")  # fresh interpreters: no forked sim state
    with context.Pool(min(num_workers, len(jobs))) as pool:
        yield from pool.imap_unordered(record_episode, jobs)


def collect(cfg: DictConfig) -> Path:
    """Collect (or finish collecting) the store of ``cfg.data``; returns the store directory.

    Reads cfg.data, cfg.sim, cfg.human, cfg.paths and cfg.seed only.
    """
    data = cfg.data
    collection_cfg = collection_config(cfg)
    config_hash = hash_config(collection_cfg)
    plans = plan_episodes(data)
    store = store_dir_of(cfg)
    repair = bool(data.get("repair", False))

    dagger = collection_cfg["data"].get("dagger")
    kind = "demonstration"
    options: dict[str, Any] = {}
    if dagger is not None:  # pact.experiment.dagger: the policy drives, the expert labels
        from pact.experiment.dagger import dagger_profile_key, driving_policy_dir

        kind = "dagger"
        options = {"dagger": {**dagger, "policy": str(driving_policy_dir(cfg))}}

    with open_store(store, plans, str(data.name), config_hash, collection_cfg, repair) as txn:
        pending = txn.pending
        jobs = [
            EpisodeJob(
                plan=plan,
                store_dir=str(store),
                kind=kind,
                controller=str(data.controller),
                sim_cfg=collection_cfg["sim"],
                human_cfg=collection_cfg["human"],
                gains=collection_cfg["data"]["profiles"][plan.stiffness],
                base_seed=int(cfg.seed),
                max_reseeds=int(data.max_reseeds),
                config_hash=config_hash,
                store_image_size=data.store_image_size,
                image_codec=str(data.image_codec),
                jpeg_quality=int(data.jpeg_quality),
                png_compression=int(data.png_compression),
                seed_key=(dagger_profile_key(plan.stiffness, dagger["round"])
                          if dagger is not None else ""),
                trial_options=options,
                accept_key="labels_valid" if dagger is not None else "success",
            )
            for plan in pending
        ]
        if pending:
            log.info("%s: %d of %d episodes to collect", store, len(pending), len(plans))
        started = time.perf_counter()
        with _progress(bool(data.get("progress", True)) and bool(pending)) as progress:
            task = progress.add_task(
                str(data.name), total=len(plans), completed=len(txn.done), rate="",
            )
            for n_new, result in enumerate(_run_jobs(jobs, int(data.get("num_workers", 1))), 1):
                txn.add(result.plan, result.tmp_path, {
                    "seconds": round(result.seconds, 3),
                    "attempts": result.attempts,
                    "trials": result.trial_wall_clock,
                })
                per_minute = 60.0 * n_new / max(time.perf_counter() - started, 1e-9)
                progress.update(task, advance=1, rate=f"{per_minute:.1f} ep/min")

        entries = txn.finish()
    counts = build_manifest("", "", {}, len(plans), entries)["counts"]
    log.info(
        "%s: %d episodes (train %d, val %d)", store, len(entries),
        counts["train"]["total"], counts["val"]["total"],
    )
    return store


def up_to_date(cfg: DictConfig) -> bool:
    """The store is complete, made under this config, and every listed file is there."""
    store = store_dir_of(cfg)
    if not (store / MANIFEST_NAME).is_file():
        return False
    try:
        manifest = read_manifest(store)
    except DatasetError:
        return False
    return (
        bool(manifest.get("complete"))
        and manifest["config_hash"] == hash_config(collection_config(cfg))
        and all((store / e["file"]).is_file()
                and (store / e["file"]).stat().st_size == e.get("bytes", -1)
                for e in manifest["episodes"])
    )


run = collect  # the name every stage module exposes (pact.pipeline calls run)
