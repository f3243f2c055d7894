"""A distributed run's checkpoint folder: the run's identity, its last completed loop, the
record so far, and every partition's cells after that loop.

``run.json`` names the run (:func:`run_identity`) and the last loop saved; the record of
loops 0..t is ``record-<t>.npz`` and the cells ``cells-<t>-<first>-<end>.npz``, one file a
partition. Each file is written whole and renamed, ``run.json`` last, and a loop's files
are removed only once the next loop's ``run.json`` names it: so a run killed at any point
leaves the folder at a loop it completed. A resumed run may split its cells otherwise.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from cellsynth.compiler import CompiledMaze, dump_maze_json

from .._errors import ClusterError
from ..config._params import Params

__all__ = ["Checkpoint", "run_identity"]

Records = list[tuple[np.ndarray, np.ndarray]]


def run_identity(compiled: CompiledMaze, params: Params, backend: str) -> str:
    """The run as a word: its maze, its cell's options, its parameters and its backend."""
    cell = {k: getattr(compiled, k) for k in ("rule", "charge", "timer", "delta",
                                                "rerandomize")}
    text = json.dumps({"maze": dump_maze_json(compiled.maze), "cell": cell,
                       "params": _plain(asdict(params)), "backend": backend}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value if isinstance(value, (int, float, str, bool, type(None))) else str(value)


class Checkpoint:
    """The checkpoint folder ``folder`` of the run ``identity``: created where missing;
    refused where it holds something else (:class:`~cellsynth.sim.engine.ClusterError`)."""

    def __init__(self, folder: str | Path, identity: str) -> None:
        self.folder, self.identity = Path(folder), identity
        self.loop: int | None = None
        run = self.folder / "run.json"
        if run.exists():
            try:
                saved = json.loads(run.read_text())
                held, loop = saved["identity"], int(saved["loop"])
            except (ValueError, KeyError, TypeError, OSError):
                raise ClusterError(f"{str(run)!r} is not a cellsynth checkpoint") from None
            if held != identity:
                raise ClusterError(f"Checkpoint folder {str(self.folder)!r} holds another run "
                                   f"({held}, not {identity}): give a folder of its own")
            self.loop = loop
        elif self.folder.exists() and (not self.folder.is_dir() or any(self.folder.iterdir())):
            raise ClusterError(f"Checkpoint folder {str(self.folder)!r} exists and is not a "
                               f"checkpoint: give a new or empty folder")
        else:
            self.folder.mkdir(parents=True, exist_ok=True)

    def files(self, t: int) -> list[tuple[str, int, int]]:
        """The cells' files of loop ``t``, as (path, first, end)."""
        out = []
        for path in self.folder.glob(f"cells-{t}-*-*.npz"):
            _, _, first, end = path.stem.split("-")
            out.append((str(path), int(first), int(end)))
        return sorted(out, key=lambda f: f[1])

    def records(self) -> Records:
        """The record of loops 0..t saved."""
        with np.load(self.folder / f"record-{self.loop}.npz") as saved:
            return [(saved[f"w{t}"], saved[f"c{t}"]) for t in range((self.loop or 0) + 1)]

    def save(self, t: int, records: Records) -> None:
        """Loop ``t`` completed (the partitions' files are written): its record, then
        ``run.json``, then loop t − 1's files removed."""
        path = self.folder / f"record-{t}.npz"
        with open(path.with_suffix(".tmp"), "wb") as out:
            arrays: dict[str, Any] = {f"w{i}": w for i, (w, _) in enumerate(records)}
            arrays.update({f"c{i}": c for i, (_, c) in enumerate(records)})
            np.savez(out, **arrays)
        os.replace(path.with_suffix(".tmp"), path)
        run = self.folder / "run.json"
        run.with_suffix(".tmp").write_text(json.dumps({"identity": self.identity, "loop": t}))
        os.replace(run.with_suffix(".tmp"), run)
        for old in [*self.folder.glob(f"cells-{t - 1}-*.npz"), self.folder / f"record-{t - 1}.npz"]:
            old.unlink(missing_ok=True)
        self.loop = t
