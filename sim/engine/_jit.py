"""The engine's compiled kernels are numba functions, all made by :func:`jit`.

Compiled code is cached between runs. Numba's default puts the cache beside the source
files, that is inside an installed package, where it outlives an uninstall (and leaves
folders behind that make the package a namespace); so each kernel's cache is placed with
cellsynth's other rebuildable files, ``cache_dir() / "numba"`` (or the user's
``NUMBA_CACHE_DIR``; a folder of its own for each ``NUMBA_OPT``), in a folder named by the
kernel's module and stamped by its source file's content: an installed copy of cellsynth
and an editable checkout of the same source share compiled code, where numba's own folders
(named by where the file lies) would make each compile everything again. Numba's settings
are never changed: other numba code in the process keeps its cache, and a user's
``NUMBA_CACHE_LOCATOR_CLASSES`` still decides.

With ``CELLSYNTH_SERIAL_KERNELS`` set (to anything but ``0``) when cellsynth is imported,
every kernel compiles without threads, its ``prange`` loops plain ones (:data:`SERIAL`):
the same results, a shorter first compile, and never a thread started. The
fast tier of the tests compiles so; such kernels are cached in a folder of their own.

Kernels copy between arrays in loops, never by slice assignment (``a[lo:hi] = b[lo:hi]``):
numba lowers one with a check whose failure message formats both shapes, and that string
code is compiled into every kernel that reaches the assignment, and again into each kernel
that calls it. LLVM makes the same copy of a loop.

Numba keys a cached function by its own source file only: a kernel that calls an
inlined helper or a kernel from another module keeps its compiled code when only that
module changes. An install rewrites every file, so users never see this; while editing
those helpers, clear ``cache_dir() / "numba"``.

Beside :func:`jit`, the intrinsics compiled code needs and numba lacks: a prefetch of a
line some steps ahead, a word's population count, its bytes reversed.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
import types as pytypes
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from llvmlite import ir
from numba.core import cgutils, types
from numba.core.caching import (
    CompileResultCacheImpl,
    FunctionCache,
    IndexDataCacheFile,
    _CacheLocator,
)
from numba.extending import intrinsic

from cellsynth.compiler import cache_dir

__all__ = ["jit", "shared", "SERIAL", "prefetch_read", "prefetch_write", "PREFETCH_PAST",
           "popcount", "bswap", "kernel_cache_dir", "compiled_before"]


#: Whether the kernels compile without threads (``CELLSYNTH_SERIAL_KERNELS`` set, not to
#: ``0``, when this module was imported): read once, as every kernel is made at import.
SERIAL = os.environ.get("CELLSYNTH_SERIAL_KERNELS", "0") not in ("", "0")


@functools.cache
def kernel_cache_dir() -> Path | None:
    """The folder the kernels are cached in: ``NUMBA_CACHE_DIR`` where the user set it,
    else ``cache_dir() / "numba"`` where it can be written (``numba-O1`` and so on under
    another ``NUMBA_OPT`` than numba's default), else None (numba's default, beside the
    sources); kernels compiled without threads (:data:`SERIAL`) in a ``serial`` folder
    inside ``NUMBA_CACHE_DIR``, or ``numba-serial``, ``numba-O1-serial`` and so on.

    Numba's cache tells neither optimization levels nor threaded code from serial apart:
    kernels compiled at ``-O1`` or without threads (as the fast tier of the tests compiles
    them) would be loaded by a later run at the default level, and run slower, were they
    kept in the same folder. The other way round is harmless, so such a run also reads the
    default level's folder (:class:`_FunctionCache`)."""
    if numba.config.CACHE_DIR:  # type: ignore[attr-defined]
        folder = Path(numba.config.CACHE_DIR)  # type: ignore[attr-defined]
        return folder / "serial" if SERIAL else folder
    folder = _default_cache_dir()
    level = _opt_level()
    name = "numba" if level == "3" else f"numba-O{level}"
    folder = folder.with_name(name + "-serial" if SERIAL else name)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return None
    return folder


def _opt_level() -> str:
    """``NUMBA_OPT`` as this process reads it: ``"0"`` to ``"3"`` or ``"max"``."""
    opt = numba.config.OPT  # type: ignore[attr-defined]
    return "max" if getattr(opt, "is_opt_max", False) else str(int(opt))


def _default_cache_dir() -> Path:
    """The kernels' folder at numba's default level."""
    return cache_dir() / "numba"


def compiled_before(*kernels: Any) -> bool:
    """Whether every one of ``kernels`` (made by :func:`jit`) has compiled code cached from
    an earlier process, so that a run starts without compiling them: their cache's index
    file exists, or the default level's that :class:`_FunctionCache` reads (numba keeps
    the path on the dispatcher; where it does not, True, so that nobody is told of a
    compilation that may not come)."""
    try:
        return all(any(Path(file._index_path).is_file()
                       for file in (k._cache._cache_file, getattr(k._cache, "_default", None))
                       if file is not None) for k in kernels)
    except AttributeError:
        return True


class _PackageLocator(_CacheLocator):
    """Numba's cache locator for a kernel of cellsynth: the folder
    :func:`kernel_cache_dir` / the kernel's module (``cellsynth.sim.engine.state._lanes``), the
    source stamped by a hash of its bytes (numba before 0.61 stamps it by time and size,
    which differ between two copies of one file)."""

    def __init__(self, py_func: Any, py_file: str, folder: Path) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(folder / py_func.__module__)

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self) -> str:
        stat = Path(self._py_file).stat()
        return _source_hash(self._py_file, stat.st_mtime_ns, stat.st_size)

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> _PackageLocator | None:
        folder = kernel_cache_dir()
        if folder is None or not Path(py_file).is_file():
            return None                    # (numba's own locators are asked next)
        locator = cls(py_func, py_file, folder)
        try:
            locator.ensure_cache_path()
        except OSError:
            return None
        return locator


@functools.cache
def _source_hash(path: str, mtime_ns: int, size: int) -> str:
    """The SHA-256 of the file ``path``, once per version of it (its time and size key the
    memo, so that a file changed while the process runs is hashed again)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class _CacheImpl(CompileResultCacheImpl):
    _locator_classes: list[Any] = [_PackageLocator, *CompileResultCacheImpl._locator_classes]


class _FunctionCache(FunctionCache):
    """Numba's cache of one kernel in :func:`kernel_cache_dir`; at another level than
    numba's default or without threads, a miss is looked up in the default level's
    folder too, read only (so that the fast tier of the tests loads what an earlier run
    compiled at ``-O3``, and compiles at ``-O1`` and serial only the rest)."""

    _impl_class = _CacheImpl

    def __init__(self, py_func: Any) -> None:
        super().__init__(py_func)
        self._default: IndexDataCacheFile | None = None
        folder, default = kernel_cache_dir(), _default_cache_dir()
        # (Not where the user named the folder: NUMBA_CACHE_DIR holds one level.)
        if (folder is not None and folder.parent == default.parent and folder != default
                and isinstance(self._impl.locator, _PackageLocator)):
            self._default = IndexDataCacheFile(
                cache_path=str(default / py_func.__module__),
                filename_base=self._impl.filename_base,
                source_stamp=self._impl.locator.get_source_stamp())

    def _load_overload(self, sig: Any, target_context: Any) -> Any:
        data = super()._load_overload(sig, target_context)
        if data is None and self._enabled and self._default is not None:
            data = self._default.load(self._index_key(sig, target_context.codegen()))
            if data is not None:
                data = self._impl.rebuild(target_context, data)
        return data


def _cached(dispatcher: Any) -> Any:
    """``dispatcher`` with its cache in :func:`kernel_cache_dir` (what numba's
    ``enable_caching`` does, with cellsynth's locator)."""
    dispatcher._cache = _FunctionCache(dispatcher.py_func)
    return dispatcher


def jit(parallel: bool = False, inline: bool = False) -> Callable[[Any], Any]:
    """``numba.njit`` as every kernel here uses it: cached in :func:`kernel_cache_dir`,
    releasing the GIL, with ``parallel`` its ``prange`` loops on several threads, and with
    ``inline`` inlined into its callers before compiling (so that their loops vectorize as
    one); ``parallel`` is dropped where :data:`SERIAL`."""
    def make(function: Callable[..., Any]) -> Any:
        return _cached(numba.njit(parallel=parallel and not SERIAL, nogil=True,
                                  inline="always" if inline else "never")(function))
    return make


class _Shared:
    """A kernel whose last argument is the number of shares its ``prange`` splits the work
    into, compiled twice: on the run's threads, and on the calling thread alone for one
    share (a parallel region costs microseconds to enter even on one thread, and on a
    small ensemble a loop is a few hundred of them). Where :data:`SERIAL`, the one copy
    runs every call."""

    def __init__(self, function: Callable[..., Any]) -> None:
        # Its own name, so that numba caches the two apart.
        alone = pytypes.FunctionType(function.__code__, function.__globals__,
                                     function.__name__ + "_alone", function.__defaults__,
                                     function.__closure__)
        alone.__qualname__ = function.__qualname__ + "_alone"
        alone.__module__ = function.__module__
        alone.__doc__ = function.__doc__
        self.alone = jit()(alone)
        self.parallel = self.alone if SERIAL else jit(parallel=True)(function)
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


def _unary_u64(llvm: str) -> Callable[..., Any]:
    """An intrinsic (x) -> uint64 of a uint64: the LLVM intrinsic ``llvm`` (one instruction
    where the machine has one)."""
    def typer(typingctx, x):
        if not (isinstance(x, types.Integer) and x.bitwidth == 64):  # type: ignore[attr-defined]
            return None

        def codegen(context, builder, signature, args):
            i64 = ir.IntType(64)
            fnty = ir.FunctionType(i64, [i64])
            function = cgutils.get_or_insert_function(builder.module, fnty, llvm)
            return builder.call(function, [args[0]])
        return types.uint64(x), codegen
    typer.__name__ = typer.__qualname__ = llvm.split(".")[1]
    return intrinsic(typer)


#: ``popcount(x)``: the bits set in uint64 ``x`` (compiled code).
popcount: Any = _unary_u64("llvm.ctpop.i64")
#: ``bswap(x)``: uint64 ``x`` with its bytes reversed (compiled code): a limb's bytes in
#: big-endian order where the machine is little-endian.
bswap: Any = _unary_u64("llvm.bswap.i64")
