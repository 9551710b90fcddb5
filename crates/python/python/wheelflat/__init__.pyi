"""wheelflat: the impact force of a railway wheel flat on the rail, in Python (type stub)."""

import os
from collections.abc import Mapping
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt
import pandas
import pyarrow

from ._wheelflat import InputError as InputError
from ._wheelflat import RunError as RunError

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

__version__: str
ENGINE_VERSION: str

CaseSource = Union[Mapping[str, Any], str, os.PathLike[str], None]
StudySource = Union[Mapping[str, Any], str, os.PathLike[str]]
Progress = Union[bool, Callable[[int, int], Any]]

class Result:
    """One run's result: ``summary`` (summary.json as a dict), ``arrays`` and ``history``."""

    summary: Dict[str, Any]
    arrays: Dict[str, npt.NDArray[np.float64]]
    def __init__(self, summary: Dict[str, Any], columns: List[Tuple[str, npt.NDArray[np.float64]]]) -> None: ...
    @property
    def case(self) -> Dict[str, Any]: ...
    @property
    def history(self) -> pyarrow.Table: ...
    def __arrow_c_stream__(self, requested_schema: Optional[object] = None) -> object: ...
    def to_pandas(self) -> pandas.DataFrame: ...

def simulate(case: CaseSource = None, /, **params: Any) -> Result: ...
def resolve(case: CaseSource = None, /, **params: Any) -> Dict[str, Any]: ...
def green(
    case: CaseSource = None, /, *, bay_position_m: Optional[float] = None, **params: Any
) -> Dict[str, npt.NDArray[np.float64]]: ...
def parameters() -> List[Dict[str, Any]]: ...
def sweep(
    study: StudySource,
    /,
    out: Union[str, os.PathLike[str], None] = None,
    threads: Optional[int] = None,
    progress: Progress = True,
    *,
    resume: bool = False,
) -> pyarrow.Table: ...
def limit(
    study: StudySource,
    /,
    limit: Optional[Mapping[str, Any]] = None,
    *,
    out: Union[str, os.PathLike[str], None] = None,
    threads: Optional[int] = None,
    progress: Progress = True,
    resume: bool = False,
) -> pyarrow.Table: ...
