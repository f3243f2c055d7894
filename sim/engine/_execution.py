"""How a run uses the machine: its threads and block sizes, never what it computes.

Every kernel's result is a function of its inputs only, so a history does not depend on
anything here (tests run every golden case on one thread and on two, with one-word
blocks). :class:`Execution` is passed to :func:`~cellsynth.sim.engine.simulate` and to
the backends; :func:`shares` is the one rule by which a kernel call splits its work
across the run's threads.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numba

from ._errors import ScenarioError

__all__ = ["Execution", "shares", "available_cpus", "THREADS_VARIABLE"]

#: The environment variable that sets the threads of every run that does not say
#: (``Execution(threads=None)``), as ``--threads`` does for one command.
THREADS_VARIABLE = "CELLSYNTH_THREADS"


def available_cpus(cgroup: Path = Path("/sys/fs/cgroup")) -> int:
    """The CPUs this process may use: those its affinity allows, within its cgroup's CPU
    quota (``cpu.max`` of cgroup v2, ``cpu.cfs_quota_us`` over ``cpu.cfs_period_us`` of v1;
    a container given 1.5 CPUs gets 1), at least one. A machine's core count says nothing
    of a container's share, and threads past the share only wait for each other."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):          # not Linux
        cpus = os.cpu_count() or 1
    quota = _quota(cgroup)
    if quota is not None:
        cpus = min(cpus, max(1, math.floor(quota)))
    return max(1, cpus)


def _quota(cgroup: Path) -> float | None:
    """CPUs the cgroup's quota allows, or None where it sets none (or cannot be read)."""
    try:
        limit, _, period = (cgroup / "cpu.max").read_text().partition(" ")
        if limit.strip() != "max":
            return int(limit) / int(period)
        return None
    except (OSError, ValueError):
        pass
    try:
        quota = int((cgroup / "cpu" / "cpu.cfs_quota_us").read_text())
        per = int((cgroup / "cpu" / "cpu.cfs_period_us").read_text())
        return quota / per if quota > 0 and per > 0 else None
    except (OSError, ValueError):
        return None


def default_threads() -> int:
    """The threads of a run that does not say: :data:`THREADS_VARIABLE` where set, else
    :func:`available_cpus`."""
    text = os.environ.get(THREADS_VARIABLE)
    if text is None or not text.strip():
        return available_cpus()
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise ScenarioError(f"{THREADS_VARIABLE} is {text!r}, not a positive integer")
    return value


@dataclass(frozen=True)
class Execution:
    """The threads and block sizes of a run.

    ``threads``: the most threads the run's kernels use (None: ``CELLSYNTH_THREADS`` where
    set, else the CPUs free to the process, :func:`available_cpus`); ``cells_per_thread``: a
    run takes one thread per so many cells at most, since on fewer cells starting the
    threads costs more than they share; ``block_words``: lane words (64 cells each) per block of the
    gate backend's evaluation, so that a block's nets stay in a core's cache.

    >>> Execution(threads=2).threads_for(10**6), Execution(threads=2).threads_for(1000)
    (2, 1)
    """

    threads: int | None = None
    cells_per_thread: int = 1 << 17
    block_words: int = 256

    def __post_init__(self) -> None:
        for name in ("threads", "cells_per_thread", "block_words"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, int) or value < 1):
                raise ScenarioError(f"Execution {name} is {value!r}, not a positive integer")

    def threads_for(self, cells: int) -> int:
        """Threads a run of ``cells`` cells uses: one per :attr:`cells_per_thread` cells, at
        least one, at most :attr:`threads` (and what numba was started with)."""
        most = min(self.threads or default_threads(),
                   numba.config.NUMBA_NUM_THREADS)                  # type: ignore[attr-defined]
        return max(1, min(most, cells // self.cells_per_thread))

    @contextlib.contextmanager
    def running(self, cells: int) -> Iterator[int]:
        """Within the block, numba's threads set to :meth:`threads_for` ``cells``; restored
        after. Yields the number."""
        before = numba.get_num_threads()
        use = self.threads_for(cells)
        numba.set_num_threads(use)
        try:
            yield use
        finally:
            numba.set_num_threads(before)


def shares(work: int, least: int) -> int:
    """Into how many shares a kernel call splits ``work`` items: one up to ``least`` items
    (so little work costs more to share out than it saves), else one a thread of those the
    run set (:meth:`Execution.running`)."""
    return numba.get_num_threads() if work > least else 1
