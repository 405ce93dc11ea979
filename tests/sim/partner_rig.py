"""The kinematic partner rig of the partner tests (v2, v3): the partner driven tick by tick with
the box placed by the test and the hand riding on the box's +x face (no robot, no contact
physics), so what its arm commands follows from its plan alone."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pybullet as p
import yaml

from sim.config import ScheduleConfig, SimConfig, as_human_config
from sim.human import Partner, sample_human_params
from sim.task import DIRECTION_VECTORS

ROOT = Path(__file__).resolve().parents[2]
DT = 0.002
BOX_START = np.array([0.60, 0.0, 0.525])
ONSET = 6.5  # s: make_partner's lead onset (lift end 5.5 s + pause 1 s)


def human_v2() -> dict:
    return dataclasses.asdict(as_human_config(
        yaml.safe_load((ROOT / "conf" / "human" / "v2.yaml").read_text())))


def human_v1() -> dict:
    return dataclasses.asdict(as_human_config({}))


class KinematicWorld:
    """What the partner reads from a sim.scene.World: a client for its hand, the box (placed by
    the test), dt and the task config."""

    def __init__(self) -> None:
        self.client = p.connect(p.DIRECT)
        self.cfg = SimConfig()
        self.dt = DT
        self.box_size = np.asarray(self.cfg.box.size, dtype=float)
        self.box_position = BOX_START.copy()
        self.partner = None

    def box_state(self):
        return SimpleNamespace(position=self.box_position.copy())


def make_partner(world, direction: str, human: dict | None = None, **params) -> Partner:
    """A partner of model `human` (default v2) whose values `params` replace the drawn ones;
    onset at 6.5 s (pause 1 s), K_arm 400 N/m, lead 3 cm, no ramp unless given."""
    human = copy.deepcopy(human or human_v2())
    fixed = dict(pause_s=1.0, lift_delay_s=0.0, lift_duration_s=1.5, arm_stiffness=400.0,
                 lead_distance=0.03, transport_distance=0.28, transport_duration_s=3.0,
                 escalation_delay_s=1.0, escalation_rate=20.0, push_cap=90.0, tremor_std=0.0,
                 lead_ramp_s=0.0, cocontraction_gain=1.0)
    fixed.update(params)
    drawn = sample_human_params(human, direction, 7)
    partner = Partner(world, dataclasses.replace(drawn, **fixed), DIRECTION_VECTORS[direction],
                      ScheduleConfig(), human["hand"], 0.15)
    partner.reset(BOX_START)
    return partner


def drive(partner: Partner, world: KinematicWorld, box_offset, t_end: float,
          hand_offset=None) -> dict:
    """Tick from 0 to t_end with the box at BOX_START + box_offset(t) and the hand on its face
    (+ hand_offset(t)), at its intended height. Returns per-tick arrays."""
    hand_offset = hand_offset or STILL
    face = np.array([world.box_size[0] / 2 + partner.hand_size[0] / 2, 0.0, 0.0])
    out = {k: [] for k in ("t", "force", "p_int", "escalation", "factor", "press", "progress",
                           "squeeze")}
    for i in range(int(round(t_end / DT))):
        t = i * DT
        world.box_position = BOX_START + np.asarray(box_offset(t), dtype=float)
        hand = world.box_position + face + np.asarray(hand_offset(t), dtype=float)
        hand[2] = partner.intended_position(t)[2] + hand_offset(t)[2]
        partner._update_escalation(t, DT)
        partner.arm_force(t, hand, np.zeros(3))
        squeeze = partner.squeeze_ramp(t) * partner.squeeze_command
        out["t"].append(t)
        out["force"].append(partner.last_arm_force.copy())
        out["p_int"].append(partner.intended_position(t))
        out["escalation"].append(partner.escalation)
        out["factor"].append(partner.stiffness_factor)
        out["press"].append(squeeze - partner.last_arm_force[0])  # palm's push on the box, N
        out["squeeze"].append(partner.squeeze_command)  # the grip's command, N
        out["progress"].append(float(np.dot(partner.intended_position(t) - partner.anchor,
                                            partner.direction)))
    return {k: np.asarray(v) for k, v in out.items()}


def moving(*legs):
    """A path offset(t) (3,): the sum of legs (start s, duration s, displacement m (3,)), each
    covered at constant speed."""
    def offset(t: float) -> np.ndarray:
        total = np.zeros(3)
        for start, duration, vector in legs:
            total += np.clip((t - start) / duration, 0.0, 1.0) * np.asarray(vector, dtype=float)
        return total
    return offset


STILL = moving()


def force_along(run: dict, u: np.ndarray, since_onset: float) -> float:
    return float(run["force"][np.searchsorted(run["t"], ONSET + since_onset)] @ u)
