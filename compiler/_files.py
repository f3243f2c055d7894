"""One bounded reader for every file a user hands cellsynth (mazes, scenarios, sweeps,
netlists, liberties): regular files only, and no more than :data:`MAX_INPUT_BYTES`, so that
``/dev/zero``, a pipe or a file of gigabytes costs one line instead of the machine's memory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ._errors import CellsynthError

__all__ = ["InputFileError", "read_input", "check_input", "MAX_INPUT_BYTES"]

#: The largest input file read: past every maze, scenario, netlist or liberty cellsynth
#: makes (a netlist of B = 10 000 is tens of megabytes), far below a machine's memory.
MAX_INPUT_BYTES = 250 * 10**6


class InputFileError(CellsynthError):
    """A file given as input is not a readable regular file of bounded size, or not text."""


def read_input(path: str | os.PathLike[str], what: str, limit: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` (``what`` names it in messages), of at
    most ``limit`` bytes; anything else raises :class:`InputFileError` in one line.

    >>> try:
    ...     read_input("/dev/zero", "maze")
    ... except InputFileError as error:
    ...     print(error)
    maze '/dev/zero' is not a regular file (a device); give a file
    """
    path = Path(path)
    try:
        check_input(path, what, limit)
        with path.open("rb") as file:
            data = file.read(limit + 1)      # a file that grew since: still bounded
    except OSError as error:
        raise InputFileError(f"{what} {str(path)!r} cannot be read: "
                             f"{error.strerror or error}") from None
    if len(data) > limit:
        raise InputFileError(f"{what} {str(path)!r} is more than {_size(limit)}; cellsynth "
                             f"reads input files of at most {_size(limit)}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise InputFileError(f"{what} {str(path)!r} is not UTF-8 text (byte "
                             f"{error.start})") from None


def check_input(path: str | os.PathLike[str], what: str, limit: int = MAX_INPUT_BYTES) -> None:
    """Raise :class:`InputFileError` unless ``path`` is a regular file of at most ``limit``
    bytes (for readers that open the file themselves, as networkx's do)."""
    path = Path(path)
    try:
        info = path.stat()
    except OSError as error:
        raise InputFileError(f"{what} {str(path)!r} cannot be read: "
                             f"{error.strerror or error}") from None
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(f"{what} {str(path)!r} is not a regular file "
                             f"({_kind(info.st_mode)}); give a file")
    if info.st_size > limit:
        raise InputFileError(f"{what} {str(path)!r} is {_size(info.st_size)}; cellsynth "
                             f"reads input files of at most {_size(limit)}")


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a device"


def _size(n: int) -> str:
    for unit, size in (("GB", 10**9), ("MB", 10**6), ("kB", 10**3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n} bytes"
