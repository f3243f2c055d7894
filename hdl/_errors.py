"""Errors of the hardware layer: synthesis, netlists and the equivalence proof."""

from cellsynth.compiler import CellsynthError

__all__ = ["SynthesisError", "EquivalenceError"]


class SynthesisError(CellsynthError):
    """Yosys could not be run, it rejected the design, or a netlist is malformed;
    carries Yosys' own message where there is one."""


class EquivalenceError(SynthesisError):
    """The gate netlist could not be proved equivalent to the Amaranth design."""
