"""wheelflat: the impact force of a railway wheel flat on the rail, in Python.

The engine of the ``wheelflat`` binary (Rust, Green's functions), with the same answers to the bit:

- :func:`simulate` runs one case and returns a :class:`Result` (summary dict and history table);
- :func:`sweep` runs a study (a grid of cases) and returns its peaks table;
- :func:`limit` runs a limit study (where a field first passes a threshold as a parameter rises);
- :func:`green` returns the track's Green's functions as NumPy arrays;
- :func:`parameters` lists every case parameter: name, default, unit, allowed range and meaning.

A case is a dict of docs/model.md's parameters or the path of a case file; keyword arguments override
it. A study is a dict or the path of a study file, as ``wheelflat sweep`` reads. Bad input raises
:class:`InputError` (a ``ValueError``) with the engine's message, which names the parameter, its
value and what is allowed. The engine computes with the GIL released, on its own threads.

Tables are ``pyarrow.Table`` objects: pandas (``.to_pandas()``), polars (``polars.from_arrow``)
and DuckDB read them without a copy, through the Arrow PyCapsule interface.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np

from . import _wheelflat as _native
from ._wheelflat import InputError, RunError

if TYPE_CHECKING:  # pragma: no cover
    import pandas
    import pyarrow

__all__ = [
    "ENGINE_VERSION",
    "InputError",
    "Result",
    "RunError",
    "__version__",
    "green",
    "limit",
    "parameters",
    "resolve",
    "simulate",
    "sweep",
]

#: The version of this package.
__version__: str = _native.VERSION
#: The version of the engine (``wheelflat_core``), as every output records it.
ENGINE_VERSION: str = _native.ENGINE_VERSION

CaseSource = Union[Mapping[str, Any], str, "os.PathLike[str]", None]
StudySource = Union[Mapping[str, Any], str, "os.PathLike[str]"]
Progress = Union[bool, Callable[[int, int], Any]]


def _json_default(value: Any) -> Any:
    """NumPy scalars and arrays as their Python values (json.dumps calls this for them)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a JSON value: {value!r}")


def _check_finite(value: Any, where: str) -> None:
    """Refuses NaN and infinities, which JSON (the engine's input) cannot hold, naming the key."""
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"parameter `{where}` = {value}: expected a finite number (JSON has no NaN or infinity)")
    if isinstance(value, Mapping):
        for k, v in value.items():
            _check_finite(v, str(k))
    elif isinstance(value, (list, tuple)):
        for v in value:
            _check_finite(v, where)


def _dumps(value: Mapping[str, Any], what: str) -> str:
    _check_finite(value, what)
    return json.dumps(value, default=_json_default)


def _source(source: Any, what: str) -> Tuple[Optional[str], Optional[str]]:
    """A case or study as (JSON text, origin): a file's text and its path, or a dict's JSON."""
    if source is None:
        return None, None
    if isinstance(source, (str, os.PathLike)):
        path = os.fspath(source)
        with open(path, encoding="utf-8") as f:
            return f.read(), path
    if isinstance(source, Mapping):
        return _dumps(source, what), None
    raise TypeError(f"{what}: expected a dict or the path of a {what} file, not {type(source).__name__}")


class Result:
    """One run's result, as ``wheelflat simulate`` writes it.

    Attributes:
        summary: ``summary.json`` as a dict: the summary fields of docs/model.md (``peak_force_n``,
            ``time_of_peak_s``, ...; ``None`` where the file has ``null``, such as the per-sleeper
            forces on a continuous foundation), ``case`` (the resolved case, every parameter with
            its default filled in), ``engine_version`` and ``peak_refinement``.
        arrays: the history's columns (``history.parquet``'s) as NumPy float64 arrays, in order.
    """

    __slots__ = ("summary", "arrays", "_history")

    def __init__(self, summary: Dict[str, Any], columns: List[Tuple[str, np.ndarray]]) -> None:
        self.summary: Dict[str, Any] = summary
        self.arrays: Dict[str, np.ndarray] = dict(columns)
        self._history: Optional[pyarrow.Table] = None

    @property
    def case(self) -> Dict[str, Any]:
        """The resolved case: every parameter, defaults filled in (``summary["case"]``)."""
        return self.summary["case"]  # type: ignore[no-any-return]

    @property
    def history(self) -> pyarrow.Table:
        """The history table (``history.parquet``'s columns) as a ``pyarrow.Table``.

        Built on first use from :attr:`arrays` without a copy; it exports the Arrow PyCapsule
        interface, so ``polars.from_arrow(r.history)`` and DuckDB read it without a copy too.
        """
        if self._history is None:
            import pyarrow as pa

            self._history = pa.table(self.arrays)
        return self._history

    def __arrow_c_stream__(self, requested_schema: Optional[object] = None) -> object:
        """The history as an Arrow C stream (the PyCapsule interface), for any Arrow reader."""
        return self.history.__arrow_c_stream__(requested_schema)

    def to_pandas(self) -> pandas.DataFrame:
        """The history as a pandas DataFrame (one column per history column, float64)."""
        import pandas as pd

        return pd.DataFrame(self.arrays, copy=False)

    def __repr__(self) -> str:
        s = self.summary
        n = len(next(iter(self.arrays.values()))) if self.arrays else 0
        return (
            f"<wheelflat.Result peak_force_n={s.get('peak_force_n')!r} "
            f"time_of_peak_s={s.get('time_of_peak_s')!r} steps={n}>"
        )


def simulate(case: CaseSource = None, /, **params: Any) -> Result:
    """Run one case; the same numbers, to the bit, as ``wheelflat simulate``.

    Args:
        case: a dict of case parameters, the path of a case file, or ``None`` for the defaults
            (the paper's numerical application).
        **params: case parameters that override ``case``, e.g. ``speed_m_s=20.0``; ``None``
            restores a parameter's default. :func:`parameters` lists them.

    Returns:
        The :class:`Result`: ``.summary`` (a dict), ``.history`` (a ``pyarrow.Table``),
        ``.to_pandas()``.

    Raises:
        InputError: a parameter that does not exist (the message suggests the closest name), a
            value of the wrong type or out of range, a key given twice in the case file.
        RunError: the run of a valid case failed (the contact solve did not converge, or the
            response diverged).
        OSError: the case file cannot be read.
    """
    text, origin = _source(case, "case")
    overrides = _dumps(params, "case") if params else None
    summary, columns = _native.simulate(text, origin, overrides)
    return Result(json.loads(summary), columns)


def resolve(case: CaseSource = None, /, **params: Any) -> Dict[str, Any]:
    """The case that :func:`simulate` would run, checked, with every default filled in.

    Raises :class:`InputError` as :func:`simulate` does; computes nothing.
    """
    text, origin = _source(case, "case")
    overrides = _dumps(params, "case") if params else None
    return json.loads(_native.resolve_case(text, origin, overrides))  # type: ignore[no-any-return]


def green(case: CaseSource = None, /, *, bay_position_m: Optional[float] = None, **params: Any) -> Dict[str, np.ndarray]:
    """The track's Green's functions of a case, as ``wheelflat green`` writes them in green.parquet.

    Args:
        case: a dict, a case file's path or ``None``; ``**params`` override it (only the track,
            speed and numerical settings matter).
        bay_position_m: on discrete sleepers, where in the bay the force acts (m past the sleeper
            behind it, in [0, sleeper_spacing_m); default 0, above a sleeper). Refused on a
            continuous foundation.

    Returns:
        ``{"t_s": ..., "green_m_n_s": ..., "moving_green_m_n_s": ...}``: NumPy float64 arrays of
        the time (s), the point Green's function g_w(0, 0, t) and the moving-contact one at the
        case's speed (m/(N·s)).
    """
    text, origin = _source(case, "case")
    overrides = _dumps(params, "case") if params else None
    return _native.green(text, origin, overrides, bay_position_m)  # type: ignore[no-any-return]


def parameters() -> List[Dict[str, Any]]:
    """Every case parameter, in docs/model.md's order, from the engine's one parameter table.

    Each is a dict: ``name``; ``default`` (``None`` where the default is derived: the body mass
    from the load, the flat depth from its shape; and where it is automatic: the Green's-function
    horizon, chosen from the track, and the frequency step, from the horizon); ``unit`` (SI, from the name's suffix);
    ``kind`` (``"number"``, ``"integer"`` or ``"choice"``); ``choices`` (for a choice);
    ``allowed`` (the engine's own words for the values it refuses); ``meaning``.
    ``pandas.DataFrame(wheelflat.parameters())`` shows them as a table.
    """
    return json.loads(_native.parameters())  # type: ignore[no-any-return]


def _progress(progress: Progress, what: str) -> Tuple[Optional[Callable[[int, int], Any]], bool, Callable[[], None]]:
    """(callback for the engine, whether the engine draws its own bar, closer)."""
    if callable(progress):
        return progress, False, lambda: None
    if not progress:
        return None, False, lambda: None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None, sys.stderr.isatty(), lambda: None
    bars: List[Any] = []

    def update(done: int, total: int) -> None:
        if not bars:
            bars.append(tqdm(total=total, unit=what, initial=done, dynamic_ncols=True))
        bar = bars[0]
        bar.update(done - bar.n)

    def close() -> None:
        for bar in bars:
            bar.close()

    return update, False, close


def _table(columns: List[Tuple[str, Any]]) -> pyarrow.Table:
    import pyarrow as pa

    return pa.table(dict(columns))


def _study_text(study: StudySource) -> Tuple[str, Optional[str]]:
    text, origin = _source(study, "study")
    if text is None:
        raise TypeError("study: expected a dict or the path of a study file, not None")
    return text, origin


def _out(out: Union[str, "os.PathLike[str]", None]) -> Optional[str]:
    return None if out is None else os.fspath(out)


def sweep(
    study: StudySource,
    /,
    out: Union[str, "os.PathLike[str]", None] = None,
    threads: Optional[int] = None,
    progress: Progress = True,
    *,
    resume: bool = False,
) -> pyarrow.Table:
    """Run a study; the peaks table, the same bits as ``wheelflat sweep``'s peaks.parquet.

    Args:
        study: a study dict (``name``, ``base``, ``grid``, ...) or the path of a study file. A
            study with a ``limit`` block runs as :func:`limit`.
        out: an output folder: then the same files as the binary (``peaks.parquet``, the dataset,
            the charts; checkpoints while it runs; the folder's lock). ``None``: nothing is
            written to disk.
        threads: worker threads (``None``: all cores). Any count gives the same bits.
        progress: ``True`` for a progress bar (tqdm if installed, else the engine's own on a
            terminal), ``False`` for none, or a callable ``(done, total)`` called about every
            50 ms from the calling thread (an exception it raises stops the sweep, as Ctrl-C does).
        resume: continue the interrupted sweep whose checkpoints are in ``out`` (as
            ``wheelflat sweep --resume``).

    Returns:
        A ``pyarrow.Table``: ``point``, every case parameter, the summary fields,
        ``flat_passages_requested`` and ``status`` (``ok``, or the point's error).

    Raises:
        InputError: a bad study, an unknown or out-of-range parameter at some point (before any
            work starts), left-over checkpoints without ``resume``, an output another run holds.
        KeyboardInterrupt: Ctrl-C, within a point's time; with ``out``, the finished chunks are
            saved and ``resume=True`` continues from them.
    """
    text, origin = _study_text(study)
    if "limit" in json.loads(text):
        return limit(study, out=out, threads=threads, progress=progress, resume=resume)
    return _run(_native.sweep, text, origin, out, threads, progress, "point", resume)


def limit(
    study: StudySource,
    /,
    limit: Optional[Mapping[str, Any]] = None,
    *,
    out: Union[str, "os.PathLike[str]", None] = None,
    threads: Optional[int] = None,
    progress: Progress = True,
    resume: bool = False,
) -> pyarrow.Table:
    """Run a limit study: for every combination of the study's axes, where a summary field first
    exceeds a threshold as one parameter rises (e.g. the speed at which the impact passes 350 kN).

    Args:
        study: a study dict or file, with a ``limit`` block or with ``limit`` given here.
        limit: the limit block, e.g. ``{"parameter": "speed_m_s", "from": 5, "to": 50,
            "resolution": 0.5, "tolerance": 0.05, "field": "peak_force_n", "threshold": 350e3}``;
            it replaces the study's.
        out, threads, progress, resume: as for :func:`sweep` (``limits.parquet`` and
            ``limits.svg`` in ``out``).

    Returns:
        The limits table (``limits.parquet``'s): the axes, ``limit_value``, ``exceeded_value``,
        ``evaluations`` and ``status``.
    """
    text, origin = _study_text(study)
    if limit is not None:
        doc = json.loads(text)
        doc["limit"] = dict(limit)
        text = _dumps(doc, "study")
    return _run(_native.limit, text, origin, out, threads, progress, "combination", resume)


def _run(native: Any, text: str, origin: Optional[str], out: Any, threads: Optional[int],
         progress: Progress, unit: str, resume: bool) -> pyarrow.Table:
    """Runs a native sweep or limit study with its progress shown in `unit`s: the table."""
    callback, engine_bar, close = _progress(progress, unit)
    try:
        columns = native(text, origin, _out(out), threads, callback, engine_bar, resume)
    finally:
        close()
    return _table(columns)
