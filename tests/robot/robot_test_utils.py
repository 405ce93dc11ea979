"""Helpers of the robot-bridge tests: a franky-sim server and ``python -m pact.deploy`` runs.

The bridge is only ever exercised as the real command in its own process (as a lab runs it),
against ``python -m pact.robot.sim_server`` on 127.0.0.1 (franky-sim's fixed port 1337, so one
server at a time; a server serves one client and exits when it leaves).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
from contextlib import contextmanager
from pathlib import Path

import pytest
from runtimes import on_reference_runtime

from pact.robot.sim_server import REHEARSAL_THRESHOLDS, serving

ROOT = Path(__file__).resolve().parents[2]
HOME_Q = [0.0, -0.625, 0.0, -2.35, 0.0, 3.296, 0.0]  # sim.robot.home_q
# sigma_min above any spread the random tiny policy makes: sigma_norm 0, alpha 1 (the high
# profile) until a fault, so a fault's drop to the low profile is visible in the gains.
HIGH_ALPHA_CALIBRATION = {"sigma_min": 50.0, "sigma_max": 100.0}


def make_tiny_policy(out_dir: Path, **kwargs) -> Path:
    """The reliability suite's random tiny policy, starting at HOME_Q (one helper for both)."""
    sys.path.insert(0, str(ROOT / "tests" / "reliability"))
    from reliability_utils import make_tiny_policy as make

    return make(out_dir, HOME_Q, **kwargs)


def require_franky() -> None:
    """Skip without the robot extra, unless PACT_REQUIRE_ROBOT=1 (CI) makes that a failure."""
    for module in ("franky", "franky_sim"):
        try:
            __import__(module)
        except ImportError:
            if os.environ.get("PACT_REQUIRE_ROBOT") == "1":
                pytest.fail(f"{module} is missing but PACT_REQUIRE_ROBOT=1: pip install -e "
                            "'.[robot]'")
            pytest.skip(f"{module} not installed (pip install -e '.[robot]')")


@contextmanager
def sim_server(q0: list[float] | None = None, *hooks: str, timeout_s: float = 60.0):
    """A franky-sim FR3 at 127.0.0.1, started at q0 (default: home), killed afterwards;
    ``hooks``: sim_server's test flags (--served-urdf PATH, --start-in-error)."""
    flags = list(hooks) + (["--q0", ",".join(str(v) for v in q0)] if q0 is not None else [])
    with serving(*flags, timeout_s=timeout_s, cwd=str(ROOT)) as server:
        yield server


FRANKY_SIM_GROUP = "franky_sim"  # the pytest-xdist group of every test that starts a server
FRANKY_SIM_THRESHOLDS = REHEARSAL_THRESHOLDS  # its reason: pact.robot.sim_server
# test_bias_above_half_the_reflex_threshold_is_refused runs the default thresholds.


def deploy_command(out: Path, policy: Path, *overrides: str) -> list[str]:
    return [sys.executable, "-m", "pact.deploy", "robot.host=127.0.0.1", "robot.realtime=ignore",
            "robot.camera.kind=synthetic", f"policy={policy}", "preset=smoke", "logger=none",
            f"paths.output_dir={out}", f"hydra.run.dir={out}/hydra", FRANKY_SIM_THRESHOLDS,
            *on_reference_runtime(overrides)]


def run_deploy(out: Path, policy: Path, *overrides: str, timeout_s: float = 120.0
               ) -> subprocess.CompletedProcess:
    return subprocess.run(deploy_command(out, policy, *overrides), cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout_s)


def policy_pid(stderr_line: str) -> int | None:
    match = re.search(r"\(pid (\d+)\)", stderr_line)
    return int(match.group(1)) if match else None


class StderrLog:
    """A running ``pact.deploy``'s stderr, read line by line on a thread: the pipe never fills,
    and the test waits on what the bridge reports (pact.robot.franky_robot's progress lines)
    rather than on wall time."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.process, self.lines = process, []
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        for line in self.process.stderr:
            self.lines.append(line)

    def text(self) -> str:
        return "".join(list(self.lines))

    def count(self, fragment: str) -> int:
        return sum(fragment in line for line in list(self.lines))

    def steps(self) -> int:
        """The steps the trial has recorded so far, as its last progress line says (0 before
        the first: one a second of the robot's time)."""
        found = re.findall(r"pact\.deploy: (\d+) steps recorded", self.text())
        return int(found[-1]) if found else 0

    def finish(self, timeout_s: float = 120.0) -> str:
        """Waits for the process to exit and its stderr to end; returns all of it."""
        self.process.wait(timeout=timeout_s)
        self._thread.join(timeout_s)
        assert not self._thread.is_alive(), "stderr still open after pact.deploy exited"
        return self.text()


def outputs(out: Path) -> tuple[dict, dict, dict, Path]:
    """(episode record, its meta, timing, episode path) of the run's one trial."""
    from pact.data.episode_file import load_episode

    folder = out / "runs" / "deploy"
    (episode,) = sorted(folder.glob("episode_*.zip"))
    (timing,) = sorted(folder.glob("timing_*.json"))
    (result,) = sorted(folder.glob("result_*.json"))
    record, meta = load_episode(episode)
    return record, meta, {**json.loads(timing.read_text()),
                          "result": json.loads(result.read_text())}, episode
