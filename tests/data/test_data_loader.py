"""EpisodeDataset / EpisodeDataModule: sample shapes, padding, z-scores, augmentation, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from data_test_utils import make_cfg
from omegaconf import OmegaConf

from pact.control.torque_change import torque_change
from pact.data.augment import AugmentConfig
from pact.data.datamodule import EpisodeDataModule, EpisodeDataset
from pact.data.episode_file import DatasetError, load_episode
from pact.data.manifest import read_manifest
from pact.data.stats import NormStats
from pact.data.transforms import image_to_chw_float, resize_image
from pact.experiment.collection import collect

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("test_data_loader")

torch.set_num_threads(1)
CHUNK = 10  # k + 1
SIZE = 16  # model input size; the store keeps 32x32


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> Path:
    return collect(make_cfg(tmp_path_factory.mktemp("loader")))


def test_sample_shapes_and_dtypes(store: Path) -> None:
    dataset = EpisodeDataset(store, "train", CHUNK, SIZE)
    assert len(dataset) == 8 * 30
    sample = dataset[0]
    assert sample["image"].shape == (3, SIZE, SIZE) and sample["image"].dtype == torch.float32
    assert 0.0 <= float(sample["image"].min()) and float(sample["image"].max()) <= 1.0
    assert sample["external_torque"].shape == (7,)
    assert sample["external_torque"].dtype == torch.float32
    assert sample["action"].shape == (CHUNK, 7) and sample["action"].dtype == torch.float32
    assert sample["action_is_pad"].shape == (CHUNK,) and sample["action_is_pad"].dtype == torch.bool


def test_values_are_z_scored_and_padded_at_the_end(store: Path) -> None:
    dataset = EpisodeDataset(store, "train", CHUNK, SIZE)
    stats = NormStats.load(store / "stats.json")
    entry = dataset.entries[1]
    record, _ = load_episode(store / entry["file"])
    t = 25  # the chunk runs 5 steps past the 30-step episode
    sample = dataset[30 + t]
    expected = stats.normalize_action(record["joint_target"][[25, 26, 27, 28, 29] + [29] * 5])
    np.testing.assert_allclose(sample["action"].numpy(), expected, rtol=1e-5, atol=1e-5)
    assert sample["action_is_pad"].tolist() == [False] * 5 + [True] * 5
    np.testing.assert_allclose(
        sample["external_torque"].numpy(), stats.normalize_torque(record["external_torque"][t]),
        rtol=1e-5, atol=1e-5,
    )
    np.testing.assert_array_equal(
        sample["image"].numpy(), image_to_chw_float(resize_image(record["image"][t], SIZE))
    )
    assert not dataset[30]["action_is_pad"].any()  # first step of the episode: nothing padded
    # the high-passed torque over the episode so far, as the loop's filter computes it
    np.testing.assert_allclose(
        sample["torque_change"].numpy(),
        torque_change(record["external_torque"])[t] / stats.torque_std, rtol=1e-5, atol=1e-5,
    )
    assert not dataset[30]["torque_change"].any()  # an episode's first step: no change yet


def test_training_stats_normalise_train_actions_to_zero_mean(store: Path) -> None:
    dataset = EpisodeDataset(store, "train", CHUNK, SIZE)
    rows = np.concatenate(dataset.actions)
    np.testing.assert_allclose(rows.mean(axis=0), 0.0, atol=1e-4)
    np.testing.assert_allclose(rows.std(axis=0), 1.0, atol=1e-3)
    val_rows = np.concatenate(EpisodeDataset(store, "val", CHUNK, SIZE).actions)
    assert not np.allclose(val_rows.mean(axis=0), 0.0, atol=1e-3)


def test_augmentation_on_train_only(store: Path) -> None:
    cfg = make_cfg(store.parents[1], data={"cache_in_ram": True})
    cfg.model = {"image_size": SIZE, "chunk_size": CHUNK}
    cfg.trainer = {"batch_size": 4, "num_workers": 0}
    cfg.data.augment.blur_prob = 1.0
    module = EpisodeDataModule(cfg)
    module.setup("fit")
    assert module.train_set.augment.enabled and not module.val_set.augment.enabled
    torch.manual_seed(0)
    train_a, train_b = module.train_set[3]["image"], module.train_set[3]["image"]
    assert not torch.equal(train_a, train_b)  # random crop + blur differ per draw
    val_a, val_b = module.val_set[3]["image"], module.val_set[3]["image"]
    assert torch.equal(val_a, val_b)
    batch = next(iter(module.train_dataloader()))
    assert batch["image"].shape == (4, 3, SIZE, SIZE) and batch["action"].shape == (4, CHUNK, 7)
    stored = NormStats.load(store / "stats.json")
    np.testing.assert_allclose(module.stats.action_mean, stored.action_mean)


def test_cache_gives_the_same_samples(store: Path) -> None:
    lazy = EpisodeDataset(store, "val", CHUNK, SIZE)
    cached = EpisodeDataset(store, "val", CHUNK, SIZE, cache_in_ram=True)
    for index in (0, 17, 59, len(lazy) - 1):
        for key in ("image", "action", "action_is_pad", "external_torque"):
            assert torch.equal(lazy[index][key], cached[index][key])


def test_dataloader_workers_reopen_files(store: Path) -> None:
    dataset = EpisodeDataset(store, "val", CHUNK, SIZE)
    dataset[0]  # opens a file in this process before the workers fork
    loader = torch.utils.data.DataLoader(dataset, batch_size=16, num_workers=2)
    images = torch.cat([batch["image"] for batch in loader])
    expected = torch.stack([dataset[i]["image"] for i in range(len(dataset))])
    assert torch.equal(images, expected)


def _copy_store(store: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "copy"
    copy.mkdir()
    for path in store.iterdir():
        (copy / path.name).write_bytes(path.read_bytes())
    return copy


def test_missing_episode_names_file_and_entry(store: Path, tmp_path: Path) -> None:
    copy = _copy_store(store, tmp_path)
    (copy / "low_backward_000.zip").unlink()
    with pytest.raises(DatasetError, match=r"low_backward_000\.zip: episode file is missing "
                                           r"\(manifest entry .*low/backward trial 0, split train"):
        EpisodeDataset(copy, "train", CHUNK, SIZE)
    EpisodeDataset(copy, "val", CHUNK, SIZE)  # the other split is untouched and still loads
    assert sorted(p.name for p in copy.iterdir()) == sorted(
        p.name for p in store.iterdir() if p.name != "low_backward_000.zip")


def test_truncated_and_tampered_episodes_name_the_file(store: Path, tmp_path: Path) -> None:
    copy = _copy_store(store, tmp_path)
    path = copy / "high_forward_001.zip"  # a val episode
    data = path.read_bytes()
    path.write_bytes(data[:-100])
    with pytest.raises(DatasetError, match=r"high_forward_001\.zip: sha256 does not match"):
        EpisodeDataset(copy, "val", CHUNK, SIZE)
    with pytest.raises(DatasetError, match=r"high_forward_001\.zip: not a readable episode .*"
                                           r"manifest entry"):
        EpisodeDataset(copy, "val", CHUNK, SIZE, verify_checksums=False)
    assert path.read_bytes() == data[:-100]  # nothing repaired or deleted behind the user's back


def test_incomplete_store_is_refused(store: Path, tmp_path: Path) -> None:
    copy = _copy_store(store, tmp_path)
    manifest = read_manifest(copy)
    manifest["episodes"] = manifest["episodes"][:-1]
    manifest["complete"] = False
    (copy / "manifest.json").write_text(__import__("json").dumps(manifest))
    with pytest.raises(DatasetError, match="incomplete .15 of 16 episodes"):
        EpisodeDataset(copy, "train", CHUNK, SIZE)


def test_bad_augment_config_is_named() -> None:
    with pytest.raises(ValueError, match="crop_scale"):
        AugmentConfig.from_mapping(OmegaConf.create({"enabled": True, "crop_scale": [0.9, 1.5]}))
    with pytest.raises(ValueError, match="unknown keys"):
        AugmentConfig.from_mapping({"enabled": True, "flip": True})
