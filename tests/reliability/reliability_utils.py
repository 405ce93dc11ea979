"""Shared helpers of the reliability tests: composed configs, a tiny policy, a checked env.

- :func:`compose` gives the resolved config tree for a list of overrides (the CLI's composition).
- :func:`make_tiny_policy` writes a random-init policy directory (``save_policy``) small enough
  for a 60-step closed-loop trial to take about a second.
- :class:`CheckedEnv` is ``sim.env.TransportEnv`` that records every command the robot receives:
  each 30 Hz joint target, each 500 Hz (K, D) and alpha from the gain source, and each torque
  ``apply_impedance`` returns, so a test asserts on all of them after the trial.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
from runtimes import on_reference_runtime

from pact.common.utils import to_container

REPO = Path(__file__).resolve().parents[2]
PYTHON = sys.executable

# Overrides that make a closed-loop trial short: 60 steps (2 s) of a 32x24 camera.
FAST_SIM = ["sim.episode_steps=60", "sim.camera.width=32", "sim.camera.height=24",
            "sim.camera.renderer=tiny"]
# A random-init net in the shape the runtime needs: 7 joints, 30-step chunks (the ensemble window).
TINY_MODEL = dict(
    kind="cvae", name="tiny", image_size=16,
    vit=dict(patch_size=8, width=16, depth=1, heads=2, mlp_ratio=2.0),
    d_model=16, n_heads=2, n_encoder_layers=1, n_decoder_layers=1, dim_feedforward=32,
    dropout=0.0, chunk_size=30, action_dim=7, torque_dim=7, latent_dim=4,
    posterior_layers=1, posterior_heads=2, prior_layers=2,
)
# A smoke collect cut to one direction: 2 stiffness profiles x 2 trials = 4 real expert
# episodes (about 10 s on one core), enough to test resume, determinism and bad files.
SMOKE_STORE = ["preset=smoke", "data.directions=[right]", "data.num_workers=1",
               "data.progress=false", "logger=none"]
CALIBRATION = {"sigma_min": 0.05, "sigma_max": 0.5}


def compose(overrides: list[str]):
    """The config ``python -m pact.<verb> <overrides>`` would see (without Hydra's run dir)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    import pact.config.registry  # noqa: F401  (registers the schema)
    from pact.config.cli import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return hydra_compose("config", overrides=list(overrides))


def make_tiny_policy(out_dir: Path, home_q: list[float], action_std: float = 0.05,
                     seed: int = 0, calibration: dict[str, float] | None = CALIBRATION,
                     **model_overrides: Any) -> Path:
    """A random-init policy whose de-normalised targets scatter ``action_std`` rad around home.

    A large ``action_std`` (e.g. 5 rad) makes targets beyond the joint limits, to test clipping.
    """
    import torch

    from pact.common.utils import atomic_write_json
    from pact.data.stats import NormStats
    from pact.model import PolicyNet, save_policy
    from pact.model.config import ModelConfig

    torch.manual_seed(seed)
    config = ModelConfig.from_dict({**TINY_MODEL, **model_overrides})
    stats = NormStats(
        action_mean=np.asarray(home_q, dtype=np.float64)[: config.action_dim],
        action_std=np.full(config.action_dim, float(action_std)),
        torque_mean=np.zeros(config.torque_dim),
        torque_std=np.full(config.torque_dim, 5.0),
    )
    save_policy(PolicyNet(config), stats, out_dir)
    if calibration is not None:
        atomic_write_json(Path(out_dir) / "calibration.json", calibration)
    return Path(out_dir)


def trial_settings(cfg, faults: dict[str, Any] | None = None,
                   calibration: dict[str, float] | None = CALIBRATION) -> dict[str, Any]:
    """The ``settings`` dict ``pact.experiment.trials.run_policy_trial`` takes, from a composed
    config."""
    return {
        "sim": to_container(cfg.sim), "human": to_container(cfg.human),
        "controller": to_container(cfg.controller), "faults": dict(faults or {}),
        "delay_by_latency": False, "calibration": calibration, "save_frames": False,
    }


class CheckedEnv:
    """Factory of a TransportEnv subclass that records every command (see module docstring).

    ``agent`` is set by the test to the trial's policy agent
    (``pact.experiment.trials.policy_agent`` is wrapped), so each tick can log the gain
    controller's alpha beside K and D."""

    @staticmethod
    def make():
        from sim.env import TransportEnv

        class _Checked(TransportEnv):
            last: _Checked | None = None
            agent = None

            def __init__(self, *args, **kwargs):
                super().__init__(*args, **kwargs)
                self.step_targets: list[np.ndarray] = []
                self.tick_targets: list[np.ndarray] = []
                self.tick_gains: list[tuple[np.ndarray, np.ndarray, float]] = []
                self.tick_torques: list[np.ndarray] = []
                self.tick_of_step: list[int] = []  # the step each tick belongs to
                type(self).last = self

            @property
            def runtime(self):
                agent = type(self).agent
                return None if agent is None else agent.runtime

            def apply_tick(self, q_desired, K, D):  # noqa: N803
                runtime = self.runtime
                alpha = float(runtime.gain_controller.alpha) if runtime else float("nan")
                self.tick_gains.append((np.array(K, float), np.array(D, float), alpha))
                self.tick_of_step.append(self.step_index)
                return super().apply_tick(q_desired, K, D)

            def reset(self, *args, **kwargs):
                out = super().reset(*args, **kwargs)
                robot = self.world.robot
                original = robot.apply_impedance

                def apply_impedance(q_desired, K, D):  # noqa: N803
                    self.tick_targets.append(np.array(q_desired, float))
                    tau = original(q_desired, K, D)
                    self.tick_torques.append(np.array(tau, float))
                    return tau

                robot.apply_impedance = apply_impedance
                return out

            def end_step(self, joint_target):
                self.step_targets.append(np.array(joint_target, float))
                return super().end_step(joint_target)

        return _Checked


def run_pact(verb: str, *overrides: str, timeout: float = 300,
             env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``python -m pact.<verb> <overrides>`` from the repository root, output captured."""
    return subprocess.run(
        [PYTHON, "-m", f"pact.{verb}", *on_reference_runtime(overrides)], cwd=REPO,
        capture_output=True, text=True, timeout=timeout, env=subprocess_env(env),
    )


def subprocess_env(extra: dict[str, str] | None = None) -> dict[str, str]:
    """Single-threaded, offline, no GUI: what a test subprocess needs on a shared 2-core box."""
    env = dict(os.environ)
    env.update({"WANDB_MODE": "offline", "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1",
                "MKL_NUM_THREADS": "1", "PYTHONHASHSEED": "0"})
    env.update(extra or {})
    return env
