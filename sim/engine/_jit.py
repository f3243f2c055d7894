"""The engine's compiled kernels are numba functions, all made by :func:`jit`.

Compiled code is cached between runs. Numba's default puts the cache beside the
source files, that is inside an installed package, where it outlives an uninstall
(and a left-over ``cellsynth`` folder would shadow a later editable install); so,
unless the user has chosen a folder (``NUMBA_CACHE_DIR``), the cache goes with
cellsynth's other rebuildable files, ``cache_dir() / "numba"`` (where that folder cannot be
written, numba's own choice stands).

Numba keys a cached function by its own source file only: a kernel that calls an
inlined helper or intrinsic from another module (:mod:`._stream`, :mod:`._planes`) keeps
its compiled code when only that module changes. An install rewrites every file, so
users never see this; while editing those helpers, clear ``cache_dir() / "numba"``.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from typing import Any

import numba

from cellsynth.compiler import cache_dir

__all__ = ["jit"]


def _cache_in_cache_dir() -> None:
    """Point numba's cache at ``cache_dir() / "numba"`` when the user has not chosen one and
    that folder can be written (else numba's own choice stands)."""
    if numba.config.CACHE_DIR:  # type: ignore[attr-defined]
        return
    folder = cache_dir() / "numba"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return
    numba.config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]


_cache_in_cache_dir()


def jit(parallel: bool = False, inline: bool = False) -> Callable[[Any], Any]:
    """``numba.njit`` as every kernel here uses it: cached, releasing the GIL, with
    ``parallel`` its ``prange`` loops on several threads, and with ``inline`` inlined into
    its callers before compiling (so that their loops vectorize as one)."""
    return numba.njit(parallel=parallel, cache=True, nogil=True,
                      inline="always" if inline else "never")
