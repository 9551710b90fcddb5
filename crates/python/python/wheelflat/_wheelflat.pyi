"""The native half of wheelflat (Rust, pyo3): JSON text in, NumPy arrays and lists of str out."""

from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__all__ = [
    "ENGINE_VERSION",
    "VERSION",
    "InputError",
    "RunError",
    "simulate",
    "solve_seconds",
    "green",
    "parameters",
    "sweep",
    "limit",
    "resolve_case",
]

ENGINE_VERSION: str
VERSION: str

class InputError(ValueError):
    """Bad input: the message names the parameter, its value and what is allowed."""

class RunError(RuntimeError):
    """A valid input whose run failed (no convergence, divergence, files)."""

def simulate(
    case_text: Optional[str], origin: Optional[str], overrides: Optional[str]
) -> Tuple[str, List[Tuple[str, npt.NDArray[np.float64]]]]: ...
def solve_seconds(case_text: Optional[str], repeats: int) -> float: ...
def green(
    case_text: Optional[str], origin: Optional[str], overrides: Optional[str], bay_position_m: Optional[float]
) -> Dict[str, npt.NDArray[np.float64]]: ...
def parameters() -> str: ...
def sweep(
    study_text: str,
    origin: Optional[str],
    out: Optional[str],
    threads: Optional[int],
    callback: Optional[Callable[[int, int], Any]],
    engine_bar: bool,
    resume: bool,
) -> List[Tuple[str, Any]]: ...
def limit(
    study_text: str,
    origin: Optional[str],
    out: Optional[str],
    threads: Optional[int],
    callback: Optional[Callable[[int, int], Any]],
    engine_bar: bool,
    resume: bool,
) -> List[Tuple[str, Any]]: ...
def resolve_case(case_text: Optional[str], origin: Optional[str], overrides: Optional[str]) -> str: ...
