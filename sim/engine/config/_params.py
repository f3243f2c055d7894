"""Simulation parameters (docs/ensemble.md) and their validation.

:class:`Params` holds every knob of an ensemble run with docs/ensemble.md's defaults.
A target schedule is a tuple of (first loop, target nodes) entries in
increasing loop order; before its first entry (and with no schedule at all)
the maze's own default targets apply.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

from cellsynth.compiler import CREDIT_RULES

if TYPE_CHECKING:   # (annotations only: the command line reads Params without the compiler)
    from cellsynth.compiler import CompiledMaze, NodeId

from .._errors import ScenarioError

__all__ = ["Params", "WALKS", "SCHEDULERS", "INIT_SUCCESS", "PHYSICS", "DWELL", "MEET", "PAIRS",
           "AUTHORS_PARAMS", "AUTHORS_DEFAULTS", "params_for_cell", "TRANSIT_DEFAULTS",
           "MAX_COUNT",
           "resolve_nodes", "check_targets"]

#: Largest number of cells or loops: counts are 64-bit integers, with headroom for sums.
MAX_COUNT = 2**62

SCHEDULERS = ("matching", "sequential")
INIT_SUCCESS = ("random", "zero")
#: How cells move (docs/transit.md): ``loop`` a whole loop at a time in lock-step (the
#: paper's model), ``transit`` a node or an edge's step at a time.
PHYSICS = ("loop", "transit")
#: Where a node's dwell chance comes from: ``given`` (its own ``p_dwell``, else the
#: global one) or ``authors`` (1/(out-degree + 1), the authors' self-loop).
DWELL = ("given", "authors")
#: Where cells at one node meet under transit: at every node, or at start only.
MEET = ("everywhere", "start")
#: Who meets at a node: a uniformly random matching, or every pair in a random order.
PAIRS = ("matching", "all")
#: The authors' dynamics (docs/transit.md), what ``authors`` sets: transit, their dwell,
#: meetings everywhere, every pair in turn, each pair meeting.
AUTHORS_PARAMS = {"physics": "transit", "dwell": "authors", "meet": "everywhere",
                  "pairs": "all", "p_meet": 1.0}
#: What ``authors`` sets where the run does not say: their sensor (no false positives or
#: negatives), no decay at the start (their timer is the decay), and cells that start
#: unsuccessful (their agents' success counts start at 0).
AUTHORS_DEFAULTS = {"p_fp": 0.0, "p_fn": 0.0, "p_decay": 0.0, "init_success": "zero"}


def params_for_cell(given: dict[str, Any], *, authors: bool, timer: bool,
                    spell: Callable[[str, Any], str]) -> dict[str, Any]:
    """The run's parameters ``given`` with what its cell implies: with ``authors`` the
    authors' dynamics (a given parameter that contradicts them raises
    :class:`ScenarioError`, named as ``spell`` writes it), else with a ``timer`` no decay
    unless given (the timer is the success fields' decay).

    >>> params_for_cell({"cells": 9}, authors=False, timer=True, spell=str)
    {'p_decay': 0.0, 'cells': 9}
    """
    if not authors:
        return {"p_decay": 0.0, **given} if timer else dict(given)
    for name, value in AUTHORS_PARAMS.items():
        if name in given and given[name] != value:
            raise ScenarioError(f"{spell('authors', True)} runs the authors' dynamics "
                                f"({spell(name, value)}); {spell(name, given[name])} "
                                f"contradicts it")
    if "p_dwell" in given:
        raise ScenarioError(f"{spell('authors', True)} runs the authors' dwell (1/(out-degree"
                            f" + 1)); {spell('p_dwell', True)} contradicts it")
    return {**AUTHORS_DEFAULTS, **given, **AUTHORS_PARAMS}
#: How a run makes its walks (:mod:`~cellsynth.sim.engine.walks`; never its history):
#: ``auto``, ``tables``, ``paths``, ``nodes``.
WALKS = ("auto", "tables", "paths", "nodes")
_PROBABILITIES = ("p_fp", "p_fn", "p_lost", "p_decay", "p_flip", "p_meet")
#: Pairs a step of ``pairs = "all"`` may have to meet at most: M(M − 1)/2 for M cells at
#: one node, so that a run past it is refused before it starts.
MAX_PAIRS_ALL = 10**7
#: The transit physics' parameters and their defaults: under ``loop`` each must keep its
#: default, and the JSON of a loop run leaves them out (its runs' ids are unchanged).
TRANSIT_DEFAULTS = {"p_dwell": 0.0, "dwell": "given", "meet": "everywhere",
                    "pairs": "matching", "p_meet": 1.0, "record_every": None}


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
    physics: str = "loop"
    p_dwell: float = 0.0
    dwell: str = "given"
    meet: str = "everywhere"
    pairs: str = "matching"
    p_meet: float = 1.0
    record_every: int | None = None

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
        self._check_transit()

    def _check_transit(self) -> None:
        for name, allowed in (("physics", PHYSICS), ("dwell", DWELL), ("meet", MEET),
                              ("pairs", PAIRS)):
            if getattr(self, name) not in allowed:
                raise ScenarioError(f"Parameter {name!r} is {getattr(self, name)!r}, not one "
                                    f"of {', '.join(allowed)}")
        if not _is_number(self.p_dwell) or not 0.0 <= self.p_dwell < 1.0:
            raise ScenarioError(f"Parameter 'p_dwell' is {self.p_dwell!r}, not a number in "
                                f"[0, 1) (at 1 no cell would ever move)")
        object.__setattr__(self, "p_dwell", float(self.p_dwell))
        every = self.record_every
        if every is not None and (not isinstance(every, int) or isinstance(every, bool)
                                  or not 1 <= every <= MAX_COUNT):
            raise ScenarioError(f"Parameter 'record_every' is {every!r}, not a positive "
                                f"integer of steps")
        if self.physics == "loop":
            for name, value in TRANSIT_DEFAULTS.items():
                if getattr(self, name) != value:
                    raise ScenarioError(f"Parameter {name!r} applies under physics "
                                        f"'transit' only (physics is 'loop')")
        elif self.pairs == "all" and self.cells * (self.cells - 1) // 2 > MAX_PAIRS_ALL:
            raise ScenarioError(f"Pairs 'all' meets every pair of the cells at a node, up to "
                                f"{self.cells * (self.cells - 1) // 2:,} a step for "
                                f"{self.cells} cells; use pairs 'matching', or at most "
                                f"{math.isqrt(2 * MAX_PAIRS_ALL)} cells")
        elif self.rho != 1.0 or self.scheduler != "matching":
            raise ScenarioError("Under physics 'transit' cells meet where they are, as "
                                "'meet', 'pairs' and 'p_meet' say; 'rho' and 'scheduler' "
                                "are the loop model's (leave them at 1 and matching)")

    @property
    def transit(self) -> bool:
        """Whether cells move a step at a time (``physics = "transit"``)."""
        return self.physics == "transit"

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
        if not self.transit:
            for name in ("physics", *TRANSIT_DEFAULTS):
                del data[name]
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
