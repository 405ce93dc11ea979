"""The typed config sections of the stages: paths, logger, eval, data, trainer, calibrate, report
and pipeline (bench: ``pact.config.bench``). Plain dataclasses (no Hydra); ``pact.config.registry``
assembles them with the model (``pact/model/config.py``) and controller
(``pact/control/config.py``) sections into the root schema and registers it in Hydra's
ConfigStore.

These dataclasses are the defaults: a ``conf/<group>/*.yaml`` file only selects or overrides. A
misspelt key or a wrong type fails while composing (Hydra names the key); a bad value fails in
``pact.config.registry.validate_config``, which builds each section (``__post_init__``) before a
stage starts. Paper values come from ``pact.common.paper``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from pact.common import paper
from pact.config.evaluation import EvalConfig  # noqa: F401  (re-exported: one place per section)
from pact.control.profiles import TABLE_I

LOGGER_KINDS = ("wandb", "csv", "none")
SCHEDULERS = ("cosine", "constant")
# trainer.attention_kernel: torch's kernels, or pact/model/attention.py's (issue 31); auto: explicit
# where trainer.precision resolves to bf16-mixed on a CPU (pact/training/precision.py).
ATTENTION_KERNELS = ("auto", "fused", "explicit")


def _fail(key: str, value: object, rule: str) -> None:
    raise ValueError(f"{key}={value!r}: {rule}")


def _at_least(section: str, obj: object, minimum: int, *keys: str) -> None:
    for key in keys:
        value = getattr(obj, key)  # None (off) or an unresolved "${...}" default: no check
        if isinstance(value, (int, float)) and value < minimum:
            _fail(f"{section}.{key}", value, f"must be >= {minimum}")


@dataclass
class PathsConfig:
    """Where every stage's artefacts live (relative paths: from the launch directory).

    Args:
        output_dir: root of all outputs; two runs with different output dirs never meet.
        data_dir: demonstration stores, one folder per data.name.
        runs_dir: training, calibration and evaluation runs, one folder per preset.
        report_dir: reports, one folder per preset.
    """

    output_dir: str = "outputs"
    data_dir: str = "${paths.output_dir}/data"
    runs_dir: str = "${paths.output_dir}/runs"
    report_dir: str = "${paths.output_dir}/report"


@dataclass
class LoggerConfig:
    """Experiment logging (training curves, the report's tables and figures).

    Args:
        kind: wandb | csv | none.
        project: wandb project name.
        mode: wandb mode; offline never waits on the network (`wandb sync` later).
        dir: the report's and sweeps' logs (training's: <run dir>/wandb, pact.common.loggers).
        tags: extra wandb tags.
    """

    kind: str = "none"
    project: str = "pact"
    mode: str = "offline"
    dir: str = "${paths.output_dir}/logs"
    tags: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.kind not in LOGGER_KINDS:
            _fail("logger.kind", self.kind, f"expected one of {LOGGER_KINDS}")


@dataclass
class DataAugmentConfig:
    """Training-split image augmentation: FACTR's mild random resized crop and Gaussian blur.

    Args:
        enabled: augment the training split (validation and inference never are).
        crop_scale: area fraction range of the random resized crop.
        crop_ratio: aspect ratio (width / height) range of the crop.
        blur_prob: probability of a Gaussian blur per sample.
        blur_sigma: Gaussian blur sigma range (pixels at model resolution).
    """

    enabled: bool = True
    crop_scale: list[float] = field(default_factory=lambda: [0.9, 1.0])
    crop_ratio: list[float] = field(default_factory=lambda: [0.95, 1.05])
    blur_prob: float = 0.5
    blur_sigma: list[float] = field(default_factory=lambda: [0.1, 1.0])

    def __post_init__(self) -> None:
        for key in ("crop_scale", "crop_ratio", "blur_sigma"):
            value = list(getattr(self, key))
            if len(value) != 2 or not 0 < value[0] <= value[1]:
                _fail(f"data.augment.{key}", value, "need [low, high] with 0 < low <= high")
        if self.crop_scale[1] > 1:
            _fail("data.augment.crop_scale", list(self.crop_scale), "at most 1")
        if not 0.0 <= self.blur_prob <= 1.0:
            _fail("data.augment.blur_prob", self.blur_prob, "must lie in [0, 1]")


@dataclass
class DaggerConfig:
    """DAgger relabelling (pact.experiment.dagger): a trained policy drives, the scripted expert
    labels.

    Args:
        policy: an exported policy directory, or ``auto`` (the preset's trained policy under
            paths.runs_dir); set, ``pact.collect`` records policy rollouts at the plan's fixed
            profiles with the expert's targets as labels (null: the expert demonstrates, the
            paper's collection).
        round: the DAgger round; each draws its own partners (trial seeds).
        follow_measured: re-anchor the expert's plan to the measured state each step (IK from
            the measured q, travel kept near the pad's; sim.expert). false: the expert's own
            plan, whose labels sat 5-15 cm from the visited states in transport (issue 15).
    """

    policy: str | None = None
    round: int = 1
    follow_measured: bool = True

    def __post_init__(self) -> None:
        if self.round < 1:
            _fail("data.dagger.round", self.round, "must be >= 1")


@dataclass
class DataConfig:
    """The demonstration store: what `python -m pact.collect` records and training reads.
    The collection keys (controller .. png_compression), with sim, human and seed, form the store's
    config hash; the gains of each stiffness profile come from pact.control.profiles (Table I).

    Args:
        name: store directory name under paths.data_dir (presets: smoke | small | paper).
        controller: who records the demonstrations (the scripted expert).
        directions: transport directions recorded (paper: right, forward, left, backward).
        stiffness_profiles: Table I profiles recorded (paper: low, high).
        trials_per_condition: demonstrations per (stiffness, direction) (paper: 15, 120 in all).
        val_fraction: validation share, stratified (paper: 20 of 120).
        store_image_size: square side images are stored at (pixels; paper: 224; null: camera
            size); the default, model.image_size, gives training the pixels inference sees.
        image_codec: png (lossless) | jpeg (about 3x smaller, lossy).
        jpeg_quality: JPEG quality 0..100.
        png_compression: PNG compression 0..9 (speed / size only, same pixels).
        max_reseeds: extra attempts with new seeds when the expert fails a trial.
        num_workers: parallel trial processes (0 or 1: serial); results identical to serial.
        repair: move damaged or unknown episode files aside and re-collect them.
        progress: show a progress bar.
        cache_in_ram: decode every frame once at start (small stores, fast CPU training).
        verify_checksums: check every episode's sha256 against the manifest when a split opens.
        augment: training-split augmentation (DataAugmentConfig).
        dagger: record DAgger rollouts instead of demonstrations (DaggerConfig; off by default).
        aggregate: names of further stores under paths.data_dir (e.g. DAgger rounds) whose
            train and val episodes join this store's in training; this store's stats.json
            normalises all of them.
    """

    name: str = "default"
    controller: str = "expert"
    directions: list[str] = field(default_factory=lambda: list(paper.DIRECTIONS))
    stiffness_profiles: list[str] = field(default_factory=lambda: list(paper.STIFFNESS_PROFILES))
    trials_per_condition: int = paper.TRIALS_PER_CONDITION
    val_fraction: float = paper.VAL_TRIALS / paper.DEMONSTRATIONS
    store_image_size: int | None = "${oc.select:model.image_size,224}"  # type: ignore[assignment]
    image_codec: str = "png"
    jpeg_quality: int = 95
    png_compression: int = 3
    max_reseeds: int = 5
    num_workers: int = 1
    repair: bool = False
    progress: bool = True
    cache_in_ram: bool = False
    verify_checksums: bool = True
    augment: DataAugmentConfig = field(default_factory=DataAugmentConfig)
    dagger: DaggerConfig = field(default_factory=DaggerConfig)
    aggregate: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        unknown = [p for p in self.stiffness_profiles if p not in TABLE_I]
        if not self.stiffness_profiles or unknown:
            _fail("data.stiffness_profiles", list(self.stiffness_profiles),
                  f"expected a non-empty list of Table I's {sorted(TABLE_I)}")
        if not self.directions:
            _fail("data.directions", list(self.directions), "expected a non-empty list")
        if self.name in self.aggregate or len(set(self.aggregate)) != len(self.aggregate):
            _fail("data.aggregate", list(self.aggregate),
                  f"must name other stores than data.name={self.name!r}, each once")
        if not 0.0 < self.val_fraction < 1.0:
            _fail("data.val_fraction", self.val_fraction, "must lie strictly between 0 and 1")
        _at_least("data", self, 1, "trials_per_condition", "store_image_size")
        _at_least("data", self, 0, "max_reseeds", "num_workers")  # 0 or 1: serial
        if not 0 <= self.jpeg_quality <= 100:
            _fail("data.jpeg_quality", self.jpeg_quality, "expected 0..100")
        if not 0 <= self.png_compression <= 9:
            _fail("data.png_compression", self.png_compression, "expected 0..9")


@dataclass
class TrainerConfig:
    """Optimisation and the Lightning Trainer (FACTR's hyper-parameters, which the paper adopts).

    Args:
        max_steps: optimiser steps (paper size: 20000).
        batch_size: samples per step (paper size: 128).
        lr: AdamW learning rate (paper: 3e-4).
        weight_decay: AdamW weight decay (paper: 0.05).
        warmup_steps: linear LR warm-up steps, clipped to max_steps // 10 (paper: 250).
        scheduler: cosine (decay to 0 after warm-up) | constant.
        kl_warmup_steps: CVAE KL weight ramps 0 -> beta over these steps, clipped to
            max_steps // 5 (0: off; not in the paper).
        precision: Lightning precision, or auto (the default, pact/training/precision.py):
            bf16-mixed on a CPU with native bf16 (avx512_bf16 or AMX) and on a GPU that computes
            bf16, 32-true elsewhere; the run records and hashes the resolved value. 32-true is
            the paper's.
        attention_kernel: how training steps compute attention and dropout: auto (the default:
            explicit where precision resolves to bf16-mixed on a CPU, else fused) | fused
            (torch's nn.MultiheadAttention / SDPA and nn.Dropout, the paper's) | explicit
            (attention as matmuls, dropout masks from a uniform draw, pact/model/attention.py;
            evaluation and export unchanged). In the deviations table.
        accelerator: Lightning accelerator (auto: a GPU where present, else the CPU).
        devices: Lightning devices (auto, a count or a list of ids).
        strategy: Lightning strategy (auto: DDP across several GPUs / nodes).
        num_nodes: nodes of a multi-node run.
        val_check_interval: optimiser steps between validations (null: at the end only).
        limit_val_batches: validation batches per check (null: the whole validation split).
        log_every_n_steps: steps between logged training metrics.
        gradient_clip_val: gradient norm clip (null: off).
        num_workers: DataLoader worker processes.
        checkpoint_every_n_steps: steps between checkpoints (null or 0: no step checkpoints).
        plot_samples: sampled-chunk figure at each validation (logger and run_dir/plots).
        progress_bar: show Lightning's progress bar.
        deterministic: Lightning's deterministic algorithms flag.
        init_from: an exported policy directory whose weights start the training (fine-tuning;
            null: a fresh initialisation, the paper's). The model config and stats must be the
            same; the optimiser, LR schedule and curriculum start afresh, and the KL warm-up is
            skipped (prior and posterior are already trained together). Issue 15's DAgger round in
            ``preset=small`` fine-tunes the first policy on the aggregate (pact.pipeline).
    """

    max_steps: int = paper.MAX_STEPS
    batch_size: int = paper.BATCH_SIZE
    lr: float = paper.LR
    weight_decay: float = paper.WEIGHT_DECAY
    warmup_steps: int = paper.WARMUP_STEPS
    scheduler: str = "cosine"
    kl_warmup_steps: int = 1000
    precision: str = "auto"
    attention_kernel: str = "auto"
    accelerator: str = "auto"
    devices: Any = "auto"
    strategy: str = "auto"
    num_nodes: int = 1
    val_check_interval: int | None = 1000
    limit_val_batches: int | float | None = None
    log_every_n_steps: int = 10
    gradient_clip_val: float | None = None
    num_workers: int = 2
    checkpoint_every_n_steps: int | None = 2000
    plot_samples: bool = True
    progress_bar: bool = True
    deterministic: bool = False
    init_from: str | None = None

    def __post_init__(self) -> None:
        _at_least("trainer", self, 1, "max_steps", "batch_size", "num_nodes",
                  "log_every_n_steps", "val_check_interval")
        _at_least("trainer", self, 0, "warmup_steps", "kl_warmup_steps", "num_workers",
                  "checkpoint_every_n_steps")
        if not self.lr > 0:
            _fail("trainer.lr", self.lr, "must be > 0")
        if self.weight_decay < 0:
            _fail("trainer.weight_decay", self.weight_decay, "must be >= 0")
        if self.scheduler not in SCHEDULERS:
            _fail("trainer.scheduler", self.scheduler, f"expected one of {SCHEDULERS}")
        if self.attention_kernel not in ATTENTION_KERNELS:
            _fail("trainer.attention_kernel", self.attention_kernel,
                  f"expected one of {ATTENTION_KERNELS}")


@dataclass
class CalibrateConfig:
    """sigma_min / sigma_max from the smoothed signal on validation episodes or closed-loop trials.

    Args:
        mode: offline (the paper's: replay validation demonstrations) | closed_loop (the
            policy's own harness trials at fixed medium gains;
            pact/experiment/closed_loop_calibration.py).
        num_episodes: validation episodes replayed, or closed-loop trials run (paper: 10).
        min_margin: fraction subtracted from the mean of per-episode minima (paper: 0.10).
        max_margin: fraction subtracted from the mean of per-episode maxima (paper: 0.40).
        seed_offset: closed_loop: trial i meets partner seed seed_offset + 1000 seed + i, checked
            disjoint from the demonstrations' and the evaluation's seeds.
    """

    mode: str = "offline"
    num_episodes: int = paper.CALIBRATION_EPISODES
    min_margin: float = paper.CALIBRATION_MIN_MARGIN
    max_margin: float = paper.CALIBRATION_MAX_MARGIN
    seed_offset: int = 900_000

    def __post_init__(self) -> None:
        if self.mode not in ("offline", "closed_loop"):
            _fail("calibrate.mode", self.mode, "must be offline or closed_loop")
        _at_least("calibrate", self, 1, "num_episodes")
        for key in ("min_margin", "max_margin"):
            if not 0.0 <= getattr(self, key) < 1.0:
                _fail(f"calibrate.{key}", getattr(self, key), "must be in [0, 1)")


@dataclass
class ReportConfig:
    """The report stage's options.

    Args:
        sweep: a multirun directory to aggregate instead of the pipeline's outputs (null: none).
        reference: the sweep's condition (+exp) every run is paired against (McNemar).
        paired_with: another sweep directory of the same jobs (a variant: another setting of the
            same populations and conditions); each run is also paired with its namesake there
            (null: none).
        video: render one video per condition and direction.
        video_stride: every n-th 30 Hz step goes into the video.
        video_height: video frame height (pixels).
        latent_stride: every n-th step of the latent-variance figure.
        latent_max_episodes: validation episodes in the latent-variance figure (null: all).
        chunk_episode: the validation episode file of the sampled-chunk figure (null: the first).
        chunk_every: steps between the sampled-chunk figure's inference points.
        chunk_samples: chunks sampled per point (paper: M = 10).
    """

    sweep: str | None = None
    reference: str = "proposed_closed_loop"
    paired_with: str | None = None
    video: bool = True
    video_stride: int = 1
    video_height: int = 240
    latent_stride: int = 1
    latent_max_episodes: int | None = None
    chunk_episode: str | None = None
    chunk_every: int = 25
    chunk_samples: int = paper.NUM_SAMPLES

    def __post_init__(self) -> None:
        _at_least("report", self, 1, "video_stride", "video_height", "latent_stride",
                  "latent_max_episodes", "chunk_every", "chunk_samples")
