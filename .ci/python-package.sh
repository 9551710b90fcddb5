#!/usr/bin/env bash
# The Python package (crates/python): built from the clone with the documented command, in a fresh
# virtual environment (never the system Python), then its pytest suite against the release binary.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/pyvenv
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip
# The documented install: maturin builds the wheel in release (in the workspace's target/).
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check ./crates/python
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check pytest polars duckdb pandas mypy tqdm
cargo build --release --locked --bin wheelflat # the binary the tests compare with
"$venv/bin/python" -m pytest -q crates/python/tests
