"""Where each stage's artefacts live (docs/architecture.md, "Artefact layout").

One function per directory and one constant per file name, so every stage and the report agree
on paths without passing them around. Everything sits under ``paths.output_dir``. No imports
beyond the standard library at module level: the data and model layers read the names too.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from omegaconf import DictConfig

# ---- file names, by the stage that writes them ---------------------------------------------
# collect: ${paths.data_dir}/<data.name>/
MANIFEST_NAME = "manifest.json"  # the store's index: plan, episodes and their sha256
STATS_NAME = "stats.json"  # normalisation statistics (also in an exported policy)
TIMINGS_NAME = "timings.json"  # wall-clock times, kept out of the hashed files
# train: <runs>/train_<kind>/ and its exported policy/
POLICY_DIRNAME = "policy"
CHECKPOINTS_DIRNAME = "checkpoints"
LAST_CHECKPOINT_NAME = "last.ckpt"
WEIGHTS_NAME = "model.safetensors"  # the exported PolicyNet state dict
CONFIG_NAME = "config.json"  # the exported policy's model config
TRAIN_RECORD_NAME = "train.json"  # training record beside the exported policy (config hash)
# calibrate: policy/
CALIBRATION_NAME = "calibration.json"  # the paper's: action deviation, offline validation trials


def calibration_name(signal: str = "action_deviation", mode: str = "offline") -> str:
    """The thresholds file of one signal (controller.signal) and calibrate.mode, beside the
    policy: the paper's pair keeps calibration.json, every other pair has its own file, so
    Proposed with offline and with closed-loop thresholds, and the force heuristic, coexist."""
    if (signal, mode) == ("action_deviation", "offline"):
        return CALIBRATION_NAME
    return f"calibration_{signal}_{mode}.json"
# eval: <runs>/eval_<exp>/
RESULTS_NAME = "results.json"
RESULTS_MD_NAME = "results.md"
TRACES_DIRNAME = "traces"
TRIALS_DIRNAME = "trials"
# report and bench
REPORT_MD_NAME = "report.md"
REPORT_JSON_NAME = "report.json"
SWEEP_MD_NAME = "sweep.md"
SWEEP_JSON_NAME = "sweep.json"
BENCH_NAME = "bench.json"
MECHANISM_NAME = "mechanism.json"  # the mechanism gate's rows and premise checks
MECHANISM_MD_NAME = "mechanism.md"
MECHANISM_PLOT_NAME = "mechanism.png"


def trace_name(index: int) -> str:
    """An eval trial's per-step trace, relative to the eval run: ``traces/trial_NNN.npz``."""
    return f"{TRACES_DIRNAME}/trial_{index:03d}.npz"


def trial_name(index: int) -> str:
    """An eval trial's record, relative to the eval run: ``trials/trial_NNN.json``."""
    return f"{TRIALS_DIRNAME}/trial_{index:03d}.json"


# The policy kind decides the training run: Proposed and Ablation share the CVAE.
TRAIN_RUN_OF_MODEL_KIND = {"cvae": "train_proposed", "deterministic": "train_factr"}
ENSEMBLE_RUN = "train_ensemble"  # +exp=ensemble: member_<i>/ (i >= 1) and the ensemble's policy/
MODEL_KIND_OF_EXP = {"proposed": "cvae", "ablation": "cvae", "factr": "deterministic"}


def multirun_job_dir() -> Path | None:
    """The Hydra job directory when running inside a multirun sweep (``-m``), else None.

    Sweep jobs must not share the preset's single-run directories, so each writes into its own.
    """
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        hydra_cfg = HydraConfig.get()
    except (ImportError, ValueError):  # not running under a Hydra app
        return None
    if hydra_cfg.mode == RunMode.MULTIRUN:
        return Path(hydra_cfg.runtime.output_dir)
    return None


DEFAULT_HARNESS = "v4"  # conf/config.yaml's `harness`; its artefacts carry no suffix


def harness_suffix(cfg) -> str:
    """'' for the default harness, '_<harness_name>' for any other (v1's runs: ``small_v1``)."""
    harness = str(cfg.get("harness_name", DEFAULT_HARNESS)) if hasattr(cfg, "get") else (
        DEFAULT_HARNESS)
    return "" if harness == DEFAULT_HARNESS else f"_{harness}"


def preset_label(cfg) -> str:
    """``<preset>`` when the recipe is the preset's own (``preset_recipe``), else
    ``<preset>_<recipe>`` (``small_paper``): what results and reports call the setting."""
    preset = str(cfg.preset_name)
    recipe = str(cfg.get("recipe_name", "paper")) if hasattr(cfg, "get") else "paper"
    own = str(cfg.get("preset_recipe", "paper")) if hasattr(cfg, "get") else "paper"
    return preset if recipe == own else f"{preset}_{recipe}"


def run_group(cfg: DictConfig) -> str:
    """The folder name of a setting's runs and report: ``preset_label`` for the default
    harness, ``<label>_<harness>`` for any other: runs of different harnesses or recipes never
    share a folder."""
    return f"{preset_label(cfg)}{harness_suffix(cfg)}"


def runs_dir(cfg: DictConfig) -> Path:
    return Path(str(cfg.paths.runs_dir)).expanduser().resolve() / run_group(cfg)


def train_dir(cfg: DictConfig, model_kind: str | None = None) -> Path:
    kind = model_kind or str(cfg.model.kind)
    try:
        return runs_dir(cfg) / TRAIN_RUN_OF_MODEL_KIND[kind]
    except KeyError:
        raise ValueError(
            f"model.kind={kind!r}: expected one of {list(TRAIN_RUN_OF_MODEL_KIND)}"
        ) from None


def policy_dir(cfg: DictConfig, model_kind: str | None = None) -> Path:
    return train_dir(cfg, model_kind) / POLICY_DIRNAME


SCRIPTED_POLICIES = ("expert", "hold", "wrong")  # sim.expert's controllers, by name


def eval_dir(cfg: DictConfig, exp_name: str | None = None) -> Path:
    """``eval_<exp>``; ``+exp=expert`` is named by the scripted policy and the gains it ran at
    (``eval_expert_fixed_low``, ``eval_hold_fixed_high``), so evaluating it at other gains never
    overwrites an earlier results.json."""
    name = exp_name or str(cfg.exp_name)
    if exp_name is None and name == "expert" and str(cfg.get("policy")) in SCRIPTED_POLICIES:
        name = f"{cfg.policy}_{cfg.controller.name}"
    return runs_dir(cfg) / f"eval_{name}"


def mechanism_dir(cfg: DictConfig) -> Path:
    """The mechanism gate's outputs for this preset, harness and partner model."""
    from omegaconf import OmegaConf

    human = OmegaConf.select(cfg, "human.name", default="v1") if OmegaConf.is_config(cfg) \
        else cfg["human"]["name"]
    return runs_dir(cfg) / f"mechanism_{human}"


def report_dir(cfg: DictConfig) -> Path:
    return Path(str(cfg.paths.report_dir)).expanduser().resolve() / run_group(cfg)


def ensemble_enabled(cfg: DictConfig) -> bool:
    from omegaconf import OmegaConf

    return bool(OmegaConf.select(cfg, "ensemble.enabled", default=False))


def resolve_policy_path(cfg: DictConfig, model_kind: str | None = None,
                        reading: bool = True) -> Path:
    """``policy=`` if given, else the preset's trained policy of this model kind (the ensemble's
    directory when ``ensemble.enabled``). reading: for a stage that reads the policy (calibrate,
    diagnose, eval, deploy), the one the preset's pipeline ends with: with DAgger rounds
    (``pipeline.dagger_rounds``, e.g. ``preset=small``) and the default runs folder, the last
    round's (``runs_dagger<r>/``) once it has been exported."""
    if cfg.policy not in (None, "", "auto"):
        return Path(str(cfg.policy)).expanduser().resolve()

    def own(runs: Path) -> Path:
        if ensemble_enabled(cfg):
            return runs / ENSEMBLE_RUN / POLICY_DIRNAME
        return runs / train_dir(cfg, model_kind).name / POLICY_DIRNAME

    rounds = int(cfg.get("pipeline", {}).get("dagger_rounds", 0) or 0)
    default_runs = str(cfg.paths.runs_dir) == f"{cfg.paths.output_dir}/runs"
    if reading and rounds and default_runs:
        final = Path(f"{Path(str(cfg.paths.runs_dir)).expanduser().resolve()}_dagger{rounds}")
        if (own(final / run_group(cfg)) / CONFIG_NAME).is_file():
            return own(final / run_group(cfg))
    return own(runs_dir(cfg))


def exported_policy(policy_dir: Path | str, key: str = "policy") -> Path:
    """``policy_dir``, resolved, once it holds an exported policy; else a PactError naming the
    setting (``key``) that pointed there."""
    from pact.common.errors import PactError

    path = Path(policy_dir).expanduser().resolve()
    if not (path / CONFIG_NAME).is_file():
        raise PactError(f"{key}={policy_dir}: no exported policy there ({path / CONFIG_NAME} "
                        "is missing); train one with python -m pact.train or pass policy=<dir>")
    return path


def policy_fingerprint(policy_dir: Path | str) -> str:
    """What identifies an exported policy's weights: its training record's config hash, or its
    path when it has none (a policy made by hand). Eval's and DAgger's config hashes use it."""
    from pact.common.utils import read_json

    info = Path(policy_dir) / TRAIN_RECORD_NAME
    return str(read_json(info, "training record")["config_hash"]) if info.exists() else str(
        policy_dir)
