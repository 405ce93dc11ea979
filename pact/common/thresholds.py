"""A policy's calibrated thresholds: which file holds them for a config, and reading it.

Evaluation, deployment and the report read thresholds through here; ``pact.experiment.calibration``
writes them.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from pact.common.errors import PactError
from pact.common.layout import CALIBRATION_NAME, calibration_name
from pact.common.results import Calibration
from pact.common.utils import read_json


def calibration_file(cfg: DictConfig) -> str:
    """This config's thresholds file name (its controller.signal and calibrate.mode; a config
    without them, as a report's, means the paper's pair: calibration.json)."""
    from omegaconf import OmegaConf

    return calibration_name(
        str(OmegaConf.select(cfg, "controller.signal", default="action_deviation")),
        str(OmegaConf.select(cfg, "calibrate.mode", default="offline")))


def load_calibration(policy_path: Path, name: str = CALIBRATION_NAME) -> Calibration:
    """A thresholds file beside a policy (calibration.json: the paper's), checked: finite
    thresholds with sigma_max > sigma_min."""
    path = Path(policy_path) / name
    return Calibration.from_json(read_json(path, "calibration"), path)


def policy_thresholds(policy_path: Path, cfg: DictConfig) -> dict[str, float] | None:
    """{sigma_min, sigma_max} from the policy's thresholds file for this config's
    controller.signal and calibrate.mode; None without one, which only a fixed-gain controller
    accepts (the adaptive one needs them: PactError)."""
    policy_path, name = Path(policy_path), calibration_file(cfg)
    if (policy_path / name).is_file():
        calibration = load_calibration(policy_path, name)
        return {"sigma_min": calibration.sigma_min, "sigma_max": calibration.sigma_max}
    if cfg.controller.kind == "adaptive":
        raise PactError(f"{policy_path / name} is missing: the adaptive controller needs "
                        f"sigma_min / sigma_max; run python -m pact.calibrate policy={policy_path}"
                        f" controller.signal={cfg.controller.signal} "
                        f"calibrate.mode={cfg.calibrate.mode}")
    return None
