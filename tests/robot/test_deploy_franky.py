"""End to end over 127.0.0.1: ``python -m pact.deploy`` drives franky-sim's FR3 with a policy.

Each test starts a franky-sim server (unpatched: its torque motions run on the plain package),
runs the real command with a random tiny policy and the synthetic camera, and checks one
behaviour of the bridge as a lab runs it:

- the gains franky holds follow alpha, start where the motion started and never step by more
  than the slew limiter allows; every target is finite and inside the joint limits;
- a black, frozen or stalled camera sends the low profile; a camera lost for
  ``robot.camera_lost_s`` ends the trial (cause camera) with its records;
- a policy slower than its deadline never holds up the 500 Hz reference: the watchdog sends the
  low profile and the late answers are still applied;
- a killed policy process ends the trial (cause policy): the release holds the last target;
- the first Ctrl-C (to the whole process group, as a terminal sends it) releases to the low
  profile while the policy worker keeps answering; a second one stops the motion at once;
- the robot vanishing mid-trial still leaves the episode, result and timing;
- refusals before anything moves: a wrong robot model, an unacknowledged robot error (and its
  acknowledgement with robot.recover=true), a bias above half a reflex threshold, a start away
  from the policy's start pose;
- a dry run moves nothing.
"""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from robot_test_utils import (
    FRANKY_SIM_GROUP,
    FRANKY_SIM_THRESHOLDS,
    HIGH_ALPHA_CALIBRATION,
    HOME_Q,
    ROOT,
    StderrLog,
    deploy_command,
    make_tiny_policy,
    outputs,
    policy_pid,
    require_franky,
    run_deploy,
    sim_server,
)
from waiting import WAIT_S, wait_until

# franky-sim listens on a fixed port (1337): under pytest-xdist every test that starts one runs
# on the same worker, one after another (jobs/test.sh: --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group(FRANKY_SIM_GROUP)]


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory):
    require_franky()
    return make_tiny_policy(tmp_path_factory.mktemp("tiny") / "policy",
                            calibration=HIGH_ALPHA_CALIBRATION)


@pytest.fixture(scope="module")
def profiles():
    from pact.common import paper
    from pact.control.profiles import HIGH_K, LOW_K
    from pact.robot.config import fr3_joint_limits

    lower, upper = fr3_joint_limits()
    return {"low": LOW_K, "high": HIGH_K, "dalpha": paper.DALPHA_MAX,
            "lower": np.asarray(lower), "upper": np.asarray(upper)}


def _blend(alpha: np.ndarray, profiles: dict) -> np.ndarray:
    return alpha[:, None] * profiles["high"] + (1 - alpha[:, None]) * profiles["low"]


def _no_gain_step(timing: dict, profiles: dict) -> np.ndarray:
    """franky's stiffness at every tick, checked to start at the motion's own gains and never to
    step by more than one slew step; returns it (ticks + 1, 7)."""
    ticks = np.asarray(timing["gains_ticks"])
    assert len(ticks) > 100
    step = profiles["dalpha"] * (profiles["high"] - profiles["low"])
    assert np.all(np.abs(np.diff(ticks, axis=0)) <= step + 1e-6)
    return ticks


def _camera_fault_trial(tmp_path, policy, fault: str, after_s: float, duration_s: float,
                        event: str | None = None):
    """A trial whose synthetic camera turns ``fault`` after ``after_s``: (record, meta, timing),
    checked to have run and counted the fault."""
    with sim_server():
        done = run_deploy(tmp_path, policy, f"robot.duration_s={duration_s}",
                          f"robot.camera.synthetic_fault={fault}",
                          f"robot.camera.synthetic_fault_after_s={after_s}")
    assert done.returncode == 0, done.stderr[-3000:]
    record, meta, timing, _ = outputs(tmp_path)
    assert timing["result"]["events"][event or f"{fault}_image"] > 0
    return record, meta, timing


def test_black_camera_sends_low_and_gains_follow_alpha(tiny_policy, profiles, tmp_path):
    record, meta, timing = _camera_fault_trial(tmp_path, tiny_policy, "black", 3.0, 6)
    steps = len(record["joint_target"])
    assert steps == 180 and meta["length"] == 180  # 6 s at 30 Hz: the bridge ran >= 5 s
    assert timing["result"]["failure_reason"] is None  # ended by its duration
    targets = record["joint_target"]
    assert np.all(np.isfinite(targets))
    assert np.all(targets >= profiles["lower"] - 1e-6)
    assert np.all(targets <= profiles["upper"] + 1e-6)
    # What the robot holds at each step's end follows alpha (one 2 ms slew step apart at most).
    readback = np.asarray(timing["gains_readback"])[:-1]
    alpha_next = np.asarray(meta["alpha"], dtype=float)[1:len(readback) + 1]
    span = profiles["high"] - profiles["low"]
    assert np.all(np.abs(readback - _blend(alpha_next, profiles)) <= 0.0051 * span + 1e-6)
    # The motion started at alpha0's gains (the high profile), so the first tick is no step.
    ticks = _no_gain_step(timing, profiles)
    assert np.allclose(ticks[0], profiles["high"])
    # High before the fault (a late answer on a loaded machine may dip it: the maximum), low after
    # it (slew: 200 ticks = 12 steps), and low at the end of the release.
    assert np.allclose(record["stiffness"][:90].max(axis=0), profiles["high"])
    assert np.allclose(record["stiffness"][-1], profiles["low"])
    assert np.allclose(ticks[-1], profiles["low"])
    assert timing["inference"]["median_ms"] == pytest.approx(133.3, abs=2.0)
    assert timing["dispatch"]["median_ms"] == pytest.approx(400.0, abs=2.0)


def test_frozen_camera_sends_low(tiny_policy, profiles, tmp_path):
    record, _, _ = _camera_fault_trial(tmp_path, tiny_policy, "frozen", 1.5, 4)
    assert np.allclose(record["stiffness"][:45].max(axis=0), profiles["high"])
    assert np.allclose(record["stiffness"][-1], profiles["low"])


def test_stalled_camera_is_a_missing_image_then_ends_the_trial(tiny_policy, profiles, tmp_path):
    record, _, timing = _camera_fault_trial(tmp_path, tiny_policy, "stall", 1.5, 10,
                                            event="missing_image")
    result = timing["result"]
    assert result["failure_reason"] == "camera", result
    # stalled at 1.5 s (wall), lost after robot.camera_lost_s = 1 s more (robot time, which
    # franky-sim slows on a loaded machine): ended long before its 10 s
    assert 30 < len(record["joint_target"]) < 5 * 30
    assert np.allclose(record["stiffness"][-1], profiles["low"])
    assert np.allclose(np.asarray(timing["gains_ticks"])[-1], profiles["low"])


def test_slow_policy_never_holds_up_the_reference(tiny_policy, profiles, tmp_path):
    # Every answer 0.3 s late, past the 133 ms deadline: a bridge that waited on the policy
    # would miss 150 ticks at a time.
    with sim_server():
        done = run_deploy(tmp_path, tiny_policy, "robot.duration_s=4",
                          "robot.policy_extra_latency_s=0.3")
    assert done.returncode == 0, done.stderr[-3000:]
    record, _, timing, _ = outputs(tmp_path)
    events = timing["result"]["events"]
    assert events["inference_late"] > 0  # the watchdog fired ...
    assert events["result_applied"] >= events["inference"] - 1 > 0  # ... the answers still count
    assert timing["tick_late_ms"]["max"] < 50.0  # functional: nothing waited 300 ms
    # From each deadline to its answer (~170 ms, 80 ticks) alpha slews down; the answer lifts it.
    assert np.min(record["stiffness"][:, 0]) < profiles["high"][0] - 40
    _no_gain_step(timing, profiles)


# Mid-trial: the trial has recorded 2 s of the robot's time (the robot's clock, not the wall's:
# franky-sim runs at a fraction of real time on a loaded machine), long before its 20 s.
MID_TRIAL_STEPS = 60


def _wait_for(log: StderrLog, predicate, what: str):
    """``wait_until`` on the bridge's stderr; fails at once if pact.deploy has exited."""
    return wait_until(predicate, WAIT_S, what, process=log.process,
                      details=lambda: "pact.deploy's stderr:\n" + log.text()[-3000:])


def _started_trial(out: Path, policy: Path, **popen) -> tuple[subprocess.Popen, int, StderrLog]:
    """``pact.deploy`` for a 20 s trial, once it has recorded MID_TRIAL_STEPS steps:
    (process, policy pid, its stderr)."""
    bridge = subprocess.Popen(deploy_command(out, policy, "robot.duration_s=20"), cwd=ROOT,
                              stderr=subprocess.PIPE, text=True, **popen)
    log = StderrLog(bridge)
    try:
        pid = _wait_for(log, lambda: policy_pid(log.text()), "pact.deploy to start its trial")
        _wait_for(log, lambda: log.steps() >= MID_TRIAL_STEPS,
                  f"the trial to record {MID_TRIAL_STEPS} steps")
    except BaseException:
        bridge.kill()
        bridge.wait()
        raise
    return bridge, pid, log


def test_killed_policy_ends_the_trial_holding_compliantly(tiny_policy, profiles, tmp_path):
    with sim_server():
        bridge, pid, log = _started_trial(tmp_path, tiny_policy)
        os.kill(pid, signal.SIGKILL)  # the policy process dies mid-trial
        stderr = log.finish()
    assert bridge.returncode == 0, stderr[-3000:]
    record, _, timing, _ = outputs(tmp_path)
    result = timing["result"]
    assert result["failure_reason"] == "policy" and "code -9" in result["details"]["stopped"]
    assert len(record["joint_target"]) < 5 * 30  # ended at once, long before its 20 s
    # The release held the last target while the gains slewed to the low profile.
    _released_then_held(record, timing)
    assert np.allclose(np.asarray(timing["gains_ticks"])[-1], profiles["low"])
    _no_gain_step(timing, profiles)


def _release_ticks(record: dict, timing: dict) -> int:
    """Ticks run after the trial's last step: the release (the trial's steps 0..N-1 span
    round(N * 500 / 30) ticks, pact.control.loop.TickSchedule; gains_ticks has one more row,
    read before the first tick)."""
    return len(timing["gains_ticks"]) - 1 - round(len(record["joint_target"]) * 500 / 30)


def _released_then_held(record: dict, timing: dict) -> None:
    """The end (issue 43): robot.release_s = 1 s (500 ticks) of slew to the low profile, then
    the box held there until the person lets go (robot.letgo_s = 0.3 s quiet, 150 ticks) or
    robot.end_hold_s = 5 s (2500 ticks) has passed; only then the stop."""
    end_hold = timing["result"]["details"]["end_hold"]
    assert _release_ticks(record, timing) == 500 + end_hold["ticks_after_release"]
    held = end_hold["ticks_after_release"]
    assert (150 <= held <= 2500) if end_hold["let_go"] else held == 2500


def _interrupted_trial(tmp_path, policy, signals: int) -> tuple[dict, dict, str]:
    """A 20 s trial sent a SIGINT to its whole process group mid-trial, as a terminal's Ctrl-C,
    and with ``signals=2`` a second one once the release has begun: (record, timing, stderr)."""
    with sim_server():
        bridge, _, log = _started_trial(tmp_path, policy, start_new_session=True)
        os.killpg(bridge.pid, signal.SIGINT)
        if signals == 2:
            _wait_for(log, lambda: log.count("releasing to the low profile"),
                      "the release after the first Ctrl-C")
            os.killpg(bridge.pid, signal.SIGINT)
        stderr = log.finish()
    assert bridge.returncode == 0, stderr[-3000:]
    record, _, timing, _ = outputs(tmp_path)
    return record, timing, stderr


def test_first_ctrl_c_releases_to_low_with_the_policy_still_answering(tiny_policy, profiles,
                                                                      tmp_path):
    record, timing, stderr = _interrupted_trial(tmp_path, tiny_policy, 1)
    result = timing["result"]
    assert result["failure_reason"] == "operator_stop"
    assert "inference_error" not in result["events"]  # the worker ignored the Ctrl-C
    assert len(record["joint_target"]) < 10 * 30
    ticks = _no_gain_step(timing, profiles)  # released by the slew limiter ...
    assert np.allclose(ticks[-1], profiles["low"])  # ... all the way to the low profile
    _released_then_held(record, timing)


def test_second_ctrl_c_stops_at_once(tiny_policy, profiles, tmp_path):
    record, timing, stderr = _interrupted_trial(tmp_path, tiny_policy, 2)
    assert "stopping the motion at once" in stderr
    result = timing["result"]
    assert result["failure_reason"] == "operator_stop"
    assert "second stop signal" in result["details"]["stopped"]
    assert _release_ticks(record, timing) < 250  # not the whole 1 s (500-tick) release


def test_robot_vanishing_mid_trial_still_leaves_its_records(tiny_policy, tmp_path):
    with sim_server() as server:
        bridge, _, log = _started_trial(tmp_path, tiny_policy)
        server.kill()  # the robot is gone mid-trial: no state, no clock
        stderr = log.finish()
    record, _, timing, _ = outputs(tmp_path)
    result = timing["result"]
    assert result["failure_reason"] in ("robot_error", "communication_constraint", "exception")
    assert MID_TRIAL_STEPS <= len(record["joint_target"]) < 10 * 30
    if result["failure_reason"] == "exception":  # raised again after the records were written
        assert bridge.returncode == 1 and "RobotClockStalled" in stderr, stderr[-2000:]


def _refused(done: subprocess.CompletedProcess, out: Path, *words: str) -> None:
    assert done.returncode == 1, done.stderr[-3000:]
    for word in words:
        assert word in done.stderr, done.stderr[-3000:]
    assert not (out / "runs" / "deploy").exists() or not list(
        (out / "runs" / "deploy").glob("*.zip"))


def test_wrong_robot_model_is_refused(tiny_policy, tmp_path):
    import franky_sim

    urdf = (Path(franky_sim.__file__).parent / "assets" / "fr3_clean.urdf").read_text()
    joint4 = urdf.index('<joint name="joint4"')
    origin = urdf.index('xyz="0.0825 0 0"', joint4)  # link 3 -> 4 offset, 82.5 mm on the FR3
    wrong = tmp_path / "wrong.urdf"
    wrong.write_text(urdf[:origin] + 'xyz="0.0875 0 0"' + urdf[origin + 16:])  # 5 mm off
    with sim_server(None, "--served-urdf", str(wrong)):
        done = run_deploy(tmp_path, tiny_policy, "robot.duration_s=2")
    _refused(done, tmp_path, "robot model libfranka built from the URDF", "refusing to move")


def test_robot_error_needs_an_acknowledgement(tiny_policy, tmp_path):
    with sim_server(None, "--start-in-error"):
        done = run_deploy(tmp_path / "refused", tiny_policy, "robot.duration_s=1")
    _refused(done, tmp_path / "refused", 'reports ["joint_reflex"]', "robot.recover=true")
    with sim_server(None, "--start-in-error") as server:
        done = run_deploy(tmp_path, tiny_policy, "robot.duration_s=1", "robot.recover=true")
        server.kill()
        log = server.stdout.read()
    assert done.returncode == 0, done.stderr[-3000:]
    assert "error recovered by the client" in log
    _, _, timing, _ = outputs(tmp_path)
    assert "joint_reflex" in timing["result"]["details"]["recovered_error"]


def test_bias_above_half_the_reflex_threshold_is_refused(tiny_policy, tmp_path):
    # franky-sim's joint 4 reads +22.5 N m at rest: over half of the default 18 N m threshold
    with sim_server():
        done = subprocess.run([a for a in deploy_command(tmp_path, tiny_policy)
                               if a != FRANKY_SIM_THRESHOLDS], cwd=ROOT, capture_output=True,
                              text=True, timeout=120)
    _refused(done, tmp_path, "tau_ext bias on joint 4", "half its reflex threshold")


def test_dry_run_moves_nothing(tiny_policy, tmp_path):
    # at the default runtime (auto): the policy process resolves it and the result records it
    with sim_server():
        done = run_deploy(tmp_path, tiny_policy, "--dry-run", "robot.duration_s=3",
                          "controller.inference_runtime=auto")
    assert done.returncode == 0, done.stderr[-3000:]
    record, meta, timing, _ = outputs(tmp_path)
    assert meta["dry_run"] is True and timing["gains_readback"] == []
    details = timing["result"]["details"]
    assert details["inference_runtime"] == "openvino"
    assert "within" in details["inference_runtime_choice"]
    q = record["joint_position"]
    assert np.max(np.ptp(q, axis=0)) < 1e-3  # within noise: nothing was commanded
    assert timing["result"]["events"]["inference"] > 0  # yet the policy ran


def test_start_away_from_start_pose_is_refused(tiny_policy, tmp_path):
    away = list(HOME_Q)
    away[0] += 0.2
    with sim_server(q0=away):
        done = run_deploy(tmp_path, tiny_policy, "robot.duration_s=2")
    _refused(done, tmp_path, "refusing to start: joint 1")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGHUP])
def test_a_stop_during_the_bias_window_aborts_before_any_motion(tiny_policy, tmp_path, signum):
    """Issue 43: a stop before the motion (here while tau_ext is zeroed at rest) aborts the
    trial; no motion is started, so no episode, no tick and no gains were ever sent."""
    with sim_server():
        bridge = subprocess.Popen(deploy_command(tmp_path, tiny_policy, "robot.bias_window_s=3"),
                                  cwd=ROOT, stderr=subprocess.PIPE, text=True,
                                  start_new_session=True)
        log = StderrLog(bridge)
        _wait_for(log, lambda: log.count("zeroing tau_ext"), "the bias window")
        os.killpg(bridge.pid, signum)
        stderr = log.finish()
    assert bridge.returncode != 0, stderr[-3000:]
    name = signal.Signals(signum).name
    assert f"{name} from the operator during the bias window: aborted, no motion was started" \
        in stderr, stderr[-3000:]
    assert "steps recorded" not in stderr and "trial ended" not in stderr
    assert not list((tmp_path / "runs" / "deploy").glob("episode_*.zip"))


def test_sigterm_mid_trial_releases_to_low_like_ctrl_c(tiny_policy, profiles, tmp_path):
    with sim_server():
        bridge, _, log = _started_trial(tmp_path, tiny_policy, start_new_session=True)
        os.killpg(bridge.pid, signal.SIGTERM)
        stderr = log.finish()
    assert bridge.returncode == 0, stderr[-3000:]
    record, _, timing, _ = outputs(tmp_path)
    assert timing["result"]["failure_reason"] == "operator_stop"
    assert "SIGTERM" in timing["result"]["details"]["stopped"]
    assert np.allclose(_no_gain_step(timing, profiles)[-1], profiles["low"])
    _released_then_held(record, timing)
    assert "command_guard" in timing["result"]["details"]  # every tick was guarded


def test_a_stalled_bridge_is_held_low_by_the_robot_side_watchdog(tiny_policy, profiles,
                                                                 tmp_path):
    """Issue 43: the Python side stops refreshing for 0.5 s (a rehearsal stall 2 s into the
    trial); franky's control thread swaps in the low-profile hold by itself within
    robot.watchdog_s, and the bridge ends the trial (watchdog) when it wakes."""
    with sim_server():
        done = run_deploy(tmp_path, tiny_policy, "robot.duration_s=6",
                          "robot.rehearsal_stall_at_s=2", "robot.rehearsal_stall_s=0.5",
                          "robot.rehearsal_watchdog_probe=true")
    assert done.returncode == 0, done.stderr[-3000:]
    _, _, timing, _ = outputs(tmp_path)
    details = timing["result"]["details"]
    assert timing["result"]["failure_reason"] == "watchdog", details["stopped"]
    # the stall on the robot's clock (franky-sim runs behind real time on a loaded machine)
    assert details["watchdog"]["gap_ms"] > details["watchdog"]["bound_ms"] == 100
    # the hold ran on the robot side during the stall: within the bound (plus a step's re-arm
    # period and two ticks) of the stall's start
    stall_ms = 2000.0
    assert stall_ms < details["watchdog_hold_ran_ms"] < stall_ms + 100 + 34 + 4
