"""Collection into an episode store with a fake trial function: manifest, resume, faults, bytes."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from data_test_utils import make_cfg, store_files

from pact.common.utils import git_commit
from pact.data.episode_file import DatasetError, EpisodeReader, load_episode, sha256_file
from pact.data.manifest import merge_commits, read_manifest
from pact.data.stats import NormStats
from pact.experiment.collection import CollectionError, collect, plan_episodes, trial_seed

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("test_data_collect")


@pytest.fixture(scope="module")
def reference_store(tmp_path_factory) -> Path:
    """One uninterrupted collection, shared by the read-only checks."""
    return collect(make_cfg(tmp_path_factory.mktemp("reference")))


def test_manifest_lists_every_episode(reference_store: Path) -> None:
    manifest = read_manifest(reference_store)
    assert manifest["complete"] and manifest["planned_episodes"] == 16
    assert len(manifest["episodes"]) == 16
    assert manifest["counts"]["train"]["total"] == 8 and manifest["counts"]["val"]["total"] == 8
    for split in ("train", "val"):
        assert set(manifest["counts"][split]["by_condition"].values()) == {1}
    for entry in manifest["episodes"]:
        path = reference_store / entry["file"]
        assert sha256_file(path) == entry["sha256"]
        assert entry["length"] == 30 and entry["success"] and entry["human_model"] == "fake_partner"
        assert entry["seed"] == trial_seed(0, entry["stiffness"], entry["direction"],
                                           entry["trial_index"], entry["attempts"] - 1)
    assert "seconds" not in json.dumps(manifest)  # timings live in timings.json


def test_episode_round_trip(reference_store: Path) -> None:
    record, meta = load_episode(reference_store / "low_right_000.zip")
    assert record["image"].shape == (30, 32, 32, 3) and record["image"].dtype == np.uint8
    for key in ("external_torque", "joint_position", "joint_velocity", "joint_target",
                "stiffness", "damping", "box_pose"):
        assert record[key].shape == (30, 7) and record[key].dtype == np.float32
    assert record["human_force"].shape == (30, 3)
    assert record["phase"].dtype == np.int8
    assert meta["stiffness_profile"] == "low" and meta["direction"] == "right"
    np.testing.assert_array_equal(record["stiffness"][0], [70, 70, 230, 90, 30, 20, 10])
    assert meta["reflex_events"] == 0  # run_trial's extras are kept ...
    assert "wall_time_s" not in meta  # ... except wall-clock times, which go to timings.json
    timings = json.loads((reference_store / "timings.json").read_text())
    assert "wall_time_s" in next(iter(timings["low_right_000.zip"]["trials"].values()))


def test_stats_from_training_split_only(reference_store: Path) -> None:
    manifest = read_manifest(reference_store)
    stats = NormStats.load(reference_store / "stats.json")

    def rows(split: str, key: str) -> np.ndarray:
        return np.concatenate([
            load_episode(reference_store / e["file"])[0][key]
            for e in manifest["episodes"] if e["split"] == split
        ]).astype(np.float64)

    expected = NormStats.from_arrays(
        rows("train", "joint_target"), rows("train", "external_torque")
    )
    np.testing.assert_allclose(stats.action_mean, expected.action_mean)
    np.testing.assert_allclose(stats.torque_std, expected.torque_std)
    everything = np.concatenate([rows("train", "joint_target"), rows("val", "joint_target")])
    assert not np.allclose(stats.action_mean, everything.mean(axis=0))


def test_same_seed_same_bytes_and_workers_change_nothing(tmp_path: Path,
                                                         reference_store: Path) -> None:
    again = collect(make_cfg(tmp_path / "again"))
    assert store_files(again).keys() - {"timings.json"} == store_files(reference_store).keys() - {
        "timings.json"}
    reference = store_files(reference_store)
    for name, data in store_files(again).items():
        if name != "timings.json":
            assert data == reference[name], name
    parallel = collect(make_cfg(tmp_path / "parallel", data={"num_workers": 2}))
    for name, data in store_files(parallel).items():
        if name != "timings.json":
            assert data == reference[name], name
    other_seed = collect(make_cfg(tmp_path / "seed1", seed=1))
    assert store_files(other_seed)["low_right_000.zip"] != reference["low_right_000.zip"]


def test_rerun_writes_nothing_and_deleted_episode_is_restored(tmp_path: Path) -> None:
    cfg = make_cfg(tmp_path)
    store = collect(cfg)
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in store.iterdir()}
    collect(cfg)
    after = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in store.iterdir()}
    assert after == before

    victim = store / "high_left_001.zip"
    victim.unlink()
    collect(cfg)
    assert victim.read_bytes() == before[victim.name][1]
    for p in store.iterdir():
        if p.name not in (victim.name, "timings.json"):
            assert p.stat().st_mtime_ns == before[p.name][0], f"{p.name} was rewritten"


def test_manifest_names_the_code_of_every_run_that_recorded_episodes(tmp_path: Path) -> None:
    cfg = make_cfg(tmp_path)
    store = collect(cfg)
    assert read_manifest(store)["commit"] == git_commit()
    # A store begun by other code and finished by this one names both, oldest first.
    manifest_path = store / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["commit"] = "0123abc"
    manifest_path.write_text(json.dumps(manifest))
    (store / "low_right_000.zip").unlink()
    collect(cfg)
    assert read_manifest(store)["commit"] == f"0123abc, {git_commit()}"


def test_merge_commits() -> None:
    assert merge_commits(None, "b") == "b" and merge_commits("not recorded", "b") == "b"
    assert merge_commits("a", "b") == "a, b" and merge_commits("a, b", "a") == "a, b"


def test_failed_trials_are_reseeded_and_counted(tmp_path: Path) -> None:
    store = collect(make_cfg(tmp_path, sim={"fake_fail_prob": 0.4}))
    manifest = read_manifest(store)
    retried = [e for e in manifest["episodes"] if e["attempts"] > 1]
    assert retried, "with a 40% failure chance some of 16 trials must have failed"
    total_failures = 0
    for entry in manifest["episodes"]:
        assert len(entry["failures"]) == entry["attempts"] - 1
        for attempt, failure in enumerate(entry["failures"]):
            assert failure["reason"] == "torque_limit"
            assert failure["seed"] == trial_seed(0, entry["stiffness"], entry["direction"],
                                                 entry["trial_index"], attempt)
        total_failures += len(entry["failures"])
    assert manifest["failures"] == {
        "total": total_failures, "by_reason": {"torque_limit": total_failures}
    }
    assert manifest["attempts"] == 16 + total_failures


def test_expert_that_always_fails_stops_with_a_clear_error(tmp_path: Path) -> None:
    cfg = make_cfg(tmp_path, sim={"fake_always_fail": True}, data={"max_reseeds": 2})
    with pytest.raises(CollectionError, match=r"low/right trial 0: the expert failed all 3 "):
        collect(cfg)


def test_tampered_episode_is_refused_then_repaired(tmp_path: Path) -> None:
    cfg = make_cfg(tmp_path)
    store = collect(cfg)
    victim = store / "low_forward_001.zip"
    original = victim.read_bytes()
    damaged = bytearray(original)
    damaged[len(damaged) // 2] ^= 0xFF
    victim.write_bytes(bytes(damaged))
    with pytest.raises(DatasetError, match=r"low_forward_001\.zip: sha256 does not match") as err:
        collect(cfg)
    assert "trial 1" in str(err.value)
    assert victim.read_bytes() == bytes(damaged)  # never silently overwritten

    cfg.data.repair = True
    collect(cfg)
    assert victim.read_bytes() == original
    assert (store / "low_forward_001.zip.corrupt").read_bytes() == bytes(damaged)


def test_store_of_another_config_is_refused(tmp_path: Path) -> None:
    collect(make_cfg(tmp_path))
    with pytest.raises(CollectionError, match="different config"):
        collect(make_cfg(tmp_path, sim={"fake_steps": 31}))


def test_orphan_file_from_a_killed_run_is_adopted(tmp_path: Path) -> None:
    """Renamed into place but not yet in the manifest: kept after checking it is the plan's."""
    cfg = make_cfg(tmp_path)
    store = collect(cfg)
    manifest_path = store / "manifest.json"
    full_manifest = manifest_path.read_bytes()
    manifest = json.loads(full_manifest)
    manifest["episodes"] = manifest["episodes"][:-1]
    manifest_path.write_text(json.dumps(manifest))
    orphan = store / plan_episodes(cfg.data)[-1].file
    mtime = orphan.stat().st_mtime_ns
    collect(cfg)
    assert orphan.stat().st_mtime_ns == mtime  # not re-collected
    assert manifest_path.read_bytes() == full_manifest

    # A foreign file under a planned name is not adopted.
    foreign = collect(make_cfg(tmp_path / "other", seed=5)) / orphan.name
    manifest_path.write_text(json.dumps(manifest))
    orphan.write_bytes(foreign.read_bytes())
    with pytest.raises(DatasetError, match="not listed in the manifest"):
        collect(cfg)


def test_truncated_and_corrupted_files_name_the_file(tmp_path: Path) -> None:
    store = collect(make_cfg(tmp_path))
    path = store / "high_right_000.zip"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match=r"high_right_000\.zip: not a readable episode archive"):
        EpisodeReader(path)

    # One flipped byte inside a frame: the zip CRC catches it when that frame is read.
    with zipfile.ZipFile(store / "high_right_001.zip") as archive:
        info = archive.getinfo("image/000005.png")
    frame_data_at = info.header_offset + 30 + len(info.filename) + len(info.extra) + 40
    damaged = bytearray((store / "high_right_001.zip").read_bytes())
    damaged[frame_data_at] ^= 0x55
    (store / "high_right_001.zip").write_bytes(bytes(damaged))
    with EpisodeReader(store / "high_right_001.zip", "entry x") as reader:
        reader.frame(4)
        with pytest.raises(DatasetError, match=r"high_right_001\.zip: member 'image/000005.png' is "
                                               r"corrupted .*\(entry x\)"):
            reader.frame(5)


@pytest.mark.parametrize(
    ("edit", "named"),
    [
        (lambda text: text[:-20], "not valid JSON"),
        (lambda text: text.replace('"config_hash"', '"config_hsh"'), "lacks key 'config_hash'"),
        (lambda text: text.replace('"split": "val"', '"split": "test"', 1),
         r"episodes\[1\]\.split is 'test'"),
        (lambda text: text.replace('"length": 30', '"length": "30"', 1),
         r"episodes\[0\]\.length must be int"),
    ],
)
def test_bad_manifest_names_file_and_key(tmp_path: Path, edit, named: str) -> None:
    store = collect(make_cfg(tmp_path))
    manifest_path = store / "manifest.json"
    manifest_path.write_text(edit(manifest_path.read_text()))
    with pytest.raises(DatasetError, match=named) as err:
        read_manifest(store)
    assert str(manifest_path) in str(err.value)


def test_broken_manifest_is_rebuilt_with_repair(tmp_path: Path) -> None:
    cfg = make_cfg(tmp_path)
    store = collect(cfg)
    original = (store / "manifest.json").read_bytes()
    (store / "manifest.json").write_bytes(original[:100])
    with pytest.raises(DatasetError, match="manifest.json: not valid JSON"):
        collect(cfg)
    cfg.data.repair = True
    collect(cfg)
    rebuilt = json.loads((store / "manifest.json").read_text())
    # Rebuilt from the episode files alone, which do not say what code recorded them.
    assert rebuilt.pop("commit") == "not recorded"
    assert rebuilt == {k: v for k, v in json.loads(original).items() if k != "commit"}
    assert (store / "manifest.json.corrupt").read_bytes() == original[:100]


def test_second_collector_on_the_same_store_is_refused(tmp_path: Path) -> None:
    from pact.data.store import store_lock

    cfg = make_cfg(tmp_path)
    store = tmp_path / "data" / "unit"
    store.mkdir(parents=True)
    with store_lock(store):
        with pytest.raises(CollectionError, match="another collect is running"):
            collect(cfg)
    assert not (store / "manifest.json").exists()


def test_public_readers() -> None:
    from pact.data import load_episode as exported_load
    from pact.data import read_manifest as exported_read

    assert exported_load is load_episode and exported_read is read_manifest
