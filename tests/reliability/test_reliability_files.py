"""Bad files give one clear error naming the file and what is wrong, and a non-zero exit.

Through the CLI (a subprocess: exit 1, ``pact: error: <file>: ...`` on stderr, no traceback) for
the policy directory, calibration.json, the dataset manifest, an episode and Lightning checkpoints;
through the functions for the rest. Checkpoints load with ``weights_only=True``: a pickle that
would run code on load is refused and its code never runs.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from reliability_utils import SMOKE_STORE, run_pact

from pact.common.errors import PactError
from pact.common.thresholds import load_calibration
from pact.data import read_manifest
from pact.data.episode_file import DatasetError, EpisodeReader
from pact.model import load_policy

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("test_reliability_files")

torch.set_num_threads(1)


def copy_policy(tiny_policy_dir: Path, tmp_path: Path) -> Path:
    target = tmp_path / "policy"
    shutil.copytree(tiny_policy_dir, target)
    return target


def assert_one_line_error(result, *named: str) -> None:
    """Exit 1 and a single ``pact: error:`` line naming each of ``named``; no traceback."""
    assert result.returncode == 1, (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
    lines = [line for line in result.stderr.splitlines() if line.startswith("pact: error:")]
    assert len(lines) == 1, result.stderr[-2000:]
    for text in named:
        assert text in lines[0], (text, lines[0])


# --------------------------------------------------------------------------- policy directory
def truncate(path: Path, keep: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


POLICY_DAMAGE = {
    "weights_missing": (lambda p: (p / "model.safetensors").unlink(),
                        "model.safetensors", "not found"),
    "weights_truncated": (lambda p: truncate(p / "model.safetensors"),
                          "model.safetensors", "not a valid safetensors file"),
    "weights_garbage": (lambda p: (p / "model.safetensors").write_bytes(b"\x00" * 64),
                        "model.safetensors", "not a valid safetensors file"),
    "config_bad_json": (lambda p: (p / "config.json").write_text('{"model": '),
                        "config.json", "not valid JSON"),
    "config_unknown_key": (lambda p: _edit_json(p / "config.json",
                                                lambda c: c["model"].update(colour=1)),
                           "config.json", "unknown keys ['colour']"),
    "config_other_network": (lambda p: _edit_json(p / "config.json",
                                                  lambda c: c["model"].update(d_model=32)),
                             "model.safetensors", "weights do not fit"),
    "stats_wrong_action_dim": (lambda p: _edit_json(p / "stats.json", _drop_action_dim),
                               "stats.json", "action stats have 6 dims"),
    "stats_nonfinite": (lambda p: _edit_json(p / "stats.json",
                                             lambda s: s["torque_std"].__setitem__(0, None)),
                        "stats.json", "torque_std"),
    "calibration_bad_json": (lambda p: (p / "calibration.json").write_text("{sigma_min: 1"),
                             "calibration.json", "not valid JSON"),
    "calibration_missing_key": (lambda p: _edit_json(p / "calibration.json",
                                                     lambda c: c.pop("sigma_max")),
                                "calibration.json", "sigma_max"),
    "calibration_inverted": (lambda p: _edit_json(p / "calibration.json",
                                                  lambda c: c.update(sigma_max=0.01)),
                             "calibration.json", "not a valid range"),
}


def _edit_json(path: Path, change) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


def _drop_action_dim(stats: dict) -> None:
    stats["action_mean"] = stats["action_mean"][:6]
    stats["action_std"] = stats["action_std"][:6]


def load_checked(policy_dir: Path) -> None:
    """What eval loads from a policy directory: the policy and its calibration."""
    load_policy(policy_dir)
    load_calibration(policy_dir)


@pytest.mark.parametrize("damage", list(POLICY_DAMAGE))
def test_damaged_policy_directory_is_refused_naming_the_file(damage, tiny_policy_dir, tmp_path):
    policy = copy_policy(tiny_policy_dir, tmp_path)
    load_checked(policy)  # the undamaged copy loads
    change, file_name, message = POLICY_DAMAGE[damage]
    change(policy)
    with pytest.raises((ValueError, OSError, PactError)) as caught:
        load_checked(policy)
    assert str(policy / file_name) in str(caught.value)
    assert message in str(caught.value)


def test_a_folder_without_an_exported_policy_is_refused_naming_the_setting(tiny_policy_dir,
                                                                          tmp_path):
    """Every stage that takes a policy folder (train's init_from, DAgger's driver, eval, deploy,
    diagnose) checks it with pact.common.layout.exported_policy: the error names the setting and the
    missing file."""
    from pact.common.layout import CONFIG_NAME, exported_policy
    from pact.experiment.dagger import check_policy_dir

    policy = copy_policy(tiny_policy_dir, tmp_path)
    assert exported_policy(policy) == policy.resolve()
    (policy / CONFIG_NAME).unlink()
    with pytest.raises(PactError, match=rf"^data.dagger.policy={policy}: no exported policy "
                                        rf"there \({policy.resolve() / CONFIG_NAME} is missing"):
        check_policy_dir(str(policy))
    with pytest.raises(PactError, match=rf"^policy={tmp_path / 'nowhere'}: no exported policy"):
        exported_policy(tmp_path / "nowhere")


def test_nonfinite_weights_are_refused(tiny_policy_dir, tmp_path):
    """A tampered tensor full of NaN would make every inference a fault: refuse it at load."""
    from safetensors.torch import load_file, save_file

    policy = copy_policy(tiny_policy_dir, tmp_path)
    state = load_file(str(policy / "model.safetensors"))
    key = sorted(state)[0]
    state[key] = torch.full_like(state[key], float("nan"))
    save_file(state, str(policy / "model.safetensors"))
    with pytest.raises(ValueError, match=f"model.safetensors: tensor {key!r} has non-finite"):
        load_policy(policy)


@pytest.mark.parametrize("damage", ["weights_truncated", "stats_wrong_action_dim"])
def test_eval_cli_refuses_a_bad_policy_in_one_line(damage, tiny_policy_dir, tmp_path):
    policy = copy_policy(tiny_policy_dir, tmp_path)
    change, file_name, message = POLICY_DAMAGE[damage]
    change(policy)
    result = run_pact("eval", "preset=smoke", "+exp=proposed", f"policy={policy}",
                      "logger=none", f"paths.output_dir={tmp_path / 'out'}", timeout=120)
    assert_one_line_error(result, str(policy / file_name), message)
    assert not (tmp_path / "out" / "runs").exists() or not list(
        (tmp_path / "out").rglob("trial_*.json")), "trials ran on a refused policy"


# --------------------------------------------------------------------------- data store
def test_bad_manifest_and_episode_files_name_the_file(smoke_store, tmp_path):
    store = tmp_path / "store"
    shutil.copytree(smoke_store / "data" / "smoke", store)
    read_manifest(store)
    episode = sorted(store.glob("*.zip"))[0]
    with EpisodeReader(episode) as reader:
        reader.frames()

    manifest = store / "manifest.json"
    original = manifest.read_text()
    for text, message in ((original[: len(original) // 2], "not valid JSON"),
                          (original.replace('"sha256"', '"sha"', 1), "lacks key 'sha256'"),
                          (original.replace('"split": "train"', '"split": "test"', 1),
                           "split is 'test'")):
        manifest.write_text(text)
        with pytest.raises(DatasetError, match=message) as caught:
            read_manifest(store)
        assert str(manifest) in str(caught.value)

    truncate(episode, keep=0.9)
    with pytest.raises(DatasetError, match="truncated or corrupted") as caught:
        EpisodeReader(episode)
    assert str(episode) in str(caught.value)


def flip_byte_in_frame(path: Path) -> None:
    """Change one byte inside the first image member (the zip stays readable, its CRC not)."""
    import zipfile

    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("image/000000.png")
    data = bytearray(path.read_bytes())
    data_start = info.header_offset + 30 + len(info.filename) + len(info.extra)  # local header
    offset = data_start + info.compress_size // 2
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


def test_collect_cli_refuses_a_tampered_episode(smoke_store, tmp_path):
    shutil.copytree(smoke_store / "data", tmp_path / "data")
    episode = sorted((tmp_path / "data" / "smoke").glob("*.zip"))[0]
    flip_byte_in_frame(episode)
    with pytest.raises(DatasetError, match="image/000000.png"):
        EpisodeReader(episode).frame(0)
    result = run_pact("collect", *SMOKE_STORE, f"paths.output_dir={tmp_path}", timeout=120)
    assert_one_line_error(result, str(episode), "sha256 does not match the manifest")


def test_train_cli_refuses_a_damaged_manifest(smoke_store, tmp_path):
    shutil.copytree(smoke_store / "data", tmp_path / "data")
    manifest = tmp_path / "data" / "smoke" / "manifest.json"
    manifest.write_text(manifest.read_text()[:100])
    result = run_pact("train", "preset=smoke", "+exp=proposed", "logger=none",
                      f"paths.output_dir={tmp_path}", timeout=120)
    assert_one_line_error(result, str(manifest), "not valid JSON")


# --------------------------------------------------------------------------- checkpoints
class CodeOnLoad:
    """A pickle whose loading would create ``marker`` (any code could run the same way)."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def malicious_checkpoint(path: Path, marker: Path) -> Path:
    torch.save({"state_dict": {}, "epoch": 0, "global_step": 10, "payload": CodeOnLoad(marker)},
               path)
    return path


def test_checkpoint_pickle_payload_is_refused_by_weights_only_load(tmp_path):
    marker = tmp_path / "pwned"
    ckpt = malicious_checkpoint(tmp_path / "evil.ckpt", marker)
    with pytest.raises(Exception, match="Weights only load failed"):
        torch.load(ckpt, weights_only=True)
    assert not marker.exists()
    from lightning.fabric.utilities.cloud_io import _load  # what Trainer.fit(ckpt_path) calls

    with pytest.raises(Exception, match="Weights only load failed"):
        _load(ckpt, weights_only=None)  # Trainer.fit's default: torch's default, weights_only
    assert not marker.exists()


def run_train_with_checkpoint(kind: str, smoke_store: Path, tmp_path: Path):
    marker = tmp_path / "pwned"
    ckpt = tmp_path / f"{kind}.ckpt"
    if kind == "pickle_payload":
        malicious_checkpoint(ckpt, marker)
    else:
        torch.save({"state_dict": {"w": torch.zeros(1000)}, "epoch": 0}, ckpt)
        truncate(ckpt)
    result = run_pact("train", "preset=smoke", "+exp=proposed", "data.directions=[right]",
                      "logger=none", f"paths.data_dir={smoke_store / 'data'}",
                      f"paths.output_dir={tmp_path / 'out'}", f"ckpt_path={ckpt}",
                      "trainer.max_steps=4", "trainer.val_check_interval=4",
                      "trainer.plot_samples=false", timeout=180)
    return result, ckpt, marker


@pytest.fixture(scope="module", params=["pickle_payload", "truncated"])
def bad_checkpoint_run(request, smoke_store, tmp_path_factory):
    return run_train_with_checkpoint(request.param, smoke_store,
                                     tmp_path_factory.mktemp(request.param))


def test_train_cli_never_runs_a_checkpoints_code_and_fails(bad_checkpoint_run):
    result, ckpt, marker = bad_checkpoint_run
    assert not marker.exists(), "the checkpoint's pickle ran code"
    assert result.returncode != 0
    assert not (ckpt.parent / "out" / "runs" / "smoke" / "train_proposed" / "policy").exists()


def test_train_cli_names_a_bad_checkpoint_in_one_line(bad_checkpoint_run):
    result, ckpt, _ = bad_checkpoint_run
    assert_one_line_error(result, str(ckpt))


def test_policy_and_config_dims_must_agree(tiny_policy_dir):
    """Stats whose dims disagree with the network config are refused by save and load alike."""
    from pact.data.stats import NormStats
    from pact.model import PolicyNet, save_policy

    policy = load_policy(tiny_policy_dir)
    stats = NormStats(np.zeros(6), np.ones(6), np.zeros(7), np.ones(7))
    with pytest.raises(ValueError, match="action stats have 6 dims.*action_dim=7"):
        save_policy(PolicyNet(policy.config), stats, tiny_policy_dir.parent / "never")
    assert not (tiny_policy_dir.parent / "never").exists()
