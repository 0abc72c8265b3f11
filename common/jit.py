"""Scalar loops compiled by numba, on first use and cached on disk.

The benchmark path (``bench/episode.py``) runs a few hot loops compiled: the lidar's and
camera's ray march, the camera's object, truth and background passes, the mapping's scan
marking. Each is a plain Python function that repeats its numpy counterpart's arithmetic
operation for operation (tests compare them bit for bit); this module compiles it once
per process, so that no module imports numba before it is needed.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


def compiled(function: F, *, numpy_errors: bool = False) -> F:
    """``function`` compiled by numba (``nogil``, cached on disk); ``numpy_errors``: a
    division by zero gives inf or nan, as in numpy, instead of raising."""
    out: F = _compile(function, numpy_errors)
    return out


@cache
def _compile(function: Callable[..., Any], numpy_errors: bool) -> Any:
    import numba

    options: dict[str, Any] = {"cache": True, "nogil": True}
    if numpy_errors:
        options["error_model"] = "numpy"
    return numba.njit(**options)(function)
