#!/usr/bin/env bash
# `make test`: installs the tests' outside tools, starts Slurm, runs every test in release, stops Slurm.
set -euo pipefail
cd "$(dirname "$0")/.."
# Python readers that a user's notebook would use, to open our Parquet files in the tests. They go
# into a virtual environment under the build folder, never into the system Python (which PEP 668
# distributions refuse); the tests run its interpreter, named by WHEELFLAT_PYTHON.
VENV="${WHEELFLAT_VENV:-target/venv}"
if ! "$VENV/bin/python" -c "import pyarrow, polars, duckdb" 2>/dev/null; then
    if ! "$VENV/bin/python" -c "" 2>/dev/null; then
        rm -rf "$VENV"
        if ! python3 -m venv "$VENV"; then
            # Debian ships the venv module's pip (ensurepip) apart, in python3-venv; CI runs as root.
            rm -rf "$VENV"
            apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv
            python3 -m venv "$VENV"
        fi
    fi
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check pyarrow polars duckdb
fi
WHEELFLAT_PYTHON="$(cd "$VENV/bin" && pwd)/python"
export WHEELFLAT_PYTHON
# A real single-node Slurm for the scale-out test (tests/slurm.rs); it fails, saying why, without it.
export SLURM_SCRATCH="${SLURM_SCRATCH:-/tmp/wheelflat-slurm}"
if bash .ci/slurm-up.sh; then
    trap 'bash .ci/slurm-down.sh' EXIT
    . "$SLURM_SCRATCH/env" # exports SLURM_CONF for sbatch, squeue and the tests
else
    echo "slurm-up failed: the Slurm test will fail and say why" >&2
fi
# The code stays formatted and lint-free: either failing fails the run.
cargo fmt --all --check
cargo clippy --workspace --all-targets --release --locked -- -D warnings
# Every test, those marked #[ignore] for needing an outside tool (Slurm, the Python readers) too:
# they fail, saying why, when their tool is missing.
cargo test --release --locked --workspace -- --include-ignored
# The Python package: its own virtual environment (target/pyvenv), wheel and pytest suite.
bash .ci/python-package.sh
