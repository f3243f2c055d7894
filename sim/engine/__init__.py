"""cellsynth.sim.engine: the simulation engine (the third layer, above hdl).

The harness (:func:`simulate`) alone draws the randomness of a run, as a loop of named
stages; the backends answer only what the cell's circuit would. Every per-cell backend
implements :class:`CellBackend` in full: :class:`ModelBackend` (the behavioural model,
numpy on field codes), :class:`GateBackend` (the synthesized netlist, 64 cells a machine
word) and :class:`RtlBackend` (Amaranth's simulator, a few cells). Given a seed they give
identical histories, whatever the way of walking (:class:`Walks`) and the threads
(:class:`Execution`). :func:`simulate_counts` runs the same ensemble in count space for
populations of 10^12 cells. :func:`simulator` gives any of them by name, for text
interfaces.

The subpackages hold the parts: ``config`` (parameters, scenarios, resources), ``draws``
(the random stream and every draw made of it), ``state`` (states, the record),
``walks``, ``backends`` (``backends.gate`` the gate backend's plans and kernels),
``count``, ``harness`` (the loop's stages), ``cluster`` (one run over many partitions:
:func:`simulate_distributed`).

>>> from cellsynth.compiler import compile_maze, load_maze
>>> from cellsynth.sim.engine import GateBackend, ModelBackend, Params, simulate
>>> cm = compile_maze(load_maze("two-path"))
>>> p = Params(cells=200, loops=4)
>>> simulate(cm, p, GateBackend).same(simulate(cm, p, ModelBackend))
True
"""

import lazy_loader as _lazy

# Each name is imported from its module when first used (the names and their modules
# are in __init__.pyi), so that a command loads only what it runs.
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
