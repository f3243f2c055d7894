"""What runs keep: per compiled maze and process (forgotten on request), and the compiled
kernels numba keeps on disk (asked whether an earlier process left them)."""

from __future__ import annotations

from cellsynth.hdl import clear_caches as _clear_hdl_caches

from ._jit import compiled_before
from .backends.gate import clear_wiring_cache, evaluate
from .draws import initial_fields
from .walks import clear_walk_caches

__all__ = ["clear_caches", "kernels_compiled"]


def clear_caches() -> None:
    """Forget what runs keep per compiled maze and process (walk tables and trees, the
    gate backend's wirings, the synthesized netlists): each is rebuilt when next needed,
    the same."""
    clear_walk_caches()
    clear_wiring_cache()
    _clear_hdl_caches()


def kernels_compiled() -> bool:
    """Whether the kernels every run takes (the draws of the initial states, the gate
    netlist's evaluation) were compiled and cached by an earlier process: where not, the
    first run compiles the engine, a matter of minutes."""
    return compiled_before(initial_fields, evaluate)
