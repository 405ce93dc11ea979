"""``python -m pact.train +exp=proposed|factr|ensemble``: train a policy and export it.

The run lives in ``runs/<preset>/train_<proposed|factr>/`` (Lightning checkpoints, logs, plots);
the exported policy in its ``policy/`` sub-directory, which inference loads without Lightning.
The last line printed is ``policy: <path>``. ``+exp=ensemble`` trains N deterministic members
(``ensemble.members``; member 0 is the FACTR run) and writes ``train_ensemble/policy``.

Resuming: ``ckpt_path=<file>`` resumes that checkpoint exactly; otherwise a run whose
``checkpoints/last.ckpt`` was written under the same config hash resumes from it (an interrupted
run picks up where it stopped), and a run whose exported policy records the same hash is skipped.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from omegaconf import DictConfig

from pact.common.errors import PactError
from pact.common.layout import (
    CHECKPOINTS_DIRNAME,
    ENSEMBLE_RUN,
    POLICY_DIRNAME,
    TRAIN_RECORD_NAME,
    ensemble_enabled,
    exported_policy,
    multirun_job_dir,
    policy_fingerprint,
    resolve_policy_path,
    runs_dir,
    train_dir,
)
from pact.common.loggers import lightning_logger
from pact.common.utils import atomic_write_json, config_hash, git_commit, read_json, to_container
from pact.training.precision import resolved_trainer

log = logging.getLogger(__name__)
TRAIN_INFO = TRAIN_RECORD_NAME


def run_dir_of(cfg: DictConfig) -> Path:
    """A sweep job (``-m``) trains in its own Hydra directory; a single run in the layout's."""
    return multirun_job_dir() or train_dir(cfg)


def train_hash(cfg: DictConfig, dataset_hash: str) -> str:
    """What decides the trained weights: model, optimisation, the data and the seed."""
    trainer = {k: v for k, v in resolved_trainer(to_container(cfg.trainer)).items()
               if k not in ("progress_bar", "num_workers", "checkpoint_every_n_steps",
                            "accelerator", "devices", "strategy", "num_nodes")}
    if trainer.get("init_from"):  # the starting weights, by what trained them (or their path)
        trainer["init_from"] = policy_fingerprint(_init_policy_dir(cfg))
    else:  # a fresh start hashes as before the option existed: existing runs stay up to date
        trainer.pop("init_from", None)
    if trainer.get("attention_kernel") == "fused":  # likewise the default kernel (issue 31)
        trainer.pop("attention_kernel")
    return config_hash(cfg.model, trainer, cfg.data.augment, dataset_hash, int(cfg.seed))


def _init_policy_dir(cfg: DictConfig) -> Path:
    return exported_policy(str(cfg.trainer.init_from), "trainer.init_from")


def initialise_from(module, cfg: DictConfig) -> None:
    """Copy the weights of ``trainer.init_from`` into ``module.net`` (fine-tuning).

    The policy must have this run's model config and normalisation statistics: weights trained
    on other units or another architecture would be a silent restart, not a fine-tune.
    """
    from dataclasses import asdict

    from pact.model import load_policy

    path = _init_policy_dir(cfg)
    try:
        policy = load_policy(path)
    except (OSError, ValueError) as err:
        raise PactError(f"trainer.init_from={path}: {err}") from None
    theirs, ours = asdict(policy.config), asdict(module.net.config)
    if theirs != ours:
        keys = sorted(k for k in ours if theirs.get(k) != ours[k])
        raise PactError(f"trainer.init_from={path}: its model config differs from this run's "
                        f"in {keys}")
    if policy.stats.to_dict() != module.stats.to_dict():
        raise PactError(f"trainer.init_from={path}: its stats.json differs from this run's "
                        "store's (the weights would read other units)")
    module.net.load_state_dict(policy.net.state_dict())


def _dataset_hash(cfg: DictConfig) -> str:
    """The store's collection hash; with ``data.aggregate``, every store's, in order."""
    from pact.data import store_dir_of
    from pact.data.datamodule import aggregate_store_dirs, read_complete_manifest

    hashes = [str(read_complete_manifest(store)["config_hash"])
              for store in (store_dir_of(cfg), *aggregate_store_dirs(cfg))]
    return hashes[0] if len(hashes) == 1 else "+".join(hashes)


def up_to_date(cfg: DictConfig, run_dir: Path | None = None) -> bool:
    """The exported policy was trained under this config and dataset."""
    if ensemble_enabled(cfg) and run_dir is None:
        return all(up_to_date(member, directory) for member, directory in _members(cfg))
    info_path = (run_dir or run_dir_of(cfg)) / POLICY_DIRNAME / TRAIN_INFO
    if not info_path.is_file():
        return False
    try:
        digest = train_hash(cfg, _dataset_hash(cfg))
    except PactError:
        return False
    return read_json(info_path, "training record").get("config_hash") == digest


def _members(cfg: DictConfig) -> list[tuple[DictConfig, Path | None]]:
    """+exp=ensemble: (config, run dir) of each member; member i has seed + i, member 0 is the
    FACTR run itself (run dir None: the layout's train_factr, reused when up to date)."""
    from omegaconf import open_dict

    members = []
    for i in range(int(cfg.ensemble.members)):
        member = cfg.copy()
        with open_dict(member):
            member.seed = int(cfg.seed) + i
            member.ensemble.enabled = False
            member.exp_name = "factr"
        members.append((member, None if i == 0 else
                        runs_dir(cfg) / ENSEMBLE_RUN / f"member_{i}"))
    return members


def train_ensemble(cfg: DictConfig) -> Path:
    """Train (or reuse) every member, then write the ensemble's policy directory."""
    from pact.model.ensemble import save_ensemble

    if cfg.model.kind != "deterministic":
        raise PactError(f"ensemble.enabled needs model=deterministic members, got "
                        f"model.kind={cfg.model.kind}")
    members = _members(cfg)
    paths = [run(member, run_dir) for member, run_dir in members]
    out = save_ensemble(resolve_policy_path(cfg, reading=False), paths,
                        [int(m.seed) for m, _ in members])
    print(f"policy: {out}")
    return out


def run(cfg: DictConfig, run_dir: Path | None = None) -> Path:
    import lightning.pytorch as pl

    from pact.data.datamodule import EpisodeDataModule
    from pact.training import build_module, build_trainer, export_policy

    if ensemble_enabled(cfg):
        return train_ensemble(cfg)
    run_dir = run_dir or run_dir_of(cfg)
    policy_path = run_dir / POLICY_DIRNAME
    if up_to_date(cfg, run_dir):
        print("training up to date")
        print(f"policy: {policy_path}")
        return policy_path
    digest = train_hash(cfg, _dataset_hash(cfg))
    info_path = policy_path / TRAIN_INFO

    pl.seed_everything(int(cfg.seed), workers=True, verbose=False)
    datamodule = EpisodeDataModule(cfg)
    trainer_cfg = resolved_trainer(to_container(cfg.trainer))  # auto precision resolved
    print(f"training at precision {trainer_cfg['precision']}, attention "
          f"{trainer_cfg['attention_kernel']}", flush=True)
    try:
        module = build_module(to_container(cfg.model), trainer_cfg, datamodule.stats,
                              seed=int(cfg.seed))
        trainer = build_trainer(trainer_cfg, run_dir,
                                logger=lightning_logger(cfg, f"train_{cfg.exp_name}", run_dir))
    except ValueError as err:
        raise PactError(str(err)) from None
    if cfg.trainer.get("init_from"):
        initialise_from(module, cfg)

    ckpt_path = _resume_checkpoint(cfg, run_dir, digest)
    commit = git_commit()  # the code that trains, read before the long fit
    atomic_write_json(run_dir / "run.json", {"config_hash": digest, "commit": commit,
                                             "config": {**to_container(cfg),
                                                        "trainer": trainer_cfg}})
    start = time.perf_counter()
    trainer.fit(module, datamodule=datamodule, ckpt_path=ckpt_path)
    wall = time.perf_counter() - start
    if trainer.interrupted:
        raise PactError(f"training was interrupted; re-run to resume from {run_dir}/checkpoints")

    steps = int(trainer.global_step)
    if not trainer.is_global_zero:  # DDP (trainer.devices=N): rank 0 alone writes the policy
        return policy_path
    export_policy(module, policy_path)
    batch = int(cfg.trainer.batch_size) * trainer.world_size  # the global batch
    atomic_write_json(info_path, {
        "config_hash": digest, "commit": commit, "exp_name": cfg.exp_name,
        "model_kind": cfg.model.kind, "steps": steps, "wall_s": wall,
        "seconds_per_step": wall / max(steps, 1), "samples_per_s": steps * batch / max(wall, 1e-9),
        "world_size": trainer.world_size, "resumed_from": ckpt_path,
    })
    print(f"trained {steps} steps in {wall:.0f} s ({wall / max(steps, 1):.2f} s/step)")
    print(f"policy: {policy_path}")
    return policy_path


def _readable_checkpoint(path: Path) -> str | None:
    """Why ``path`` cannot be resumed from (None if it can): weights-only load, no pickle code."""
    import torch

    try:
        torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # truncated zip, tampered pickle, anything torch refuses
        return f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"
    return None


def _resume_checkpoint(cfg: DictConfig, run_dir: Path, digest: str) -> str | None:
    """``ckpt_path=`` (must be readable), else this run's newest readable checkpoint, else None.

    Every checkpoint is opened with ``weights_only=True`` first, so a file carrying pickled code
    is refused before Lightning touches it; a checkpoint a kill left half-written is skipped.
    """
    explicit = cfg.get("ckpt_path")
    if explicit:
        path = Path(str(explicit)).expanduser().resolve()
        if not path.is_file():
            raise PactError(f"ckpt_path={explicit}: no such checkpoint file")
        problem = _readable_checkpoint(path)
        if problem:
            raise PactError(f"checkpoint {path} cannot be loaded (weights only): {problem}")
        return str(path)
    record = run_dir / "run.json"
    checkpoints = run_dir / CHECKPOINTS_DIRNAME
    if not (record.is_file() and checkpoints.is_dir()):
        return None
    if read_json(record, "training run record").get("config_hash") != digest:
        log.warning("%s holds checkpoints of another config; starting afresh", checkpoints)
        for old in checkpoints.glob("*.ckpt"):
            old.unlink()
        return None
    candidates = sorted(checkpoints.glob("*.ckpt"), key=lambda p: p.stat().st_mtime, reverse=True)
    for path in candidates:
        problem = _readable_checkpoint(path)
        if problem is None:
            log.info("resuming from %s", path)
            return str(path)
        log.warning("skipping unreadable checkpoint %s (%s)", path, problem)
    return None
