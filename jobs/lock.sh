#!/usr/bin/env bash
# Refresh requirements.lock: every package the README's two commands install (pact and its
# runtime, dev, robot, runtimes and slurm extras), resolved by pip-tools for CPython 3.11 on Linux
# x86_64, with torch held at the CPU build the lock pins. torch comes from the index set-up uses
# (PyTorch's CPU index, or a local wheel where one lies: jobs/torch_source.sh). Run it after
# changing a dependency in pyproject.toml, then `jobs/setup.sh` installs exactly what it wrote (a
# test checks the .venv against it, and another resolves it against set-up's indexes).
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
tools="$(mktemp -d)"
trap 'rm -rf "$tools"' EXIT
"$PYTHON" -m venv "$tools/venv"
# pip-tools' own versions are pinned too, so a refresh resolves the same way on every machine.
"$tools/venv/bin/pip" install --quiet pip==26.3.1 pip-tools==7.7.0
# shellcheck source=jobs/torch_source.sh
source jobs/torch_source.sh
torch_pip_args "$tools/venv/bin/python"
echo "lock: $PACT_TORCH from $TORCH_SOURCE"
echo "$PACT_TORCH" >"$tools/torch.txt"
"$tools/venv/bin/pip-compile" --quiet --strip-extras --allow-unsafe --no-emit-index-url \
    --no-emit-find-links "${TORCH_PIP_ARGS[@]}" --extra dev --extra robot \
    --extra runtimes --extra slurm --constraint "$tools/torch.txt" \
    --output-file requirements.lock pyproject.toml
# pip-compile writes the temporary constraint's path into the header; name the pin instead.
sed -i -e "s|--constraint=$tools/torch.txt|--constraint=<$PACT_TORCH>|" \
    -e "s|-c $tools/torch.txt|-c <$PACT_TORCH>|" requirements.lock
echo "lock: wrote requirements.lock ($(grep -c '==' requirements.lock) pinned packages)"
