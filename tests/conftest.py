"""Fixtures every test folder shares."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "fakes"))
# Helpers every test folder imports by name (``from waiting import wait_until``).
sys.path.insert(0, str(Path(__file__).resolve().parent / "helpers"))
import fake_trials  # noqa: E402

# Exported sampling graphs (pact.model.graph.graph_cache_dir) go to a folder of this run, not the
# user's ~/.cache; subprocesses and xdist workers inherit it, so each graph is exported once.
if not os.environ.get("PACT_CACHE_DIR"):
    import tempfile

    os.environ["PACT_CACHE_DIR"] = tempfile.mkdtemp(prefix="pact-test-cache-")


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
