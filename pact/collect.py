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
- Resumable and atomic: each episode is written to a temporary name and renamed, and the manifest
  is rewritten atomically after every episode, so an interrupt loses at most the episodes in
  progress. A re-run checks every finished episode's sha256 and collects only what is missing;
  with nothing missing it writes nothing. A deleted episode is re-collected byte-identically.
- It never silently overwrites data: an episode whose checksum does not match the manifest, or a
  file the manifest does not know and that does not match the plan, stops the run with an error
  naming the file. ``data.repair=true`` moves such files aside (``<file>.corrupt``) and
  re-collects them instead; an unreadable manifest is moved aside and rebuilt from the files.
  A store made with a different collection config is refused: collect into another
  ``data.name``.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib
import json
import logging
import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from pact.cli import CONF_DIR, PactError, entry_point  # noqa: F401  (CONF_DIR: the config tree)
from pact.data.episode_file import (
    IMAGE_CODECS,
    DatasetError,
    EpisodeReader,
    atomic_write_bytes,
    encode_episode,
    sha256_file,
    to_jsonable,
    validate_record,
)
from pact.data.manifest import (
    MANIFEST_NAME,
    STATS_NAME,
    TIMINGS_NAME,
    build_manifest,
    describe_entry,
    merge_commits,
    read_manifest,
    store_dir_of,
    write_manifest,
)
from pact.data.split import split_of_trial, stratified_split
from pact.data.stats import NormStats
from pact.utils import git_commit

log = logging.getLogger("pact.collect")

# The data keys that decide what is recorded; together with sim, human and seed they form the
# store's config hash. Keys such as num_workers, repair or the loader settings are left out: they
# change how the store is made or read, not its bytes.
COLLECTION_KEYS = (
    "trial_fn",
    "controller",
    "directions",
    "stiffness_profiles",
    "trials_per_condition",
    "val_fraction",
    "store_image_size",
    "image_codec",
    "jpeg_quality",
    "png_compression",
)
N_JOINTS = 7


def is_wall_clock_key(key: str) -> bool:
    """Meta fields that measure wall-clock time (run_trial's ``wall_time_s``) differ on every run;
    they go to timings.json, never into an episode file, so same seed still means same bytes."""
    return key.startswith("wall_") or "_wall_" in key
_LOCK_NAME = ".collect.lock"


class CollectionError(PactError):
    """Collection cannot go on (a condition keeps failing, the store belongs to another config)."""


# --------------------------------------------------------------------------------------------
# The plan: which episodes a store holds, their seeds and split.


def _name_key(name: str) -> int:
    """A stable 32-bit number for a condition name (seeds must not depend on list order)."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:4], "little")


def trial_seed(
    base_seed: int, stiffness: str, direction: str, trial_index: int, attempt: int
) -> int:
    """The simulator seed of one attempt of one trial: a pure function of its identity."""
    sequence = np.random.SeedSequence(
        entropy=int(base_seed),
        spawn_key=(_name_key(stiffness), _name_key(direction), int(trial_index), int(attempt)),
    )
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class EpisodePlan:
    stiffness: str
    direction: str
    trial_index: int
    split: str

    @property
    def file(self) -> str:
        return f"{self.stiffness}_{self.direction}_{self.trial_index:03d}.zip"


def plan_episodes(data_cfg: DictConfig | dict) -> list[EpisodePlan]:
    """Every episode of the design, in store order (stiffness, direction, trial index)."""
    directions = list(data_cfg["directions"])
    stiffness_profiles = list(data_cfg["stiffness_profiles"])
    per_condition = int(data_cfg["trials_per_condition"])
    n_train = stratified_split(
        per_condition, directions, stiffness_profiles, float(data_cfg["val_fraction"])
    )
    return [
        EpisodePlan(s, d, i, split_of_trial(i, per_condition, n_train[(s, d)]))
        for s in stiffness_profiles
        for d in directions
        for i in range(per_condition)
    ]


def profile_gains(data_cfg: DictConfig | dict, stiffness: str) -> dict[str, list[float]]:
    """``data.profiles.<stiffness>`` -> {"K": 7 floats, "D": 7 floats}, checked."""
    profiles = data_cfg["profiles"]
    if stiffness not in profiles:
        raise PactError(
            f"data.stiffness_profiles lists {stiffness!r} but data.profiles has only "
            f"{sorted(profiles)}"
        )
    gains = {}
    for key in ("K", "D"):
        values = profiles[stiffness].get(key) if hasattr(profiles[stiffness], "get") else None
        try:
            array = np.asarray(list(values), dtype=float)
        except (TypeError, ValueError):
            raise PactError(
                f"data.profiles.{stiffness}.{key}={values!r}: expected 7 numbers"
            ) from None
        if array.shape != (N_JOINTS,) or not np.all(np.isfinite(array)) or np.any(array < 0):
            raise PactError(
                f"data.profiles.{stiffness}.{key}={values!r}: expected 7 finite non-negative "
                "numbers"
            )
        gains[key] = array.tolist()
    return gains


def collection_config(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config that decides the store's bytes (hashed into the manifest)."""
    data = cfg.data
    missing = [k for k in (*COLLECTION_KEYS, "profiles", "name") if k not in data]
    if missing:
        raise PactError(f"data config lacks keys {missing} (see conf/data/default.yaml)")
    resolved = OmegaConf.to_container(data, resolve=True)
    chosen = {k: resolved[k] for k in COLLECTION_KEYS}
    _check_collection_values(chosen)
    chosen["profiles"] = {s: profile_gains(resolved, s) for s in resolved["stiffness_profiles"]}
    return {
        "seed": int(cfg.seed),
        "data": chosen,
        "sim": OmegaConf.to_container(cfg.sim, resolve=True) if "sim" in cfg else {},
        "human": OmegaConf.to_container(cfg.human, resolve=True) if "human" in cfg else {},
    }


def _check_collection_values(data: dict[str, Any]) -> None:
    """Values collect() would otherwise trip over half way, named by their key."""
    size = data["store_image_size"]
    if size is not None and (not isinstance(size, int) or isinstance(size, bool) or size < 1):
        raise PactError(f"data.store_image_size={size!r}: expected a positive integer or null")
    if data["image_codec"] not in IMAGE_CODECS:
        raise PactError(
            f"data.image_codec={data['image_codec']!r}: expected one of {sorted(IMAGE_CODECS)}"
        )
    if not 0 <= int(data["jpeg_quality"]) <= 100:
        raise PactError(f"data.jpeg_quality={data['jpeg_quality']}: expected 0..100")
    if not 0 <= int(data["png_compression"]) <= 9:
        raise PactError(f"data.png_compression={data['png_compression']}: expected 0..9")
    for key in ("directions", "stiffness_profiles"):
        if not isinstance(data[key], list) or not data[key]:
            raise PactError(f"data.{key}={data[key]!r}: expected a non-empty list")
    try:
        stratified_split(
            data["trials_per_condition"], data["directions"], data["stiffness_profiles"],
            float(data["val_fraction"]),
        )
    except (TypeError, ValueError) as err:
        raise PactError(str(err)) from None


def hash_config(collection_cfg: dict[str, Any]) -> str:
    payload = json.dumps(collection_cfg, sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()


# --------------------------------------------------------------------------------------------
# One episode: run attempts until the expert succeeds, write the file under a temporary name.


def resolve_trial_fn(dotted: str) -> Callable[..., tuple[dict, dict]]:
    """'package.module.function' -> the function (``data.trial_fn``; tests inject a fake)."""
    module_name, _, attr = str(dotted).rpartition(".")
    try:
        function = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError, ValueError) as err:
        raise PactError(f"data.trial_fn={dotted!r} cannot be imported ({err})") from None
    if not callable(function):
        raise PactError(f"data.trial_fn={dotted!r} is not callable")
    return function


@dataclass(frozen=True)
class EpisodeJob:
    """Everything a worker process needs to record one episode (picklable, plain values)."""

    plan: EpisodePlan
    store_dir: str
    trial_fn: str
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
    trial_fn = resolve_trial_fn(job.trial_fn)
    plan = job.plan
    failures: list[dict[str, Any]] = []
    wall_clock: dict[str, Any] = {}
    for attempt in range(job.max_reseeds + 1):
        seed = trial_seed(job.base_seed, plan.stiffness, plan.direction, plan.trial_index, attempt)
        record, meta = trial_fn(
            sim_cfg=job.sim_cfg,
            human_cfg=job.human_cfg,
            direction=plan.direction,
            gains=job.gains,
            seed=seed,
            controller=job.controller,
            record=True,
            render=True,
        )
        wall_clock[str(seed)] = {k: v for k, v in meta.items() if is_wall_clock_key(k)}
        meta = {k: v for k, v in meta.items() if not is_wall_clock_key(k)}
        if bool(meta.get("success")):
            break
        failures.append({"seed": seed, "reason": str(meta.get("failure_reason") or "unknown")})
    else:
        reasons = sorted({f["reason"] for f in failures})
        raise CollectionError(
            f"{plan.stiffness}/{plan.direction} trial {plan.trial_index}: the expert failed all "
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
        "success": True,
        "failure_reason": None,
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
# The store: resume, verify, collect what is missing, keep the manifest current.


def manifest_entry(path: Path, plan: EpisodePlan) -> dict[str, Any]:
    """The manifest entry of a finished episode file: everything comes from the file itself."""
    with EpisodeReader(path) as reader:
        meta = reader.meta
    collection = meta.get("collection", {})
    return {
        "file": plan.file,
        "stiffness": plan.stiffness,
        "direction": plan.direction,
        "trial_index": plan.trial_index,
        "split": plan.split,
        "seed": int(meta["seed"]),
        "attempts": int(collection.get("attempts", 1)),
        "failures": list(collection.get("failures", [])),
        "human_model": str(meta["human_model"]),
        "success": bool(meta["success"]),
        "length": int(meta["length"]),
        "sha256": sha256_file(path),
        "bytes": path.stat().st_size,
    }


def _matches_plan(path: Path, plan: EpisodePlan, config_hash: str) -> str | None:
    """None when an unlisted episode file is this plan's episode, else what is wrong with it."""
    try:
        with EpisodeReader(path) as reader:
            meta = reader.meta
            for key in reader.meta.get("arrays", []):
                reader.array(key)
            for t in range(reader.length):
                reader.frame(t)
    except DatasetError as err:
        return str(err)
    expected = {
        "config_hash": config_hash,
        "stiffness_profile": plan.stiffness,
        "direction": plan.direction,
        "trial_index": plan.trial_index,
    }
    wrong = {k: meta.get(k) for k, v in expected.items() if meta.get(k) != v}
    return f"its metadata does not match the plan: {wrong}" if wrong else None


def _move_aside(path: Path) -> Path:
    target = path.with_name(path.name + ".corrupt")
    n = 1
    while target.exists():
        target = path.with_name(f"{path.name}.corrupt{n}")
        n += 1
    os.replace(path, target)
    log.warning("moved %s aside to %s (data.repair=true)", path, target.name)
    return target


def _remove_stale_temporaries(store: Path) -> None:
    """Temporary files of an interrupted run (only ours: '.<name>.tmp-<pid>')."""
    for tmp in store.glob(".*.tmp-*"):
        tmp.unlink()


@contextlib.contextmanager
def _store_lock(store: Path) -> Iterator[None]:
    """One collector per store at a time; the OS drops the lock even if the process is killed."""
    with open(store / _LOCK_NAME, "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise CollectionError(f"{store}: another collect is running on this store") from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@contextlib.contextmanager
def _sigterm_as_exit() -> Iterator[None]:
    """SIGTERM unwinds like Ctrl-C, so worker processes are stopped with the collector."""
    previous = signal.getsignal(signal.SIGTERM)

    def handler(signum: int, frame: object) -> None:
        raise SystemExit(128 + signum)

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _existing_manifest(store: Path, repair: bool) -> dict[str, Any] | None:
    """The store's manifest, or None for a new store. With data.repair=true an unreadable
    manifest is moved aside and rebuilt from the episode files (each file names its own plan)."""
    if not (store / MANIFEST_NAME).is_file():
        return None
    try:
        return read_manifest(store)
    except DatasetError:
        if not repair:
            raise
        _move_aside(store / MANIFEST_NAME)
        return None


def _check_existing(
    store: Path,
    plans: list[EpisodePlan],
    manifest: dict[str, Any] | None,
    config_hash: str,
    repair: bool,
) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    """Finished entries by file, and the checksum each listed-but-missing episode must reproduce."""
    listed = {e["file"]: e for e in manifest["episodes"]} if manifest else {}
    planned_files = {p.file for p in plans}
    unknown = sorted(set(listed) - planned_files)
    if unknown:
        raise DatasetError(f"{store / MANIFEST_NAME}: lists episodes outside the plan: {unknown}")
    done: dict[str, dict[str, Any]] = {}
    expected_sha: dict[str, str] = {}
    for plan in plans:
        path = store / plan.file
        entry = listed.get(plan.file)
        if entry is not None and path.is_file():
            if sha256_file(path) == entry["sha256"]:
                done[plan.file] = entry
                continue
            if not repair:
                raise DatasetError(
                    f"{path}: sha256 does not match the manifest ({describe_entry(entry)}); the "
                    "file was changed or damaged. Restore it, delete it to re-collect it, or run "
                    "with data.repair=true to move it aside and re-collect"
                )
            _move_aside(path)
            expected_sha[plan.file] = entry["sha256"]
        elif entry is not None:
            expected_sha[plan.file] = entry["sha256"]
        elif path.is_file():
            # Renamed into place, but the collector died before it wrote the manifest.
            problem = _matches_plan(path, plan, config_hash)
            if problem is None:
                done[plan.file] = manifest_entry(path, plan)
                continue
            if not repair:
                raise DatasetError(
                    f"{path}: not listed in the manifest and not this store's episode ({problem}); "
                    "remove it or run with data.repair=true to move it aside"
                )
            _move_aside(path)
    return done, expected_sha


def _train_stats(store: Path, entries: list[dict[str, Any]]) -> NormStats:
    """NormStats over every row of the training split: actions = joint_target, torques = tau_ext."""
    actions, torques = [], []
    for entry in entries:
        if entry["split"] != "train":
            continue
        with EpisodeReader(store / entry["file"], describe_entry(entry)) as reader:
            actions.append(reader.array("joint_target"))
            torques.append(reader.array("external_torque"))
    return NormStats.from_arrays(
        np.concatenate(actions).astype(np.float64), np.concatenate(torques).astype(np.float64)
    )


def _write_if_changed(path: Path, data: bytes) -> None:
    if path.is_file() and path.read_bytes() == data:
        return
    atomic_write_bytes(path, data)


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
    resolve_trial_fn(data.trial_fn)  # fail before touching the disk
    collection_cfg = collection_config(cfg)
    config_hash = hash_config(collection_cfg)
    plans = plan_episodes(data)
    store = store_dir_of(cfg)
    store.mkdir(parents=True, exist_ok=True)
    repair = bool(data.get("repair", False))

    with _store_lock(store), _sigterm_as_exit():
        _remove_stale_temporaries(store)
        manifest = _existing_manifest(store, repair)
        if manifest is not None and manifest["config_hash"] != config_hash:
            raise CollectionError(
                f"{store / MANIFEST_NAME}: this store was collected with a different config "
                f"(hash {manifest['config_hash'][:12]}, now {config_hash[:12]}); collect into "
                "another data.name or delete the store"
            )
        done, expected_sha = _check_existing(store, plans, manifest, config_hash, repair)

        # Entries of listed episodes that are being re-collected stay until replaced, so an
        # interrupt keeps the checksum the re-collection must reproduce.
        listed = {e["file"]: e for e in manifest["episodes"]} if manifest else {}

        pending = [p for p in plans if p.file not in done]
        # The manifest names the code of every run that recorded some of its episodes.
        recorded = manifest.get("commit") if manifest else None
        commit = merge_commits(recorded, git_commit()) if pending else (recorded or "not recorded")

        def save_manifest() -> None:
            entries = [
                done.get(p.file, listed.get(p.file)) for p in plans
                if p.file in done or p.file in listed
            ]
            write_manifest(store, build_manifest(
                str(data.name), config_hash, collection_cfg, len(plans), entries, commit
            ))

        save_manifest()
        timings_path = store / TIMINGS_NAME
        try:
            timings = json.loads(timings_path.read_text()) if timings_path.is_file() else {}
        except (OSError, json.JSONDecodeError):
            timings = {}  # informative only; never blocks a collection
        jobs = [
            EpisodeJob(
                plan=plan,
                store_dir=str(store),
                trial_fn=str(data.trial_fn),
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
            )
            for plan in pending
        ]
        if pending:
            log.info("%s: %d of %d episodes to collect", store, len(pending), len(plans))
        started = time.perf_counter()
        with _progress(bool(data.get("progress", True)) and bool(pending)) as progress:
            task = progress.add_task(
                str(data.name), total=len(plans), completed=len(done), rate="",
            )
            for n_new, result in enumerate(_run_jobs(jobs, int(data.get("num_workers", 1))), 1):
                path = store / result.plan.file
                os.replace(result.tmp_path, path)
                entry = manifest_entry(path, result.plan)
                wanted = expected_sha.get(result.plan.file)
                if wanted is not None and entry["sha256"] != wanted and not repair:
                    _move_aside(path)
                    raise CollectionError(
                        f"{path}: re-collected, but its sha256 differs from the manifest's: the "
                        "simulator or its dependencies changed since this store was made; the new "
                        "file was moved aside. Collect into another data.name, or run with "
                        "data.repair=true to accept it"
                    )
                done[result.plan.file] = entry
                save_manifest()
                timings[result.plan.file] = {
                    "seconds": round(result.seconds, 3),
                    "attempts": result.attempts,
                    "trials": result.trial_wall_clock,
                }
                timings_text = json.dumps(timings, indent=1, sort_keys=True)
                atomic_write_bytes(timings_path, timings_text.encode())
                per_minute = 60.0 * n_new / max(time.perf_counter() - started, 1e-9)
                progress.update(task, advance=1, rate=f"{per_minute:.1f} ep/min")

        entries = [done[p.file] for p in plans]
        stats = _train_stats(store, entries)
        _write_if_changed(store / STATS_NAME, json.dumps(stats.to_dict(), indent=2).encode())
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
main = entry_point(collect)

if __name__ == "__main__":
    main()
