"""Makes fake_trial and data_test_utils importable, also in spawned worker processes, and runs
every data test on the fake trials (tests/fakes/fake_trials.py)."""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))


import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def _fake_trials(fake_trials_for_the_module):
    """The data tests record the fake trial, never the PyBullet harness."""
