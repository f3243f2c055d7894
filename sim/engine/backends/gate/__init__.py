"""The gate backend: the synthesized netlist, evaluated bit-parallel over the cells, its
plans per protocol step, its kernels and its partner exchange."""

from ._activity import Activity
from ._backend import GateBackend, StuckAt, gate_backend
from ._kernels import ONES, evaluate
from ._plans import GATE_CODES, WORD_OPS, Faults, GatePlan, plan_of, specialized
from ._wiring import STEP_INPUTS, Wiring, clear_wiring_cache, wiring_for

__all__ = ["Activity", "GateBackend", "StuckAt", "gate_backend", "GatePlan", "Faults", "GATE_CODES",
           "WORD_OPS", "plan_of", "specialized", "Wiring", "wiring_for", "STEP_INPUTS",
           "clear_wiring_cache", "evaluate", "ONES"]
