"""The synthetic cell as an Amaranth component (the cell's ports and registers are
documented in ``docs/cell.md``).

:class:`Cell` is generated from a :class:`~cellsynth.compiler.CompiledMaze`.
Its only state is B flip-flops: ``policy`` (Σ w_i bits, intersection 1 in the
most significant bits) and ``success`` (I bits, intersection 1 first, so in the
most significant bit; with a timer, a counter of ⌈log₂(L + 1)⌉ bits a field).
Everything else is combinational.

The encounter rule lives here and nowhere else in hardware (the compiled maze's
``rule``, :data:`~cellsynth.compiler.RULES`): on a clock edge with ``rx_valid``
set, field k is replaced by the partner's field k when the partner's success bit
k is set and (our own bit k is clear or ``listen`` is set); under ``keep`` the
``listen`` term is dropped; under ``whole`` the success register is one field
that every field reads (so the whole policy is copied) and a detection with any
credit sets, and ``teach`` is ``whole`` with a successful listener copying only a
policy unlike its own. Success bits are changed by an encounter only with the
charge, and the encounter reads them from before the edge, so a detection and an
encounter on the same edge do not interfere. The authors' features (docs/cell.md)
are options of the compiled maze: a timer a success field (``tick``), fresh codes at
the start (``home``, ``rand_policy``) and the charge.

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

from amaranth.hdl import Cat, ClockDomain, Const, Module, Mux, Signal, Value
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from cellsynth.compiler import WHOLE_RULES, CompiledMaze, encoding_of, format_table

__all__ = ["Cell", "cell_signature", "link_signature", "port_widths", "policy_layout", "PORTS",
           "INPUTS", "OPTIONAL_PORTS", "cell_ports"]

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
    "tick": ("in", "a step passed: every success timer not at 0 counts down (a cell with a "
                   "timer)"),
    "home": ("in", "the cell is at the start: each field it is not successful on takes its "
                   "code from `rand_policy` (a cell that rerandomizes)"),
    "rand_policy": ("in", "a uniform code per field, laid out as `policy`, taken on `home` "
                          "(a cell that rerandomizes; SPEC's `rand`, a SystemVerilog "
                          "keyword)"),
}

#: The ports only some cells have, and the compiled maze's attribute that gives them.
OPTIONAL_PORTS = {"tick": "timer", "home": "rerandomize", "rand_policy": "rerandomize"}


#: The input ports, in :data:`PORTS` order.
INPUTS = tuple(name for name, (flow, _) in PORTS.items() if flow == "in")


def cell_ports(compiled: CompiledMaze) -> tuple[str, ...]:
    """The names of the ports ``compiled``'s cell has, in :data:`PORTS` order.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cell_ports(compile_maze(load_maze("circulatory")).with_timer(4))[-1]
    'tick'
    """
    return tuple(name for name in PORTS
                 if name not in OPTIONAL_PORTS or getattr(compiled, OPTIONAL_PORTS[name]))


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
            "credit": compiled.success_fields, "rx_valid": 1, "rx_policy": pw,
            "rx_success": S, "listen": 1, "tx_policy": pw, "tx_success": S, "policy": pw,
            "success": S, "tick": 1, "home": 1, "rand_policy": pw}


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
    members = {
        "region": In(width["region"]),
        "direction": Out(width["direction"]),
        "detect": In(1),
        "credit": In(width["credit"]),
        "rx_valid": In(1),
        "rx": In(link),
        "listen": In(1),
        "tx": Out(link),
    }
    members.update({name: In(width[name]) for name in cell_ports(compiled)
                    if name in OPTIONAL_PORTS})
    return wiring.Signature(members)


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
    t, F = compiled.timer_bits, compiled.success_fields
    bits = [f"[{(F - 1 - c) * t}]" if t == 1 else f"[{(F - 1 - c) * t}:{(F - c) * t}]"
            for c in range(F)]
    if compiled.rule in WHOLE_RULES:
        rows += [("success", bits[0], "all", "", "")] if F else []
    else:
        rows += [("success", bits[i.number - 1], str(i.number), repr(i.node), str(i.P))
                 for i in compiled.intersections]
    return format_table(("register", "bits", "intersection", "node", "branches"), rows, False,
                        "lllll")


class Cell(wiring.Component):
    """One synthetic cell for a compiled maze, in the paper's field encoding.

    Parameters
    ----------
    compiled : CompiledMaze
        The maze the cell is built for (its cell options, and how its flip-flops reset:
        :attr:`~cellsynth.compiler.CompiledMaze.reset_style`).
    own_domain : bool
        Under ``--reset async``, whether the cell makes its own ``sync`` clock domain with
        an asynchronous reset (and so ``clk`` and ``rst`` ports): a cell alone, as the
        generated files have it. False: the design it is in gives it its ``sync`` domain.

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
        as ``success`` (a bit a success field: I, or 1 under ``whole`` and ``teach``).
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

    def __init__(self, compiled: CompiledMaze, *, own_domain: bool = True) -> None:
        self.compiled = compiled
        width = encoding_of(compiled, self.encoding).policy_bits
        super().__init__(cell_signature(compiled, width))
        #: The names of this cell's ports (:func:`cell_ports`).
        self.names = cell_ports(compiled)
        # --reset none: the programming encounter sets every policy flip-flop, so they need
        # no reset (and no logic before their D for it); async: flip-flops with a clear, in
        # a clock domain of this cell's own, whose clk and rst are its ports.
        style = compiled.reset_style
        self.policy = Signal(width, name="policy", reset_less=style == "none")
        self.success = Signal(compiled.success_bits, name="success")
        #: The cell's clock domain where it makes its own (``--reset async``, unless
        #: ``own_domain`` is false: a design of many cells gives them one), else None: the
        #: ``sync`` domain of the design it is in (Amaranth's default: a synchronous reset).
        self.domain = (ClockDomain("sync", async_reset=True)
                       if style == "async" and own_domain else None)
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
        if name not in self.names:
            raise KeyError(f"The cell has no port {name!r}")
        link, _, member = name.partition("_")
        if link in ("rx", "tx") and member != "valid":
            return getattr(getattr(self, link), member)
        return getattr(self, name)

    def ports(self) -> dict[str, tuple[Value, str]]:
        """Every port by its docs/cell.md name, with its direction (``in``/``out``)."""
        return {name: (self.port(name), PORTS[name][0]) for name in self.names}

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

    def success_field(self, word: Value, c: int) -> Value:
        """Success field ``c`` (a column, 0 the most significant) of a success-word signal:
        one bit, or a timer of :attr:`~cellsynth.compiler.CompiledMaze.timer_bits`."""
        t, F = self.compiled.timer_bits, self.compiled.success_fields
        return word[(F - 1 - c) * t:(F - c) * t]

    def success_bit(self, word: Value, k: int) -> Value:
        """Whether a success word is successful on field k (1-based): its column's bit, or
        its timer not at 0."""
        column = self.success_field(word, self.compiled.success_columns[k - 1])
        return column.any() if self.compiled.timer else column

    def elaborate(self, platform: object) -> Module:
        m = Module()
        if self.domain is not None:
            m.domains += self.domain
        m.d.comb += [self.tx.policy.eq(self.policy), self.tx.success.eq(self.success)]
        # direction: an OR of masked fields rather than a Switch, which would become an
        # overlapping casez in Verilog; each region value selects at most one field.
        here = [self.region == Const(k, len(self.region)) for k in range(self.compiled.I + 1)]
        selected = [Mux(here[k], self.decode(self.policy, k), 0)
                    for k in range(1, self.compiled.I + 1)]
        m.d.comb += self.direction.eq(balanced(operator.or_, selected))
        # teach: of two successful cells, only a listener whose policy differs copies.
        listens = (self.listen & (self.policy != self.rx.policy)
                   if self.compiled.rule == "teach" else self.listen)
        adopt = []
        for k in range(1, self.compiled.I + 1):
            told = self.success_bit(self.rx.success, k)
            mine = self.success_bit(self.success, k)
            # keep: a successful cell never listens, so the coin drops out of the logic.
            free = (~mine | listens) if self.compiled.successful_listen else ~mine
            adopt.append(self.rx_valid & told & free)
        self.update_policy(m, adopt)
        if self.compiled.rerandomize:
            for k in range(1, self.compiled.I + 1):
                with m.If(self.home & ~self.success_bit(self.success, k)):
                    m.d.sync += self.field(self.policy, k).eq(self.field(self.rand_policy, k))
        if self.compiled.timer:
            self.update_timers(m, adopt)
        else:
            m.d.sync += self.success.eq(self.success | Mux(self.detect, self.credit, 0)
                                        | self.charged(adopt))
        return m

    def update_timers(self, m: Module, adopt: list[Any]) -> None:
        """Each success timer on the clock edge: loaded with L by a detection that credits
        it, else with δ by a charge, else counted down by ``tick`` while not at 0."""
        c = self.compiled
        charged = self.charged(adopt)
        for col in range(c.success_fields):
            timer = self.success_field(self.success, col)
            bit = c.success_fields - 1 - col
            with m.If(self.detect & self.credit[bit]):
                m.d.sync += timer.eq(c.timer)
            with m.Elif(charged[bit]):
                m.d.sync += timer.eq(c.charge_load)
            with m.Elif(self.tick & timer.any()):
                m.d.sync += timer.eq(timer - 1)

    def charged(self, adopt: list[Any]) -> Value:
        """The success fields a clock edge's encounter charges (those of the fields taken;
        none without the charge), a bit a field laid out as ``credit``."""
        F = self.compiled.success_fields
        if not self.compiled.charge or not F:
            return Const(0, max(F, 1))
        bits: list[list[Any]] = [[] for _ in range(F)]  # by column, 0 the most significant
        for k, taken in enumerate(adopt, start=1):
            bits[self.compiled.success_columns[k - 1]].append(taken)
        return Cat(*(balanced(operator.or_, bits[F - 1 - j]) if bits[F - 1 - j] else Const(0, 1)
                     for j in range(F)))
