"""Shared fixtures: the repository, the `wheelflat` binary, and comparisons to the bit."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any, List

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

ROOT = Path(__file__).resolve().parents[3]
STUDIES = ROOT / "studies"


def binary() -> Path:
    """The release binary the package is compared with (`cargo build --release` makes it)."""
    path = Path(os.environ.get("WHEELFLAT_BIN", ROOT / "target" / "release" / "wheelflat"))
    if not path.exists():
        pytest.fail(f"{path} not found: run `cargo build --release` first (or set WHEELFLAT_BIN)")
    return path


def run_binary(*args: Any, check: bool = True) -> subprocess.CompletedProcess[str]:
    done = subprocess.run([str(binary()), *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    if check and done.returncode != 0:
        raise AssertionError(f"wheelflat {' '.join(map(str, args))} failed: {done.stderr}")
    return done


def binary_error(*args: Any) -> str:
    """The binary's message for bad input (exit code 2), without its `wheelflat: error: ` prefix."""
    done = run_binary(*args, check=False)
    assert done.returncode == 2, done.stderr
    line = done.stderr.strip().splitlines()[-1]
    prefix = "wheelflat: error: "
    assert line.startswith(prefix), line
    return line[len(prefix) :]


def bits(column: Any) -> List[Any]:
    """A column's values as comparable exactly: floats by their bit pattern (NaN included)."""
    if isinstance(column, pa.ChunkedArray):
        column = column.combine_chunks()
    if pa.types.is_floating(column.type):
        return np.asarray(column.to_numpy(zero_copy_only=False), dtype=np.float64).view(np.uint64).tolist()
    return column.to_pylist()


def assert_same_table(ours: pa.Table, theirs: pa.Table) -> None:
    """The same columns, in the same order, with the same values to the bit."""
    assert ours.column_names == theirs.column_names
    assert ours.num_rows == theirs.num_rows
    for name in ours.column_names:
        assert bits(ours.column(name)) == bits(theirs.column(name)), name


def read_parquet(path: Path) -> pa.Table:
    return pq.read_table(path)


def write_json(path: Path, value: Any) -> Path:
    path.write_text(json.dumps(value))
    return path
