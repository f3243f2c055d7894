"""Resources of a run, estimated before it starts, so that a run that would not fit this
machine is refused with one line instead of being killed.

Memory per cell is the peak resident set a run adds (:func:`measured_peak`, which sees
numba's allocations too), measured at 2·10^5 cells on the bundled mazes and generated ones
up to B = 85; the formulas below bound every measurement from above. On the compiled path
(walks looked up in tables, state words of at most 20 bits) a cell costs its states and a
few bytes of the harness's rows (measured: model 13–17 bytes a cell, gate 8–15); walking
by path (:mod:`._walk_paths`), node by node or counting wider words costs the codes
asked of every intersection and the record's copies, and node by node the walk's per-cell
rows (open scopes, position, slot) and per detection slot a threshold and a credit set
(measured: by path 133–349 bytes a cell, 2 242 on a tree of B = 720; node by node
108–1 365). The gate backend adds a bit per net and its encounter's tx and rx words
(:mod:`._exchange`). On top come the history (two tallies of at most min(M, 2^B, 65 536)
words a loop, and the per-field counts) and, for mazes small enough to tabulate, the walk
tables. Time is the work (cell-loops times the encounter rounds) over a rate each backend
sustains on one core of this machine, deliberately on the fast side, so that only runs that
are clearly too long are refused.
"""

from __future__ import annotations

import math
import os
import pickle
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from cellsynth.compiler import CompiledMaze

from ._errors import ScenarioError
from .config._params import Params
from .state._history import DENSE_BITS, MAX_TALLY
from .state._layout import state_dtype
from .walks._choice import auto_walks
from .walks._tables import TABLE_POLICIES

__all__ = ["Estimate", "estimate", "check_resources", "available_memory", "MAX_SECONDS",
           "measured_peak"]

#: Longest estimated run accepted, in seconds (a working day).
MAX_SECONDS = 8 * 3600
#: Cell-loops per second each backend sustains at least (one core); count: rounds a second.
_RATE = {"model": 2e7, "gate": 2e7, "rtl": 2e3, "count": 2e3}
#: Seconds an encounter round costs whatever the number of cells (drawing a matching,
#: dispatching to the backend): what dominates small ensembles at a large rho.
_ROUND = 2e-5


@dataclass(frozen=True)
class Estimate:
    """What a run needs: bytes of memory, and seconds at the backend's rate."""

    bytes: float
    seconds: float
    per_cell: float
    history: float


def available_memory() -> float:
    """Bytes this process may still take: MemAvailable of /proc/meminfo where there is one,
    else the machine's physical memory."""
    meminfo = Path("/proc/meminfo")
    if meminfo.exists():
        for line in meminfo.read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def estimate(compiled: CompiledMaze, params: Params, backend: str, slots: int,
             walks: str | None = None) -> Estimate:
    """The memory and time a run of ``backend`` (``model``, ``gate``, ``rtl``, ``count``) with
    ``slots`` detection slots per walk needs; ``walks``: how its walks are made,
    ``tables``, ``paths`` or ``nodes`` (None: as ``walks = "auto"`` decides)."""
    I, B, loops = compiled.I, compiled.B, params.loops + 1
    key = 8 + max(1, -(-B // 8))
    distinct = min(float(params.cells), _power(B), float(MAX_TALLY))
    # Two tallies (states, policies) a loop, and the per-field counts.
    history = loops * (2 * distinct * key + 16.0 * I * 2 ** max(
        (i.bits for i in compiled.intersections), default=0))
    if B <= DENSE_BITS:
        history = max(history, 8.0 * _power(B))       # a dense count vector, one at a time
    small = compiled.counts.total_policies <= TABLE_POLICIES
    tables = (16.0 + 8 * slots) * compiled.counts.total_policies if small else 0.0
    if backend == "count":
        per_cell = 0.0
        fixed = 8.0 * _power(2 * B + 1) + 8.0 * _power(B + slots)
        work = float(params.loops) * params.rounds
    else:
        if walks is None:
            walks = auto_walks(compiled)
        per_cell = _per_cell(compiled, backend, slots, walks)
        fixed = 0.0
        work = float(params.cells) * params.loops * max(1, params.rounds)
    total = per_cell * params.cells + history + tables + fixed
    seconds = work / _RATE.get(backend, _RATE["model"]) + params.loops * params.rounds * _ROUND
    return Estimate(total, seconds, per_cell, history)


def _power(bits: int) -> float:
    """2^bits as a float, where it is one: past 2^1000 (no machine holds it either way)
    the float's range would end, so the figure stops there."""
    return 2.0 ** min(bits, 1000)


def _per_cell(compiled: CompiledMaze, backend: str, slots: int, walks: str) -> float:
    I, B, S = compiled.I, compiled.B, compiled.success_bits
    # Field codes in the narrowest type that holds them (StateLayout.field_dtype), a bit a
    # success column held as a byte.
    width = max((i.bits for i in compiled.intersections), default=1)
    states = I * state_dtype(width).itemsize + S
    lanes = _nets(compiled) / 8 if backend in ("gate", "rtl") else 0.0
    if walks == "tables" and B <= DENSE_BITS:
        # The compiled path: the states (the model's field codes and success bits, or the
        # gate's net rows and its encounter's tx and rx words, paired where they fit), the
        # alive flags, the walk index, every slot's credit set (a byte), the alive cells'
        # ids and the pairs of a round, the words the record counts.
        if backend == "model":
            return 16 + 2 * states + slots
        rx = state_dtype(B + 2).itemsize if B + 2 <= 64 else 0
        return lanes + 12 + states + 2 * rx + slots
    # Walking by path or node by node, or counting wide words: the codes asked of each
    # intersection, the record's copies and sorted words (past 64 bits, a state's limbs
    # and their hash table); node by node also a block's walks and the execution's
    # per-slot thresholds and credit sets, by path a walk index and a credit set a slot.
    if walks == "paths":
        # (Up to a word the record's words are 8 bytes and their sorted copy another 8;
        # past it, limbs, their policies' and the partitioned count's rows.)
        per_cell = 56.0 + 4 * I + 2 * slots + (2 * B if B > 64 else 24)
    else:
        per_cell = 56.0 + 6 * I + 3 * B + 25 * slots
    if backend in ("gate", "rtl"):
        per_cell += lanes + 16
    return per_cell


def _nets(compiled: CompiledMaze) -> float:
    # About 8 nets per state bit in the synthesized cells (57 for circulatory's 7 bits).
    return 10.0 * compiled.B + 16


def check_resources(compiled: CompiledMaze, params: Params, backend: str, slots: int,
                    walks: str | None = None) -> None:
    """Raise :class:`ScenarioError` with the estimate, the limit and what to do instead when
    the run would not fit this machine's memory or a working day."""
    need = estimate(compiled, params, backend, slots, walks)
    have = 0.8 * available_memory()
    if need.bytes > have:
        instead = ("fewer loops" if need.history > have / 2 else
                   "the count backend, or fewer cells" if backend != "count" else "fewer loops")
        raise ScenarioError(
            f"This run needs about {_gb(need.bytes)} of memory ({params.cells} cells at "
            f"{need.per_cell:.0f} bytes each, {_gb(need.history)} of history over "
            f"{params.loops} loops); this machine has {_gb(have)} to spare. Use {instead}")
    if need.seconds > MAX_SECONDS:
        instead = ("a smaller rho or fewer loops" if params.rounds > 100 else
                   "the count backend, fewer cells or fewer loops")
        raise ScenarioError(
            f"This run would take about {_duration(need.seconds)} on the {backend} backend "
            f"({params.cells} cells x {params.loops} loops x {params.rounds} encounter "
            f"rounds); the limit is {_duration(MAX_SECONDS)}. Use {instead}")


def _gb(n: float) -> str:
    """Bytes in the unit that reads best: 32.1 kB, 68 GB, 6.8e+12 TB."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} bytes"


def _duration(seconds: float) -> str:
    if seconds < 3600:
        return f"{seconds / 60:.0f} minutes"
    hours = seconds / 3600
    return f"{hours:.3g} hours" if hours < 48 else f"{hours / 24:.3g} days" if (
        hours < 24 * 3650) else f"10^{math.log10(hours / 24 / 365):.0f} years"


def measured_peak(compiled: CompiledMaze, params: Params, backend: str = "model") -> float:
    """Bytes a run of ``backend`` (``model`` or ``gate``) adds to a process at its peak: the
    resident set's high-water mark (Linux's ``VmHWM``, reset just before the run) less the
    resident set before it, measured in a fresh interpreter so that no memory freed
    earlier is reused. Unlike tracemalloc it sees every allocation, numba's included; NaN
    where /proc cannot be read."""
    if not Path("/proc/self/clear_refs").exists():
        return math.nan
    done = subprocess.run([sys.executable, "-c", _CHILD],
                          input=pickle.dumps((compiled, params, backend)),
                          capture_output=True, check=True)
    return float(done.stdout.decode().split()[-1])


# The measuring interpreter: warm the caches on a few cells, reset the high-water mark,
# run, print the difference.
_CHILD = """
import pickle, sys
from pathlib import Path
from cellsynth.sim.engine import GateBackend, ModelBackend, simulate

def status(field):
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return float(line.split()[1]) * 1024
    return float("nan")

compiled, params, backend = pickle.loads(sys.stdin.buffer.read())
factory = {"model": ModelBackend, "gate": GateBackend}[backend]
simulate(compiled, params.with_(cells=min(params.cells, 256), loops=1), factory)
try:
    Path("/proc/self/clear_refs").write_text("5")
except OSError:
    print("nan")
    sys.exit()
before = status("VmRSS")
simulate(compiled, params, factory)
print(status("VmHWM") - before)
"""
