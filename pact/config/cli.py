"""What every ``python -m pact.<verb>`` shares: the config tree, seeding, clean errors.

A stage is a plain function ``fn(cfg) -> result``; :func:`entry_point` wraps it in ``hydra.main``
so overrides, multirun (``-m``) and ``--cfg job`` work the same for every verb.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Callable
from pathlib import Path

import hydra
from omegaconf import DictConfig

from pact.common.errors import NotImplementedStage, PactError

__all__ = ["CONF_DIR", "NotImplementedStage", "PactError", "entry_point"]

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
log = logging.getLogger("pact")


def entry_point(stage: Callable[[DictConfig], object], verb: str) -> Callable[[], None]:
    """Wrap ``stage(cfg)`` as the Hydra app ``python -m pact.<verb>`` reading
    ``conf/config.yaml``; Hydra names the job (``hydra.job.name``: its run and multirun
    folders) after the verb."""
    # Importing pact.config.registry registers the typed schema before Hydra composes anything.
    from pact.config.registry import validate_config

    def main(cfg: DictConfig) -> None:
        # wandb must never block on the network: offline unless the user asked otherwise.
        os.environ.setdefault("WANDB_MODE", "offline")
        try:
            validate_config(cfg)
            return stage(cfg)
        except NotImplementedStage as err:
            print(f"pact: {err}", file=sys.stderr)
            sys.exit(2)
        except PactError as err:
            print(f"pact: error: {err}", file=sys.stderr)
            sys.exit(1)

    # Hydra names the job after the task function's module: the command's (pact.<verb>), not the
    # library module that holds the stage, so no functools.wraps (Hydra would unwrap to it).
    main.__module__, main.__name__, main.__doc__ = f"pact.{verb}", verb, stage.__doc__
    return hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")(main)
