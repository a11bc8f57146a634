"""Optional numba compilation of the 3-link kernels, with a clean fallback.

``kernel(fn)`` compiles ``fn`` with ``numba.njit(cache=True, error_model="numpy")`` (no
ZeroDivisionError checks; same arithmetic) when numba can be imported and
``ARM_MODEL_JIT`` is not ``0``; otherwise it returns ``fn`` unchanged, so the same Python
source runs on floats. ``parallel_kernel(fn)`` is the same with ``parallel=True`` (``prange``
spreads a batch over the cores), or None without numba. The compiled code is cached next to
the source (``__pycache__``) or in ``NUMBA_CACHE_DIR``: only the first run on a machine pays
the compilation.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

numba: Any
try:
    if os.environ.get("ARM_MODEL_JIT", "1") == "0":
        raise ImportError("ARM_MODEL_JIT=0")
    import numba

    ENABLED = True
    prange: Callable[..., Any] = numba.prange
except ImportError:             # numba missing or disabled: plain Python
    numba = None
    ENABLED = False
    prange = range


def kernel(fn: F) -> F:
    """``fn`` compiled (numba, cached) or unchanged."""
    if not ENABLED:
        return fn
    compiled: F = cast(F, numba.njit(cache=True, nogil=True, error_model="numpy")(fn))
    return compiled


def parallel_kernel(fn: F) -> F | None:
    """``fn`` compiled with ``parallel=True`` (its ``prange`` loops run on all cores), or
    None without numba."""
    if not ENABLED:
        return None
    compiled: F = cast(F, numba.njit(cache=True, nogil=True, parallel=True,
                                     error_model="numpy")(fn))
    return compiled


def python_function(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The Python source function behind ``fn`` (``fn`` itself when not compiled)."""
    return getattr(fn, "py_func", fn)
