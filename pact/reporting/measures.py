"""Outcome measures beyond success (issue 29), per trial and per phase, from a trial's trace.

Success saturates once a policy follows its partner; what adaptive stiffness is meant to change
is the conflict on the way (paper: "mitigating external joint-torque conflicts"). Each measure is
computed from the recorded 30 Hz rows (``EpisodeRecorder.trace_arrays``) and the pad's path, the
same for every condition, and stored in the trial's ``details["measures"]``:

- ``peak_tau_ext_nm`` / ``rms_tau_ext_nm``: |tau_ext| at joints 2, 4 and 6 (the joints of the
  paper's Fig. 5), the largest value and the root mean square over the rows and those joints;
  also per phase (``_determination``, ``_transport``, ``_hold``; NaN where the phase never came);
- ``peak_partner_force_n``: the largest |F| the partner's hand put on the box after the lift
  (the function of that name; the mechanism gate's peak force too);
  ``mean_partner_force_determination_n``: its mean |F| while the direction was being conveyed;
- ``partner_work_j``: the partner's work on the box, sum of F . v dt (v: the box's velocity,
  finite differences of its recorded positions); ``resisted_work_j``: its negative part, the
  work of the partner's force against the box's motion (the box driven where the partner
  resisted), a positive number;
- ``conflict_time_s``: time with the partner's force opposing the box's motion, F . v / |v| <
  -``CONFLICT_FORCE_N``, while the box moves faster than ``CONFLICT_MIN_SPEED``;
- ``time_to_target_s``: from the partner's onset (the first DETERMINATION row, or TRANSPORT
  where the box was already moving) to the box first at the success distance, whether or not it
  stayed (NaN: never, or before the onset): ``sim.task.time_to_target_s``, the one definition
  (the sweep's median and the mechanism gate read the same);
- ``final_position_error_m``: at the end, how far the box is from the success region, the
  shortfall along the direction and the sideways offset, hypot(max(d - along, 0), perp);
- ``path_deviation_m``: the largest sideways offset of the box after the lift;
- ``pad_jerk_rms``: RMS of the pad's jerk (m/s^3, third finite difference at 30 Hz) after the
  lift: how smoothly the robot carried.

Rows before the end of the lift count for nothing but the torque measures (the lift itself
loads the arm equally in every condition).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from sim.task import Phase, after_lift, partner_onset_row, time_to_target_s

FIG5_JOINTS = (1, 3, 5)  # 0-based: joints 2, 4 and 6, the rows of the paper's Fig. 5
# N: a partner force against the box's motion counts as conflict above this: the smallest lead a
# follower is built to feel (the expert's detect_force, 2 N; the partner's tremor is < 0.5 N).
CONFLICT_FORCE_N = 2.0
# m/s: below this the box is still (its tremor jitter is < 0.5 mm per 33 ms step = 0.015 m/s)
CONFLICT_MIN_SPEED = 0.02
PHASES = {"determination": Phase.DETERMINATION, "transport": Phase.TRANSPORT,
          "hold": Phase.HOLD}
# name -> (label, unit), in report order: what the report and the claim's paired tests read
MEASURES: dict[str, tuple[str, str]] = {
    "peak_tau_ext_nm": ("peak |tau_ext| j2/4/6", "N m"),
    "rms_tau_ext_nm": ("RMS |tau_ext| j2/4/6", "N m"),
    "rms_tau_ext_determination_nm": ("RMS |tau_ext|, determination", "N m"),
    "rms_tau_ext_transport_nm": ("RMS |tau_ext|, transport", "N m"),
    "rms_tau_ext_hold_nm": ("RMS |tau_ext|, hold", "N m"),
    "peak_partner_force_n": ("peak partner force after the lift", "N"),
    "mean_partner_force_determination_n": ("mean partner force, determination", "N"),
    "partner_work_j": ("partner work", "J"),
    "resisted_work_j": ("partner work resisted", "J"),
    "conflict_time_s": ("time in conflict", "s"),
    "time_to_target_s": ("time to target (onset to first reach)", "s"),
    "final_position_error_m": ("final position error", "m"),
    "path_deviation_m": ("path deviation", "m"),
    "pad_jerk_rms": ("pad jerk RMS", "m/s^3"),
}


def _tau_stats(torque: np.ndarray) -> tuple[float, float]:
    """(peak, RMS) of |tau_ext| over rows x FIG5_JOINTS; NaN for no rows."""
    if torque.size == 0:
        return float("nan"), float("nan")
    selected = np.abs(torque[:, FIG5_JOINTS])
    return float(selected.max()), float(np.sqrt(np.mean(selected ** 2)))


def peak_partner_force_n(phase: np.ndarray, human_force: np.ndarray) -> float:
    """The largest |F| (N) the partner's hand put on the box after the lift (phase (T,),
    human_force (T, 3) N: a trace's rows); NaN without such rows. The lift and the approach
    before it load the box alike in every condition, so they count for nothing here."""
    magnitude = np.linalg.norm(np.asarray(human_force, dtype=float), axis=1)[after_lift(phase)]
    return float(magnitude.max()) if magnitude.size else float("nan")


def trial_measures(trace: dict[str, np.ndarray], direction_vector: np.ndarray,
                   success_distance: float, obs_hz: float,
                   pad_position: Callable[[np.ndarray], np.ndarray]) -> dict[str, float]:
    """The measures of the module docstring for one trial.

    trace: the recorder's trace arrays (phase, external_torque (T, 7), joint_position (T, 7),
    box_position (T, 3), human_force (T, 3), box_displacement (T,)); direction_vector: unit (3,);
    pad_position: q (7,) -> the pad-face centre (3,) m (the robot's forward kinematics).
    """
    phase = np.asarray(trace["phase"]).astype(int)
    torque = np.asarray(trace["external_torque"], dtype=float)
    force = np.asarray(trace["human_force"], dtype=float)
    box = np.asarray(trace["box_position"], dtype=float)
    dt = 1.0 / obs_hz
    out: dict[str, float] = {}
    out["peak_tau_ext_nm"], out["rms_tau_ext_nm"] = _tau_stats(torque)
    for name, code in PHASES.items():
        _, out[f"rms_tau_ext_{name}_nm"] = _tau_stats(torque[phase == int(code)])

    after = np.flatnonzero(after_lift(phase))  # after the scheduled lift
    magnitude = np.linalg.norm(force, axis=1)
    out["peak_partner_force_n"] = peak_partner_force_n(phase, force)
    determination = phase == int(Phase.DETERMINATION)
    out["mean_partner_force_determination_n"] = (float(magnitude[determination].mean())
                                                 if determination.any() else float("nan"))
    # work over each step: the step's mean force times the box's displacement over it
    if after.size >= 2:
        rows = after[1:]
        step = box[rows] - box[rows - 1]
        power = np.einsum("ij,ij->i", force[rows], step)  # J per step
        out["partner_work_j"] = float(power.sum())
        out["resisted_work_j"] = float(-power[power < 0].sum())
        speed = np.linalg.norm(step, axis=1) / dt
        moving = speed > CONFLICT_MIN_SPEED
        along_motion = np.where(moving, power / np.maximum(speed * dt, 1e-12), 0.0)
        out["conflict_time_s"] = float(np.count_nonzero(
            moving & (along_motion < -CONFLICT_FORCE_N)) * dt)
    else:
        out["partner_work_j"] = out["resisted_work_j"] = out["conflict_time_s"] = float("nan")

    out["time_to_target_s"] = time_to_target_s(phase, trace["box_displacement"],
                                               success_distance, obs_hz)
    if after.size:
        reference = box[after[0]]
        offset = box[after] - reference
        offset[:, 2] = 0.0
        u = np.asarray(direction_vector, dtype=float)
        along = offset @ u
        sideways = np.linalg.norm(offset - np.outer(along, u), axis=1)
        out["final_position_error_m"] = float(np.hypot(max(success_distance - along[-1], 0.0),
                                                       sideways[-1]))
        out["path_deviation_m"] = float(sideways.max())
    else:
        out["final_position_error_m"] = out["path_deviation_m"] = float("nan")
    if after.size >= 4:
        pad = np.array([pad_position(q) for q in np.asarray(trace["joint_position"])[after]])
        jerk = np.diff(pad, n=3, axis=0) / dt ** 3
        out["pad_jerk_rms"] = float(np.sqrt(np.mean(np.sum(jerk ** 2, axis=1))))
    else:
        out["pad_jerk_rms"] = float("nan")
    return out


def measures_of_env(env, trace: dict[str, np.ndarray]) -> dict[str, float]:
    """``trial_measures`` for a trial that ran in ``env`` (a sim.env.TransportEnv, still open),
    NaN as None (a measure that does not apply: null in results.json)."""
    robot = env.world.robot
    measures = trial_measures(trace, env.u, env.tracker.success_distance, env.obs_hz,
                              lambda q: robot.pad_pose(np.asarray(q, dtype=float))[0])
    return {k: (v if np.isfinite(v) else None) for k, v in measures.items()}  # JSON: null


def fig5_series(trace: dict[str, np.ndarray], obs_hz: float, before_s: float = 2.0,
                after_s: float = 6.0) -> dict[str, Any] | None:
    """|tau_ext| at joints 2, 4, 6 on a time axis aligned at the partner's onset
    (``sim.task.partner_onset_row``), from ``before_s`` before to ``after_s`` after, NaN past
    the trial's end: one trial's rows of the Fig. 5 plot. None if the onset never came."""
    onset = partner_onset_row(trace["phase"])
    if onset is None:
        return None
    before, after = int(round(before_s * obs_hz)), int(round(after_s * obs_hz))
    torque = np.abs(np.asarray(trace["external_torque"], dtype=float)[:, FIG5_JOINTS])
    series = np.full((before + after, len(FIG5_JOINTS)), np.nan)
    start = onset - before
    for row in range(before + after):
        source = start + row
        if 0 <= source < len(torque):
            series[row] = torque[source]
    return {"t_s": ((np.arange(before + after) - before) / obs_hz).tolist(),
            "abs_tau_ext": series.tolist()}
