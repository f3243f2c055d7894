"""The synthetic cell as an Amaranth component (SPEC §4).

:class:`Cell` is generated from a :class:`~cellsynth.compiler.CompiledMaze`.
Its only state is B flip-flops: ``policy`` (Σ w_i bits, intersection 1 in the
most significant bits) and ``success`` (I bits, intersection 1 first, so in the
most significant bit). Everything else is combinational:

- ``direction`` is field k of ``policy`` while ``region`` = k (0 in region 0);
- on a clock edge with ``detect`` set, success bit ``region`` is set;
- on a clock edge with ``rx_valid`` set, each field k is replaced by the
  partner's field k when the partner's success bit k is set and (our own bit k
  is clear or ``listen`` is set). Success bits are never changed by an
  encounter, and the encounter reads the success bits from before the edge, so
  a detection and an encounter on the same edge do not interfere.

Initial states, decay and bit flips are physics: simulators write the
``policy`` and ``success`` registers directly.
"""

from __future__ import annotations

import functools
import operator

from amaranth.hdl import Const, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from cellsynth.compiler import CompiledMaze

__all__ = ["Cell", "policy_layout", "cell_signature"]


def cell_signature(compiled: CompiledMaze, policy_bits: int | None = None) -> wiring.Signature:
    """The ports of SPEC §4 for ``compiled``; ``policy_bits`` overrides the policy width
    (for the alternative encodings)."""
    pw = compiled.policy_bits if policy_bits is None else policy_bits
    return wiring.Signature({
        "region": In(compiled.region_bits),
        "direction": Out(compiled.direction_bits),
        "detect": In(1),
        "rx_valid": In(1),
        "rx_policy": In(pw),
        "rx_success": In(compiled.I),
        "listen": In(1),
        "tx_policy": Out(pw),
        "tx_success": Out(compiled.I),
    })


def policy_layout(compiled: CompiledMaze) -> str:
    """The layout of the policy and success registers, as a small table.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> print(policy_layout(compile_maze(load_maze("circulatory"))))
    register  bits     intersection  node  branches
    policy    [2:5]    1             2     7
    policy    [0:2]    2             12    4
    success   [1]      1             2     7
    success   [0]      2             12    4
    """
    rows = [("register", "bits", "intersection", "node", "branches")]
    for i in compiled.intersections:
        rows.append(("policy", f"[{i.lsb}:{i.lsb + i.bits}]", str(i.number), repr(i.node),
                     str(i.P)))
    for i in compiled.intersections:
        rows.append(("success", f"[{compiled.I - i.number}]", str(i.number), repr(i.node),
                     str(i.P)))
    widths = [max(len(r[c]) for r in rows) for c in range(5)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


class Cell(wiring.Component):
    """One synthetic cell for a compiled maze, in the paper's field encoding.

    Parameters
    ----------
    compiled : CompiledMaze
        The maze the cell is built for.

    Attributes
    ----------
    policy : Signal
        The policy register, Σ w_i bits.
    success : Signal
        The success register, I bits.

    The instance's ``__doc__`` ends with the register layout of its maze.

    Examples
    --------
    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cell = Cell(compile_maze(load_maze("circulatory")))
    >>> len(cell.policy), len(cell.success), len(cell.region), len(cell.direction)
    (5, 2, 2, 3)
    """

    #: Name of the encoding, as ``cellsynth compile --encoding`` spells it.
    encoding = "fields"

    def __init__(self, compiled: CompiledMaze) -> None:
        self.compiled = compiled
        width = self.policy_width(compiled)
        super().__init__(cell_signature(compiled, width))
        self.policy = Signal(width, name="policy")
        self.success = Signal(compiled.I, name="success")
        self.__doc__ = (f"{type(self).__doc__}\n    Register layout for maze "
                        f"{compiled.maze.name!r}::\n\n" +
                        "\n".join("        " + line for line in self.layout().splitlines()))

    @staticmethod
    def policy_width(compiled: CompiledMaze) -> int:
        """Width of the policy register in this encoding."""
        return compiled.policy_bits

    def layout(self) -> str:
        """The register layout of this cell, for its docstring and reports."""
        return policy_layout(self.compiled)

    def field(self, word: Signal, k: int):
        """Field k (1-based) of a policy-word signal."""
        inter = self.compiled.intersections[k - 1]
        return word[inter.lsb:inter.lsb + inter.bits]

    def decode(self, word: Signal, k: int):
        """The branch code field k of ``word`` selects (as ``direction`` shows it)."""
        return self.field(word, k)

    def update_policy(self, m: Module, adopt: list) -> None:
        """On the clock edge, take the partner's field k wherever ``adopt[k - 1]`` holds."""
        for k, condition in enumerate(adopt, start=1):
            with m.If(condition):
                m.d.sync += self.field(self.policy, k).eq(self.field(self.rx_policy, k))

    def success_bit(self, word: Signal, k: int):
        """Success bit k (1-based) of a success-word signal."""
        return word[self.compiled.I - k]

    def elaborate(self, platform: object) -> Module:
        m = Module()
        m.d.comb += [self.tx_policy.eq(self.policy), self.tx_success.eq(self.success)]
        # direction: an OR of masked fields rather than a Switch, which would become an
        # overlapping casez in Verilog; each region value selects at most one field.
        here = [self.region == Const(k, len(self.region)) for k in range(self.compiled.I + 1)]
        selected = [Mux(here[k], self.decode(self.policy, k), 0)
                    for k in range(1, self.compiled.I + 1)]
        m.d.comb += self.direction.eq(functools.reduce(operator.or_, selected))
        adopt = []
        for k in range(1, self.compiled.I + 1):
            with m.If(self.detect & here[k]):
                m.d.sync += self.success_bit(self.success, k).eq(1)
            told = self.success_bit(self.rx_success, k)
            mine = self.success_bit(self.success, k)
            adopt.append(self.rx_valid & told & (~mine | self.listen))
        self.update_policy(m, adopt)
        return m
