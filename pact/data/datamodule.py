"""Serving the episode store to training: samples (image, torque, action chunk, padding mask).

One sample is one (episode, t) of a split:

    image            (3, S, S) float32 in [0, 1]   frame t resized to model.image_size (+ augment)
    external_torque  (7,) float32                  z-scored tau_ext at t
    action           (k+1, 7) float32              z-scored joint_target[t : t + k + 1]
    action_is_pad    (k+1,) bool                   True past the episode end (masked from the loss)
    joint_position   (7,) float32                  z-scored (action stats) measured q_t
    torque_change    (7,) float32                  high-passed tau_ext at t / torque std

Past the end the chunk repeats the last action, so padded rows are plausible values even before
the mask removes them. z-scores use the training split's ``stats.json`` (pact.data.stats).

The low-dimensional arrays of every episode are read when a split opens (a few hundred kB per
episode); frames are decoded on demand from the episode's zip, with one open file per
DataLoader worker process. ``data.cache_in_ram`` decodes and resizes every frame once instead
(S*S*3 bytes per frame), which keeps CPU training on small stores fast.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from torch.utils.data import DataLoader, Dataset

from pact.control.torque_change import torque_change
from pact.data.augment import AugmentConfig, augment_image
from pact.data.episode_file import DatasetError, EpisodeReader, sha256_file
from pact.data.manifest import (
    SPLITS,
    STATS_NAME,
    describe_entry,
    read_manifest,
    store_dir_of,
)
from pact.data.sampler import ShuffledStreamSampler, mixed_seed
from pact.data.stats import NormStats
from pact.data.transforms import image_to_chw_float, resize_image


def load_store_stats(store_dir: Path) -> NormStats:
    """``stats.json`` of a store, with errors that name the file."""
    path = Path(store_dir) / STATS_NAME
    try:
        return NormStats.load(path)
    except (FileNotFoundError, ValueError) as err:
        raise DatasetError(str(err)) from None


def read_complete_manifest(store_dir: Path) -> dict[str, Any]:
    """The store's manifest, refused while collection has not finished."""
    manifest = read_manifest(store_dir)
    if not manifest["complete"]:
        raise DatasetError(
            f"{Path(store_dir)}: the store is incomplete ({len(manifest['episodes'])} of "
            f"{manifest['planned_episodes']} episodes); re-run python -m pact.collect"
        )
    return manifest


class EpisodeDataset(Dataset):
    """Every (episode, t) of one split of a store.

    store_dir: the store (manifest.json, stats.json, episodes). split: "train" or "val".
    chunk_size: k + 1 action steps per sample. image_size: the model's square input size S.
    augment: training augmentation (None or disabled for val). stats: z-score statistics
    (default: the store's stats.json; pass a checkpoint's to evaluate with its statistics).
    augment_seed: with ``(index, draw)`` keys, the crop of a draw is a function of (seed, draw).
    extra_store_dirs: further stores (``data.aggregate``, e.g. DAgger rounds) whose ``split``
    episodes follow this store's, normalised with this store's statistics.
    """

    def __init__(
        self,
        store_dir: Path,
        split: str,
        chunk_size: int,
        image_size: int,
        augment: AugmentConfig | None = None,
        stats: NormStats | None = None,
        cache_in_ram: bool = False,
        verify_checksums: bool = True,
        augment_seed: int = 0,
        extra_store_dirs: tuple[Path, ...] | list[Path] = (),
    ):
        if split not in SPLITS:
            raise ValueError(f"split must be one of {list(SPLITS)}, got {split!r}")
        if chunk_size < 1 or image_size < 1:
            raise ValueError(
                f"chunk_size ({chunk_size}) and image_size ({image_size}) must be >= 1"
            )
        self.store_dir = Path(store_dir)
        self.split = split
        self.chunk_size = int(chunk_size)
        self.image_size = int(image_size)
        self.augment = augment or AugmentConfig(enabled=False)
        self.augment_seed = int(augment_seed)
        self.entries: list[dict[str, Any]] = []
        self._entry_dirs: list[Path] = []  # the store each entry's file lies in
        for store in (self.store_dir, *map(Path, extra_store_dirs)):
            manifest = read_complete_manifest(store)
            entries = [e for e in manifest["episodes"] if e["split"] == split]
            if not entries:
                raise DatasetError(f"{store}: the manifest has no {split!r} episodes")
            self.entries += entries
            self._entry_dirs += [store] * len(entries)
        self.stats = stats if stats is not None else load_store_stats(self.store_dir)

        # Normalised low-dimensional arrays of every episode: (T, 7) each.
        self.actions: list[np.ndarray] = []
        self.torques: list[np.ndarray] = []
        self.joint_positions: list[np.ndarray] = []
        self.torque_changes: list[np.ndarray] = []
        self.frames: list[np.ndarray] | None = [] if cache_in_ram else None
        for number, entry in enumerate(self.entries):
            path = self.episode_path(number)
            if not path.is_file():
                raise DatasetError(f"{path}: episode file is missing ({describe_entry(entry)})")
            if verify_checksums and sha256_file(path) != entry["sha256"]:
                raise DatasetError(
                    f"{path}: sha256 does not match the manifest, the file was changed or "
                    f"damaged ({describe_entry(entry)})"
                )
            with EpisodeReader(path, describe_entry(entry)) as reader:
                if reader.length != entry["length"]:
                    raise DatasetError(
                        f"{path}: {reader.length} steps but the manifest says {entry['length']}"
                    )
                action = reader.array("joint_target")
                torque = reader.array("external_torque")
                self._check_dims(action, torque, path)
                self.actions.append(self.stats.normalize_action(action).astype(np.float32))
                self.torques.append(self.stats.normalize_torque(torque).astype(np.float32))
                self.joint_positions.append(self.stats.normalize_action(
                    reader.array("joint_position")).astype(np.float32))
                self.torque_changes.append(
                    (torque_change(torque) / self.stats.torque_std).astype(np.float32))
                if self.frames is not None:
                    frames = [reader.frame(t) for t in range(reader.length)]
                    self.frames.append(np.stack([resize_image(f, self.image_size) for f in frames]))
        lengths = np.array([len(a) for a in self.actions])
        self._starts = np.concatenate([[0], np.cumsum(lengths)])  # sample index of each episode
        self._readers: dict[int, EpisodeReader] = {}
        self._reader_pid = os.getpid()

    def _check_dims(self, action: np.ndarray, torque: np.ndarray, path: Path) -> None:
        if action.shape[1] != self.stats.action_mean.shape[0]:
            raise DatasetError(f"{path}: action dim {action.shape[1]} but stats have "
                               f"{self.stats.action_mean.shape[0]}")
        if torque.shape[1] != self.stats.torque_mean.shape[0]:
            raise DatasetError(f"{path}: torque dim {torque.shape[1]} but stats have "
                               f"{self.stats.torque_mean.shape[0]}")

    def episode_path(self, episode: int) -> Path:
        """The file of episode ``episode`` (its number within the split)."""
        return self._entry_dirs[episode] / self.entries[episode]["file"]

    def __len__(self) -> int:
        return int(self._starts[-1])

    def locate(self, index: int) -> tuple[int, int]:
        """Sample index -> (episode number within the split, step t)."""
        if not 0 <= index < len(self):
            raise IndexError(f"sample {index} outside 0..{len(self) - 1}")
        episode = int(np.searchsorted(self._starts, index, side="right") - 1)
        return episode, int(index - self._starts[episode])

    def _reader(self, episode: int) -> EpisodeReader:
        # A forked worker must not share the parent's file offsets: reopen in each process.
        if self._reader_pid != os.getpid():
            self._readers, self._reader_pid = {}, os.getpid()
        reader = self._readers.get(episode)
        if reader is None:
            entry = self.entries[episode]
            reader = EpisodeReader(self.episode_path(episode), describe_entry(entry))
            self._readers[episode] = reader
        return reader

    def image(self, episode: int, t: int) -> np.ndarray:
        """(S, S, 3) uint8, resized to the model's size, before augmentation."""
        if self.frames is not None:
            return self.frames[episode][t]
        return resize_image(self._reader(episode).frame(t), self.image_size)

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, torch.Tensor]:
        """``key``: a sample index, or ``(index, draw)`` from :class:`ShuffledStreamSampler`,
        whose draw number seeds this sample's augmentation (a resumed run replays it)."""
        index, draw = (key, None) if isinstance(key, int | np.integer) else key
        episode, t = self.locate(int(index))
        generator = None
        if draw is not None and self.augment.enabled:
            generator = torch.Generator().manual_seed(mixed_seed(self.augment_seed, draw))
        image = augment_image(self.image(episode, t), self.augment, generator)
        actions = self.actions[episode]
        steps = np.arange(t, t + self.chunk_size)
        is_pad = steps >= len(actions)
        chunk = actions[np.minimum(steps, len(actions) - 1)]  # pad: repeat the last action
        return {
            "image": torch.from_numpy(np.ascontiguousarray(image_to_chw_float(image))),
            "external_torque": torch.from_numpy(self.torques[episode][t].copy()),
            "action": torch.from_numpy(chunk),
            "action_is_pad": torch.from_numpy(is_pad),
            # measured q_t, z-scored like the actions (model.joint_position_token reads it)
            "joint_position": torch.from_numpy(self.joint_positions[episode][t].copy()),
            # tau_ext minus its 1 s causal baseline over the episode so far, / the torque std
            # (model.torque_change_token reads it; pact.control.torque_change)
            "torque_change": torch.from_numpy(self.torque_changes[episode][t].copy()),
        }

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_readers"] = {}  # open files do not travel to spawned workers
        return state

    def close(self) -> None:
        for reader in self._readers.values():
            reader.close()
        self._readers = {}


def _select(cfg: DictConfig, key: str, default: Any = None, required: bool = True) -> Any:
    value = OmegaConf.select(cfg, key, default=default)
    if value is None and required:
        raise DatasetError(f"config key {key!r} is required to build the data module")
    return value


def aggregate_store_dirs(cfg: DictConfig) -> list[Path]:
    """The stores ``data.aggregate`` names, found as ``data.name``'s is (``store_dir_of``:
    under paths.data_dir, with the harness suffix)."""
    from pact.common.layout import harness_suffix

    names = list(_select(cfg, "data.aggregate", default=[], required=False) or [])
    return [store_dir_of(cfg).parent / f"{name}{harness_suffix(cfg)}" for name in names]


class EpisodeDataModule(pl.LightningDataModule):
    """Train/val loaders of the store ``${paths.data_dir}/<data.name>`` (and of the stores
    ``data.aggregate`` names beside it, normalised with this one's stats).

    Reads cfg.data (name, augment, cache_in_ram, verify_checksums), cfg.model.image_size,
    cfg.model.chunk_size (k + 1), cfg.trainer.batch_size and cfg.trainer.num_workers (default 0),
    cfg.seed, cfg.paths. ``.stats`` (the training split's NormStats) is available right after
    construction, so a model can be built with it before ``setup``.

    The training loader is an endless :class:`ShuffledStreamSampler` stream: it has no epochs
    (training counts optimiser steps) and, when Lightning resumes a checkpoint, it starts at the
    draw the checkpointed step had reached, so a resumed run reads the same batches and crops as
    an uninterrupted one. Under DDP each process reads its own block of every global batch; the
    Trainer must not swap in a DistributedSampler (``use_distributed_sampler=False``).
    """

    def __init__(self, cfg: DictConfig):
        super().__init__()
        self.store_dir = store_dir_of(cfg)
        self.image_size = int(_select(cfg, "model.image_size"))
        self.chunk_size = int(_select(cfg, "model.chunk_size"))
        self.batch_size = int(_select(cfg, "trainer.batch_size"))
        self.num_workers = int(_select(cfg, "trainer.num_workers", default=0))
        augment_cfg = _select(cfg, "data.augment", required=False)
        if augment_cfg is not None:
            augment_cfg = OmegaConf.to_container(augment_cfg, resolve=True)
        try:
            self.augment = AugmentConfig.from_mapping(augment_cfg)
        except (TypeError, ValueError) as err:
            raise DatasetError(str(err)) from None
        self.cache_in_ram = bool(_select(cfg, "data.cache_in_ram", default=False, required=False))
        self.verify_checksums = bool(
            _select(cfg, "data.verify_checksums", default=True, required=False)
        )
        self.extra_store_dirs = aggregate_store_dirs(cfg)
        for store in (self.store_dir, *self.extra_store_dirs):
            read_complete_manifest(store)  # fail early, naming the file, if unusable
        self.stats = load_store_stats(self.store_dir)
        self.seed = int(_select(cfg, "seed", default=0, required=False))
        self.train_set: EpisodeDataset | None = None
        self.val_set: EpisodeDataset | None = None

    def _dataset(self, split: str) -> EpisodeDataset:
        return EpisodeDataset(
            self.store_dir,
            split,
            self.chunk_size,
            self.image_size,
            augment=self.augment if split == "train" else None,
            stats=self.stats,
            cache_in_ram=self.cache_in_ram,
            verify_checksums=self.verify_checksums,
            augment_seed=self.seed,
            extra_store_dirs=self.extra_store_dirs,
        )

    def setup(self, stage: str | None = None) -> None:
        if self.train_set is None and stage in (None, "fit"):
            self.train_set = self._dataset("train")
        if self.val_set is None and stage in (None, "fit", "validate"):
            self.val_set = self._dataset("val")

    def _loader(self, dataset: EpisodeDataset, sampler: ShuffledStreamSampler | None = None
                ) -> DataLoader:
        return DataLoader(
            dataset,
            batch_size=self.batch_size,
            sampler=sampler,
            shuffle=False,
            num_workers=self.num_workers,
            persistent_workers=self.num_workers > 0,
        )

    def train_sampler(self) -> ShuffledStreamSampler:
        """The stream, started where the attached trainer's (possibly restored) step is."""
        self.setup("fit")
        trainer = self.trainer
        step, rank, world_size = ((trainer.global_step, trainer.global_rank, trainer.world_size)
                                  if trainer is not None else (0, 0, 1))
        return ShuffledStreamSampler(len(self.train_set), self.seed, self.batch_size,
                                     start_step=step, rank=rank, world_size=world_size)

    def train_dataloader(self) -> DataLoader:
        # Lightning calls this after restoring a checkpoint's loop state, so global_step is the
        # resumed step here.
        return self._loader(self.train_set, self.train_sampler())

    def val_dataloader(self) -> DataLoader:
        self.setup("validate")
        return self._loader(self.val_set)
