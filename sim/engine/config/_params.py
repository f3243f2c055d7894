"""Simulation parameters (docs/ensemble.md) and their validation.

:class:`Params` holds every knob of an ensemble run with docs/ensemble.md's defaults.
A target schedule is a tuple of (first loop, target nodes) entries in
increasing loop order; before its first entry (and with no schedule at all)
the maze's own default targets apply.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from cellsynth.compiler import CREDIT_RULES, CompiledMaze, NodeId

from .._errors import ScenarioError

__all__ = ["Params", "SCHEDULERS", "INIT_SUCCESS", "MAX_COUNT", "resolve_nodes",
           "check_targets"]

#: Largest number of cells or loops: counts are 64-bit integers, with headroom for sums.
MAX_COUNT = 2**62

SCHEDULERS = ("matching", "sequential")
INIT_SUCCESS = ("random", "zero")
_PROBABILITIES = ("p_fp", "p_fn", "p_lost", "p_decay", "p_flip")


@dataclass(frozen=True)
class Params:
    """The parameters of one ensemble run.

    >>> Params(cells=10, rho=2.5).rounds
    3
    >>> Params(p_fp=1.5)
    Traceback (most recent call last):
    ...
    cellsynth.sim.engine._errors.ScenarioError: Parameter 'p_fp' is 1.5, not a probability in [0, 1]
    """

    cells: int = 1000
    loops: int = 30
    seed: int = 0
    rho: float = 1.0
    p_fp: float = 0.1
    p_fn: float = 0.1
    p_lost: float = 0.0
    p_decay: float = 1.0
    p_flip: float = 0.0
    scheduler: str = "matching"
    init_success: str = "random"
    credit: str = "scope"
    schedule: tuple[tuple[int, tuple[NodeId, ...]], ...] = field(default=())

    def __post_init__(self) -> None:
        for name in ("cells", "loops"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ScenarioError(f"Parameter {name!r} is {value!r}, not a positive integer")
            if value > MAX_COUNT:
                raise ScenarioError(f"Parameter {name!r} is {value!r}; simulators count in "
                                    f"64-bit integers, so at most {MAX_COUNT} (2^62)")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ScenarioError(f"Parameter 'seed' is {self.seed!r}, not a non-negative integer")
        for name in _PROBABILITIES:
            value = getattr(self, name)
            if not _is_number(value) or not 0.0 <= value <= 1.0:
                raise ScenarioError(f"Parameter {name!r} is {value!r}, not a probability in "
                                    f"[0, 1]")
        if not _is_number(self.rho) or not 0.0 <= self.rho < math.inf:
            raise ScenarioError(f"Parameter 'rho' is {self.rho!r}, not a non-negative number")
        # One spelling per value: rho = 1 and rho = 1.0 are one run (sweep ids, JSON).
        for name in ("rho", *_PROBABILITIES):
            object.__setattr__(self, name, float(getattr(self, name)))
        if self.scheduler not in SCHEDULERS:
            raise ScenarioError(f"Scheduler {self.scheduler!r} is not one of "
                                f"{', '.join(SCHEDULERS)}")
        if self.credit not in CREDIT_RULES:
            raise ScenarioError(f"Credit rule {self.credit!r} is not one of "
                                f"{', '.join(CREDIT_RULES)}")
        if self.init_success not in INIT_SUCCESS:
            raise ScenarioError(f"init_success {self.init_success!r} is not one of "
                                f"{', '.join(INIT_SUCCESS)}")
        _check_schedule(self.schedule, self.loops)

    @property
    def rounds(self) -> int:
        """R = ⌈ρ⌉, the matching scheduler's rounds per loop."""
        return math.ceil(self.rho)

    def with_(self, **changes: Any) -> Params:
        """A copy with some parameters changed (and validated again)."""
        return replace(self, **changes)

    def targets_at(self, loop: int, default: Sequence[NodeId]) -> tuple[NodeId, ...]:
        """The target nodes during ``loop`` (1-based)."""
        current = tuple(default)
        for start, targets in self.schedule:
            if start <= loop:
                current = targets
        return current

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Params:
        """The inverse of :meth:`as_dict`.

        >>> p = Params(rho=2.0, schedule=((1, (13,)),))
        >>> Params.from_dict(p.as_dict()) == p
        True
        """
        values = dict(data)
        schedule = tuple((e["from"], tuple(e["targets"])) for e in values.pop("schedule", ()))
        return cls(**values, schedule=schedule)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready parameters (the schedule as a list of objects)."""
        data = asdict(self)
        data["schedule"] = [{"from": s, "targets": list(t)} for s, t in self.schedule]
        return data


def _is_number(value: object) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and not math.isnan(value))


def _check_schedule(schedule: object, loops: int) -> None:
    previous = 0
    for entry in schedule:  # type: ignore[attr-defined]
        start, targets = entry
        if not isinstance(start, int) or isinstance(start, bool) or start < 1:
            raise ScenarioError(f"Target schedule entry {entry!r} must start at a loop >= 1")
        if start <= previous:
            raise ScenarioError(f"Target schedule is out of order: loop {start} comes after "
                                f"loop {previous}")
        if start > loops:
            raise ScenarioError(f"Target schedule entry from loop {start} comes after the last "
                                f"loop ({loops}): it would never apply")
        previous = start


def check_targets(compiled: CompiledMaze, params: Params) -> None:
    """Every target the schedule names is a node of ``compiled``'s maze (a Python caller may
    build :class:`Params` with any names)."""
    for _, targets in params.schedule:
        for target in targets:
            if target not in compiled.maze:
                raise ScenarioError(f"Target {target!r} is not a node of maze "
                                    f"{compiled.maze.name!r}")


def resolve_nodes(compiled: CompiledMaze, names: Sequence[object], what: str) -> tuple[NodeId, ...]:
    """Node ids of ``compiled`` named by ``names`` (ids, or their text as on a command line)."""
    by_text = {str(n): n for n in compiled.maze.nodes}
    found: list[NodeId] = []
    for name in names:
        if isinstance(name, (str, int)) and name in compiled.maze:
            found.append(name)
        elif str(name) in by_text:
            found.append(by_text[str(name)])
        else:
            raise ScenarioError(f"{what} {name!r} is not a node of maze {compiled.maze.name!r}")
    return tuple(found)
