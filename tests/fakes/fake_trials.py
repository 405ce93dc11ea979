"""Test-only: run fake trials instead of the PyBullet harness, in this process and in every
``python -m pact.<verb>`` subprocess and worker a test starts.

pact has no seam for this: the collector looks ``run_scripted_trial`` and
``run_relabelled_trial`` up on their modules at call time, and a test replaces them there. In
process the ``fake_trials`` fixture (tests/conftest.py) does it; in a subprocess
``sitecustomize.py`` beside this file does it at interpreter start-up, reading
``PACT_FAKE_TRIALS`` (``scripted=module.function;dagger=module.function``), with this folder and
the fakes' folders on ``PYTHONPATH`` (``environment``).
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
FAKE_DIRS = (TESTS / "fakes", TESTS / "data", TESTS / "reliability")
ENV = "PACT_FAKE_TRIALS"
TARGETS = {"scripted": ("pact.experiment.trials", "run_scripted_trial"),
           "dagger": ("pact.experiment.dagger", "run_relabelled_trial")}
DEFAULT = {"scripted": "fake_trial.run_trial", "dagger": "fake_trial.run_relabelled_trial"}


def spec_text(**fakes: str) -> str:
    """``scripted=...;dagger=...`` for ``PACT_FAKE_TRIALS``: the given fakes, or both defaults
    when none is given (a kind not named keeps the real harness trial)."""
    return ";".join(f"{kind}={dotted}" for kind, dotted in (fakes or DEFAULT).items())


def environment(base: dict[str, str] | None = None, **fakes: str) -> dict[str, str]:
    """``base`` (default: os.environ) with the fakes switched on for a subprocess."""
    env = dict(os.environ if base is None else base)
    paths = [str(p) for p in FAKE_DIRS] + [env.get("PYTHONPATH", "")]
    env.update({ENV: spec_text(**fakes), "PYTHONPATH": os.pathsep.join(p for p in paths if p)})
    return env


def install(spec: str, setattr_fn=setattr) -> None:
    """Replace each named harness trial by its fake (``setattr_fn``: a monkeypatch's, in
    process, so the test undoes it)."""
    for item in filter(None, spec.split(";")):
        kind, _, dotted = item.partition("=")
        module_name, attribute = TARGETS[kind.strip()]
        fake_module, _, fake_name = dotted.strip().rpartition(".")
        fake = getattr(importlib.import_module(fake_module), fake_name)
        setattr_fn(importlib.import_module(module_name), attribute, fake)
