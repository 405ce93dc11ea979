"""The environment is the lock: what jobs/setup.sh installed is exactly requirements.lock, and the
lock satisfies every requirement pyproject.toml states (so a new dependency cannot land unlocked).
Refresh the lock with jobs/lock.sh."""

from __future__ import annotations

import re
from importlib import metadata
from pathlib import Path

import tomllib
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[2]
LOCKED_EXTRAS = ("dev", "robot")  # the extras jobs/setup.sh installs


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
