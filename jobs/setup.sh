#!/usr/bin/env bash
# Idempotent set-up: .venv with the CPU build torch==2.13.0+cpu first (from PyTorch's CPU index,
# or a local wheel where one lies; PACT_TORCH / PACT_TORCH_INDEX pick another build or a mirror:
# jobs/torch_source.sh), then every package at the version requirements.lock pins, then pact in
# editable mode.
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

# shellcheck source=jobs/torch_source.sh
source jobs/torch_source.sh
torch_version="${PACT_TORCH#torch==}"
# The lock without its torch line: PACT_TORCH may name another build (CUDA, say) than the lock's
# CPU one, and every other pin holds either way.
lock_rest="$(mktemp)"
trap 'rm -f "$lock_rest"' EXIT
grep -v '^torch==' requirements.lock >"$lock_rest"

# pip itself pinned, then torch first and pinned, from PyTorch's index or a local wheel
# (jobs/torch_source.sh): a plain `pip install torch` would fetch PyPI's multi-GB CUDA build.
# Its dependencies are held at the lock's versions.
if ! "$PY" -c "import torch, sys; sys.exit(0 if torch.__version__ == '$torch_version' else 1)" \
        2>/dev/null; then
    "$PY" -m pip install --quiet pip==26.3.1
    torch_pip_args "$PY"
    echo "setup: installing $PACT_TORCH from $TORCH_SOURCE"
    if [ "$TORCH_LOCAL" = 1 ]; then  # offline: its dependencies come with the lock below
        "$PY" -m pip install --quiet --no-index --no-deps "${TORCH_PIP_ARGS[@]}" "$PACT_TORCH"
    else
        "$PY" -m pip install --quiet "${TORCH_PIP_ARGS[@]}" --constraint "$lock_rest" \
            "$PACT_TORCH"
    fi
fi

# Exactly the lock (jobs/lock.sh writes it), then pact itself without resolving anything again
# (no build isolation: the locked setuptools builds it, not whatever is newest that day).
# Re-install only when pyproject.toml or the lock changed since the last successful install.
stamp=.venv/.pact-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ requirements.lock -nt "$stamp" ] \
        || ! "$PY" -c 'import pact, sim, franky, franky_sim' 2>/dev/null; then
    "$PY" -m pip install --quiet pip==26.3.1
    "$PY" -m pip install --quiet -r "$lock_rest"
    "$PY" -m pip install --quiet --no-deps --no-build-isolation -e .
    touch "$stamp"
fi
"$PY" -c "import torch; assert torch.__version__ == '$torch_version', torch.__version__" || {
    echo "setup: a dependency replaced $PACT_TORCH; see pip's log above" >&2
    exit 1
}
echo "setup: ok ($("$PY" -V), torch $("$PY" -c 'import torch; print(torch.__version__)'))"
