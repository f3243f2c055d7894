"""No output replaces an input: every file a command reads, against every file and folder it
writes, compared by identity before any work starts.

A command's inputs are its maze, scenario or sweep file (and the maze file such a file
names, where one lies beside it), ``--netlist``, ``--liberty``, ``--report`` and ``--db`` (a
sweep's database is read as well as written: it holds finished runs). Its outputs are
``--json``, ``--vcd``, ``--density``, ``--animate``, ``--plot``, the maze generators' ``-o``
file and the folder of ``compile``, ``chain``, ``paper``, ``routes`` and ``rules``. Two paths
are one file when they resolve to the same place or, existing, are the same file
(:func:`os.path.samefile`: hard links and symbolic links alike). An input inside an output
folder is refused too: the folder's files are the command's to replace.
"""

from __future__ import annotations

import argparse
import os
import tomllib
from pathlib import Path

from cellsynth import compiler

__all__ = ["PathClash", "check_paths", "inputs", "outputs"]

#: Options that name a file the command reads.
_INPUTS = ("maze", "source", "sweep", "netlist", "liberty", "report", "db")
#: Options that name a file the command writes (``output`` is a file or a folder).
_OUTPUTS = ("json", "vcd", "density", "animate", "plot", "db", "output")
#: Commands whose ``-o`` is a folder they write into.
_FOLDERS = frozenset({"compile", "chain", "paper", "routes", "rules"})


class PathClash(compiler.CellsynthError):
    """An output of a command would replace one of its inputs, or another output."""


def _option(name: str) -> str:
    return {"maze": "MAZE", "source": "MAZE-or-SCENARIO", "sweep": "SWEEP",
            "output": "-o"}.get(name, "--" + name.replace("_", "-"))


def _named_maze(path: Path) -> Path | None:
    """The maze file a scenario or sweep file names beside itself, if it names one."""
    try:
        data = tomllib.loads(compiler.read_input(path, "file"))
    except (compiler.CellsynthError, tomllib.TOMLDecodeError):
        return None              # the loader says what is wrong with it, in one line
    local = path.parent / str(data.get("maze", ""))
    return local if data.get("maze") and local.is_file() else None


def inputs(args: argparse.Namespace) -> list[tuple[str, Path]]:
    """(what it is, path) of each existing file the parsed command reads: ``MAZE 'm.json'``,
    or ``the maze 'm.json' of 's.toml'``."""
    found = []
    for name in _INPUTS:
        value = getattr(args, name, None)
        if value is None:
            continue
        path = Path(str(value).removeprefix("scenario:"))
        if path.is_file():
            found.append((f"{_option(name)} {str(path)!r}", path))
            if path.suffix == ".toml" and (maze := _named_maze(path)) is not None:
                found.append((f"the maze {str(maze)!r} of {str(path)!r}", maze))
    return found


def outputs(args: argparse.Namespace) -> list[tuple[str, Path]]:
    """(option, path) of each file or folder the parsed command writes."""
    return [(_option(name), Path(value)) for name in _OUTPUTS
            if (value := getattr(args, name, None)) is not None]


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def _inside(path: Path, folder: Path) -> bool:
    return folder.resolve() in path.resolve().parents


def check_paths(args: argparse.Namespace) -> None:
    """Refuse, in one line, a command whose outputs would replace an input or each other."""
    reads, writes = inputs(args), outputs(args)
    folder = getattr(args, "command", None) in _FOLDERS
    for out_name, out in writes:
        for what, source in reads:
            if out_name == "--db" and what.startswith("--db "):
                continue                    # a sweep's database is read and then added to
            if _same(out, source):
                raise PathClash(f"{out_name} {str(out)!r} is {what}: writing it would replace "
                                f"the input; name another file")
            if folder and out_name == "-o" and _inside(source, out):
                raise PathClash(f"{what} lies in the output folder {str(out)!r}, whose files "
                                f"{args.command} writes; choose another folder for -o or move "
                                f"the input out of it")
    files = [(n, p) for n, p in writes if not (folder and n == "-o")]
    for i, (first_name, first) in enumerate(files):
        for second_name, second in files[i + 1:]:
            if _same(first, second):
                raise PathClash(f"{first_name} and {second_name} both name {str(first)!r}; "
                                f"give each output its own file")
