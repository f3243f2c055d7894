"""The switching activity of a gate-level run: the compiled count against a plain numpy
one, the counts against what the protocol says they must be, and the SAIF."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from cellsynth.compiler import compile_maze, load_maze
from cellsynth.hdl import synthesized_netlist
from cellsynth.sim import (
    Activity,
    GateBackend,
    ModelBackend,
    Params,
    ScenarioError,
    StateLayout,
    gate_backend,
    saif,
    simulate,
)
from cellsynth.sim.engine.backends.gate._activity import Stages, transaction
from cellsynth.sim.engine.backends.gate._wiring import Wiring

_NONE = np.zeros(0, dtype=np.int64)


def _settled(lanes: np.ndarray, netlist) -> np.ndarray:
    """Every gate of ``netlist`` in order over ``lanes`` (N, W) bool: the reference."""
    ops = {"NOT": lambda a, b, s: ~a, "AND": lambda a, b, s: a & b,
           "NAND": lambda a, b, s: ~(a & b), "OR": lambda a, b, s: a | b,
           "NOR": lambda a, b, s: ~(a | b), "XOR": lambda a, b, s: a ^ b,
           "XNOR": lambda a, b, s: ~(a ^ b), "ANDNOT": lambda a, b, s: a & ~b,
           "ORNOT": lambda a, b, s: a | ~b, "MUX": lambda a, b, s: np.where(s, b, a)}
    for g in netlist.gates:
        ins = [lanes[i] for i in g.inputs] + [lanes[0]] * (3 - len(g.inputs))
        lanes[g.output] = ops[g.kind](*ins)
    return lanes


def _reference(state, nets, netlist, stages, mask):
    """The transaction of docs/cell.md, "Activity and power", cell by cell in numpy bools,
    from the rest of the flip-flops ``state``: the toggles per net and the new state."""

    def bits(a: np.ndarray) -> np.ndarray:
        return np.unpackbits(a.view(np.uint8), axis=1, bitorder="little").astype(bool)

    q = [f.q for f in netlist.flops]
    nets_b, keep = bits(nets), bits(mask[None, :])[0]
    before = np.zeros((netlist.nets, len(keep)), dtype=bool)
    before[1] = True
    before[q] = bits(state)
    _settled(before, netlist)                       # the rest: every input at 0
    counts = np.zeros(netlist.nets, dtype=np.int64)
    after = before.copy()
    inputs = [*stages.driven, *stages.fixed]
    if inputs:
        after[stages.driven] = nets_b[stages.driven]
        for r, v in zip(stages.fixed, stages.values, strict=True):
            after[r] = v != 0
        _settled(after, netlist)
        counts += stages.weight * ((before ^ after) & keep).sum(axis=1)
        before = after.copy()
    if stages.edge:
        after[q] = nets_b[q]
        _settled(after, netlist)
        counts += ((before ^ after) & keep).sum(axis=1)
        before = after.copy()
    if stages.release and inputs:
        after[inputs] = False
        _settled(after, netlist)
        counts += ((before ^ after) & keep).sum(axis=1)
    packed = np.packbits(after[q], axis=1, bitorder="little").view(np.uint64)
    return counts, packed


@pytest.mark.parametrize("maze", ["two-path", "circulatory"])
@pytest.mark.parametrize("shape", ["edge", "query", "fixed", "write"])
def test_transaction_equals_a_plain_numpy_count(maze, shape):
    netlist = synthesized_netlist(compile_maze(load_maze(maze))).clocked()
    plan = Wiring.of(netlist).plans["all"]
    assert plan.q.tolist() == [f.q for f in netlist.flops]
    rng = np.random.default_rng(7)
    W = 70                                  # past the kernel's block of words, and odd
    state = rng.integers(0, 2 ** 63, (len(netlist.flops), W), dtype=np.uint64)
    nets = rng.integers(0, 2 ** 63, (netlist.nets, W), dtype=np.uint64)
    mask = rng.integers(0, 2 ** 63, W, dtype=np.uint64)
    region = np.array(netlist.inputs["region"], dtype=np.int64)
    driven = np.array(netlist.inputs["rx_policy"] + netlist.inputs["listen"], dtype=np.int64)
    empty = np.zeros(0, dtype=np.uint64)
    stages = {"edge": Stages(driven, _NONE, empty, True, True, 1),
              "query": Stages(region, _NONE, empty, False, False, 2),
              "fixed": Stages(_NONE, region, np.array([2 ** 64 - 1, 0][:len(region)],
                                                       dtype=np.uint64), False, False, 2),
              "write": Stages(_NONE, _NONE, empty, True, True, 1)}[shape]
    want, want_state = _reference(state, nets, netlist, stages, mask)
    for parts in (1, 3):
        got = np.zeros((parts, netlist.nets), dtype=np.int64)
        lanes = state.copy()
        transaction(lanes, nets, plan, stages, mask, got, parts)
        assert got.sum(axis=0).tolist() == want.tolist()
        assert np.array_equal(lanes, want_state if stages.edge else state)


class _States:
    """A model backend that keeps the state words after every call (the reference for
    the flip-flops' toggles)."""

    def __init__(self, compiled, cells, **_):
        self.model = ModelBackend(compiled, cells)
        self.kept: list[np.ndarray] = []
        self.name = "model"

    def __getattr__(self, name):
        method = getattr(self.model, name)

        def call(*args):
            out = method(*args)
            if name not in ("read", "words", "direction", "close"):
                self.kept.append(self.model.words().copy())
            return out
        return call


def _run(maze: str, **params):
    compiled = compile_maze(load_maze(maze))
    p = Params(cells=params.pop("cells", 300), loops=params.pop("loops", 4), seed=3, **params)
    activity = Activity()
    history = simulate(compiled, p, gate_backend(), activity=activity)
    return compiled, p, activity, history


@pytest.mark.parametrize("maze, params", [
    ("circulatory", {}), ("two-path", {"p_decay": 0.3, "p_flip": 0.05, "p_lost": 0.1}),
    ("four-path", {"rho": 2.0}), ("circulatory", {"scheduler": "sequential"})])
def test_counts_follow_the_protocol(maze, params):
    compiled, p, activity, history = _run(maze, **params)
    assert history.same(simulate(compiled, p, GateBackend))      # the history is the run's
    n = activity.netlist

    def toggles(name: str) -> list[int]:
        return [int(activity.toggles[x]) for x in n.names[name]]

    # A pulse rises and falls: each detection, each listening, each meeting twice.
    assert toggles("detect") == [2 * activity.detections]
    # (at most every cell meets in each of ⌈ρ⌉ rounds; sequential pairs: ρn/2 + 1 a loop)
    met = 2 * (activity.cell_loops * math.ceil(p.rho) + 2 * p.loops)
    assert 0 < toggles("rx_valid")[0] <= met
    assert toggles("listen")[0] % 2 == 0 and toggles("rx_valid")[0] % 2 == 0
    # Every alive cell saw every edge of the loops it was alive in.
    edges = activity.edges
    assert activity.cell_loops == int(history.alive[:-1].sum())
    assert activity.cycles <= activity.cell_loops * edges
    # A cell's region bits rise and fall at each query where they are 1.
    assert sum(toggles("region")) >= 2 * activity.queries // len(n.names["region"])


def test_flip_flops_toggle_as_the_state_changes():
    # The state words after every step of the same run on the model: a flip-flop's
    # toggles are the alive cells whose bit changed from one step to the next.
    compiled, p, activity, _ = _run("two-path", p_decay=0.3, p_flip=0.05)
    recorder: list[_States] = []

    def factory(compiled, cells, **kw):
        recorder.append(_States(compiled, cells))
        return recorder[0]
    simulate(compiled, p, factory, walks="paths")
    words = np.array(recorder[0].kept)                 # (steps, M), from initialization on
    changed = words[1:] ^ words[:-1]
    layout = StateLayout(compiled)
    for j, net in enumerate(activity.netlist.registers["success"]
                            + activity.netlist.registers["policy"]):
        want = int(((changed >> j) & 1).sum())         # (no cell is lost in this run)
        assert int(activity.toggles[net]) == want, (j, layout.B)


def test_time_at_one_is_the_state_at_each_loop_end():
    # A flip-flop is 1 for a loop's clock cycles in the cells whose state bit is 1 at the
    # loop's end (the history's record); the constant 1 for every cycle.
    compiled, p, activity, history = _run("two-path", p_decay=0.3, p_flip=0.05)
    per_loop = activity.edges // p.loops
    assert activity.edges == per_loop * p.loops and per_loop > 0
    assert activity.cycles == per_loop * int(history.alive[1:].sum())
    counts = history.counts[1:]                       # (loops, 2^B), after each loop
    words = np.arange(counts.shape[1])
    for j, net in enumerate(activity.netlist.registers["success"]
                            + activity.netlist.registers["policy"]):
        ones = int(counts[:, (words >> j) & 1 == 1].sum())
        assert int(activity.high[net]) == per_loop * ones, j
    assert int(activity.high[1]) == activity.cycles


def test_saif_carries_every_count():
    _, _, activity, _ = _run("circulatory")
    text = saif(activity, activity.netlist.names, 2.5)
    assert text.count("(") == text.count(")")
    counts = [int(tc) for tc in re.findall(r"\(TC (\d+)\)", text)]
    listed = [net for nets in activity.netlist.names.values() for net in nets]
    assert counts == [int(activity.toggles[net]) for net in listed]
    duration = int(re.search(r"\(DURATION (\d+)\)", text).group(1))
    assert duration == activity.cycles * 2500
    for t0, t1 in re.findall(r"\(T0 (\d+)\) \(T1 (\d+)\)", text):
        assert int(t0) + int(t1) == duration


def test_activity_needs_the_gate_backend_and_walks_by_path():
    compiled = compile_maze(load_maze("two-path"))
    with pytest.raises(ScenarioError, match="gate backend"):
        simulate(compiled, Params(cells=10, loops=1), ModelBackend, activity=Activity())
    with pytest.raises(ScenarioError, match="loop physics"):
        simulate(compiled, Params(cells=10, loops=1, physics="transit"), gate_backend(),
                 activity=Activity())


def test_a_counted_run_is_estimated_with_a_row_a_net():
    # The counted run's backend keeps every net (about 7.5 B + 10 of them): the estimate
    # bounds them by 8 B + 16 rows a cell, above a plain run's.
    from cellsynth.sim.engine import estimate
    compiled = compile_maze(load_maze("vascular"))
    p = Params(cells=10**6, loops=2)
    plain = estimate(compiled, p, "gate", compiled.detection_slots(p.credit), "paths")
    counted = estimate(compiled, p, "gate", compiled.detection_slots(p.credit), "paths",
                       activity=True)
    nets = synthesized_netlist(compiled).nets
    assert counted.per_cell - plain.per_cell >= (nets - 2.5 * compiled.B - 8) / 8


def test_a_maze_whose_walks_are_not_listed_is_refused_with_why():
    cm = compile_maze(load_maze("vascular"), max_listed=10)
    with pytest.raises(ScenarioError, match=r"^Counting activity walks cells by path \(each "
                       r"asked only where its walk decides\), and maze 'vascular' has more "
                       r"walks than the 10 its compilation listed$"):
        simulate(cm, Params(cells=10, loops=1), gate_backend(), activity=Activity())
