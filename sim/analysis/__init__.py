"""cellsynth.sim.analysis: what ensembles are checked against and what is made of them.

The fourth layer, above the engine: docs/ensemble.md's references (the
:func:`particle_filter` and its exact :func:`bayes_limit`), metrics
(:func:`tv_distance`, :func:`on_target`, :func:`convergence_loop`),
:func:`compare` (an ensemble against both, per ρ), :func:`defect_sweep`
(manufacturing faults at gate level), the paper's experiments
(:func:`run_paper`), sweeps into SQLite (:func:`run_sweep`), the whole chain
(:func:`run_chain`) and the figures. (The bench is :mod:`cellsynth.sim.bench`.)

>>> from cellsynth.compiler import compile_maze, load_maze
>>> from cellsynth.sim.analysis import bayes_limit
>>> from cellsynth.sim.engine import Params
>>> trace = bayes_limit(compile_maze(load_maze("two-path")), Params(loops=2, p_fp=0.2,
...                                                                 p_fn=0.2))
>>> trace.distribution[-1].round(3).tolist()
[0.941, 0.059]
"""

import lazy_loader as _lazy

# Each name is imported from its module when first used (the names and their modules
# are in __init__.pyi), so that a command loads only what it runs.
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
