"""Test-only (tests/fakes/fake_trials.py): a subprocess started with PACT_FAKE_TRIALS runs the
fake trials it names. Python imports this module at start-up when this folder is on PYTHONPATH."""

import os

if os.environ.get("PACT_FAKE_TRIALS"):
    import fake_trials

    fake_trials.install(os.environ["PACT_FAKE_TRIALS"])
