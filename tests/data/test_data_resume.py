"""Killing a collect part way and re-running it gives the uninterrupted run's store."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from data_test_utils import HERE, ROOT, make_cfg, store_files
from omegaconf import OmegaConf
from waiting import WAIT_S, wait_until

from pact.data.manifest import read_manifest
from pact.experiment.collection import collect

COLLECT_SCRIPT = """
import sys
from omegaconf import OmegaConf
from pact.experiment.collection import collect
collect(OmegaConf.load(sys.argv[1]))
"""


def _episodes_listed(store: Path) -> int:
    try:
        return len(read_manifest(store)["episodes"])
    except Exception:  # not written yet, or caught mid-replace on a slow disk
        return 0


@pytest.mark.parametrize(
    ("sig", "num_workers"),
    [(signal.SIGKILL, 1), (signal.SIGTERM, 1), (signal.SIGTERM, 2)],
)
def test_killed_collect_resumes_to_identical_store(
    tmp_path: Path, sig: int, num_workers: int
) -> None:
    reference = collect(make_cfg(tmp_path / "reference"))

    cfg = make_cfg(tmp_path / "killed", data={"num_workers": num_workers})
    cfg_path = tmp_path / "killed.yaml"
    OmegaConf.save(cfg, cfg_path)
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), str(HERE), os.environ.get("PYTHONPATH", "")]),
        "FAKE_TRIAL_SLEEP": "0.2",  # slows the trials; changes no byte
    }
    process = subprocess.Popen([sys.executable, "-c", COLLECT_SCRIPT, str(cfg_path)], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    store = tmp_path / "killed" / "data" / "unit"
    try:
        wait_until(lambda: _episodes_listed(store) >= 3, WAIT_S,
                   "the collector to list 3 episodes", process=process,
                   details=lambda: (process.communicate()[1].decode()
                                    if process.poll() is not None else ""))
        process.send_signal(sig)
        process.wait(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode != 0
    partial = read_manifest(store)
    assert 3 <= len(partial["episodes"]) < 16 and not partial["complete"]

    collect(cfg)  # resume in this process, at full speed
    resumed, expected = store_files(store), store_files(reference)
    resumed.pop("timings.json")
    expected.pop("timings.json")
    assert resumed.keys() == expected.keys()
    for name in expected:
        assert resumed[name] == expected[name], f"{name} differs from the uninterrupted run"
    assert not list(store.glob(".*.tmp-*"))  # no temporary left behind


NEEDS_TREE = [ROOT / "conf" / "sim" / "default.yaml", ROOT / "conf" / "human" / "v1.yaml"]


@pytest.mark.skipif(not all(p.is_file() for p in NEEDS_TREE),
                    reason="conf/sim and conf/human are not in the tree yet")
def test_hydra_entry_point_smoke(tmp_path: Path) -> None:
    """`python -m pact.collect preset=smoke` with the fake trial: counts, re-run, bad file exit."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), str(HERE), os.environ.get("PYTHONPATH", "")]),
        "HYDRA_FULL_ERROR": "0",
        "WANDB_MODE": "offline",
        "FAKE_TRIAL_STEPS": "20",  # the typed sim config refuses unknown keys like sim.fake_steps
        "FAKE_TRIAL_HW": "120,160",
    }
    command = [
        sys.executable, "-m", "pact.collect", "preset=smoke", f"paths.output_dir={tmp_path}",
        "data.progress=false",
    ]
    first = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    store = tmp_path / "data" / "smoke"
    manifest = read_manifest(store)
    assert manifest["complete"] and len(manifest["episodes"]) == 16
    assert manifest["counts"]["train"]["total"] == 8 and manifest["counts"]["val"]["total"] == 8
    before = {p.name: p.stat().st_mtime_ns for p in store.iterdir()}
    second = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    assert {p.name: p.stat().st_mtime_ns for p in store.iterdir()} == before

    victim = store / manifest["episodes"][3]["file"]
    victim.write_bytes(victim.read_bytes()[:-10])
    third = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert third.returncode == 1
    assert f"{victim}: sha256 does not match the manifest" in third.stderr
    assert "Traceback" not in third.stderr
