"""The compiled maze: intersections, the bit budget, loops and regions.

:func:`compile_maze` turns a :class:`Maze` into a :class:`CompiledMaze`, the
one frozen description of a cell that :mod:`cellsynth.hdl` and
:mod:`cellsynth.sim` consume. Notation follows the paper and docs/mazes.md:
intersection i (numbered 1..I in node-file order) has P_i branches and a
policy field of w_i = ⌈log₂ P_i⌉ bits; B = Σ w_i + I. The policy word holds
the fields with intersection 1 in the most significant bits; the state word is
the policy word followed by the success bits: I of them, or one under the
``authors`` encounter rule (:data:`RULES`), which makes B = Σ w_i + 1.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from ._credit import (
    CreditMap,
    Segment,
    check_credit,
    credit_by_node,
    credited_nodes,
    merge_nodes,
    most_credited_segments,
    segments,
)
from ._errors import MazeError
from ._maze import Maze, NodeId
from ._rules import DEFAULT_RULE, RESETS, WHOLE_RULES, check_rule
from ._walks import Graph, WalkTrace, count_walks, iter_walks, trace_walk

__all__ = ["Intersection", "Walk", "LoopCounts", "CompiledMaze", "compile_maze",
           "field_bits"]

#: Default budget of branch decisions for enumerating inside cyclic components.
DEFAULT_MAX_STEPS = 200_000
#: Default number of walks (loops and trapped) listed explicitly.
DEFAULT_MAX_LISTED = 1024
#: Listing also stops once the listed walks hold this many node entries, so that
#: a maze with long walks does not spend its time and memory on the listing.
_MAX_LISTED_NODES = 1 << 18


def field_bits(branches: int) -> int:
    """w = ⌈log₂ P⌉, the bits a field needs to tell ``branches`` branches apart.

    >>> [field_bits(p) for p in (2, 3, 4, 7, 8, 9)]
    [1, 2, 2, 3, 3, 4]
    """
    return (branches - 1).bit_length()


@dataclass(frozen=True)
class Intersection:
    """One intersection: a node with P ≥ 2 branches and its policy field.

    ``offset`` counts bits from the most significant end of the policy word
    (docs/formats.md); ``lsb`` is the position of the field's least significant bit
    when the word is read as an unsigned integer.
    """

    number: int
    node: NodeId
    branches: tuple[NodeId, ...]
    bits: int
    offset: int
    lsb: int

    @property
    def P(self) -> int:
        """Number of branches."""
        return len(self.branches)

    @property
    def unused_codes(self) -> int:
        """Field values 2^w − P that name no branch (they take branch c mod P)."""
        return (1 << self.bits) - self.P


@dataclass(frozen=True)
class Walk:
    """A walk from start: the nodes entered in order, each with its region.

    A loop ends on ``start``; a trapped walk ends on the node it reached a
    second time. ``choices`` are the (intersection number, branch code) pairs
    decided along the way; every policy that agrees with them takes this walk.
    """

    nodes: tuple[NodeId, ...]
    regions: tuple[int, ...]
    choices: tuple[tuple[int, int], ...]
    trapped: bool

    def visited_regions(self) -> tuple[int, ...]:
        """Regions k ≥ 1 the walk passes through, in order of first visit."""
        return tuple(dict.fromkeys(r for r in self.regions if r))

    def nodes_in_region(self, k: int) -> tuple[NodeId, ...]:
        """Nodes entered while in region ``k``."""
        return tuple(n for n, r in zip(self.nodes, self.regions) if r == k)


@dataclass(frozen=True)
class LoopCounts:
    """How many loops the maze has and how many policies are trapped.

    When ``complete`` is false the enumeration inside a cyclic component ran
    out of its step budget: ``loops`` and ``trapped_policies`` are then lower
    bounds, and reports say so.
    """

    loops: int
    trapped_policies: int
    total_policies: int
    method: str
    complete: bool
    steps: int
    cyclic_components: int


@dataclass(frozen=True)
class CompiledMaze:
    """Everything the cell's hardware and the simulators need to know about a maze.

    ``loops`` and ``trapped`` list walks explicitly (at most ``max_listed``
    of them, see :func:`compile_maze`); ``listing_complete`` says whether that
    is all of them. ``graph`` is the maze in integer form.

    Examples
    --------
    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("circulatory"))
    >>> cm.B, cm.policy_bits, [(i.node, i.P, i.bits, i.offset) for i in cm.intersections]
    (7, 5, [(2, 7, 3, 0), (12, 4, 2, 3)])
    >>> cm.counts.loops, cm.counts.trapped_policies
    (28, 0)
    >>> walk = cm.walk(cm.policy_word((0, 0)))
    >>> walk.nodes
    (2, 3, 10, 11, 12, 13, 14, 15, 1)
    >>> walk.regions
    (0, 1, 1, 1, 1, 2, 2, 2, 2)
    >>> cm.merge_nodes                          # node 2's fan merges at 10, node 12's at start
    (10, 1)
    >>> [(s.nodes, s.credit) for s in cm.segments(walk)]
    [((2,), ()), ((3,), (1,)), ((10, 11, 12), ()), ((13, 14, 15), (2,)), ((1,), ())]
    """

    maze: Maze
    intersections: tuple[Intersection, ...]
    counts: LoopCounts
    loops: tuple[Walk, ...]
    trapped: tuple[Walk, ...]
    listing_complete: bool
    merge_nodes: tuple[NodeId, ...]
    graph: Graph = field(repr=False, compare=False)
    #: The encounter rule the cell is built with (:data:`~cellsynth.compiler.RULES`).
    rule: str = DEFAULT_RULE
    #: Whether a listener that takes a field sets that field's success bit (the authors'
    #: charge, docs/cell.md): so a cell taught a route tells it on at once.
    charge: bool = False
    #: L, where each success field is a counter of ⌈log₂(L + 1)⌉ bits loaded with L on a
    #: detection, with :attr:`charge_load` on a charge, and counted down by each ``tick``
    #: (docs/cell.md, "The authors' features"); 0: one success bit a field, as the paper.
    timer: int = 0
    #: δ, what a charge loads into a timer (0: L itself).
    delta: int = 0
    #: Whether a cell that comes ``home`` (to the start) unsuccessful on a field takes a
    #: fresh code for it from its ``rand`` input.
    rerandomize: bool = False
    #: How the flip-flops reset (:data:`~cellsynth.compiler.RESETS`); "" for the least
    #: logic the cell allows (:attr:`reset_style`).
    reset: str = ""

    @property
    def reset_style(self) -> str:
        """How the cell's flip-flops reset: :attr:`reset` where given, else the least logic
        the cell allows: ``none`` (no reset logic on the policy flip-flops, which the
        programming encounter sets), or ``sync`` for a charged cell, whose programming
        leaves the fields it does not take at their reset value.

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> cm = compile_maze(load_maze("circulatory"))
        >>> cm.reset_style, cm.with_charge().reset_style, cm.with_reset("async").reset_style
        ('none', 'sync', 'async')
        """
        return self.reset or ("sync" if self.charge else "none")

    def with_reset(self, reset: str) -> CompiledMaze:
        """The same maze with its cell's flip-flops reset as ``reset`` says (one of
        :data:`~cellsynth.compiler.RESETS`, or "" for the least logic)."""
        if reset not in ("", *RESETS):
            raise MazeError(f"Unknown reset {reset!r}; expected one of {', '.join(RESETS)}")
        _check_reset(reset, self.charge)
        return replace(self, reset=reset)

    def with_charge(self, charge: bool = True) -> CompiledMaze:
        """The same maze with its cell built with or without the charge.

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> compile_maze(load_maze("circulatory")).with_charge().charge
        True
        """
        if not isinstance(charge, bool):
            raise MazeError(f"charge must be true or false, not {charge!r}")
        _check_reset(self.reset, charge)
        return replace(self, charge=charge)

    def with_timer(self, timer: int, delta: int = 0) -> CompiledMaze:
        """The same maze with each success field a counter of ``timer`` steps (0: a bit),
        a charge loading ``delta`` (0: ``timer``).

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> cm = compile_maze(load_maze("circulatory")).with_timer(36, 12)
        >>> cm.timer_bits, cm.success_bits, cm.B, cm.charge_load
        (6, 12, 17, 12)
        """
        for name, value in (("timer", timer), ("delta", delta)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise MazeError(f"The {name} must be a whole number of steps (0 or more), "
                                f"not {value!r}")
        if delta and not timer:
            raise MazeError(f"A charge of {delta!r} steps needs a timer (--timer L)")
        if delta > timer:
            raise MazeError(f"The charge's {delta!r} steps do not fit a timer of {timer!r}")
        return replace(self, timer=timer, delta=delta)

    def with_rerandomize(self, rerandomize: bool = True) -> CompiledMaze:
        """The same maze with its cell taking fresh codes at the start where unsuccessful.

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> compile_maze(load_maze("circulatory")).with_rerandomize().rerandomize
        True
        """
        if not isinstance(rerandomize, bool):
            raise MazeError(f"rerandomize must be true or false, not {rerandomize!r}")
        return replace(self, rerandomize=rerandomize)

    def with_cell(self, options: Mapping[str, Any]) -> CompiledMaze:
        """The same maze with the cell options ``options`` (:func:`compile_maze`'s
        ``rule``, ``charge``, ``timer``, ``delta``, ``rerandomize``, ``reset``) applied;
        those not given keep this cell's.

        >>> from cellsynth.compiler import AUTHORS_CELL, compile_maze, load_maze
        >>> compile_maze(load_maze("circulatory")).with_cell(AUTHORS_CELL).B
        11
        """
        # The reset is checked against the new charge, not this cell's: set it last.
        cell = self.with_rule(options.get("rule", self.rule)).with_reset("")
        cell = cell.with_charge(options.get("charge", self.charge))
        cell = cell.with_reset(options.get("reset", self.reset))
        cell = cell.with_timer(options.get("timer", self.timer), options.get("delta", self.delta))
        return cell.with_rerandomize(options.get("rerandomize", self.rerandomize))

    def with_rule(self, rule: str) -> CompiledMaze:
        """The same maze with its cell built for encounter rule ``rule``.

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> cm = compile_maze(load_maze("circulatory")).with_rule("whole")
        >>> cm.B, cm.success_bits, cm.success_columns
        (6, 1, (0, 0))
        """
        return replace(self, rule=check_rule(rule))

    @property
    def I(self) -> int:  # noqa: E743 - the paper's name
        """Number of intersections."""
        return len(self.intersections)

    # The sizes below are sums over the intersections, kept once derived (the instance is
    # frozen): the simulators read them every loop, and each reading cost 1.5 µs at 29
    # intersections, ten times that at 300.
    @functools.cached_property
    def policy_bits(self) -> int:
        """Σ w_i, the width of the policy word."""
        return sum(i.bits for i in self.intersections)

    @property
    def success_fields(self) -> int:
        """I, one success field per intersection; 1 under the rules that keep one for the
        whole cell (:data:`~cellsynth.compiler.WHOLE_RULES`; none without intersections)."""
        return min(self.I, 1) if self.rule in WHOLE_RULES else self.I

    @property
    def timer_bits(self) -> int:
        """Bits of a success field: ⌈log₂(L + 1)⌉ with a timer of L, else 1."""
        return self.timer.bit_length() if self.timer else 1

    @property
    def success_bits(self) -> int:
        """The success register's width: :attr:`success_fields` × :attr:`timer_bits`."""
        return self.success_fields * self.timer_bits

    @property
    def charge_load(self) -> int:
        """What a charge loads into a success field: δ, or L (1 without a timer)."""
        return self.delta or self.timer or 1

    @functools.cached_property
    def success_columns(self) -> tuple[int, ...]:
        """For each intersection, the success field its detections set and its
        encounters read, as a column of the success register (0 = most significant;
        a column is :attr:`timer_bits` wide)."""
        return (0,) * self.I if self.rule in WHOLE_RULES else tuple(range(self.I))

    @property
    def successful_listen(self) -> bool:
        """Whether a cell whose success bit is set can take a field (the coin decides);
        false under ``keep``."""
        return self.rule != "keep"

    @functools.cached_property
    def B(self) -> int:
        """The bit budget Σ⌈log₂ P_i⌉ + I (the paper's Eq. 1; + 1 under ``whole`` and
        ``teach``; each success field ⌈log₂(L + 1)⌉ bits with a timer)."""
        return self.policy_bits + self.success_bits

    @property
    def region_bits(self) -> int:
        """Width of the cell's ``region`` input, ⌈log₂(I + 1)⌉."""
        return self.I.bit_length()

    @functools.cached_property
    def direction_bits(self) -> int:
        """Width of the cell's ``direction`` output, max w_i."""
        return max(i.bits for i in self.intersections)

    def intersection_at(self, node: NodeId) -> Intersection:
        """The intersection at ``node``; raises :class:`MazeError` if there is none."""
        for inter in self.intersections:
            if inter.node == node:
                return inter
        raise MazeError(f"Node {node!r} is not an intersection of maze {self.maze.name!r}")

    def fields(self, policy: int) -> tuple[int, ...]:
        """Split a policy word into its fields, intersection 1 first."""
        return tuple((policy >> i.lsb) & ((1 << i.bits) - 1) for i in self.intersections)

    def policy_word(self, fields: Sequence[int]) -> int:
        """Join fields (intersection 1 first) into a policy word."""
        if len(fields) != self.I:
            raise MazeError(f"A policy of maze {self.maze.name!r} has {self.I} fields, "
                            f"not {len(fields)}")
        word = 0
        for inter, value in zip(self.intersections, fields):
            if not 0 <= value < (1 << inter.bits):
                raise MazeError(f"Field {inter.number} (node {inter.node!r}) is {inter.bits} "
                                f"bits wide; {value!r} does not fit")
            word |= value << inter.lsb
        return word

    def format_policy(self, policy: int) -> str:
        """The policy word as a binary string, most significant bit first."""
        return format(policy, f"0{self.policy_bits}b")

    def format_state(self, state: int) -> str:
        """The state word (policy then success bits) as a binary string."""
        return format(state, f"0{self.B}b")

    def walk(self, policy: int) -> Walk:
        """The walk a cell with policy word ``policy`` takes from start."""
        return self._walk(trace_walk(self.graph, self.fields(policy)))

    def pattern(self, walk: Walk) -> str:
        """The policies taking ``walk``, as a policy word with ``-`` for free bits.

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> cm = compile_maze(load_maze("circulatory"))
        >>> cm.pattern(cm.loops[0])
        '00000'
        """
        chars = ["-"] * self.policy_bits
        for k, code in walk.choices:
            inter = self.intersections[k - 1]
            for j, bit in enumerate(format(code, f"0{inter.bits}b")):
                chars[inter.offset + j] = bit
        return "".join(chars)

    def edges(self, walk: Walk) -> tuple[tuple[NodeId, NodeId, int], ...]:
        """The (from, to, branch code) edges ``walk`` takes, from start on.

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> cm = compile_maze(load_maze("two-path"))
        >>> cm.edges(cm.walk(1))
        (('hub', 'R', 1), ('R', 'hub', 0))
        """
        codes = dict(walk.choices)
        number = {i.node: i.number for i in self.intersections}
        result, previous = [], self.maze.start
        for node in walk.nodes:
            k = number.get(previous)
            result.append((previous, node, codes[k] if k else 0))
            previous = node
        return tuple(result)

    def segments(self, walk: Walk, credit: str = "scope") -> tuple[Segment, ...]:
        """``walk`` cut into segments, each with its credit set under rule ``credit``
        (``scope`` or ``region``; docs/mazes.md)."""
        numbers = {i.node: i.number for i in self.intersections}
        merge = {i.number: m for i, m in zip(self.intersections, self.merge_nodes)}
        return segments(self.maze, numbers, merge, walk.nodes, credit)

    def credit_map(self) -> CreditMap:
        """Every ``scope`` credit set each node can have (is it a fixed function of the node?).

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> cmap = compile_maze(load_maze("circulatory")).credit_map()
        >>> cmap.fixed, sorted(cmap.sets[13]), sorted(cmap.sets[10])
        (True, [(2,)], [()])
        """
        numbers = {i.node: i.number for i in self.intersections}
        merge = {i.number: m for i, m in zip(self.intersections, self.merge_nodes)}
        return credit_by_node(self.maze, numbers, merge)

    def learnable(self, credit: str = "scope") -> frozenset[NodeId]:
        """The nodes a target can be learned at: where some walk's detection credits a
        decision under rule ``credit``.

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> cm = compile_maze(load_maze("circulatory"))
        >>> 13 in cm.learnable(), 10 in cm.learnable(), 10 in cm.learnable("region")
        (True, False, True)
        """
        numbers = {i.node: i.number for i in self.intersections}
        merge = {i.number: m for i, m in zip(self.intersections, self.merge_nodes)}
        return credited_nodes(self.maze, numbers, merge, credit)

    def detection_slots(self, credit: str = "scope") -> int:
        """Detection slots a simulator gives every walk under rule ``credit``: the most
        segments with a non-empty credit set any walk has (``region``: one per region, I).

        Exact by dynamic programming when the maze without start is acyclic, else from the
        listed walks when the listing is complete; otherwise the bound 1 + I + the number
        of distinct merge nodes (a walk is cut only where it leaves an intersection or
        enters a merge node, each at most once).

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> cm = compile_maze(load_maze("circulatory"))
        >>> cm.detection_slots(), cm.detection_slots("region")
        (2, 2)
        """
        check_credit(credit)
        if credit == "region":
            return self.I
        numbers = {i.node: i.number for i in self.intersections}
        merge = {i.number: m for i, m in zip(self.intersections, self.merge_nodes)}
        most = most_credited_segments(self.maze, numbers, merge)
        if most is None and self.listing_complete:
            most = max((sum(1 for s in self.segments(w) if s.credit)
                        for w in self.loops + self.trapped), default=0)
        if most is None:
            most = 1 + self.I + len(set(self.merge_nodes))
        return most

    def policies_taking(self, walk: Walk) -> int:
        """Number of valid policies (codes below P_i) whose walk is ``walk``."""
        decided = {k for k, _ in walk.choices}
        return math.prod(i.P for i in self.intersections if i.number not in decided)

    def _walk(self, trace: WalkTrace) -> Walk:
        ids = self.maze.nodes
        return Walk(tuple(ids[n] for n in trace.nodes), trace.regions, trace.choices,
                    trace.trapped)


def _integer_graph(maze: Maze) -> Graph:
    index = {n: i for i, n in enumerate(maze.nodes)}
    number, k = [], 0
    for succ in maze.branches:
        k += len(succ) >= 2
        number.append(k if len(succ) >= 2 else 0)
    return Graph(index[maze.start], tuple(tuple(index[v] for v in s) for s in maze.branches),
                 tuple(number))


def compile_maze(maze: Maze, *, max_steps: int = DEFAULT_MAX_STEPS,
                 max_listed: int = DEFAULT_MAX_LISTED, rule: str = DEFAULT_RULE,
                 charge: bool = False, timer: int = 0, delta: int = 0,
                 rerandomize: bool = False, reset: str = "") -> CompiledMaze:
    """Compile a validated maze: intersections, fields, B, loops, trapped policies.

    Parameters
    ----------
    maze : Maze
        A maze from :func:`load_maze` or :func:`build_maze`.
    max_steps : int
        Budget of branch decisions for enumerating walks inside cyclic parts of
        the maze; counts past it are reported as incomplete lower bounds.
    max_listed : int
        At most this many walks (loops and trapped) are listed explicitly, and
        fewer when they are long (2^18 node entries in all); the counts do not
        depend on the listing.
    rule : str
        The encounter rule the cell is built with (:data:`RULES`; default ``paper``).
    charge : bool
        Whether the cell's listener sets the success bit of a field it takes
        (:meth:`CompiledMaze.with_charge`).
    timer, delta : int
        Each success field a counter of ``timer`` steps, a charge loading ``delta``
        (:meth:`CompiledMaze.with_timer`; 0: one success bit a field).
    rerandomize : bool
        Whether a cell unsuccessful at the start takes fresh codes
        (:meth:`CompiledMaze.with_rerandomize`).
    reset : str
        How the cell's flip-flops reset (:meth:`CompiledMaze.with_reset`; default the
        least logic, :attr:`CompiledMaze.reset_style`).
    """
    check_rule(rule)
    if max_steps < 1 or max_listed < 0:
        raise MazeError(f"max_steps must be positive and max_listed non-negative, not "
                        f"{max_steps!r} and {max_listed!r}")
    intersections = _intersections(maze)
    graph = _integer_graph(maze)
    counts = _loop_counts(graph, intersections, max_steps)
    listed = _list_walks(graph, max_listed, max_steps)
    merges = merge_nodes(maze, [i.node for i in intersections])
    draft = CompiledMaze(maze, intersections, counts, (), (), False, merges, graph)
    loops = tuple(draft._walk(t) for t in listed if not t.trapped)
    trapped = tuple(draft._walk(t) for t in listed if t.trapped)
    complete = counts.complete and len(loops) == counts.loops and (
        sum(draft.policies_taking(w) for w in trapped) == counts.trapped_policies)
    return CompiledMaze(maze, intersections, counts, loops, trapped, complete, merges, graph,
                        rule).with_charge(charge).with_timer(timer, delta).with_rerandomize(
                            rerandomize).with_reset(reset)


def _check_reset(reset: str, charge: bool) -> None:
    if reset == "none" and charge:
        raise MazeError("--reset none leaves the policy flip-flops unreset, and a charged "
                        "cell's programming keeps the fields it does not take at their reset "
                        "value: use --reset sync or async")


def _intersections(maze: Maze) -> tuple[Intersection, ...]:
    found = [(node, succ) for node, succ in zip(maze.nodes, maze.branches) if len(succ) >= 2]
    widths = [field_bits(len(succ)) for _, succ in found]
    total = sum(widths)
    result, offset = [], 0
    for number, ((node, succ), w) in enumerate(zip(found, widths), start=1):
        result.append(Intersection(number, node, succ, w, offset, total - offset - w))
        offset += w
    return tuple(result)


def _loop_counts(graph: Graph, intersections: tuple[Intersection, ...],
                 max_steps: int) -> LoopCounts:
    raw = count_walks(graph, max_steps)
    total = math.prod(i.P for i in intersections)
    trapped = raw.trapped_fraction * total
    # The trapped fraction is a sum of products of 1/P_i, so times Π P_i it is whole.
    assert trapped.denominator == 1, "trapped fraction times the policy count must be whole"
    method = ("dynamic programming" if raw.cyclic_components == 0 else
              f"dynamic programming, enumeration inside {raw.cyclic_components} "
              f"cyclic component{'s' * (raw.cyclic_components != 1)}")
    return LoopCounts(raw.loops, int(trapped), total, method, raw.complete, raw.steps,
                      raw.cyclic_components)


def _list_walks(graph: Graph, max_listed: int, max_steps: int) -> list[WalkTrace]:
    listed: list[WalkTrace] = []
    if max_listed == 0:
        return listed
    size = 0
    for trace in iter_walks(graph, max_steps):
        listed.append(trace)
        size += len(trace.nodes)
        if len(listed) >= max_listed or size >= _MAX_LISTED_NODES:
            break
    return listed
