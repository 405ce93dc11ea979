"""Fixtures of the sim tests."""

from __future__ import annotations

import pybullet as p
import pytest
from partner_rig import KinematicWorld


@pytest.fixture
def world():
    w = KinematicWorld()
    yield w
    p.disconnect(w.client)
