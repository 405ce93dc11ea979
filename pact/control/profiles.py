"""Stiffness and damping profiles of the paper's Table I (FR3, joint space, per joint 1..7).

These NumPy constants are the single source for code and tests; the YAML files in
``conf/controller/profile/`` are what a run uses, and a test checks the two agree.
Units: K in N m / rad, D in N m s / rad.
"""

from __future__ import annotations

import numpy as np

NUM_JOINTS = 7

LOW_K = np.array([70.0, 70.0, 230.0, 90.0, 30.0, 20.0, 10.0])
LOW_D = np.array([7.0, 7.0, 12.0, 6.0, 2.0, 1.0, 1.0])

MEDIUM_K = np.array([200.0, 200.0, 370.0, 220.0, 100.0, 40.0, 30.0])
MEDIUM_D = np.array([20.0, 20.0, 30.0, 18.0, 8.0, 3.0, 3.0])

HIGH_K = np.array([300.0, 300.0, 450.0, 310.0, 200.0, 110.0, 100.0])
HIGH_D = np.array([40.0, 40.0, 50.0, 30.0, 20.0, 10.0, 10.0])

# name -> (K, D); the names are the ones conf/controller/profile/<name>.yaml uses.
PROFILES: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "low": (LOW_K, LOW_D),
    "medium": (MEDIUM_K, MEDIUM_D),
    "high": (HIGH_K, HIGH_D),
}

for _k, _d in PROFILES.values():
    _k.setflags(write=False)  # shared constants: a caller must never change Table I in place
    _d.setflags(write=False)
