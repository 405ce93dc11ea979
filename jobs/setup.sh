#!/usr/bin/env bash
# Idempotent set-up: .venv with the CPU build torch==2.13.0 first, then every package at the
# version requirements.lock pins, then pact in editable mode.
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

# pip itself pinned, then torch first and pinned: the lock's torch line (the CPU build) would
# otherwise be fetched as PyPI's multi-GB CUDA build where no CPU wheel lies on disk.
if ! "$PY" -c 'import torch, sys; sys.exit(0 if torch.__version__.startswith("2.13.0") else 1)' 2>/dev/null; then
    "$PY" -m pip install --quiet pip==26.3.1
    "$PY" -m pip install --quiet torch==2.13.0
fi

# Exactly the lock (jobs/lock.sh writes it), then pact itself without resolving anything again
# (no build isolation: the locked setuptools builds it, not whatever is newest that day).
# Re-install only when pyproject.toml or the lock changed since the last successful install.
stamp=.venv/.pact-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ requirements.lock -nt "$stamp" ] \
        || ! "$PY" -c 'import pact, sim, franky, franky_sim' 2>/dev/null; then
    "$PY" -m pip install --quiet pip==26.3.1
    "$PY" -m pip install --quiet -r requirements.lock
    "$PY" -m pip install --quiet --no-deps --no-build-isolation -e .
    touch "$stamp"
fi
"$PY" -c 'import torch; assert torch.__version__.startswith("2.13.0"), torch.__version__' || {
    echo "setup: a dependency replaced torch 2.13.0; see pip's log above" >&2
    exit 1
}
echo "setup: ok ($("$PY" -V), torch $("$PY" -c 'import torch; print(torch.__version__)'))"
