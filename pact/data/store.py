"""The episode store's write transaction: what ``pact.collect`` holds while it adds episodes.

:func:`open_store` takes the store's lock (one collector per store), makes SIGTERM unwind like
Ctrl-C, removes the temporaries of an interrupted run and checks every episode already in the
store against the plan and the manifest; what is left to record is ``pending``. Each recorded
episode is renamed into place by :meth:`StoreTransaction.add`, which rewrites the manifest at
once, so an interrupt loses at most the episodes in progress; :meth:`StoreTransaction.finish`
writes the training split's stats. A file is only written when its bytes change, so a re-run of
a complete store writes nothing.

It never silently overwrites data: an episode whose checksum does not match the manifest, or a
file the manifest does not know and that does not match the plan, stops the run with an error
naming the file; with ``repair`` such files are moved aside (``<file>.corrupt``) and
re-collected instead, and an unreadable manifest is moved aside and rebuilt from the files.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import signal
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pact.common.errors import PactError
from pact.common.utils import git_commit
from pact.data.episode_file import DatasetError, EpisodeReader, atomic_write_bytes, sha256_file
from pact.data.manifest import (
    MANIFEST_NAME,
    STATS_NAME,
    TIMINGS_NAME,
    EpisodePlan,
    build_manifest,
    describe_entry,
    manifest_entry,
    merge_commits,
    read_manifest,
    write_if_changed,
    write_manifest,
)
from pact.data.stats import NormStats

log = logging.getLogger(__name__)

_LOCK_NAME = ".collect.lock"


class CollectionError(PactError):
    """Collection cannot go on (a condition keeps failing, the store belongs to another config)."""


@contextlib.contextmanager
def store_lock(store: Path) -> Iterator[None]:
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


def _remove_stale_temporaries(store: Path) -> None:
    """Temporary files of an interrupted run (only ours: '.<name>.tmp-<pid>')."""
    for tmp in store.glob(".*.tmp-*"):
        tmp.unlink()


def _move_aside(path: Path) -> Path:
    target = path.with_name(path.name + ".corrupt")
    n = 1
    while target.exists():
        target = path.with_name(f"{path.name}.corrupt{n}")
        n += 1
    os.replace(path, target)
    log.warning("moved %s aside to %s (data.repair=true)", path, target.name)
    return target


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


@dataclass
class StoreTransaction:
    """An open store: what is finished, what is pending, and the manifest that lists them."""

    store: Path
    plans: list[EpisodePlan]
    name: str
    config_hash: str
    collection_cfg: dict[str, Any]
    repair: bool
    done: dict[str, dict[str, Any]]  # finished entries by file
    # Entries of listed episodes that are being re-collected stay until replaced, so an
    # interrupt keeps the checksum the re-collection must reproduce.
    listed: dict[str, dict[str, Any]]
    expected_sha: dict[str, str]  # file -> the checksum its re-collection must reproduce
    pending: list[EpisodePlan]  # what this run records, in plan order
    commit: str
    timings: dict[str, Any]

    def save_manifest(self) -> None:
        entries = [
            self.done.get(p.file, self.listed.get(p.file)) for p in self.plans
            if p.file in self.done or p.file in self.listed
        ]
        write_manifest(self.store, build_manifest(
            self.name, self.config_hash, self.collection_cfg, len(self.plans), entries, self.commit
        ))

    def add(self, plan: EpisodePlan, tmp_path: str, timing: dict[str, Any]) -> None:
        """Rename a recorded episode into place and list it; ``timing`` goes to timings.json."""
        path = self.store / plan.file
        os.replace(tmp_path, path)
        entry = manifest_entry(path, plan)
        wanted = self.expected_sha.get(plan.file)
        if wanted is not None and entry["sha256"] != wanted and not self.repair:
            _move_aside(path)
            raise CollectionError(
                f"{path}: re-collected, but its sha256 differs from the manifest's: the "
                "simulator or its dependencies changed since this store was made; the new "
                "file was moved aside. Collect into another data.name, or run with "
                "data.repair=true to accept it"
            )
        self.done[plan.file] = entry
        self.save_manifest()
        self.timings[plan.file] = timing
        timings_text = json.dumps(self.timings, indent=1, sort_keys=True)
        atomic_write_bytes(self.store / TIMINGS_NAME, timings_text.encode())

    def finish(self) -> list[dict[str, Any]]:
        """Write the training split's stats; returns every entry in plan order."""
        entries = [self.done[p.file] for p in self.plans]
        stats = _train_stats(self.store, entries)
        write_if_changed(self.store / STATS_NAME, json.dumps(stats.to_dict(), indent=2).encode())
        return entries


def _read_timings(store: Path) -> dict[str, Any]:
    path = store / TIMINGS_NAME
    try:
        return json.loads(path.read_text()) if path.is_file() else {}
    except (OSError, json.JSONDecodeError):
        return {}  # informative only; never blocks a collection


@contextlib.contextmanager
def open_store(
    store: Path,
    plans: list[EpisodePlan],
    name: str,
    config_hash: str,
    collection_cfg: dict[str, Any],
    repair: bool,
) -> Iterator[StoreTransaction]:
    """Lock and check the store of ``plans``; the transaction lasts as long as the lock."""
    store.mkdir(parents=True, exist_ok=True)
    with store_lock(store), _sigterm_as_exit():
        _remove_stale_temporaries(store)
        manifest = _existing_manifest(store, repair)
        if manifest is not None and manifest["config_hash"] != config_hash:
            raise CollectionError(
                f"{store / MANIFEST_NAME}: this store was collected with a different config "
                f"(hash {manifest['config_hash'][:12]}, now {config_hash[:12]}); collect into "
                "another data.name or delete the store"
            )
        done, expected_sha = _check_existing(store, plans, manifest, config_hash, repair)
        pending = [p for p in plans if p.file not in done]
        # The manifest names the code of every run that recorded some of its episodes.
        recorded = manifest.get("commit") if manifest else None
        commit = merge_commits(recorded, git_commit()) if pending else (recorded or "not recorded")
        transaction = StoreTransaction(
            store=store,
            plans=plans,
            name=name,
            config_hash=config_hash,
            collection_cfg=collection_cfg,
            repair=repair,
            done=done,
            listed={e["file"]: e for e in manifest["episodes"]} if manifest else {},
            expected_sha=expected_sha,
            pending=pending,
            commit=commit,
            timings=_read_timings(store),
        )
        transaction.save_manifest()
        yield transaction
