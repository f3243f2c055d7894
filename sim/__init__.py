"""cellsynth.sim: ensembles of synthetic cells, and the references they are checked against.

The public API of the simulation job, from two layers: the engine
(:mod:`cellsynth.sim.engine`: parameters, the harness that alone draws the
randomness, every backend, count space) and the analysis above it
(:mod:`cellsynth.sim.analysis`: the particle filter and the Bayes limit,
metrics, compare, faults, the paper's experiments, sweeps,
figures). Everything either exports is here too.

>>> from cellsynth.compiler import compile_maze, load_maze
>>> from cellsynth.sim import (GateBackend, ModelBackend, Params, particle_filter, simulate,
...                            tv_distance)
>>> cm = compile_maze(load_maze("four-path"))
>>> p = Params(cells=1000, loops=12)
>>> h = simulate(cm, p, GateBackend)              # the gate-level ensemble
>>> h.same(simulate(cm, p, ModelBackend))         # bit-exact with the behavioural model
True
>>> pf = particle_filter(cm, p)                   # docs/ensemble.md's reference
>>> float(tv_distance(h.policy_distribution()[-1], pf.distribution[-1])) < 0.1
True
"""

import lazy_loader as _lazy

# Each name is imported from its module when first used (the names and their modules
# are in __init__.pyi), so that a command loads only what it runs.
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
