"""Connecting to an FR3 through franky, and the one process setting that makes it safe.

libfranka's robot-model loader (``franka::RobotModel``: pinocchio parsing the URDF the robot
serves) reads uninitialised heap memory inside ``franky.Robot(...)``. Measured with
franky-control 2.0 (libfranka 0.21.2) against franky-sim 1.0: whether that read is a harmless
zero or a wild pointer (a segfault) depends on what else the process loaded: a bare
``import franky; franky.Robot(...)`` connects, the same after ``import yaml``, ``cv2``, ``hydra``
or ``pact`` crashes every time (3 of 3 each). With glibc's ``MALLOC_PERTURB_=255`` every new
allocation is zero-filled, and all of those connect (and the bridge runs its trials). So
``pact.deploy`` re-executes itself once with that variable set (``ensure_zeroed_heap``), and
``connect`` refuses, with this explanation, to open a connection in a process without it.
"""

from __future__ import annotations

import os
import sys

try:
    import franky
except ImportError:  # the optional extra is not installed; connect() says so when used
    franky = None

HEAP_VARIABLE, HEAP_VALUE = "MALLOC_PERTURB_", "255"  # glibc: zero-fill every allocation


class ConnectError(RuntimeError):
    """The robot could not be reached, or not safely (the message says why)."""


def ensure_zeroed_heap(module: str) -> None:
    """Re-execute ``python -m <module> <same args>`` with MALLOC_PERTURB_=255, once."""
    if os.environ.get(HEAP_VARIABLE) == HEAP_VALUE:
        return
    env = {**os.environ, HEAP_VARIABLE: HEAP_VALUE}
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, "-m", module, *sys.argv[1:]], env)


def connect(host: str, realtime: str = "enforce"):
    """A franky.Robot for ``host``; ConnectError (naming the host) when that is not possible."""
    if franky is None:
        raise ConnectError("the robot bridge needs franky-control: pip install -e '.[robot]'")
    if os.environ.get(HEAP_VARIABLE) != HEAP_VALUE:
        raise ConnectError(f"connecting needs {HEAP_VARIABLE}={HEAP_VALUE} in the environment "
                           "(libfranka's model loader reads uninitialised memory; see "
                           "pact/robot/connect.py); python -m pact.deploy sets it itself")
    config = (franky.RealtimeConfig.Enforce if realtime == "enforce"
              else franky.RealtimeConfig.Ignore)
    try:
        return franky.Robot(host, realtime_config=config)
    except franky.Exception as err:
        raise ConnectError(f"robot.host={host}: {type(err).__name__}: {err}") from None
