"""The backends: what a cell's circuit answers, for every cell at once, behind one
protocol (:class:`CellBackend`): the behavioural model, the gate netlist, Amaranth's
simulator."""

from ._model import ModelBackend
from ._protocol import BackendFactory, CellBackend
from ._rtl import MAX_RTL_CELLS, RtlBackend, rtl_backend
from ._vcd import SIGNALS, CellTrace
from ._vectors import cell_test_vectors
from .gate import Activity, GateBackend, StuckAt, gate_backend

__all__ = ["CellBackend", "BackendFactory", "ModelBackend", "GateBackend", "StuckAt", "Activity",
           "gate_backend", "RtlBackend", "rtl_backend", "MAX_RTL_CELLS", "CellTrace",
           "SIGNALS", "cell_test_vectors"]
