#!/usr/bin/env bash
# `make test`: installs the tests' outside tools, starts Slurm, runs every test in release, stops Slurm.
set -euo pipefail
cd "$(dirname "$0")/.."
# Python readers that a user's notebook would use, to open our Parquet files in the tests.
if ! python3 -c "import pyarrow, polars, duckdb" 2>/dev/null; then
    python3 -m pip install --quiet --disable-pip-version-check pyarrow polars duckdb
fi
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
