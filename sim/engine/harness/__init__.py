"""The harness: a run as a short sequence of named stages over plain state."""

from ._simulate import simulate
from ._stages import (
    Ensemble,
    communicate,
    initial_states,
    physics,
    record,
    start,
    walk_and_detect,
)

__all__ = ["simulate", "Ensemble", "start", "initial_states", "physics", "walk_and_detect",
           "communicate", "record"]
