#!/usr/bin/env bash
# Refresh requirements.lock: every package the README's two commands install (pact and its
# runtime, dev, robot and runtimes extras), resolved by pip-tools for CPython 3.11 on Linux
# x86_64, with torch held at the CPU build 2.13.0. Run it after changing a dependency in pyproject.toml, then
# `jobs/setup.sh` installs exactly what it wrote (a test checks the .venv against it).
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
tools="$(mktemp -d)"
trap 'rm -rf "$tools"' EXIT
"$PYTHON" -m venv "$tools/venv"
# pip-tools' own versions are pinned too, so a refresh resolves the same way on every machine.
"$tools/venv/bin/pip" install --quiet pip==26.3.1 pip-tools==7.7.0
echo "torch==2.13.0" >"$tools/torch.txt"
"$tools/venv/bin/pip-compile" --quiet --strip-extras --allow-unsafe --no-emit-index-url \
    --no-emit-find-links --extra dev --extra robot --extra runtimes --constraint "$tools/torch.txt" \
    --output-file requirements.lock pyproject.toml
# pip-compile writes the temporary constraint's path into the header; name the file instead.
sed -i "s|--constraint=$tools/torch.txt|--constraint=<torch==2.13.0>|" requirements.lock
echo "lock: wrote requirements.lock ($(grep -c '==' requirements.lock) pinned packages)"
