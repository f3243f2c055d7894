"""The engine's compiled kernels are numba functions, all made by :func:`jit`.

Compiled code is cached between runs. Numba's default puts the cache beside the
source files, that is inside an installed package, where it outlives an uninstall
(and a left-over ``cellsynth`` folder would shadow a later editable install); so,
unless the user has chosen a folder (``NUMBA_CACHE_DIR``), the cache goes with
cellsynth's other rebuildable files, ``cache_dir() / "numba"`` (where that folder cannot be
written, numba's own choice stands).

Numba keys a cached function by its own source file only: a kernel that calls an
inlined helper, an intrinsic or a kernel from another module (:mod:`._stream`,
:mod:`._planes`, the prefetches and :func:`next_block` here; :mod:`._steps` calls
:mod:`._kernels`' and :mod:`._exchange`'s) keeps its compiled code when only that module
changes. An install
rewrites every file, so users never see this; while editing those helpers, clear
``cache_dir() / "numba"``.

Beside :func:`jit`, the intrinsics compiled code needs and numba lacks: prefetches of a
line some steps ahead, the atomics (:data:`claim`, :data:`publish`, :data:`published`) by
which the threads of one parallel loop share out work; with them, :func:`next_block`
shares out blocks: each thread takes its own share in order, as a static schedule
would give it, then what is left of the others'.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from typing import Any

import numba
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from cellsynth.compiler import cache_dir

__all__ = ["jit", "prefetch_read", "prefetch_write", "PREFETCH_PAST", "claim",
           "publish", "published", "next_block", "threads_past"]


def threads_past(work: int, least: int) -> int:
    """numba's threads for ``work`` items, 1 up to ``least`` of them: so small a work runs
    on one thread, and without asking numba how many it has (a few µs a question, on a
    small ensemble a tenth of a loop's draws or a fifth of its encounter)."""
    return numba.get_num_threads() if work > least else 1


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
# loop whose indices are known some steps early prefetches them (measured at 10^6 cells:
# the exchange 3.4 -> 2.6 ms, the swaps 0.86 -> 0.77).
#: Bytes of random-access data past which those loops prefetch: inside a core's own cache
#: the prefetches only cost (at 10^4 cells the exchange took 15 µs a round with them, 10
#: without).
PREFETCH_PAST = 1 << 20
#: Prefetch ``array[i]``'s line for reading: ``prefetch_read(array, i)`` (compiled code).
prefetch_read: Any = _prefetch(0)
#: Prefetch ``array[i]``'s line for writing: ``prefetch_write(array, i)`` (compiled code).
prefetch_write: Any = _prefetch(1)


def _is_counter(array: Any) -> bool:
    return (isinstance(array, types.Array) and array.dtype == types.int64
            and array.ndim == 1)


def _claim(typingctx, counter):
    """An intrinsic (counter) -> int64: ``counter[0]`` before adding 1 to it, atomically."""
    if not _is_counter(counter):
        return None

    def codegen(context, builder, signature, args):
        pointer = _element(context, builder, signature.args[0], args[0],
                           ir.Constant(ir.IntType(64), 0))
        # Acquire and release: what a thread wrote before it claims is seen by the next
        # thread to claim, and the counter's values are handed out once each.
        return builder.atomic_rmw("add", pointer, ir.Constant(ir.IntType(64), 1), "acq_rel")
    return types.int64(counter), codegen


def _publish(typingctx, flags, i):
    """An intrinsic (flags, i) -> None: ``flags[i] = 1``, a release store."""
    if not (_is_counter(flags) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        pointer = _element(context, builder, signature.args[0], args[0], args[1])
        builder.store_atomic(ir.Constant(ir.IntType(64), 1), pointer, "release", 8)
        return context.get_dummy_value()
    return types.none(flags, i), codegen


def _published(typingctx, flags, i):
    """An intrinsic (flags, i) -> bool: whether ``flags[i]`` is set, an acquire load."""
    if not (_is_counter(flags) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        pointer = _element(context, builder, signature.args[0], args[0], args[1])
        value = builder.load_atomic(pointer, "acquire", 8)
        return builder.icmp_unsigned("!=", value, ir.Constant(ir.IntType(64), 0))
    return types.boolean(flags, i), codegen


# Threads of one parallel loop that share out work as they come free, or hand each other
# results, do it through these (compiled code; the arrays are int64): numba has no atomics.
#: ``claim(counter)``: ``counter[0]`` before it is incremented, atomically; threads that
#: claim blocks of work so take each once, as they come free.
claim: Any = intrinsic(_claim)
#: ``publish(flags, i)``: ``flags[i] = 1``, after (in every thread's view) what this thread
#: wrote before.
publish: Any = intrinsic(_publish)
#: ``published(flags, i)``: whether ``flags[i]`` is set; if so, what the thread that set it
#: wrote before is seen.
published: Any = intrinsic(_published)


@jit()
def next_block(taken, task, tasks, k, i):  # pragma: no cover
    """The next block that task ``task`` of ``tasks`` (one a thread) takes of ``len(taken)``
    blocks, as ``(block, k, i)``, block -1 when none is left; start with ``k = i = 0`` and
    pass back the k and i it returns. ``taken`` (int64, zero at first) marks the blocks
    taken, each by one task. A task takes its own share in order (the blocks a static
    schedule gives its thread: whatever the last loop over these blocks left in that
    core's cache), then what is left of each other task's share, from its end, so that a
    thread slowed (by another process, by its data's place in the caches) is helped, not
    waited on."""
    n = len(taken)
    while k < tasks:
        u = (task + k) % tasks
        first, end = u * n // tasks, (u + 1) * n // tasks
        if i >= end - first:
            k, i = k + 1, 0
            continue
        blk = first + i if k == 0 else end - 1 - i
        i += 1
        if claim(taken[blk:blk + 1]) == 0:
            return blk, k, i
        if k:                      # its owner has come this far: nothing is left of it
            k, i = k + 1, 0
    return -1, k, i
