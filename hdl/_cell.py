"""The synthetic cell as an Amaranth component (the cell's ports and registers are
documented in ``docs/cell.md``).

:class:`Cell` is generated from a :class:`~cellsynth.compiler.CompiledMaze`.
Its only state is B flip-flops: ``policy`` (Σ w_i bits, intersection 1 in the
most significant bits) and ``success`` (I bits, intersection 1 first, so in the
most significant bit). Everything else is combinational.

The encounter rule lives here and nowhere else in hardware (the compiled maze's
``rule``, :data:`~cellsynth.compiler.RULES`): on a clock edge with ``rx_valid``
set, field k is replaced by the partner's field k when the partner's success bit
k is set and (our own bit k is clear or ``listen`` is set); under ``keep`` the
``listen`` term is dropped, and under ``authors`` the success register is one bit
that every field reads (so the whole policy is copied) and a detection with any
credit sets. Success bits are never changed by an encounter, and the encounter
reads the success bits from before the edge, so a detection and an encounter on
the same edge do not interfere.

What a cell tells its partner travels on a link (:func:`link_signature`):
``tx`` is an ``Out`` link, ``rx`` an ``In`` one, so two cells that meet are
wired with ``wiring.connect(m, a.tx, b.rx)`` and ``wiring.connect(m, b.tx,
a.rx)``. The environment drives ``rx_valid`` (the two cells meet this cycle)
and ``listen`` (opposite values for the two partners). Generated files name
the link's ports as docs/cell.md spells them (``rx_policy``, ``tx_success``);
Amaranth's own converters join the path with ``__`` (``rx__policy``).

Initial states, decay and bit flips are physics: simulators write the
``policy`` and ``success`` registers directly.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Sequence
from typing import Any

from amaranth.hdl import Cat, Const, Module, Mux, Signal, Value
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from cellsynth.compiler import CompiledMaze, encoding_of, format_table

__all__ = ["Cell", "cell_signature", "link_signature", "port_widths", "policy_layout", "PORTS",
           "INPUTS"]

#: The cell's ports by the flat names of docs/cell.md, each with its direction and meaning.
PORTS: dict[str, tuple[str, str]] = {
    "region": ("in", "where the cell is: 0 = no region, k = at or after intersection k"),
    "direction": ("out", "field k of policy while region = k (0 in region 0)"),
    "detect": ("in", "sensor fired: on the clock edge, the success bits set in `credit` <- 1"),
    "credit": ("in", "the credit set of the segment the cell is in, laid out as `success`"),
    "rx_valid": ("in", "an encounter this cycle"),
    "rx_policy": ("in", "the partner's policy word (rx.policy)"),
    "rx_success": ("in", "the partner's success bits (rx.success)"),
    "listen": ("in", "pair arbitration: the two partners always get opposite values"),
    "tx_policy": ("out", "this cell's policy register (tx.policy)"),
    "tx_success": ("out", "this cell's success register (tx.success)"),
}


#: The input ports, in :data:`PORTS` order.
INPUTS = tuple(name for name, (flow, _) in PORTS.items() if flow == "in")


def balanced(op: Callable[[Any, Any], Any], items: Sequence[Any]) -> Any:
    """``items`` combined with ``op`` as a balanced tree, not a chain: the expression is
    log₂ n deep, so a maze of thousands of intersections stays within Python's recursion
    limit (and the logic before synthesis is shallow).

    >>> balanced(lambda a, b: f"({a}|{b})", ["a", "b", "c", "d", "e"])
    '(((a|b)|(c|d))|e)'
    """
    if not items:
        raise ValueError("balanced() needs at least one item")
    layer = list(items)
    while len(layer) > 1:
        paired = [op(layer[j], layer[j + 1]) for j in range(0, len(layer) - 1, 2)]
        layer = paired + ([layer[-1]] if len(layer) % 2 else [])
    return layer[0]


def port_widths(compiled: CompiledMaze, policy_bits: int | None = None) -> dict[str, int]:
    """The width of every port (by its flat name) and register of ``compiled``'s cell.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> port_widths(compile_maze(load_maze("circulatory")))["rx_policy"]
    5
    """
    pw = compiled.policy_bits if policy_bits is None else policy_bits
    S = compiled.success_bits
    return {"region": compiled.region_bits, "direction": compiled.direction_bits, "detect": 1,
            "credit": S, "rx_valid": 1, "rx_policy": pw, "rx_success": S, "listen": 1,
            "tx_policy": pw, "tx_success": S, "policy": pw, "success": S}


def link_signature(policy_bits: int, success_bits: int) -> wiring.Signature:
    """What one cell tells another: its policy word and success bits.

    >>> link_signature(5, 2).members["policy"]
    Out(5)
    """
    return wiring.Signature({"policy": Out(policy_bits), "success": Out(success_bits)})


def cell_signature(compiled: CompiledMaze, policy_bits: int | None = None) -> wiring.Signature:
    """The ports of docs/cell.md for ``compiled``; ``policy_bits`` overrides the policy width
    (for the alternative encodings).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> sig = cell_signature(compile_maze(load_maze("circulatory")))
    >>> list(sig.members)
    ['region', 'direction', 'detect', 'credit', 'rx_valid', 'rx', 'listen', 'tx']
    """
    width = port_widths(compiled, policy_bits)
    link = link_signature(width["policy"], width["success"])
    return wiring.Signature({
        "region": In(width["region"]),
        "direction": Out(width["direction"]),
        "detect": In(1),
        "credit": In(width["credit"]),
        "rx_valid": In(1),
        "rx": In(link),
        "listen": In(1),
        "tx": Out(link),
    })


def policy_layout(compiled: CompiledMaze) -> str:
    """The layout of the policy and success registers, as a small table.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> print(policy_layout(compile_maze(load_maze("circulatory"))))
    register  bits   intersection  node  branches
    policy    [2:5]  1             2     7
    policy    [0:2]  2             12    4
    success   [1]    1             2     7
    success   [0]    2             12    4
    """
    rows = [("policy", f"[{i.lsb}:{i.lsb + i.bits}]", str(i.number), repr(i.node), str(i.P))
            for i in compiled.intersections]
    S = compiled.success_bits
    if compiled.rule == "authors":
        rows += [("success", "[0]", "all", "", "")] if S else []
    else:
        rows += [("success", f"[{S - i.number}]", str(i.number), repr(i.node), str(i.P))
                 for i in compiled.intersections]
    return format_table(("register", "bits", "intersection", "node", "branches"), rows, False,
                        "lllll")


class Cell(wiring.Component):
    """One synthetic cell for a compiled maze, in the paper's field encoding.

    Parameters
    ----------
    compiled : CompiledMaze
        The maze the cell is built for.

    Members
    -------
    region : In(⌈log₂(I + 1)⌉)
        Where the cell is: 0 = no region yet, k = at or after intersection k.
    direction : Out(max w_i)
        Combinational: field k of ``policy`` while ``region`` = k (0 in region 0).
    detect : In(1)
        The sensor fired: on the clock edge, the success bits set in ``credit`` are set.
    credit : In(S)
        The credit set of the segment the cell is in (docs/mazes.md), a mask laid out
        as ``success`` (S = I success bits, or 1 under the ``authors`` rule).
    rx_valid : In(1)
        An encounter this cycle.
    rx : In(link_signature(Σ w_i, S))
        The partner's ``policy`` word and ``success`` bits.
    listen : In(1)
        Pair arbitration: the two partners always get opposite values.
    tx : Out(link_signature(Σ w_i, S))
        This cell's own ``policy`` and ``success`` registers.

    Attributes
    ----------
    policy : Signal(Σ w_i)
        The policy register, intersection 1 in the most significant bits.
    success : Signal(S)
        The success register, intersection 1 in the most significant bit.

    Bit order: each register and port, read as an unsigned integer, equals
    its word of docs/mazes.md. The instance's ``__doc__`` ends with the register
    layout of its maze.

    Examples
    --------
    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cell = Cell(compile_maze(load_maze("circulatory")))
    >>> len(cell.policy), len(cell.success), len(cell.region), len(cell.direction)
    (5, 2, 2, 3)
    >>> len(cell.rx.policy), len(cell.tx.success)
    (5, 2)
    """

    #: Name of the encoding, as ``cellsynth compile --encodings`` spells it.
    encoding = "fields"

    def __init__(self, compiled: CompiledMaze) -> None:
        self.compiled = compiled
        width = encoding_of(compiled, self.encoding).policy_bits
        super().__init__(cell_signature(compiled, width))
        self.policy = Signal(width, name="policy")
        self.success = Signal(compiled.success_bits, name="success")
        self.__doc__ = (f"{type(self).__doc__}\n    Register layout for maze "
                        f"{compiled.maze.name!r}::\n\n" +
                        "\n".join("        " + line for line in self.layout().splitlines()))

    def port(self, name: str) -> Value:
        """The port called ``name`` as docs/cell.md spells it (``rx_policy`` is ``rx.policy``).

        >>> from cellsynth.compiler import compile_maze, load_maze
        >>> cell = Cell(compile_maze(load_maze("two-path")))
        >>> cell.port("rx_policy") is cell.rx.policy
        True
        """
        if name not in PORTS:
            raise KeyError(f"The cell has no port {name!r}")
        link, _, member = name.partition("_")
        if link in ("rx", "tx") and member != "valid":
            return getattr(getattr(self, link), member)
        return getattr(self, name)

    def ports(self) -> dict[str, tuple[Value, str]]:
        """Every port by its docs/cell.md name, with its direction (``in``/``out``)."""
        return {name: (self.port(name), flow) for name, (flow, _) in PORTS.items()}

    def layout(self) -> str:
        """The register layout of this cell, for its docstring and reports."""
        return policy_layout(self.compiled)

    def field(self, word: Value, k: int) -> Value:
        """Field k (1-based) of a policy-word signal."""
        inter = self.compiled.intersections[k - 1]
        return word[inter.lsb:inter.lsb + inter.bits]

    def decode(self, word: Value, k: int) -> Value:
        """The branch code field k of ``word`` selects (as ``direction`` shows it)."""
        return self.field(word, k)

    def update_policy(self, m: Module, adopt: list[Any]) -> None:
        """On the clock edge, take the partner's field k wherever ``adopt[k - 1]`` holds."""
        for k, condition in enumerate(adopt, start=1):
            with m.If(condition):
                m.d.sync += self.field(self.policy, k).eq(self.field(self.rx.policy, k))

    def success_bit(self, word: Value, k: int) -> Value:
        """The success bit field k (1-based) reads in a success-word signal (bit k; the
        one bit under ``authors``)."""
        return word[self.compiled.success_bits - 1 - self.compiled.success_columns[k - 1]]

    def elaborate(self, platform: object) -> Module:
        m = Module()
        m.d.comb += [self.tx.policy.eq(self.policy), self.tx.success.eq(self.success)]
        # direction: an OR of masked fields rather than a Switch, which would become an
        # overlapping casez in Verilog; each region value selects at most one field.
        here = [self.region == Const(k, len(self.region)) for k in range(self.compiled.I + 1)]
        selected = [Mux(here[k], self.decode(self.policy, k), 0)
                    for k in range(1, self.compiled.I + 1)]
        m.d.comb += self.direction.eq(balanced(operator.or_, selected))
        adopt = []
        for k in range(1, self.compiled.I + 1):
            told = self.success_bit(self.rx.success, k)
            mine = self.success_bit(self.success, k)
            # keep: a successful cell never listens, so the coin drops out of the logic.
            free = (~mine | self.listen) if self.compiled.successful_listen else ~mine
            adopt.append(self.rx_valid & told & free)
        self.update_policy(m, adopt)
        m.d.sync += self.success.eq(self.success | Mux(self.detect, self.credit, 0)
                                    | self.charged(adopt))
        return m

    def charged(self, adopt: list[Any]) -> Value:
        """The success bits a clock edge's encounter sets (the charge: those of the fields
        taken; none without it), laid out as ``success``."""
        S = self.compiled.success_bits
        if not self.compiled.charge or not S:
            return Const(0, max(S, 1))
        bits: list[list[Any]] = [[] for _ in range(S)]  # by column, 0 the most significant
        for k, taken in enumerate(adopt, start=1):
            bits[self.compiled.success_columns[k - 1]].append(taken)
        return Cat(*(balanced(operator.or_, bits[S - 1 - j]) if bits[S - 1 - j] else Const(0, 1)
                     for j in range(S)))
