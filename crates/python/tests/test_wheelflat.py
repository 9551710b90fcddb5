"""The Python package against the binary, to the bit; its errors, threads, interruption and readers."""

from __future__ import annotations

import _thread
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import duckdb
import numpy as np
import polars
import pyarrow as pa
import pytest
from conftest import STUDIES, assert_same_table, binary_error, bits, read_parquet, run_binary, write_json

import wheelflat

PAPER = STUDIES / "paper-15ms-72mm.json"
PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"

# The track-models study's four track models at a few speeds: continuous and discrete support, Euler
# and Timoshenko rails.
TRACK_MODELS = json.loads((STUDIES / "track-models.json").read_text())
TRACK_MODELS_SUBSET = {
    **TRACK_MODELS,
    "name": "track-models-subset",
    "grid": {**TRACK_MODELS["grid"], "speed_m_s": [8.0, 23.5, 40.0]},
}
# Fig. 7 at a coarser speed step: 40 points, both vehicle models.
FIG7_COARSE = {
    **json.loads((STUDIES / "fig7.json").read_text()),
    "name": "fig7-coarse",
    "grid": {"vehicle_model": ["vehicle", "wheel_only"], "speed_m_s": {"start": 1.0, "stop": 40.0, "step": 2.0}},
}


# --- simulate ---------------------------------------------------------------------------------


def test_simulate_the_paper_case_gives_the_binarys_summary_and_history(tmp_path: Path) -> None:
    run_binary("simulate", PAPER, "--out", tmp_path)
    r = wheelflat.simulate(PAPER)
    assert r.summary == json.loads((tmp_path / "summary.json").read_text())
    assert_same_table(r.history, read_parquet(tmp_path / "history.parquet"))
    # The paper's numbers (Fig. 6 at 15 m/s): a peak of about 166 kN.
    assert 160e3 < r.summary["peak_force_n"] < 170e3
    assert r.case["speed_m_s"] == 15.0 and r.case["static_load_n"] == 100e3


def test_keywords_override_the_case_as_a_file_would(tmp_path: Path) -> None:
    """A dict, a file and keywords are one case: a discrete Timoshenko track at 23.5 m/s."""
    params = {"speed_m_s": 23.5, "rail_model": "timoshenko", "support": "discrete", "flat_passages": 3}
    case = {**json.loads(PAPER.read_text()), **params}
    case.pop("duration_s")
    path = write_json(tmp_path / "case.json", case)
    run_binary("simulate", path, "--out", tmp_path / "out")
    expected = json.loads((tmp_path / "out" / "summary.json").read_text())
    by_keywords = wheelflat.simulate(PAPER, duration_s=None, **params)
    assert by_keywords.summary == expected
    assert wheelflat.simulate(case).summary == expected
    assert wheelflat.simulate(path).summary == expected
    assert_same_table(by_keywords.history, read_parquet(tmp_path / "out" / "history.parquet"))
    assert "per_sleeper" in expected and expected["peak_rail_seat_force_n"] > 0
    assert wheelflat.resolve(PAPER, duration_s=None, **params) == expected["case"]


def test_numpy_scalars_are_numbers() -> None:
    speeds = np.array([15.0, 20.0])
    assert wheelflat.simulate(PAPER, speed_m_s=speeds[1]).summary == wheelflat.simulate(PAPER, speed_m_s=20.0).summary
    assert wheelflat.resolve(flat_passages=np.int64(3))["flat_passages"] == 3


# --- errors -----------------------------------------------------------------------------------


def test_an_unknown_keyword_suggests_the_closest_name() -> None:
    with pytest.raises(wheelflat.InputError) as e:
        wheelflat.simulate(PAPER, speed_ms=20.0)
    assert str(e.value) == "unknown parameter `speed_ms`; did you mean `speed_m_s`?"
    assert isinstance(e.value, ValueError)


def test_bad_values_raise_the_binarys_message(tmp_path: Path) -> None:
    bad = write_json(tmp_path / "bad.json", {"speed_m_s": 200.0})
    with pytest.raises(ValueError) as e:
        wheelflat.simulate(bad)
    assert str(e.value) == binary_error("simulate", bad, "--out", tmp_path / "o")
    assert str(e.value) == f"{bad}: parameter `speed_m_s` = 200.0: must be in (0, 150] m/s"
    with pytest.raises(wheelflat.InputError, match=r"^parameter `flat_shape` = \"square\": expected one of"):
        wheelflat.simulate(flat_shape="square")
    with pytest.raises(wheelflat.InputError, match=r"^parameter `static_load_n` = nan: expected a finite number"):
        wheelflat.simulate(static_load_n=float("nan"))
    with pytest.raises(wheelflat.InputError, match="unknown parameter `speed_m_z`; did you mean `speed_m_s`"):
        wheelflat.simulate({"speed_m_z": 3.0})


def test_duplicate_keys_raise_the_binarys_message(tmp_path: Path) -> None:
    case = tmp_path / "dup.json"
    case.write_text('{"speed_m_s": 10.0,\n "flat_length_m": 0.05,\n "speed_m_s": 20.0}')
    with pytest.raises(wheelflat.InputError) as e:
        wheelflat.simulate(case)
    assert str(e.value) == binary_error("simulate", case, "--out", tmp_path / "o")
    assert "duplicate key `speed_m_s` at line 3" in str(e.value)
    study = tmp_path / "dup-study.json"
    study.write_text('{"name": "d", "grid": {"speed_m_s": [10.0],\n"speed_m_s": [20.0]}}')
    with pytest.raises(wheelflat.InputError) as e:
        wheelflat.sweep(study, progress=False)
    assert str(e.value) == binary_error("sweep", study, "--out", tmp_path / "o2", "--quiet")


def test_a_bad_point_of_a_study_is_refused_before_any_work(tmp_path: Path) -> None:
    study = write_json(tmp_path / "s.json", {"name": "s", "grid": {"speed_m_s": [10.0, 151.0]}})
    with pytest.raises(wheelflat.InputError) as e:
        wheelflat.sweep(study, out=tmp_path / "out", progress=False)
    assert str(e.value) == binary_error("sweep", study, "--out", tmp_path / "out2", "--quiet")
    assert not (tmp_path / "out").exists()
    with pytest.raises(wheelflat.InputError, match="threads = 0"):
        wheelflat.sweep(FIG7_COARSE, threads=0, progress=False)


# --- sweep ------------------------------------------------------------------------------------


@pytest.mark.parametrize("study", [STUDIES / "fig7.json", TRACK_MODELS_SUBSET], ids=["fig7", "track-models-subset"])
def test_sweep_gives_the_binarys_peaks_in_memory_and_in_a_folder(tmp_path: Path, study: object) -> None:
    path = study if isinstance(study, Path) else write_json(tmp_path / "study.json", study)
    run_binary("sweep", path, "--out", tmp_path / "bin", "--quiet")
    expected = read_parquet(tmp_path / "bin" / "peaks.parquet")
    in_memory = wheelflat.sweep(study, progress=False)  # type: ignore[arg-type]
    assert_same_table(in_memory, expected)
    assert (in_memory.column("status").to_pylist()) == ["ok"] * in_memory.num_rows
    folder = wheelflat.sweep(study, out=tmp_path / "py", threads=2, progress=False)  # type: ignore[arg-type]
    assert_same_table(folder, expected)
    # The binary's folder, byte for byte where the bytes are ours: table, dataset and chart.
    assert (tmp_path / "py" / "peaks.parquet").read_bytes() == (tmp_path / "bin" / "peaks.parquet").read_bytes()
    assert (tmp_path / "py" / "peaks.svg").read_bytes() == (tmp_path / "bin" / "peaks.svg").read_bytes()
    ours = sorted(p.relative_to(tmp_path / "py") for p in (tmp_path / "py").rglob("*"))
    theirs = sorted(p.relative_to(tmp_path / "bin") for p in (tmp_path / "bin").rglob("*"))
    assert ours == theirs


def test_the_paper_case_as_a_one_point_sweep_matches_simulate() -> None:
    base = json.loads(PAPER.read_text())
    table = wheelflat.sweep({"name": "paper", "base": base, "grid": {"speed_m_s": [15.0]}}, progress=False)
    summary = wheelflat.simulate(PAPER).summary
    for field in ["peak_force_n", "time_of_peak_s", "first_impact_peak_n", "min_force_n", "dynamic_factor"]:
        assert bits(table.column(field)) == bits(pa.array([summary[field]], pa.float64())), field


def test_one_and_two_threads_give_the_same_table() -> None:
    one = wheelflat.sweep(FIG7_COARSE, threads=1, progress=False)
    two = wheelflat.sweep(FIG7_COARSE, threads=2, progress=False)
    assert_same_table(one, two)
    assert one.num_rows == 40


def test_an_interrupted_sweep_resumes_to_the_same_bits(tmp_path: Path) -> None:
    path = write_json(tmp_path / "study.json", FIG7_COARSE)
    run_binary("sweep", path, "--out", tmp_path / "bin", "--quiet")
    expected = (tmp_path / "bin" / "peaks.parquet").read_bytes()
    seen = []

    def stop_after_some_points(done: int, total: int) -> None:
        seen.append(done)
        if done >= 4:
            raise KeyboardInterrupt

    out = tmp_path / "py"
    with pytest.raises(KeyboardInterrupt):
        wheelflat.sweep(path, out=out, threads=1, progress=stop_after_some_points)
    assert seen[-1] >= 4 and seen[-1] < 40, seen
    assert (out / "parts" / "manifest.json").exists() and not (out / "peaks.parquet").exists()
    # Without resume the checkpoints are not touched: the binary's refusal.
    with pytest.raises(wheelflat.InputError, match="holds checkpoints of an unfinished sweep"):
        wheelflat.sweep(path, out=out, progress=False)
    # The binary resumes a folder Python left, and Python one the binary would.
    both = tmp_path / "both"
    subprocess.run(["cp", "-r", str(out), str(both)], check=True)
    changed = tmp_path / "changed"
    subprocess.run(["cp", "-r", str(out), str(changed)], check=True)
    run_binary("sweep", path, "--out", both, "--resume", "--quiet")
    # A changed study is refused, with what changed (the sweep crate's message).
    with pytest.raises(wheelflat.InputError, match=r"cannot resume: the study has changed .*study `name`"):
        wheelflat.sweep({**FIG7_COARSE, "name": "other"}, out=changed, progress=False, resume=True)
    assert (both / "peaks.parquet").read_bytes() == expected
    table = wheelflat.sweep(path, out=out, progress=False, resume=True)
    assert (out / "peaks.parquet").read_bytes() == expected
    assert not (out / "parts").exists()
    assert_same_table(table, read_parquet(tmp_path / "bin" / "peaks.parquet"))


def test_ctrl_c_stops_a_sweep_and_leaves_a_resumable_folder(tmp_path: Path) -> None:
    """A real SIGINT (as Ctrl-C sends) while the engine computes: KeyboardInterrupt, then resume."""
    out = tmp_path / "out"
    # fig7 at a fifth of its speed step: 790 points, seconds on one thread (fig7 itself takes 0.5 s).
    fig7 = json.loads((STUDIES / "fig7.json").read_text())
    study = {**fig7, "grid": {**fig7["grid"], "speed_m_s": {"start": 1.0, "stop": 40.0, "step": 0.1}}}
    # A process started in the background by a shell without job control inherits SIGINT ignored,
    # and Python then leaves it ignored, so `interrupt_main` would do nothing: install Python's
    # own handler for the test, as an interactive session has it.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, _thread.interrupt_main)
    raised = None
    start = time.perf_counter()
    timer.start()
    try:
        wheelflat.sweep(study, out=out, threads=1, progress=False)
    except KeyboardInterrupt:
        raised = time.perf_counter()
    finally:
        timer.join()
        signal.signal(signal.SIGINT, previous)
    assert raised is not None, "the sweep ended before the signal"
    print(f"\nKeyboardInterrupt {raised - start - 0.5:.3f} s after the signal")
    assert (out / "parts" / "manifest.json").exists() and not (out / "peaks.parquet").exists()
    table = wheelflat.sweep(study, out=out, progress=False, resume=True)
    assert_same_table(table, wheelflat.sweep(study, progress=False))


def test_progress_callbacks_count_up_to_the_total() -> None:
    seen = []
    wheelflat.sweep(FIG7_COARSE, threads=2, progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (40, 40)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


# --- limit ------------------------------------------------------------------------------------

LIMITS = json.loads((STUDIES / "speed-limits.json").read_text())
LIMITS_SUBSET = {**LIMITS, "name": "limits-subset", "grid": {"flat_length_m": [0.06, 0.08], "static_load_n": [100e3]}}


def test_a_limit_study_gives_the_binarys_limits(tmp_path: Path) -> None:
    path = write_json(tmp_path / "study.json", LIMITS_SUBSET)
    run_binary("sweep", path, "--out", tmp_path / "bin", "--quiet")
    expected = read_parquet(tmp_path / "bin" / "limits.parquet")
    assert_same_table(wheelflat.limit(path, progress=False), expected)
    assert_same_table(wheelflat.sweep(path, progress=False), expected)  # a sweep of a limit study is one
    assert_same_table(wheelflat.limit(path, out=tmp_path / "py", threads=1, progress=False), expected)
    assert (tmp_path / "py" / "limits.parquet").read_bytes() == (tmp_path / "bin" / "limits.parquet").read_bytes()
    assert (tmp_path / "py" / "limits.svg").exists() and not (tmp_path / "py" / "limits.parts").exists()
    # The limit block given as an argument.
    study = {k: v for k, v in LIMITS_SUBSET.items() if k != "limit"}
    assert_same_table(wheelflat.limit(study, LIMITS_SUBSET["limit"], progress=False), expected)
    limits = expected.column("limit_value").to_pylist()
    # Shorter flats allow higher speeds (about 31 and 20 m/s for 60 and 80 mm fresh flats, 100 kN).
    assert 30.0 < limits[0] < 32.0 and 19.5 < limits[1] < 21.5, limits
    assert expected.column("status").to_pylist() == ["ok", "ok"]


def test_an_interrupted_limit_study_resumes_to_the_same_bits(tmp_path: Path) -> None:
    study = {**LIMITS_SUBSET, "name": "limits-four", "grid": {"flat_length_m": [0.05, 0.06, 0.07, 0.08]}}
    path = write_json(tmp_path / "study.json", study)
    run_binary("sweep", path, "--out", tmp_path / "bin", "--quiet")

    def stop(done: int, total: int) -> None:
        if done >= 1:
            raise KeyboardInterrupt

    out = tmp_path / "py"
    with pytest.raises(KeyboardInterrupt):
        wheelflat.limit(path, out=out, threads=1, progress=stop)
    assert (out / "limits.parts" / "manifest.json").exists() and not (out / "limits.parquet").exists()
    with pytest.raises(wheelflat.InputError, match="holds checkpoints of an unfinished limit study"):
        wheelflat.limit(path, out=out, progress=False)
    wheelflat.limit(path, out=out, progress=False, resume=True)
    assert (out / "limits.parquet").read_bytes() == (tmp_path / "bin" / "limits.parquet").read_bytes()


# --- green ------------------------------------------------------------------------------------


@pytest.mark.parametrize("support", ["continuous", "discrete"])
def test_green_gives_the_binarys_green_parquet(tmp_path: Path, support: str) -> None:
    case = write_json(tmp_path / "case.json", {"support": support, "speed_m_s": 20.0})
    run_binary("green", case, "--out", tmp_path)
    expected = read_parquet(tmp_path / "green.parquet")
    assert_same_table(pa.table(wheelflat.green(case)), expected)
    assert_same_table(pa.table(wheelflat.green(support=support, speed_m_s=20.0)), expected)
    with pytest.raises(wheelflat.InputError, match="bay_position_m"):
        wheelflat.green(support=support, bay_position_m=7.0)


# --- parameters -------------------------------------------------------------------------------


def test_parameters_are_the_engines_table() -> None:
    params = wheelflat.parameters()
    names = [p["name"] for p in params]
    peaks = wheelflat.sweep({"name": "one", "grid": {"speed_m_s": [15.0]}}, progress=False)
    assert names == [n for n in peaks.column_names if n in names] and len(names) == len(set(names))
    assert names == list(wheelflat.resolve())
    defaults = wheelflat.resolve()
    for p in params:
        assert p["meaning"], p["name"]
        if p["default"] is not None:
            assert p["default"] == defaults[p["name"]], p["name"]
        # rail_roughness also takes a path: any text is one until the file is read.
        if p["name"] != "rail_roughness":
            assert p["allowed"], p["name"]
    by_name = {p["name"]: p for p in params}
    assert by_name["speed_m_s"]["unit"] == "m/s" and by_name["speed_m_s"]["default"] == 15.0
    assert "must be in (0, 150] m/s" in by_name["speed_m_s"]["allowed"]
    assert by_name["pad_stiffness_n_m2"]["unit"] == "N/m²"
    assert by_name["support"]["choices"] == ["continuous", "discrete"]
    assert by_name["flat_passages"]["kind"] == "integer"


def test_versions() -> None:
    assert wheelflat.__version__ == wheelflat.ENGINE_VERSION == wheelflat.simulate(PAPER).summary["engine_version"]


# --- readers ----------------------------------------------------------------------------------


def test_the_history_is_read_by_pyarrow_polars_and_duckdb_without_a_copy() -> None:
    r = wheelflat.simulate(PAPER)
    force = r.arrays["contact_force_n"]
    # pyarrow: the table's buffer is the NumPy array's memory.
    column = r.history.column("contact_force_n").chunk(0)
    assert column.buffers()[1].address == force.ctypes.data
    # polars, through the Arrow PyCapsule interface: the same memory again.
    frame = polars.from_arrow(r.history)
    assert isinstance(frame, polars.DataFrame)
    back = frame.to_arrow().column("contact_force_n").chunk(0)  # polars' export is without a copy
    assert back.buffers()[1].address == force.ctypes.data
    assert bits(back) == bits(pa.array(force))
    assert polars.DataFrame(r)["contact_force_n"].max() == force.max()
    # DuckDB, by a replacement scan of the Arrow table and from the capsule.
    history = r.history  # noqa: F841 (DuckDB finds it by name)
    peak = duckdb.sql("select max(contact_force_n) from history").fetchall()[0][0]
    assert peak == force.max()
    assert duckdb.from_arrow(r).aggregate("max(contact_force_n)").fetchall()[0][0] == force.max()
    # pandas.
    df = r.to_pandas()
    assert list(df.columns) == r.history.column_names and df["contact_force_n"].max() == force.max()


# --- the GIL ----------------------------------------------------------------------------------


def test_the_gil_is_released_while_the_engine_computes() -> None:
    """Two simulate calls on two threads overlap: measured and printed (no timed assertion).

    The best of 5 of one call, and of two calls on two threads; with the GIL held the two would
    take twice one call.
    """
    one = wheelflat.simulate(PAPER).summary
    results = []

    def call() -> None:
        results.append(wheelflat.simulate(PAPER).summary)

    singles, pairs = [], []
    for _ in range(5):
        start = time.perf_counter()
        call()
        singles.append(time.perf_counter() - start)
        threads = [threading.Thread(target=call) for _ in range(2)]
        start = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        pairs.append(time.perf_counter() - start)
    single, pair = min(singles), min(pairs)
    print(f"\none simulate {single * 1e3:.1f} ms; two on two threads {pair * 1e3:.1f} ms ({pair / single:.2f}x one)")
    assert results == [one] * 15


# --- the stub ---------------------------------------------------------------------------------


def test_the_stub_matches_the_module() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "wheelflat", "--mypy-config-file", str(PYPROJECT)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
