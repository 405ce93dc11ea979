# Where torch comes from, for jobs/setup.sh and jobs/lock.sh (sourced, not run).
#
# PyPI serves torch only as a multi-GB CUDA build; the CPU build the lock pins (torch==2.13.0+cpu)
# lives on PyTorch's own wheel index. So both jobs ask pip for torch there, unless a wheel that
# satisfies the pin already lies in a folder pip is told about (find-links in pip's config, in
# PIP_FIND_LINKS or in PACT_TORCH_WHEELS), which then wins and needs no network.
#
#   PACT_TORCH        the requirement for torch (default: the lock's pin, torch==2.13.0+cpu);
#                     e.g. torch==2.13.0+cu128 for a CUDA build, with its index below
#   PACT_TORCH_INDEX  the index that serves it (default: PyTorch's CPU index); e.g.
#                     https://download.pytorch.org/whl/cu128, or a mirror of either
#   PACT_TORCH_WHEELS a folder holding a torch wheel to use instead of any index

PACT_TORCH="${PACT_TORCH:-torch==2.13.0+cpu}"
PACT_TORCH_INDEX="${PACT_TORCH_INDEX:-https://download.pytorch.org/whl/cpu}"
PACT_TORCH_WHEELS="${PACT_TORCH_WHEELS:-}"

# torch_pip_args PY: set TORCH_PIP_ARGS (an array) to the pip arguments that make PACT_TORCH
# resolvable, TORCH_SOURCE to a phrase saying where it comes from and TORCH_LOCAL to 1 for a
# local wheel (else 0). A local wheel is found by a dry run with --no-index (no network, nothing
# downloaded); otherwise the index is added beside the default one, so every other package still comes from PyPI (or the mirror pip is set up for).
torch_pip_args() {
    local py="$1" local_args=(--no-index)
    if [ -n "$PACT_TORCH_WHEELS" ]; then
        local_args+=(--find-links "$PACT_TORCH_WHEELS")
    fi
    if "$py" -m pip install --quiet --dry-run --ignore-installed --no-deps "${local_args[@]}" \
            "$PACT_TORCH" >/dev/null 2>&1; then
        TORCH_SOURCE="a local wheel"
        TORCH_LOCAL=1
        TORCH_PIP_ARGS=("${local_args[@]:1}")
    else
        TORCH_SOURCE="$PACT_TORCH_INDEX"
        TORCH_LOCAL=0
        TORCH_PIP_ARGS=(--extra-index-url "$PACT_TORCH_INDEX")
    fi
}
