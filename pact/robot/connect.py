"""Connecting to an FR3 through franky, and the checks made before anything moves.

``connect`` opens the robot; ``check_model`` compares libfranka's robot model with the robot's
own forward kinematics; ``check_errors`` refuses a robot that reports an error unless the
operator acknowledges it (``robot.recover=true`` or a yes at the prompt).

Why the model check: libfranka builds its ``RobotModel`` (pinocchio) from the URDF the robot
serves, and franky's Coriolis compensation and every pose call run on it. franky-sim 1.0.0
served a URDF whose links are named ``fr3_link0..8``; libfranka 0.21 looks up ``link8``, gets
``frames.size()`` for the missing name and reads past the end of its frame vector (undefined
behaviour: a crash or a silently wrong model, depending on the heap). franky-sim 1.0.1 fixed
the URDF (the lock holds 1.0.4). A model that disagrees with the robot's reported ``O_T_EE``
at the measured q is refused, naming where it came from, instead of being worked around.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import numpy as np

try:
    import franky
except ImportError:  # the optional extra is not installed; connect() says so when used
    franky = None

MODEL_TOLERANCE_M = 1e-3  # flange position: the 1 mm
MODEL_TOLERANCE_RAD = 1e-2  # orientation: 0.6 deg, 1 mm at the 0.1 m flange-to-TCP lever


class ConnectError(RuntimeError):
    """The robot could not be reached, or not safely (the message says why)."""


def connect(host: str, realtime: str = "enforce"):
    """A franky.Robot for ``host``; ConnectError (naming the host) when that is not possible."""
    if franky is None:
        raise ConnectError("the robot bridge needs franky-control: pip install -e '.[robot]'")
    config = (franky.RealtimeConfig.Enforce if realtime == "enforce"
              else franky.RealtimeConfig.Ignore)
    try:
        return franky.Robot(host, realtime_config=config)
    except franky.Exception as err:
        raise ConnectError(f"robot.host={host}: {type(err).__name__}: {err}") from None


def pose_error(model_pose: np.ndarray, reported_pose: np.ndarray) -> tuple[float, float]:
    """(position error m, rotation angle rad) between two (4, 4) homogeneous poses."""
    position = float(np.linalg.norm(model_pose[:3, 3] - reported_pose[:3, 3]))
    relative = model_pose[:3, :3].T @ reported_pose[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(relative) - 1.0) / 2.0, -1.0, 1.0)))
    return position, angle


def check_model(robot, host: str) -> dict[str, float]:
    """The end-effector pose of libfranka's model at the measured q against the robot's
    ``O_T_EE``; ConnectError unless within 1 mm and 0.01 rad. Returns the errors (recorded)."""
    state = robot.state
    try:
        model_pose = robot.model.pose(franky.Frame.EndEffector, np.asarray(state.q),
                                      state.F_T_EE, state.EE_T_K)
    except franky.Exception as err:
        raise ConnectError(f"robot.host={host}: the robot model libfranka built from the URDF "
                           f"the robot served cannot compute a pose ({type(err).__name__}: "
                           f"{err})") from None
    position, angle = pose_error(np.asarray(model_pose.matrix), np.asarray(state.O_T_EE.matrix))
    if position > MODEL_TOLERANCE_M or angle > MODEL_TOLERANCE_RAD:
        raise ConnectError(
            f"robot.host={host}: the robot model libfranka built from the URDF the robot served "
            f"(GetRobotModel, {len(robot.model_urdf)} characters) puts the end effector "
            f"{1000 * position:.1f} mm and {angle:.3f} rad from the robot's O_T_EE at the same q "
            f"(limits {1000 * MODEL_TOLERANCE_M:.0f} mm, {MODEL_TOLERANCE_RAD} rad): a wrong "
            "model (on franky-sim, use >= 1.0.4); refusing to move")
    return {"position_error_m": position, "rotation_error_rad": angle}


def check_errors(robot, host: str, recover: bool,
                 ask: Callable[[str], str] | None = None) -> str | None:
    """Refuse a robot that reports an error unless acknowledged: ``recover`` (robot.recover) or,
    on a terminal, a yes to ``ask``. Returns the acknowledged error's text (recorded), or None."""
    if not robot.has_errors:
        return None
    state = robot.state
    errors = f"{state.current_errors} (robot mode {state.robot_mode.name})"
    if not recover:
        if ask is None and sys.stdin.isatty():
            ask = input
        answer = "" if ask is None else ask(f"robot.host={host} reports {errors}; recover and "
                                            "go on? [y/N] ")
        if answer.strip().lower() not in ("y", "yes"):
            raise ConnectError(f"robot.host={host} reports {errors}: find its cause, then run "
                               "again with robot.recover=true (or answer yes at the prompt)")
    try:
        robot.recover_from_errors()
    except franky.Exception as err:
        raise ConnectError(f"robot.host={host}: recovery failed: {type(err).__name__}: "
                           f"{err}") from None
    return errors
