"""The simulator backends by name, for the command line and scenario files.

Every entry of :data:`BACKENDS` implements :class:`~cellsynth.sim.CellBackend`
in full and runs under the shared harness; Python callers pass the class
itself to :func:`~cellsynth.sim.simulate`. ``count`` works on counts of
states rather than on cells, so it is a simulator of its own
(:func:`~cellsynth.sim.simulate_counts`) returning the same
:class:`~cellsynth.sim.History`; :func:`run_named` runs either kind by name.
"""

from __future__ import annotations

from cellsynth.compiler import ScenarioError

from ._backend import ModelBackend
from ._gate import GateBackend
from ._harness import BackendFactory
from ._rtl import RtlBackend

__all__ = ["BACKENDS", "BACKEND_NAMES", "backend_named", "run_named"]

#: Backend factories by the name ``--backend`` takes.
BACKENDS: dict[str, BackendFactory] = {"model": ModelBackend, "gate": GateBackend,
                                        "rtl": RtlBackend}


#: Every name ``--backend`` takes.
BACKEND_NAMES = (*BACKENDS, "count")


def run_named(compiled, params, name: str, progress=None):
    """Run the simulator called ``name`` (a per-cell backend or ``count``)."""
    if name == "count":
        from ._count import simulate_counts

        return simulate_counts(compiled, params, progress=progress)
    from ._harness import simulate

    return simulate(compiled, params, backend_named(name), progress=progress)


def backend_named(name: str) -> BackendFactory:
    """The backend called ``name``; raises :class:`ScenarioError` for an unknown one."""
    try:
        return BACKENDS[name]
    except KeyError:
        if name == "count":
            raise ScenarioError("The count backend simulates counts, not cells; it cannot run "
                                "here (use model, gate or rtl)") from None
        raise ScenarioError(f"Unknown backend {name!r}; expected one of "
                            f"{', '.join(BACKEND_NAMES)}") from None
