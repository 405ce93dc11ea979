"""The environment is the lock: what jobs/setup.sh installed is exactly requirements.lock, and the
lock satisfies every requirement pyproject.toml states (so a new dependency cannot land unlocked).
Refresh the lock with jobs/lock.sh."""

from __future__ import annotations

import functools
import hashlib
import http.server
import json
import os
import re
import subprocess
import sys
import threading
import urllib.request
from importlib import metadata
from pathlib import Path

import pytest
import tomllib
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[2]
LOCKED_EXTRAS = ("dev", "robot", "runtimes")  # the extras jobs/setup.sh installs


def locked_versions(text: str) -> dict[str, str]:
    """{canonical name: version} of every ``name==version`` line of a pip-compile lock."""
    pins = {}
    for line in text.splitlines():
        match = re.match(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)", line)
        if match:
            pins[canonicalize_name(match.group(1))] = match.group(2)
    return pins


LOCK = locked_versions((ROOT / "requirements.lock").read_text())


def test_the_lock_parses_and_holds_torch_at_the_cpu_build():
    assert len(LOCK) > 50
    assert LOCK["torch"].startswith("2.13.0"), LOCK["torch"]


def test_every_installed_version_equals_the_lock():
    wrong = {}
    for name, version in LOCK.items():
        try:
            installed = metadata.version(name)
        except metadata.PackageNotFoundError:
            installed = None
        if installed is None or Version(installed) != Version(version):
            wrong[name] = (installed, version)
    assert wrong == {}, f"installed vs requirements.lock (run jobs/setup.sh): {wrong}"


def test_the_lock_satisfies_every_requirement_of_pyproject():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    requirements = list(project["dependencies"])
    for extra in LOCKED_EXTRAS:
        requirements += project["optional-dependencies"][extra]
    unmet = []
    for text in requirements:
        requirement = Requirement(text)
        pinned = LOCK.get(canonicalize_name(requirement.name))
        if pinned is None or not requirement.specifier.contains(pinned, prereleases=True):
            unmet.append(f"{text} (locked: {pinned})")
    assert unmet == [], (f"pyproject.toml asks for what requirements.lock lacks; run "
                         f"jobs/lock.sh: {unmet}")


# ------------------------------------------------------------ set-up off this machine
# jobs/setup.sh and jobs/lock.sh take torch from PyTorch's CPU index (jobs/torch_source.sh), so a
# machine with no torch wheel on disk resolves the lock from PyPI plus that index. This machine
# reaches PyPI but not download.pytorch.org, so the test serves a stand-in of PyTorch's index on
# localhost: the page for torch lists the locked wheel with its metadata published beside it
# (PEP 658, as PyTorch's index does), and the wheel itself is absent, so a resolution that
# downloaded torch would fail. pip runs with no config file and no find-links: what a new machine
# has.

TORCH_WHEEL = "torch-{version}-cp311-cp311-manylinux_2_28_x86_64.whl"


def _serve(folder: Path):
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    handler.log_message = lambda *args: None
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def _stand_in_torch_index(folder: Path) -> None:

    version = LOCK["torch"]
    meta = metadata.distribution("torch").read_text("METADATA").encode()
    assert f"Version: {version}" in meta.decode(), "the installed torch is not the locked one"
    wheel = TORCH_WHEEL.format(version=version)
    (folder / "torch").mkdir(parents=True)
    (folder / "torch" / f"{wheel}.metadata").write_bytes(meta)
    digest = hashlib.sha256(meta).hexdigest()
    (folder / "torch" / "index.html").write_text(
        f'<html><body><a href="{wheel.replace("+", "%2B")}" data-dist-info-metadata="sha256='
        f'{digest}" data-core-metadata="sha256={digest}">{wheel}</a></body></html>\n')
    (folder / "index.html").write_text('<html><body><a href="torch/">torch</a></body></html>\n')


def _new_machine_env(**extra: str) -> dict[str, str]:

    env = {k: v for k, v in os.environ.items() if not k.startswith(("PIP_", "PACT_TORCH"))}
    env.update(PIP_CONFIG_FILE=os.devnull, PIP_DISABLE_PIP_VERSION_CHECK="1", **extra)
    return env


def _pypi_reachable() -> bool:

    try:
        urllib.request.urlopen("https://pypi.org/simple/pip/", timeout=10).close()
        return True
    except OSError:
        return False


@pytest.mark.network
def test_the_lock_resolves_from_pypi_and_the_torch_index_setup_names(tmp_path):
    if not _pypi_reachable():
        pytest.skip("PyPI is not reachable from this machine")
    _stand_in_torch_index(tmp_path / "index")
    server = _serve(tmp_path / "index")
    index = f"http://127.0.0.1:{server.server_address[1]}/"
    report = tmp_path / "report.json"
    # the same function set-up and the lock job call to decide where torch comes from
    script = ('source jobs/torch_source.sh && torch_pip_args "$0" && echo "$TORCH_SOURCE" && '
              '"$0" -m pip install --quiet --dry-run --ignore-installed --report "$1" '
              '-r requirements.lock "${TORCH_PIP_ARGS[@]}"')
    try:
        result = subprocess.run(["bash", "-c", script, sys.executable, str(report)], cwd=ROOT,
                                env=_new_machine_env(PACT_TORCH_INDEX=index),
                                capture_output=True, text=True, timeout=600)
    finally:
        server.shutdown()
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.splitlines()[0] == index, "set-up would have used a local wheel"
    resolved = {canonicalize_name(item["metadata"]["name"]): item
                for item in json.loads(report.read_text())["install"]}
    assert {name: item["metadata"]["version"] for name, item in resolved.items()} == LOCK
    assert resolved["torch"]["download_info"]["url"].startswith(index)
    assert not any((tmp_path / "index" / "torch").glob("*.whl"))


@pytest.mark.network
def test_without_the_torch_index_the_lock_does_not_resolve():
    # The set-up before jobs/torch_source.sh: PyPI alone serves no +cpu build.

    if not _pypi_reachable():
        pytest.skip("PyPI is not reachable from this machine")
    result = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--dry-run",
                             "--ignore-installed", "--no-deps", f"torch=={LOCK['torch']}"],
                            cwd=ROOT, env=_new_machine_env(), capture_output=True, text=True,
                            timeout=300)
    assert result.returncode != 0
    assert f"torch=={LOCK['torch']}" in result.stderr


def test_setup_and_the_lock_job_take_torch_from_the_same_place():
    for job in ("setup.sh", "lock.sh"):
        text = (ROOT / "jobs" / job).read_text()
        assert "source jobs/torch_source.sh" in text and '"${TORCH_PIP_ARGS[@]}"' in text, job
    assert "download.pytorch.org/whl/cpu" in (ROOT / "jobs" / "torch_source.sh").read_text()
