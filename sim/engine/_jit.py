"""The engine's compiled kernels are numba functions, all made by :func:`jit`.

Compiled code is cached between runs. Numba's default puts the cache beside the
source files, that is inside an installed package, where it outlives an uninstall
(and a left-over ``cellsynth`` folder would shadow a later editable install); so,
unless the user has chosen a folder (``NUMBA_CACHE_DIR``), the cache goes with
cellsynth's other rebuildable files, ``cache_dir() / "numba"``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba

from cellsynth.compiler import cache_dir

__all__ = ["jit"]

if not numba.config.CACHE_DIR:  # type: ignore[attr-defined]
    numba.config.CACHE_DIR = str(cache_dir() / "numba")  # type: ignore[attr-defined]


def jit(parallel: bool = False) -> Callable[[Any], Any]:
    """``numba.njit`` as every kernel here uses it: cached, releasing the GIL, and with
    ``parallel`` its ``prange`` loops on several threads."""
    return numba.njit(parallel=parallel, cache=True, nogil=True)
