"""The ``rtl`` backend: Amaranth's own simulator running M instances of the cell.

Slow (it interprets every signal of every instance) and meant for a few cells:
it cross-checks the gate netlist and the behavioural model against the
Amaranth design itself. The protocol calls become commands executed by one
long-lived testbench, so the simulation advances only when the harness asks
for a clock edge; between commands all inputs are quiet and the idle clock
edges change nothing.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Awaitable, Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from amaranth.hdl import ClockDomain, Module
from amaranth.sim import Simulator

from cellsynth.compiler import CompiledMaze
from cellsynth.hdl import INPUTS, Cell

from .._errors import ScenarioError
from .._execution import Execution
from ..state._layout import StateLayout, States, state_dtype
from ._vcd import CellTrace

__all__ = ["RtlBackend", "rtl_backend", "MAX_RTL_CELLS"]

#: Past this many instances Amaranth's simulator is too slow to be worth it.
MAX_RTL_CELLS = 4096


def rtl_backend(*, trace: tuple[Path, Sequence[int]] | None = None):
    """A backend factory for :func:`~cellsynth.sim.simulate` with a VCD trace."""
    def factory(compiled: CompiledMaze, cells: int, *,
                execution: Execution | None = None) -> RtlBackend:
        return RtlBackend(compiled, cells, trace=trace)
    factory.name = "rtl"  # type: ignore[attr-defined]
    return factory


class RtlBackend:
    """M Amaranth cells in one simulation.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("two-path"))
    >>> rtl = RtlBackend(cm, 2)
    >>> rtl.load(StateLayout(cm).from_words(np.array([0b01, 0b10])))
    >>> rtl.encounter(np.array([1]), np.array([0]), np.array([False]))
    >>> StateLayout(cm).words(rtl.read()).tolist()
    [1, 0]
    """

    name = "rtl"

    def __init__(self, compiled: CompiledMaze, cells: int, *,
                 trace: tuple[Path, Sequence[int]] | None = None,
                 execution: Execution | None = None) -> None:
        if cells > MAX_RTL_CELLS:
            raise ScenarioError(f"The rtl backend simulates at most {MAX_RTL_CELLS} cells, "
                                f"not {cells}")
        self.compiled, self.S = compiled, compiled.success_bits
        self.layout = StateLayout(compiled)
        self.cell = [Cell(compiled, own_domain=False) for _ in range(cells)]
        top = Module()
        for i, cell in enumerate(self.cell):
            top.submodules[f"cell{i}"] = cell
        # The sync domain made explicit, so that initialization can assert its reset; one
        # for every cell, with the reset the cell's flip-flops have.
        top.domains.sync = sync = ClockDomain(
            "sync", async_reset=compiled.reset_style == "async")
        self.reset = sync.rst
        self.sim = Simulator(top)
        self.sim.add_clock(1e-6)
        self.commands: deque = deque()
        self.busy = False
        self.sim.add_testbench(self._serve, background=True)
        self.trace = None if trace is None else CellTrace(trace[0], compiled, trace[1])

    async def _serve(self, ctx) -> None:
        while True:
            if self.commands:
                await self.commands.popleft()(ctx)
                self.busy = False
            else:
                await ctx.tick()

    def _run(self, command: Callable[[object], Awaitable[None]]) -> None:
        self.commands.append(command)
        self.busy = True
        while self.busy:
            self.sim.advance()

    async def _edge(self, ctx: Any, inputs: dict[str, list[int]]) -> None:
        """Drive ``inputs`` (per cell; ``rst`` is the shared domain's reset, asserted when
        any cell asks), take one clock edge, quiet the inputs again."""
        reset = any(inputs.pop("rst", []))
        if reset:
            ctx.set(self.reset, 1)
        for name, driven in inputs.items():
            for cell, value in zip(self.cell, driven):
                ctx.set(cell.port(name), int(value))
        outputs = {n: [ctx.get(self.cell[c].port(n)) for c in self._traced()]
                   for n in ("direction", "tx_policy", "tx_success")}
        await ctx.tick()
        if self.trace is not None:
            values: dict[str, list[int]] = {
                n: [int(inputs.get(n, [0] * len(self.cell))[c]) for c in self._traced()]
                for n in INPUTS}
            values.update(outputs)
            values["rst"] = [int(reset)] * len(self._traced())
            values["policy"] = [ctx.get(self.cell[c].policy) for c in self._traced()]
            values["success"] = [ctx.get(self.cell[c].success) for c in self._traced()]
            self.trace.sample({n: np.asarray(v) for n, v in values.items()})
        for name in inputs:
            for cell in self.cell:
                ctx.set(cell.port(name), 0)
        if reset:
            ctx.set(self.reset, 0)

    def _traced(self) -> list[int]:
        return [] if self.trace is None else self.trace.cells

    # -- the backend protocol -----------------------------------------------------

    def initialize(self, states: States) -> None:
        # Through the ports, as the gate backend does (docs/cell.md, "Initialization").
        states = self.layout.coerce(states)
        n, full = len(self.cell), (1 << self.S) - 1
        policies = [self._policy(row) for row in states.fields.tolist()]
        # The detect pulse's credit: the success fields set (a timer: loaded with L).
        successes = [self._bits(row) for row in self.layout.successful(states.success).tolist()]

        async def command(ctx) -> None:
            await self._edge(ctx, {"rst": [1] * n})
            await self._edge(ctx, {"rx_valid": [1] * n, "listen": [1] * n,
                                   "rx_success": [full] * n, "rx_policy": policies})
            if self.compiled.charge:        # the programming encounter charged every bit
                for cell in self.cell:
                    ctx.set(cell.success, 0)
            await self._edge(ctx, {"detect": [1] * n, "credit": successes})
        self._run(command)

    def load(self, states: States) -> None:
        states = self.layout.coerce(states)
        # Python integers: the registers of a large maze are wider than 64 bits.
        policies = [self._policy(row) for row in states.fields.tolist()]
        successes = [self._bits(row) for row in states.success.tolist()]

        async def command(ctx) -> None:
            for cell, policy, success in zip(self.cell, policies, successes):
                ctx.set(cell.policy, policy)
                ctx.set(cell.success, success)
        self._run(command)

    def decay(self, clear: np.ndarray) -> None:
        states = self.read()
        states.success[...] &= ~np.repeat(np.asarray(clear, dtype=bool), self.layout.t, axis=1)
        self.load(states)

    def read(self) -> States:
        out: list[tuple[int, int]] = []

        async def command(ctx) -> None:
            out.extend((ctx.get(c.policy), ctx.get(c.success)) for c in self.cell)
        self._run(command)
        states = self.layout.empty(len(self.cell))
        for j, (policy, success) in enumerate(out):
            states.fields[j] = [(policy >> i.lsb) & ((1 << i.bits) - 1)
                                for i in self.compiled.intersections]
            states.success[j] = [(success >> (self.S - 1 - c)) & 1 for c in range(self.S)]
        return states

    def _policy(self, codes: list[int]) -> int:
        return sum(int(c) << i.lsb for c, i in zip(codes, self.compiled.intersections))

    def _bits(self, row: list[bool]) -> int:
        """The word of bits ``row``, column 0 the most significant."""
        return sum(int(bit) << (len(row) - 1 - c) for c, bit in enumerate(row))

    def words(self) -> np.ndarray:
        states = self.read()
        if self.layout.B > 64:
            return self.layout.planes(states)
        return self.layout.words(states, state_dtype(self.layout.B))

    def direction(self, region: np.ndarray | int) -> np.ndarray:
        regions = [int(r) for r in np.broadcast_to(region, len(self.cell)).tolist()]
        out = np.zeros(len(self.cell), dtype=np.int64)

        async def command(ctx) -> None:
            for cell, r in zip(self.cell, regions):
                ctx.set(cell.region, r)
            out[:] = [ctx.get(cell.direction) for cell in self.cell]
            for cell in self.cell:
                ctx.set(cell.region, 0)
        self._run(command)
        return out

    def detect(self, credit: np.ndarray, sets: np.ndarray) -> None:
        words = [self._bits(row) for row in np.asarray(sets, dtype=bool).tolist()]
        masks = [words[int(r)] for r in np.asarray(credit).tolist()]

        async def command(ctx) -> None:
            await self._edge(ctx, {"detect": [int(m != 0) for m in masks], "credit": masks})
        self._run(command)

    def encounter(self, a: np.ndarray, b: np.ndarray, listen_a: np.ndarray) -> None:
        async def command(ctx) -> None:
            tx = [(ctx.get(c.tx.policy), ctx.get(c.tx.success)) for c in self.cell]
            n = len(self.cell)
            inputs = {k: [0] * n for k in ("rx_valid", "rx_policy", "rx_success", "listen")}
            for x, y, listen in zip(a.tolist(), b.tolist(), np.asarray(listen_a).tolist()):
                for me, other, hears in ((x, y, listen), (y, x, not listen)):
                    inputs["rx_valid"][me] = 1
                    inputs["rx_policy"][me], inputs["rx_success"][me] = tx[other]
                    inputs["listen"][me] = int(hears)
            await self._edge(ctx, inputs)
        self._run(command)

    def tick(self) -> None:
        if not self.compiled.timer:
            return

        async def command(ctx) -> None:
            await self._edge(ctx, {"tick": [1] * len(self.cell)})
        self._run(command)

    def home(self, cells: np.ndarray, codes: np.ndarray) -> None:
        if not self.compiled.rerandomize:
            return
        at, rand = [0] * len(self.cell), [0] * len(self.cell)
        for c, row in zip(np.asarray(cells).tolist(), np.asarray(codes).tolist()):
            at[c], rand[c] = 1, self._policy(row)

        async def command(ctx) -> None:
            await self._edge(ctx, {"home": at, "rand_policy": rand})
        self._run(command)

    def close(self) -> None:
        if self.trace is not None:
            self.trace.close()
