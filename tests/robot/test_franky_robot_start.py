"""FrankyRobot's start against a fake franky (no server): the start pose is read after the bias
window, and the motion starts at the gains it is given. A person nudging joint 1 during the
0.5 s zeroing moves q; the first command must be where the arm is after it, not before."""

from __future__ import annotations

import types

import numpy as np
import pytest

from pact.common.errors import PactError
from pact.control.profiles import LOW_K
from pact.robot import connect
from pact.robot.config import RobotBridgeConfig
from pact.robot.franky_robot import FrankyRobot, StoppedBeforeMotion

HOME = np.array([0.0, -0.625, 0.0, -2.35, 0.0, 3.296, 0.0])


class _Clock:
    def __init__(self, state) -> None:
        self.state = state

    def to_msec(self) -> float:
        self.state.ms += 1.0  # every read advances the robot's clock 1 ms
        return self.state.ms


class _State:
    def __init__(self, nudge_rad: float, bias: np.ndarray) -> None:
        self.ms, self.nudge, self._bias = 0.0, nudge_rad, bias

    @property
    def time(self):
        return _Clock(self)

    @property
    def q(self):  # joint 1 drifts by nudge_rad over the first 0.4 s (the zeroing window)
        q = HOME.copy()
        q[0] += self.nudge * min(self.ms / 400.0, 1.0)
        return q

    dq = np.zeros(7)
    control_command_success_rate = 1.0

    @property
    def tau_ext_hat_filtered(self):
        return self._bias


class _Motion:
    def __init__(self, stiffness, damping, **_):
        self.stiffness, self.reference = np.asarray(stiffness), None

    def set_reference(self, reference):
        self.reference = reference

    def get_gains(self):
        return types.SimpleNamespace(stiffness=self.stiffness)

    def add_reaction(self, reaction):
        self.reaction = reaction


class _Hold:  # franky.JointImpedanceMotion: the watchdog's hold at the low profile
    def __init__(self, target, stiffness, damping, **_):
        self.target, self.stiffness = np.asarray(target), np.asarray(stiffness)


class _RelTime:  # franky.Measure.REL_TIME > t: a condition
    def __gt__(self, seconds):
        return ("REL_TIME >", seconds)


class _FakeRobot:
    def __init__(self, state) -> None:
        self.state, self.moved = state, []

    def move(self, motion, asynchronous=False):
        self.moved.append(motion)

    def set_collision_behavior(self, *_):
        pass

    def set_load(self, mass, centre, inertia):
        self.load = (mass, list(centre), list(inertia))

    def set_ee(self, ne_t_ee):
        self.ne_t_ee = list(ne_t_ee)


def _robot(monkeypatch, nudge_rad=0.0, bias=None, **cfg) -> tuple[FrankyRobot, _FakeRobot]:
    fake = _FakeRobot(_State(nudge_rad, np.zeros(7) if bias is None else bias))
    franky = types.SimpleNamespace(JointImpedanceTrackingMotion=_Motion,
                                   JointImpedanceMotion=_Hold,
                                   TorqueReaction=lambda condition, motion: (condition, motion),
                                   Measure=types.SimpleNamespace(REL_TIME=_RelTime()),
                                   JointReference=lambda q: np.asarray(q, float),
                                   Exception=RuntimeError)
    monkeypatch.setattr(connect, "franky", franky)
    monkeypatch.setattr(connect, "connect", lambda host, realtime: fake)
    monkeypatch.setattr(connect, "check_model", lambda robot, host: {"position_error_m": 0.0})
    monkeypatch.setattr(connect, "check_errors", lambda robot, host, recover, ask: None)
    monkeypatch.setattr("pact.robot.franky_robot.time.sleep", lambda s: None)
    bridge = RobotBridgeConfig(realtime="ignore", camera=types.SimpleNamespace(kind="synthetic",
                               synthetic_fault="none", max_frame_age_s=0.1), **cfg)
    camera = types.SimpleNamespace(read=lambda: np.zeros((4, 4, 3), np.uint8))
    gains = (np.full(7, 123.0), np.full(7, 4.0))
    robot = FrankyRobot(bridge, camera, HOME, np.full(7, -5.0), np.full(7, 5.0), gains)
    return robot, fake


def test_the_first_command_is_the_pose_after_the_bias_window(monkeypatch):
    robot, fake = _robot(monkeypatch, nudge_rad=0.03)  # within the 0.05 rad start tolerance
    robot.reset(seed=0, options={})
    (motion,) = fake.moved
    assert motion.reference[0] == pytest.approx(HOME[0] + 0.03)  # after the nudge, not before
    assert np.allclose(robot.commanded_position, motion.reference)
    assert robot.checks["bias_window_travel_rad"] == pytest.approx(0.03, abs=1e-3)
    assert np.allclose(motion.stiffness, 123.0)  # the gains it was given: no step at the start
    condition, hold = motion.reaction  # armed with the robot side's watchdog
    assert condition == ("REL_TIME >", 0.1) and np.allclose(hold.target, motion.reference)
    assert np.allclose(hold.stiffness, LOW_K)  # a hold at the low profile
    assert robot.timing["gains_ticks"][0] == [123.0] * 7
    assert fake.load[0] == pytest.approx(0.101) and fake.load[1] == [0.0, 0.0, 0.01]  # the pad
    assert fake.ne_t_ee[0] == fake.ne_t_ee[15] == 1.0


def test_a_stop_before_the_motion_aborts_with_nothing_moved(monkeypatch):
    robot, fake = _robot(monkeypatch)
    robot.end_reason = lambda: ("operator_stop", "SIGINT from the operator")
    with pytest.raises(StoppedBeforeMotion, match="before the bias window: aborted, no motion"):
        robot.reset(seed=0, options={})
    assert fake.moved == [] and robot.cause == "operator_stop"


def test_a_nudge_that_ends_away_from_the_start_pose_is_refused(monkeypatch):
    robot, fake = _robot(monkeypatch, nudge_rad=0.08)
    with pytest.raises(PactError, match="refusing to start: joint 1"):
        robot.reset(seed=0, options={})
    assert fake.moved == []  # nothing moved


def test_a_bias_above_half_its_joints_reflex_threshold_is_refused(monkeypatch):
    bias = np.zeros(7)
    bias[6] = 6.5  # joint 7's threshold is 12 N m: half is 6
    robot, fake = _robot(monkeypatch, bias=bias)
    with pytest.raises(PactError, match="joint 7 is \\+6.5 N m"):
        robot.reset(seed=0, options={})
    assert fake.moved == []
    bias[6] = 5.5  # below half: accepted, and subtracted from every reading
    robot, fake = _robot(monkeypatch, bias=bias)
    obs, _ = robot.reset(seed=0, options={})
    assert len(fake.moved) == 1 and np.allclose(obs["external_torque"], 0.0)
