"""Types of the compiled extension (``swarmlight._swarmlight``); use the ``swarmlight``
package's functions, which wrap these."""

from typing import Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class SwarmlightError(Exception): ...
class ConfigError(SwarmlightError): ...
class BackendError(SwarmlightError): ...
class UnsafeShow(SwarmlightError): ...

def with_overrides(text: str, path: str, overrides_json: str) -> str: ...
def toml_of_json(json: str) -> str: ...
def describe(text: str, path: str) -> str: ...
def run(
    text: str,
    path: str,
    backend: Optional[str] = None,
    duration: Optional[float] = None,
    progress: bool = True,
    keep_positions: bool = False,
) -> Tuple[
    str,
    Dict[str, npt.NDArray[np.float64]],
    Optional[npt.NDArray[np.float64]],
    Optional[npt.NDArray[np.float64]],
    Optional[str],
]: ...
def validate(text: str, path: str) -> Tuple[str, str]: ...
def fly_show(
    text: str, path: str, backend: str = "auto", progress: bool = True
) -> Tuple[str, str, str, str]: ...
def sweep(path: str, out: str, jobs: Optional[int] = None) -> str: ...
def compare(
    out: str,
    quick: bool = False,
    seeds: Optional[List[int]] = None,
    sizes: Optional[List[int]] = None,
) -> str: ...
def verdict(
    text: str, path: str, seeds: int, backend: str = "auto", workers: Optional[int] = None
) -> Tuple[str, str, str]: ...
def frames(
    text: str,
    path: str,
    out: str,
    backend: str = "auto",
    duration: Optional[float] = None,
    fps: Optional[float] = None,
    size: Optional[str] = None,
    progress: bool = True,
) -> int: ...
def read_png(path: str) -> npt.NDArray[np.uint8]: ...
