"""The Python package's costs against the engine's own (`make python-bench`, after `make python`).

1. `wheelflat.simulate` on the paper case, called from Python, against the engine's own resolve
   and solve of the same case timed inside Rust: target at most 1.2x + 0.2 ms.
2. A 10 000-point sweep through Python (in memory, and into a folder as the binary writes it)
   against `wheelflat sweep` on the same study: target within 5%.

Each figure is the median of a few quiet runs; the machine's other load shows in the spread.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import wheelflat

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("WHEELFLAT_BIN", ROOT / "target" / "release" / "wheelflat"))
PAPER = ROOT / "studies" / "paper-15ms-72mm.json"


def median_time(f, repeats: int) -> tuple[float, float, float]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times), max(times)


def bench_simulate(repeats: int) -> None:
    """Interleaved, so that the machine's other load falls on both alike."""
    text = PAPER.read_text()
    wheelflat.simulate(PAPER)  # warm: pages, allocator
    py, engine = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        wheelflat.simulate(PAPER)
        py.append(time.perf_counter() - start)
        engine.append(wheelflat._wheelflat.solve_seconds(text, 1))
    p, e = statistics.median(py), statistics.median(engine)
    target = 1.2 * e + 0.2e-3
    print(
        f"simulate (paper case, {repeats} interleaved runs): Python {p * 1e3:.2f} ms (min {min(py) * 1e3:.2f}); "
        f"engine's own resolve and solve {e * 1e3:.2f} ms (min {min(engine) * 1e3:.2f}); ratio {p / e:.3f}; "
        f"target 1.2x + 0.2 ms = {target * 1e3:.2f} ms: {'met' if p <= target else 'NOT met'}"
    )
    r = wheelflat.simulate(PAPER)
    history, _, _ = median_time(lambda: r.__class__(r.summary, list(r.arrays.items())).history, repeats)
    print(f"  the history as a pyarrow.Table on first use: {history * 1e6:.0f} µs (not part of simulate)")


def study_10k() -> dict:
    """10 000 points: 100 speeds x 100 flat lengths of a rounded flat, one passage each."""
    return {
        "name": "bench-10k",
        "base": {"flat_shape": "rounded", "flat_depth_m": 0.0006, "flat_passages": 1},
        "grid": {
            "speed_m_s": {"start": 5.0, "stop": 39.65, "step": 0.35},
            "flat_length_m": {"start": 0.03, "stop": 0.129, "step": 0.001},
        },
    }


def bench_sweep(repeats: int, threads: int | None) -> None:
    study = study_10k()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench-10k.json"
        path.write_text(json.dumps(study))
        flag = [] if threads is None else ["--threads", str(threads)]

        def binary() -> None:
            out = Path(tmp) / "bin"
            shutil.rmtree(out, ignore_errors=True)
            subprocess.run([str(BIN), "sweep", str(path), "--out", str(out), "--quiet", *flag], check=True, stdout=subprocess.DEVNULL)

        def folder() -> None:
            out = Path(tmp) / "py"
            shutil.rmtree(out, ignore_errors=True)
            wheelflat.sweep(path, out=out, threads=threads, progress=False)

        def memory() -> None:
            wheelflat.sweep(path, threads=threads, progress=False)

        b, _, _ = median_time(binary, repeats)
        f, _, _ = median_time(folder, repeats)
        m, _, _ = median_time(memory, repeats)
        same = (Path(tmp) / "py" / "peaks.parquet").read_bytes() == (Path(tmp) / "bin" / "peaks.parquet").read_bytes()
        n = 100 * 100
        print(
            f"sweep of {n} points ({repeats} runs each, threads={threads or 'all'}): binary {b:.2f} s; "
            f"Python into a folder {f:.2f} s ({(f / b - 1) * 100:+.1f}%); Python in memory {m:.2f} s ({(m / b - 1) * 100:+.1f}%); "
            f"target within 5%: {'met' if f <= 1.05 * b else 'NOT met'}; peaks.parquet the same bytes: {same}"
        )


def main() -> None:
    if not BIN.exists():
        sys.exit(f"{BIN} not found: run `cargo build --release` first")
    repeats = int(os.environ.get("REPEATS", "3"))
    print(f"wheelflat {wheelflat.__version__} (engine {wheelflat.ENGINE_VERSION}), {os.cpu_count()} cores")
    bench_simulate(max(10 * repeats, 30))
    bench_sweep(repeats, None)


if __name__ == "__main__":
    main()
