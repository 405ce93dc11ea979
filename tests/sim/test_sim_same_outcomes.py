"""Same seeds, same records: scripted trials reproduce their golden records on any machine.

``golden/scripted_records.npz`` holds every array of four scripted records (32x24 tiny-renderer
images included) and their outcomes. The outcome, length and phase sequence must match exactly;
each array must match within the tolerance of ``TOLERANCE`` below, in the array's own unit.

How the tolerances were set (measured when the goldens were written):
- A different CPU code path: the same trials with glibc's FMA/AVX2 math kernels switched off
  (``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-FMA4,-AVX``), which moves every libm result by
  an ulp, differed by at most 1.5e-8 N m in torque and 5e-10 rad in joint position over these
  cases. Rebuilt wheels (pybullet 3.2.6 against 3.2.7, numpy 1.26 / 2.2 / 2.3 / 2.4, numpy's
  SIMD dispatch switched off, OpenCV 4.12 against 5.1) gave bit-identical records.
- A real change: shifting the 500 Hz q_d interpolation by half a tick (``(i + 0.5) / n`` in
  ``pact.control.loop.interpolate_target``) moved joint positions by 5e-4 to 3.5e-3 rad, torques by
  0.03 to 0.1 N m and the partner's force by 0.05 to 0.2 N, with the same outcomes.
So each tolerance sits at least 1000x above the first and at least 25x below the second.

Why these four cases: the scripted expert's trials are not all this stable. In
backward-low-5-expert (the old golden case) the one-ulp libm change flips one of the expert's
discrete decisions at step 293 and the trajectories part by up to 0.07 rad while the outcome stays
the same; two other expert cases of the six probed moved at the float32 resolution. A golden test
must not sit on such a knife edge, so it uses cases that agreed across both code paths. This is
also why results tables carry the spread of a second machine: see docs/results/reproducibility.md.

The goldens were written by the current code, whose records matched the sha256 digests of the
pre-redesign harness (commit 69b53fe) on the machine that wrote those digests. To re-derive them
after a deliberate change to the physics, the partner or the loop, run
``python tests/sim/test_sim_same_outcomes.py --write`` and say why in the commit.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sim_test_utils import load_configs  # noqa: E402

from pact.experiment.trials import run_scripted_trial  # noqa: E402

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("test_sim_same_outcomes")

GOLDEN = Path(__file__).resolve().parent / "golden" / "scripted_records.npz"
CASES = [("backward", "low", 1, "expert"), ("right", "high", 4, "expert"),
         ("forward", "high", 3, "wrong"), ("left", "high", 3, "hold")]

# Absolute tolerance per record key, in the key's unit (rad, rad/s, N m, m or quaternion, N).
TOLERANCE = {
    "joint_position": 1e-5, "joint_target": 1e-5, "joint_velocity": 1e-4,
    "external_torque": 1e-4, "human_force": 1e-4, "box_pose": 1e-5,
    "stiffness": 1e-4, "damping": 1e-4,
}
# Images (uint8): a rendered pixel may flip at an edge; the frame's mean must not move.
IMAGE_MEAN_LEVELS = 0.25  # mean |difference| per frame, in 8-bit levels
EXACT = ("phase",)


def case_id(case) -> str:
    return "-".join(map(str, case))


def scripted_record(case) -> tuple[dict, dict]:
    sim_cfg, human_cfg = load_configs()
    sim_cfg["camera"].update(width=32, height=24, renderer="tiny")
    direction, gains, seed, controller = case
    return run_scripted_trial(sim_cfg, human_cfg, direction, gains, seed, controller,
                              record=True, render=True)


def compare_to_golden(record: dict, meta: dict, golden: dict, name: str) -> list[str]:
    """Every way ``record`` departs from the golden arrays of case ``name`` (empty: it matches)."""
    faults = []
    outcome = (str(meta["failure_reason"]), int(meta["length"]))
    expected = (str(golden[f"{name}/failure_reason"]), int(golden[f"{name}/length"]))
    if outcome != expected:
        faults.append(f"outcome {outcome} != golden {expected}")
    keys = {k.split("/", 1)[1] for k in golden if k.startswith(name + "/")} - {
        "failure_reason", "length"}
    if set(record) != keys:
        faults.append(f"record keys {sorted(record)} != golden {sorted(keys)}")
    for key in sorted(keys & set(record)):
        got, want = np.asarray(record[key]), golden[f"{name}/{key}"]
        if got.shape != want.shape:
            faults.append(f"{key}: shape {got.shape} != golden {want.shape}")
        elif key in EXACT:
            if not np.array_equal(got, want):
                faults.append(f"{key}: first differs at step {np.argmax(got != want)}")
        elif key == "image":
            frame_mean = np.abs(got.astype(np.int16) - want.astype(np.int16)).reshape(
                len(got), -1).mean(axis=1)
            if frame_mean.size and frame_mean.max() > IMAGE_MEAN_LEVELS:
                faults.append(f"image: frame {int(frame_mean.argmax())} differs by "
                              f"{frame_mean.max():.2f} levels on average (> {IMAGE_MEAN_LEVELS})")
        else:
            error = np.abs(got.astype(np.float64) - want.astype(np.float64))
            if error.size and error.max() > TOLERANCE[key]:
                step = int(np.argmax(error.reshape(len(error), -1).max(axis=1) > TOLERANCE[key]))
                faults.append(f"{key}: max |diff| {error.max():.3g} > {TOLERANCE[key]:g} "
                              f"(first at step {step})")
    return faults


@pytest.fixture(scope="module")
def golden() -> dict:
    with np.load(GOLDEN) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_scripted_records_match_their_goldens(case, golden):
    record, meta = scripted_record(case)
    assert compare_to_golden(record, meta, golden, case_id(case)) == []


def test_the_comparison_fails_on_a_half_tick_shift(golden, monkeypatch):
    """The tolerances are tight enough to see a real change: q_d half a tick early."""
    import pact.control.loop as loop

    def shifted(previous, target, tick, ticks):
        return previous + (tick + 0.5) / ticks * (target - previous)

    monkeypatch.setattr(loop, "interpolate_target", shifted)
    case = CASES[2]  # the shortest record
    record, meta = scripted_record(case)
    faults = compare_to_golden(record, meta, golden, case_id(case))
    assert any(f.startswith("joint_position") for f in faults), faults
    assert any(f.startswith("external_torque") for f in faults), faults


def write_goldens() -> None:
    arrays = {}
    for case in CASES:
        record, meta = scripted_record(case)
        name = case_id(case)
        arrays.update({f"{name}/{k}": np.asarray(v) for k, v in record.items()})
        arrays[f"{name}/failure_reason"] = np.array(str(meta["failure_reason"]))
        arrays[f"{name}/length"] = np.array(int(meta["length"]))
    GOLDEN.parent.mkdir(exist_ok=True)
    np.savez_compressed(GOLDEN, **arrays)
    print(f"wrote {GOLDEN.name}: {len(CASES)} cases, {GOLDEN.stat().st_size} bytes")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/sim/test_sim_same_outcomes.py --write")
    write_goldens()
