"""The simulator backends by name, for the command line and scenario files.

Every entry implements :class:`~cellsynth.sim.CellBackend` in full; Python
callers pass the class itself to :func:`~cellsynth.sim.simulate`.
"""

from __future__ import annotations

from cellsynth.compiler import ScenarioError

from ._backend import ModelBackend
from ._gate import GateBackend
from ._harness import BackendFactory
from ._rtl import RtlBackend

__all__ = ["BACKENDS", "backend_named"]

#: Backend factories by the name ``--backend`` takes.
BACKENDS: dict[str, BackendFactory] = {"model": ModelBackend, "gate": GateBackend,
                                        "rtl": RtlBackend}


def backend_named(name: str) -> BackendFactory:
    """The backend called ``name``; raises :class:`ScenarioError` for an unknown one."""
    try:
        return BACKENDS[name]
    except KeyError:
        raise ScenarioError(f"Unknown backend {name!r}; expected one of "
                            f"{', '.join(BACKENDS)}") from None
