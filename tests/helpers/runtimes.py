"""The sampling runtime of the tests that run stages.

``controller.inference_runtime=auto`` (the default) exports and compiles an OpenVINO graph of a
policy before its first trial: 6-12 s a process for a policy no process has exported before,
which is every tiny policy a test trains or makes, for the few hundred samples a test draws. So
the tests that run stages as subprocesses sample on torch, the reference, and the default itself
runs where it is the subject: tests/model/test_model_graph.py (auto's choice and its record),
tests/pipeline/test_pipeline_smoke.py (the whole pipeline at its defaults) and the robot's
policy process (tests/robot/test_robot_parts.py, test_deploy_franky.py's dry run).
"""

from __future__ import annotations

REFERENCE_RUNTIME = "controller.inference_runtime=torch"


def on_reference_runtime(overrides) -> list[str]:
    """``overrides`` sampling on torch, unless they name a runtime themselves or run a multirun
    (whose job folders are named after every override: one more can pass the file system's
    255-character limit)."""
    overrides = list(overrides)
    if any(o.lstrip("+").startswith("controller.inference_runtime=") or o in ("-m", "--multirun")
           for o in overrides):
        return overrides
    return [*overrides, REFERENCE_RUNTIME]
