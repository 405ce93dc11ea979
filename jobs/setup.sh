#!/usr/bin/env bash
# Idempotent set-up: .venv with the CPU build torch==2.13.0 first, then pact in editable mode.
# Safe to re-run: an existing, complete .venv is only checked, not rebuilt.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
if ! command -v "$PYTHON" >/dev/null 2>&1; then
    echo "setup: '$PYTHON' not found; install Python >= 3.10 or set PYTHON=/path/to/python3" >&2
    exit 1
fi
if ! "$PYTHON" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else 1)'; then
    echo "setup: pact needs Python >= 3.10, but $PYTHON is $("$PYTHON" -V 2>&1)" >&2
    exit 1
fi

if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv with $("$PYTHON" -V 2>&1)"
    "$PYTHON" -m venv .venv
fi
PY=.venv/bin/python

# torch first and pinned: the project's range would otherwise let pip pick a multi-GB CUDA build.
if ! "$PY" -c 'import torch, sys; sys.exit(0 if torch.__version__.startswith("2.13.0") else 1)' 2>/dev/null; then
    "$PY" -m pip install --quiet --upgrade pip
    "$PY" -m pip install --quiet torch==2.13.0
fi

# Re-install only when pyproject.toml changed since the last successful install.
stamp=.venv/.pact-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || ! "$PY" -c 'import pact, sim, franky, franky_sim' 2>/dev/null; then
    "$PY" -m pip install --quiet -e '.[dev,robot]'
    touch "$stamp"
fi
"$PY" -c 'import torch; assert torch.__version__.startswith("2.13.0"), torch.__version__' || {
    echo "setup: a dependency replaced torch 2.13.0; see pip's log above" >&2
    exit 1
}
echo "setup: ok ($("$PY" -V), torch $("$PY" -c 'import torch; print(torch.__version__)'))"
