"""Resources of a run, estimated before it starts, so that a run that would not fit this
machine is refused with one line, before anything is allocated, instead of being killed.

Memory per cell is the peak resident set a run adds (:func:`measured_peak`, which sees
numba's allocations too); :func:`estimate` sums what the engine holds a cell at that peak:
its states (the model's field codes and success bits, the gate's rows of lanes, a bit a
row, and its encounter's words), the harness's rows (alive flags, hits, ids, the
matching), the walks' (a walk index; by path a descent's node and region; node by node
every intersection's codes and each slot's thresholds and credit sets) and the record's
(the words, sorted once; past 64 bits their planes and limbs), each term from the arrays'
types, so that it follows B, I and the slots, and held above the measurements of the
bundled mazes and generated ones (tests/test_sim_resources.py checks it within 1.5 times
of them). On top come the history (two tallies of at most min(M, 2^B, 65 536) words a
loop, and the per-field counts) and, for mazes small enough to tabulate, the walk tables.
Sizes past what a float holds are figured in powers capped at 2^1000, so that any B gives
a figure, not an overflow. Time is the work (cell-loops times the encounter rounds) over a
rate each backend sustains on one core of this machine, plus a cost per state bit, both
deliberately on the fast side, so that only runs that are clearly too long are refused.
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

__all__ = ["Estimate", "estimate", "check_resources", "check_runs", "available_memory",
           "COUNT_TRANSIT", "count_refuses",
           "MAX_SECONDS",
           "measured_peak"]

#: Why the count backend refuses transit physics.
COUNT_TRANSIT = ("The count backend counts whole loops of the loop model; physics 'transit' "
                 "needs a per-cell backend (model, gate or rtl)")

#: Why the count backend refuses a cell with a timer or fresh codes.
COUNT_TIMED = ("The count backend tabulates one loop's transitions of cells without a timer "
               "or fresh codes; a cell with {} needs a per-cell backend (model, gate or rtl)")


def count_refuses(compiled: CompiledMaze, params: Params) -> str | None:
    """Why the count backend cannot run ``compiled`` under ``params``, or None."""
    if params.transit:
        return COUNT_TRANSIT
    features = [name for name, on in (("a timer", compiled.timer),
                                      ("rerandomize", compiled.rerandomize)) if on]
    return COUNT_TIMED.format(" and ".join(features)) if features else None


#: Longest estimated run accepted, in seconds (a working day).
MAX_SECONDS = 8 * 3600
#: Cell-loops per second each backend sustains at least (one core); count: rounds a second.
_RATE = {"model": 2e7, "gate": 2e7, "rtl": 2e3, "count": 2e3}
#: Seconds an encounter round costs whatever the number of cells (drawing a matching,
#: dispatching to the backend): what dominates small ensembles at a large rho.
_ROUND = 2e-5
#: Seconds a cell-loop costs per state bit on top of :data:`_RATE` (a long walk and wide
#: words cost in proportion to B), also on the fast side.
_BIT = 2e-10
#: Cell-steps per second each per-cell backend sustains at least under transit physics,
#: and the seconds a step costs whatever the number of cells (its stages' dispatch).
_STEP_RATE = {"model": 5e6, "gate": 5e6, "rtl": 5e2}
_STEP = 1e-4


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
             walks: str | None = None, *, activity: bool = False) -> Estimate:
    """The memory and time a run of ``backend`` (``model``, ``gate``, ``rtl``, ``count``) with
    ``slots`` detection slots per walk needs; ``walks``: how its walks are made,
    ``tables``, ``paths`` or ``nodes`` (None: as ``walks = "auto"`` decides);
    ``activity``: a gate-level run that counts its activity (a row a net)."""
    if backend == "count" and (why := count_refuses(compiled, params)):
        raise ScenarioError(why)                 # refused where every study asks first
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
    if params.transit and backend != "count":
        steps = float(params.loops) * (params.record_every or compiled.maze.shortest_loop())
        per_cell = _per_cell(compiled, backend, slots, "nodes") + _positions(compiled)
        seconds = (float(params.cells) * steps / _STEP_RATE.get(backend, _STEP_RATE["model"])
                   + steps * _STEP)
        return Estimate(per_cell * params.cells + history, seconds, per_cell, history)
    if backend == "count":
        per_cell = 0.0
        fixed = 8.0 * _power(2 * B + 1) + 8.0 * _power(B + slots)
        work = float(params.loops) * params.rounds
    else:
        if walks is None:
            walks = auto_walks(compiled)
        per_cell = _per_cell(compiled, backend, slots, walks, activity)
        fixed = 0.0
        work = float(params.cells) * params.loops * max(1, params.rounds)
    total = per_cell * params.cells + history + tables + fixed
    rate = _RATE.get(backend, _RATE["model"])
    per_work = 1 / rate + (_BIT * B if backend != "count" else 0.0)
    seconds = work * per_work + float(params.loops) * params.rounds * _ROUND
    return Estimate(total, seconds, per_cell, history)


def _power(bits: int) -> float:
    """2^bits as a float, where it is one: past 2^1000 (no machine holds it either way)
    the float's range would end, so the figure stops there."""
    return 2.0 ** min(bits, 1000)


def _positions(compiled: CompiledMaze) -> float:
    """Bytes a cell's position takes under transit: its node, steps left, segment's first
    node and loops (int64), its open scopes and a step's credited sets (a word per 64
    intersections each), its region, and the step's flags."""
    words = max(1, -(-compiled.I // 64))
    return 32 + 16 * words + 4 + 3


def _per_cell(compiled: CompiledMaze, backend: str, slots: int, walks: str,
              activity: bool = False) -> float:
    """Bytes a cell costs at a run's peak: its states, the harness's rows, the walks' and
    the record's (see the module docstring)."""
    I, B, S = compiled.I, compiled.B, compiled.success_bits
    L = -(-B // 64)
    width = max((i.bits for i in compiled.intersections), default=1)
    if walks == "tables" and B <= DENSE_BITS:
        # The compiled path: a cell's states, half a byte a bit but never less than the
        # one word its B bits are held in, and the harness's rows, 15 bytes or so whatever
        # B (the matching: its order, each cell's bucket).
        words = max(float(state_dtype(B).itemsize), 0.5 * B)
        if backend == "model":
            return 16 + words + I * state_dtype(width).itemsize + S + slots
        return 15 + words + slots
    # The states: the model's field codes and success bits; the gate's rows, a bit a row
    # (the flip-flops, an encounter's B + 2 inputs, and at most about B/2 rows that the
    # plans' other nets share), and its encounter's words (paired where they fit, else a
    # row of limbs and each cell's partner).
    states: float
    if activity:
        # A counted run's gate backend keeps a row a net (synthesized cells have about
        # 7.5 B + 10 nets; 8 B + 16 bounds them) and the counts a row of the flip-flops.
        states = (9 * B + 16) / 8 + (2 * state_dtype(B + 2).itemsize if B + 2 <= 64
                                     else 8 * L + 6)
    elif backend == "model":
        states = I * state_dtype(width).itemsize + S + (8 * L if B > 64 else 0)
    else:
        states = (2.5 * B + 8) / 8 + (2 * state_dtype(B + 2).itemsize if B + 2 <= 64
                                      else 8 * L + 6)
    # The harness: alive flags, every slot's hits, the ids, the matching's order and draws.
    harness = 12 + (1 if walks == "tables" else 2) * slots
    # The walks: by table a walk index; by path, a descent's node, region and codes; node
    # by node every intersection's codes, each cell's survival and each slot's threshold
    # and credit set (8 bytes each: walks/_nodes.py).
    walked = {"tables": 4, "paths": 12}.get(walks, I + 12 + 16 * slots)
    # The record: up to 64 bits the words, sorted once; past, the words' planes, a row of
    # limbs and what the sort moves.
    record = (state_dtype(min(B, 64)).itemsize + (16 if walks == "tables" else 32) if B <= 64
              else B / 8 + 16 * L)
    return states + harness + walked + record


def check_resources(compiled: CompiledMaze, params: Params, backend: str, slots: int,
                    walks: str | None = None, *, activity: bool = False) -> None:
    """Raise :class:`ScenarioError` with the estimate, the limit and what to do instead when
    the run would not fit this machine's memory or a working day (``activity``: a
    counted gate-level run, :func:`estimate`)."""
    need = estimate(compiled, params, backend, slots, walks, activity=activity)
    have = 0.8 * available_memory()
    if need.bytes > have:
        instead = ("fewer loops" if need.history > have / 2 else
                   "fewer cells" if params.transit else
                   "the count backend, or fewer cells" if backend != "count" else "fewer loops")
        raise ScenarioError(
            f"This run needs about {_gb(need.bytes)} of memory ({params.cells} cells at "
            f"{need.per_cell:.0f} bytes each, {_gb(need.history)} of history over "
            f"{params.loops} loops); this machine has {_gb(have)} to spare. Use {instead}")
    if need.seconds > MAX_SECONDS:
        instead = ("fewer cells or fewer records" if params.transit else
                   "a smaller rho or fewer loops" if params.rounds > 100 else
                   "the count backend, fewer cells or fewer loops")
        work = (f"{params.cells} cells x {params.loops} records of "
                f"{params.record_every or compiled.maze.shortest_loop()} steps"
                if params.transit else
                f"{params.cells} cells x {params.loops} loops x {_count(params.rounds)} "
                f"encounter rounds")
        raise ScenarioError(
            f"This run would take about {_duration(need.seconds)} on the {backend} backend "
            f"({work}); the limit is {_duration(MAX_SECONDS)}. Use {instead}")


def check_runs(compiled: CompiledMaze, params: Params, backend: str, runs: int, what: str,
               instead: str) -> None:
    """Raise :class:`ScenarioError` when ``runs`` runs like ``params`` (a study's seeds
    times its points, filters counted as model runs) would take past :data:`MAX_SECONDS`
    together, so that a count of seeds is refused as a single run is, before any work.
    ``what`` names the study, ``instead`` what to give fewer of."""
    need = estimate(compiled, params, backend, compiled.detection_slots(params.credit))
    seconds = float(runs) * need.seconds
    if seconds > MAX_SECONDS:
        raise ScenarioError(
            f"{what} would take about {_duration(seconds)}: {_count(runs)} runs of "
            f"{params.cells} cells x {params.loops} loops on the {backend} backend; the "
            f"limit is {_duration(MAX_SECONDS)}. Use fewer {instead}")


def _count(n: int) -> str:
    """A count as written, or past 12 digits as a power of ten (2e+305)."""
    return str(n) if n < 10**12 else f"{float(n):.3g}"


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
        hours < 24 * 3650) else f"10^{_log10(hours / 24 / 365):.0f} years"


def _log10(x: float) -> float:
    """log10 of a float that may have overflowed to infinity: then of the largest float."""
    return math.log10(min(x, sys.float_info.max))


def measured_peak(compiled: CompiledMaze, params: Params, backend: str = "model") -> float:
    """Bytes a run of ``backend`` (``model`` or ``gate``) adds to a process at its peak: the
    resident set's high-water mark (Linux's ``VmHWM``, reset just before the run) less the
    resident set before it, measured in a fresh interpreter so that no memory freed
    earlier is reused, after a first interpreter has run it once so that every kernel it
    takes is compiled and cached (compiling is not what a run needs of the memory). Unlike
    tracemalloc it sees every allocation, numba's included; NaN where /proc cannot be
    read."""
    if not Path("/proc/self/clear_refs").exists():
        return math.nan
    run = pickle.dumps((compiled, params, backend))
    subprocess.run([sys.executable, "-c", _CHILD, "compile"], input=run,
                   capture_output=True, check=True)
    done = subprocess.run([sys.executable, "-c", _CHILD], input=run, capture_output=True,
                          check=True)
    return float(done.stdout.decode().split()[-1])


# The measuring interpreter: with "compile", one loop of the run (its kernels compiled and
# cached); else warm the caches on a few cells, reset the high-water mark, run, print the
# difference.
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
if sys.argv[1:] == ["compile"]:
    simulate(compiled, params.with_(loops=1), factory)
    sys.exit()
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
