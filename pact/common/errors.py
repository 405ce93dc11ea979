"""Errors a user can fix, in a module of their own so that every layer can raise them.

The data, model and control layers import this module, never the Hydra CLI (``pact.config.cli``), so
loading a policy for inference on a robot does not pull in Hydra.
"""

from __future__ import annotations


class PactError(RuntimeError):
    """An error the user can fix (bad file, bad value). Printed without a traceback, exit 1."""


class NotImplementedStage(PactError):
    """A stage that a later issue builds. Exit code 2, never a fake success."""
