"""The shared harness: it alone draws the randomness of a run (docs/ensemble.md).

Given a seed, :func:`simulate` spawns one :class:`numpy.random.SeedSequence` for the
initial states and one per loop; each gives one key per purpose, and a draw's index names
the event it decides (cell c's loss is draw c of the loop's ``loss`` key), never the
backend, the way of walking or the threads. So two backends that answer the protocol
identically produce identical histories, on any number of threads. A loop is its stages
(:mod:`._stages`) in turn::

    ensemble = start(cells, ...)                         # initial states
    for t in 1..T:
        physics(cells, ...)                              # decay, flips      (§5.1)
        tick(cells, ...); home(cells, ...)               # timers, fresh codes (§9)
        walk_and_detect(cells, walks, ensemble, ...)     # walks, loss, hits (§5.2)
        communicate(cells, ensemble, ...)                # encounter rounds  (§5.3)
        record(history, cells, ensemble)                 # counts            (§5.4)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cellsynth.compiler import CompiledMaze

from .._errors import ScenarioError
from .._execution import Execution
from .._resources import check_resources
from ..backends._model import ModelBackend
from ..backends._protocol import BackendFactory
from ..backends.gate import Activity
from ..config._params import Params, check_targets
from ..draws._stream import loop_keys
from ..state._history import History
from ..state._layout import StateLayout
from ..state._record import HistoryBuilder
from ..walks._choice import no_paths, walks_for
from ..walks._protocol import Conditions, Walks
from ..walks._tables import WalkTables
from ._stages import communicate, home, physics, record, start, tick, walk_and_detect
from ._transit import run_transit

__all__ = ["simulate"]


def simulate(compiled: CompiledMaze, params: Params,
             backend: BackendFactory = ModelBackend, *, tables: WalkTables | None = None,
             walks: str = "auto", execution: Execution | None = None,
             progress: Callable[[int], None] | None = None,
             activity: Activity | None = None) -> History:
    """Run an ensemble of ``params.cells`` cells for ``params.loops`` loops.

    ``walks`` chooses how walks are made (:data:`~cellsynth.sim.engine.walks.WALKS`;
    ``tables`` gives the walk tables to look them up in); ``execution`` how many threads
    and what blocks the kernels use (:class:`~cellsynth.sim.engine.Execution`); neither
    changes the history. ``progress`` is called with each loop's number as it ends.
    ``activity`` (an :class:`~cellsynth.sim.engine.backends.gate.Activity`, with the gate
    backend) counts every net's toggles over the run into it; the cells then walk by path,
    each asked only at the intersections of its walk, and the history is the same.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> h = simulate(compile_maze(load_maze("two-path")), Params(cells=100, loops=5))
    >>> h.counts.shape, int(h.alive[-1])
    ((6, 4), 100)
    """
    check_targets(compiled, params)
    name = getattr(backend, "name", str(backend))
    if activity is not None:
        how = _activity_walks(compiled, params, name)
    else:
        how = walks_for(compiled, params.credit, "nodes" if params.transit else walks, tables)
    check_resources(compiled, params, name, how.slots, how.kind,
                    activity=activity is not None)
    execution = execution or Execution()
    with execution.running(params.cells):
        started = None
        if activity is None:
            cells = backend(compiled, params.cells, execution=execution)
        else:         # (a row a net, which the activity reads every net from)
            counting = activity.counting(backend(compiled, params.cells, execution=execution,
                                                 packed=False))
            cells, started = counting, counting.loop
        try:
            history = (run_transit(cells, compiled, params, progress) if params.transit
                       else _run(compiled, params, cells, how, progress, started))
        finally:
            cells.close()
    return history.build(params, name)


def _activity_walks(compiled: CompiledMaze, params: Params, name: str) -> Walks:
    """The walks of a run that counts activity: by path, where each cell is asked only at
    the intersections its walk decides at, as the hardware is."""
    if name != "gate":
        raise ScenarioError(f"Activity is counted on the gate backend's nets, not {name!r}")
    if params.transit:
        raise ScenarioError("Activity is counted under the loop physics, not transit")
    why = no_paths(compiled)
    if why is not None:
        raise ScenarioError(f"Counting activity walks cells by path (each asked only where "
                            f"its walk decides), and maze {compiled.maze.name!r} {why}")
    return walks_for(compiled, params.credit, "paths")


def _run(compiled: CompiledMaze, params: Params, cells, how: Walks,
         progress: Callable[[int], None] | None,
         started: Callable[[np.ndarray], None] | None = None) -> HistoryBuilder:
    layout = StateLayout(compiled)
    streams = np.random.SeedSequence(params.seed).spawn(params.loops + 1)
    history = HistoryBuilder(compiled)
    ensemble = start(cells, compiled, params, streams[0])
    record(history, cells, ensemble)
    for t in range(1, params.loops + 1):
        keys = loop_keys(streams[t])
        now = Conditions(params.targets_at(t, compiled.maze.targets), params.p_fp,
                         params.p_fn, params.p_lost)
        if started is not None:
            started(ensemble.alive)
        physics(cells, layout, params, keys, ensemble)
        tick(cells, compiled)
        home(cells, compiled, layout, ensemble.ids(), keys["rand"])
        walk_and_detect(cells, how, ensemble, now, keys)
        communicate(cells, ensemble, params, keys)
        record(history, cells, ensemble)
        if progress is not None:
            progress(t)
    return history
