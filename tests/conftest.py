"""Fixtures every test folder shares."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "fakes"))
import fake_trials  # noqa: E402


def _switch_on(monkeypatch: pytest.MonkeyPatch, **fakes: str) -> None:
    for folder in fake_trials.FAKE_DIRS:
        monkeypatch.syspath_prepend(str(folder))
    for key, value in fake_trials.environment(**fakes).items():
        if os.environ.get(key) != value:
            monkeypatch.setenv(key, value)
    fake_trials.install(fake_trials.spec_text(**fakes), monkeypatch.setattr)


@pytest.fixture
def fake_trials_on(monkeypatch):
    """The fake trials (fake_trial.run_trial, fake_trial.run_relabelled_trial) in this process,
    and, through the environment, in every subprocess and worker the test starts."""
    _switch_on(monkeypatch)


@pytest.fixture(scope="module")
def fake_trials_for_the_module():
    """``fake_trials_on`` for a whole module, its module-scoped fixtures included."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        _switch_on(monkeypatch)
        yield
