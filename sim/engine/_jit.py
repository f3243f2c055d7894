"""The engine's compiled kernels are numba functions, all made by :func:`jit`.

Compiled code is cached between runs. Numba's default puts the cache beside the source
files, that is inside an installed package, where it outlives an uninstall; so the
command line (and the tests) call :func:`use_cache_dir` first, which points numba's cache
at cellsynth's other rebuildable files, ``cache_dir() / "numba"``, unless the user has
chosen a folder (``NUMBA_CACHE_DIR``). Importing the engine changes nothing.

Numba keys a cached function by its own source file only: a kernel that calls an
inlined helper or a kernel from another module keeps its compiled code when only that
module changes. An install rewrites every file, so users never see this; while editing
those helpers, clear ``cache_dir() / "numba"``.

Beside :func:`jit`, the one intrinsic compiled code needs and numba lacks: a prefetch of
a line some steps ahead.
"""

from __future__ import annotations

import tempfile
import types as pytypes
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from cellsynth.compiler import cache_dir

__all__ = ["jit", "shared", "prefetch_read", "prefetch_write", "PREFETCH_PAST",
           "use_cache_dir"]


def use_cache_dir(folder: Path | None = None) -> Path | None:
    """Point numba's cache at ``folder`` (default ``cache_dir() / "numba"``) unless the user
    has chosen one (``NUMBA_CACHE_DIR``) or the folder cannot be written; returns the
    folder used, None where numba's own choice stands. Call it before the first kernel
    runs: a process that has compiled a kernel keeps the cache it found."""
    if numba.config.CACHE_DIR:  # type: ignore[attr-defined]
        return Path(numba.config.CACHE_DIR)  # type: ignore[attr-defined]
    folder = cache_dir() / "numba" if folder is None else folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return None
    numba.config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]
    return folder


def jit(parallel: bool = False, inline: bool = False) -> Callable[[Any], Any]:
    """``numba.njit`` as every kernel here uses it: cached, releasing the GIL, with
    ``parallel`` its ``prange`` loops on several threads, and with ``inline`` inlined into
    its callers before compiling (so that their loops vectorize as one)."""
    return numba.njit(parallel=parallel, cache=True, nogil=True,
                      inline="always" if inline else "never")


class _Shared:
    """A kernel whose last argument is the number of shares its ``prange`` splits the work
    into, compiled twice: on the run's threads, and on the calling thread alone for one
    share (a parallel region costs microseconds to enter even on one thread, and on a
    small ensemble a loop is a few hundred of them)."""

    def __init__(self, function: Callable[..., Any]) -> None:
        self.parallel = numba.njit(parallel=True, cache=True, nogil=True)(function)
        # Its own name, so that numba caches the two apart.
        alone = pytypes.FunctionType(function.__code__, function.__globals__,
                                     function.__name__ + "_alone", function.__defaults__,
                                     function.__closure__)
        alone.__qualname__ = function.__qualname__ + "_alone"
        alone.__module__ = function.__module__
        alone.__doc__ = function.__doc__
        self.alone = numba.njit(cache=True, nogil=True)(alone)
        self.__doc__ = function.__doc__
        self.__name__ = function.__name__

    def __call__(self, *args: Any) -> Any:
        return (self.parallel if args[-1] > 1 else self.alone)(*args)


def shared(function: Callable[..., Any]) -> _Shared:
    """A kernel over ``parts`` shares of its work (its last argument, from
    :func:`~cellsynth.sim.engine._execution.shares`): its ``prange`` on the run's threads
    for more than one share, a plain loop on the caller's thread for one."""
    return _Shared(function)


def _element(context, builder, aryty, array, i):
    """The pointer to ``array[i]`` in an intrinsic's code: no bounds or sign checked."""
    ary = context.make_array(aryty)(context, builder, array)
    return cgutils.get_item_pointer(context, builder, aryty, ary, [i], wraparound=False,
                                    boundscheck=False)


def _prefetch(write: int) -> Callable[..., Any]:
    """An intrinsic (array, i) -> None: ``llvm.prefetch`` of ``array[i]``'s cache line, for
    a read (0) or a write (1), into every level (locality 3). A hint: it never faults, so
    ``i`` may be anything the caller computes, and it changes no result."""
    def typer(typingctx, array, i):
        if not (isinstance(array, types.Array) and isinstance(i, types.Integer)):
            return None

        def codegen(context, builder, signature, args):
            pointer = _element(context, builder, signature.args[0], args[0], args[1])
            i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
            fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
            function = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
            builder.call(function, [builder.bitcast(pointer, i8p), ir.Constant(i32, write),
                                    ir.Constant(i32, 3), ir.Constant(i32, 1)])
            return context.get_dummy_value()
        return types.none(array, i), codegen
    typer.__name__ = typer.__qualname__ = f"prefetch_{'write' if write else 'read'}"
    return intrinsic(typer)


# Random reads and writes over arrays past the L2 (the encounter's exchange, the
# matching's swaps) wait on memory one line at a time unless told the lines ahead: a
# loop whose indices are known some steps early prefetches them.
#: Bytes of random-access data past which those loops prefetch: inside a core's own cache
#: the prefetches only cost.
PREFETCH_PAST = 1 << 20
#: Prefetch ``array[i]``'s line for reading: ``prefetch_read(array, i)`` (compiled code).
prefetch_read: Any = _prefetch(0)
#: Prefetch ``array[i]``'s line for writing: ``prefetch_write(array, i)`` (compiled code).
prefetch_write: Any = _prefetch(1)
