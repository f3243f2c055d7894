"""Simulators by name, for the command line, scenario and sweep files.

From Python, pass a backend class or factory to :func:`simulate` (or call
:func:`simulate_counts`); names exist for text interfaces only. Each name
gives a :class:`Simulator`, a callable ``(compiled, params, progress=None) ->
History``: ``model``, ``gate`` and ``rtl`` are per-cell backends under the
shared harness, ``count`` runs the ensemble in count space. What each one
takes besides the parameters is declared in :data:`CAPABILITIES`, and asking
a simulator for something it does not take is refused with one line, never
silently ignored.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from cellsynth.compiler import CompiledMaze, did_you_mean
from cellsynth.hdl import Netlist, read_netlist

from ._errors import ScenarioError
from ._execution import Execution
from .backends._model import ModelBackend
from .backends._protocol import BackendFactory
from .backends._rtl import RtlBackend, rtl_backend
from .backends.gate._activity import Activity
from .backends.gate._backend import GateBackend, StuckAt, gate_backend
from .cluster._simulate import simulate_distributed
from .config._params import Params
from .count._dense import simulate_counts
from .harness._simulate import simulate
from .state._history import History
from .walks._choice import check_walks

__all__ = ["BACKENDS", "SIMULATORS", "CAPABILITIES", "Simulator", "simulator"]

#: The per-cell backends by the name ``--backend`` takes.
BACKENDS: dict[str, BackendFactory] = {"model": ModelBackend, "gate": GateBackend,
                                        "rtl": RtlBackend}

#: Every name ``--backend`` takes.
SIMULATORS = (*BACKENDS, "count")

#: What each simulator takes besides the parameters.
CAPABILITIES: dict[str, frozenset[str]] = {
    "model": frozenset(), "gate": frozenset({"netlist", "trace", "faults", "activity"}),
    "rtl": frozenset({"trace"}), "count": frozenset({"netlist"}),
}

_WHAT = {"netlist": "netlist", "trace": "VCD trace", "faults": "faults",
         "activity": "activity count"}

Progress = Callable[[int], None] | None


@dataclass(frozen=True)
class Simulator:
    """A named simulator: call it with a compiled maze and parameters."""

    name: str
    run: Callable[..., History]

    def __call__(self, compiled: CompiledMaze, params: Params, *,
                 progress: Progress = None) -> History:
        return self.run(compiled, params, progress=progress)


def simulator(name: str, *, netlist: Netlist | str | Path | None = None,
              trace: tuple[Path, Sequence[int]] | None = None,
              faults: Sequence[StuckAt] = (), walks: str = "auto",
              execution: Execution | None = None, workers: int | None = None,
              cluster: str | None = None, checkpoint: str | Path | None = None,
              activity: Activity | None = None) -> Simulator:
    """The simulator called ``name``, bound to a netlist, a VCD trace and faults.

    ``walks`` is how the per-cell backends compute walks
    (:data:`~cellsynth.sim.engine.WALKS`) and ``execution`` their threads and blocks (the
    history depends on neither); the count backend always tabulates walks. ``workers``,
    ``cluster`` or ``checkpoint`` run one ensemble over several processes or a Dask
    cluster's workers (:func:`~cellsynth.sim.engine.cluster.simulate_distributed`; the
    history is the same). ``activity`` (gate) counts every net's toggles into it
    (:class:`~cellsynth.sim.engine.backends.gate.Activity`).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> run = simulator("count")
    >>> history = run(compile_maze(load_maze("two-path")), Params(cells=10**9, loops=2))
    >>> history.backend, int(history.alive[-1])
    ('count', 1000000000)
    >>> simulator("model", netlist="netlist.json")
    Traceback (most recent call last):
    ...
    cellsynth.sim.engine._errors.ScenarioError: The model backend takes no netlist (only ...)
    """
    if name not in CAPABILITIES:
        raise ScenarioError(f"Unknown backend {name!r}{did_you_mean(name, SIMULATORS)}; "
                            f"expected one of {', '.join(SIMULATORS)}")
    asked = {"netlist": netlist is not None, "trace": trace is not None, "faults": bool(faults),
             "activity": activity is not None}
    for what, given in asked.items():
        if given and what not in CAPABILITIES[name]:
            able = ", ".join(n for n, c in CAPABILITIES.items() if what in c)
            raise ScenarioError(f"The {name} backend takes no {_WHAT[what]} (only {able} do)")
    check_walks(walks)
    if workers is not None or cluster is not None or checkpoint is not None:
        if any(asked.values()) or walks != "auto":
            raise ScenarioError("A distributed run takes the maze's own cell, no netlist, "
                                "trace, faults, activity count or --walks")
        return Simulator(name, functools.partial(simulate_distributed, backend=name,
                                                 workers=workers, cluster=cluster,
                                                 checkpoint=checkpoint))
    if isinstance(netlist, (str, Path)):
        netlist = read_netlist(netlist)
    if name == "count":
        if walks == "nodes":
            raise ScenarioError("The count backend tabulates walks; it cannot walk node by "
                                "node (use model, gate or rtl)")
        return Simulator(name, functools.partial(simulate_counts, netlist=netlist))
    factory = BACKENDS[name]
    if name == "gate" and (netlist is not None or trace is not None or faults):
        factory = gate_backend(netlist, faults=faults, trace=trace)
    elif name == "rtl" and trace is not None:
        factory = rtl_backend(trace=trace)
    return Simulator(name, functools.partial(simulate, backend=factory, walks=walks,
                                             execution=execution, activity=activity))
