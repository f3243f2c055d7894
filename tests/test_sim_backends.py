"""Golden histories across backends: gate, rtl and model agree to the bit for a seed."""

import gc
import json
import weakref

import numba
import numpy as np
import pytest
from vcd.reader import TokenKind, tokenize

from cellsynth.compiler import compile_maze, load_maze, random_maze
from cellsynth.hdl import build_cell, parse_netlist
from cellsynth.sim import (
    BACKENDS,
    GateBackend,
    ModelBackend,
    Params,
    RtlBackend,
    StateLayout,
    StuckAt,
    gate_backend,
    rtl_backend,
    simulate,
)
from cellsynth.sim.engine import Execution
from cellsynth.sim.engine.state._lanes import unpack

MAZES = ["two-path", "four-path", "circulatory"]

# Flips, decay, loss, both schedulers, a moving target, zero initial success bits.
PARAMS = [
    Params(cells=130, loops=6, seed=3),
    Params(cells=97, loops=6, seed=5, p_flip=0.05, p_decay=0.3, p_lost=0.1, rho=2.5),
    Params(cells=64, loops=5, seed=8, scheduler="sequential", rho=3.0, init_success="zero"),
    Params(cells=80, loops=8, seed=9, p_flip=0.02, p_decay=0.6, rho=0.7,
           schedule=((1, ()), (4, ()))),   # targets filled per maze below
]


def params_for(cm, p):
    if p.schedule:   # a target that moves from the maze's default to its last node
        return p.with_(schedule=((1, cm.maze.targets), (4, (cm.maze.nodes[-1],))))
    return p


@pytest.fixture(scope="module", params=MAZES)
def maze(request):
    return compile_maze(load_maze(request.param))


@pytest.mark.parametrize("index", range(len(PARAMS)))
def test_gate_equals_model(maze, index):
    p = params_for(maze, PARAMS[index])
    assert simulate(maze, p, GateBackend).same(simulate(maze, p, ModelBackend))


@pytest.mark.parametrize("index", range(len(PARAMS)))
def test_rtl_equals_model_at_small_m(maze, index):
    p = params_for(maze, PARAMS[index]).with_(cells=24, loops=4)
    assert simulate(maze, p, RtlBackend).same(simulate(maze, p, ModelBackend))


def test_gate_equals_model_across_lane_words(circulatory):
    # 1000 cells: 16 words of 64 lanes, the last one partly filled.
    p = Params(cells=1000, loops=10, p_flip=0.01, p_decay=0.5, p_lost=0.02)
    assert simulate(circulatory, p, GateBackend).same(simulate(circulatory, p))


@pytest.mark.parametrize("cells", [64, 129, 131])
def test_an_encounter_of_everyone_but_one_is_the_models(circulatory, cells):
    # Every cell but one at most meeting is the gate backend's own path (rx_valid set for
    # all but the one left out, found from the pairs); each cell's state after it, over
    # many random states, pairings and listeners, is the model's.
    rng = np.random.default_rng(cells)
    layout = StateLayout(circulatory)
    gate, model = GateBackend(circulatory, cells), ModelBackend(circulatory, cells)
    for _ in range(20):
        states = layout.empty(cells)
        states.fields[:] = rng.integers(0, layout.radix, (cells, layout.I))
        states.success[:] = rng.random(states.success.shape) < 0.5
        order = rng.permutation(cells)
        a, b, listen = order[0:cells - 1:2], order[1:cells:2], rng.random(cells // 2) < 0.5
        for cell in (gate, model):
            cell.load(states)
            cell.encounter(a, b, listen)
        assert np.array_equal(gate.words(), model.words())
        met = np.zeros(cells, dtype=bool)
        met[a] = met[b] = True
        assert np.array_equal(unpack(gate.nets[gate.wires["rx_valid"]], cells)[0], met)


@pytest.mark.parametrize("threads", [1, pytest.param(2, marks=pytest.mark.threads)])
def test_gate_equals_model_past_one_block_on_any_threads(circulatory, threads):
    # 20 000 cells: 313 words, past one block of 256, so each step's compiled call takes
    # its kernels' threaded paths (and, on two threads, the exchange's shares), not the
    # one-block ones; with odd cells, one left out of every matching.
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"the machine runs at most {numba.config.NUMBA_NUM_THREADS} threads")
    execution = Execution(threads=threads, cells_per_thread=1)
    for cells in (20_000, 20_001):
        p = Params(cells=cells, loops=4)
        assert simulate(circulatory, p, GateBackend, execution=execution).same(
            simulate(circulatory, p, execution=execution))


def test_backends_are_registered():
    assert set(BACKENDS) >= {"model", "gate", "rtl"}


COMPLEMENT = {"$_AND_": "$_NAND_", "$_NAND_": "$_AND_", "$_OR_": "$_NOR_", "$_NOR_": "$_OR_",
              "$_XOR_": "$_XNOR_", "$_XNOR_": "$_XOR_", "$_ANDNOT_": "$_ORNOT_",
              "$_ORNOT_": "$_ANDNOT_"}


def test_every_complemented_gate_changes_the_history(circulatory):
    # Invert one gate's output (AND -> NAND, A & ~B -> ~A | B with pins swapped, ...).
    # Targets in both regions and bit flips exercise every field: each of the circulatory
    # cell's two-input gates must then show in the history.
    synthesis = build_cell(circulatory)
    p = Params(cells=300, loops=6, p_flip=0.02, p_decay=0.5, schedule=((1, (3, 13)),))
    reference = simulate(circulatory, p)
    cells = json.loads(synthesis.netlist_json)["modules"]["cellsynth_cell"]["cells"]
    mutated = 0
    for name, cell in cells.items():
        if cell["type"] not in COMPLEMENT:
            continue
        data = json.loads(synthesis.netlist_json)
        target = data["modules"]["cellsynth_cell"]["cells"][name]
        target["type"] = COMPLEMENT[cell["type"]]
        if cell["type"] in ("$_ANDNOT_", "$_ORNOT_"):
            target["connections"]["A"], target["connections"]["B"] = (
                target["connections"]["B"], target["connections"]["A"])
        broken = gate_backend(parse_netlist(json.dumps(data)))
        assert not simulate(circulatory, p, broken).same(reference), name
        mutated += 1
    assert mutated >= 20


def test_stuck_at_faults(circulatory):
    netlist = build_cell(circulatory).netlist
    p = Params(cells=200, loops=4)
    none = gate_backend(netlist, faults=[StuckAt(netlist.net("policy", 0), 1,
                                                 np.zeros(200, bool))])
    assert simulate(circulatory, p, none).same(simulate(circulatory, p))
    # Field 2's low bit stuck at 1 in every cell: field 2 is odd in every state recorded.
    every = gate_backend(netlist, faults=[StuckAt(netlist.net("policy", 0), 1,
                                                  np.ones(200, bool))])
    counts = simulate(circulatory, p, every).policy_counts()
    assert counts[:, 0::2].sum() == 0
    # A success flop stuck at 0 in half the cells: those never tell anyone.
    half = np.arange(200) < 100
    mute = gate_backend(netlist, faults=[StuckAt(netlist.net("success", 0), 0, half)])
    assert not simulate(circulatory, p, mute).same(simulate(circulatory, p))


def test_vcd_traces_of_gate_and_rtl_are_identical(tmp_path, circulatory):
    p = Params(cells=20, loops=3, p_flip=0.05)
    gate_file, rtl_file = tmp_path / "gate.vcd", tmp_path / "rtl.vcd"
    simulate(circulatory, p, gate_backend(trace=(gate_file, [0, 17])))
    simulate(circulatory, p, rtl_backend(trace=(rtl_file, [0, 17])))
    assert gate_file.read_text() == rtl_file.read_text()
    with open(gate_file, "rb") as f:
        tokens = list(tokenize(f))
    scopes = {t.scope.ident for t in tokens if t.kind is TokenKind.SCOPE}
    names = {t.var.reference for t in tokens if t.kind is TokenKind.VAR}
    assert scopes == {"ensemble", "cell0", "cell17"}
    assert {"clk", "rst", "region", "detect", "direction", "rx_policy", "policy",
            "success"} <= names
    changes = [t for t in tokens if t.kind is TokenKind.CHANGE_TIME]
    assert len(changes) > 10


@pytest.mark.parametrize("seed", range(3))
def test_backends_agree_on_random_mazes_with_trapped_policies(seed):
    # Three intersections (region 3 is a valid region), an inner cycle (trapped policies),
    # a target in the middle of the maze, flips and decay.
    cm = compile_maze(random_maze(14, 3, seed=seed, inner_cycles=1, max_branches=3))
    assert cm.I == 3 and cm.counts.trapped_policies > 0
    p = Params(cells=150, loops=6, p_flip=0.03, p_decay=0.5,
               schedule=((1, (cm.maze.nodes[5],)),))
    assert simulate(cm, p, GateBackend).same(simulate(cm, p))
    small = p.with_(cells=20)
    assert simulate(cm, small, RtlBackend).same(simulate(cm, small))


@pytest.mark.parametrize("backend", [GateBackend, RtlBackend])
def test_initialization_through_the_ports_reaches_any_state_twice(backend, circulatory):
    # docs/cell.md, "Initialization": reset, a programming encounter and a detect pulse.
    # Programming a second state over a first one needs the reset to clear the success
    # bits (nothing else can), and invalid field codes (7 of field 1) load too.
    layout = StateLayout(circulatory)
    first = np.array([0b1111111, 0b0000011, 0b1110101])
    second = np.array([0b0000000, 0b1101110, 0b0110001])
    cells = backend(circulatory, 3)
    cells.initialize(layout.from_words(first))
    assert layout.words(cells.read()).tolist() == first.tolist()
    cells.initialize(layout.from_words(second))
    assert layout.words(cells.read()).tolist() == second.tolist()


@pytest.mark.slow
def test_gate_equals_model_past_the_word_width():
    # 70 intersections: success bits and tx ports wider than a 64-bit word, so the gate
    # backend packs credit rows column by column, starts and loads cells from limbs, gathers
    # partners' tx words 64 rows at a time and reads states through rows (the paths that
    # small mazes never take); cells lost and pairs that do not meet leave rx_valid 0.
    maze = random_maze(260, 70, seed=3, inner_cycles=1, max_branches=3)
    cm = compile_maze(maze)
    assert cm.success_bits > 64 and cm.B > 128
    p = Params(cells=200, loops=3, p_decay=0.5, p_flip=0.01, p_lost=0.05, rho=0.7,
               schedule=((1, (maze.nodes[5],)),))
    assert simulate(cm, p, GateBackend).same(simulate(cm, p, ModelBackend))


def test_a_run_keeps_no_backend_alive():
    # A backend's rows are bytes per cell; nothing (a cache, a closure) may hold them past
    # the run, or a second large run in one process would need twice the memory.
    made = []

    def factory(compiled, cells, *, execution=None):
        backend = GateBackend(compiled, cells)
        made.append(weakref.ref(backend))
        return backend
    factory.name = "gate"
    simulate(compile_maze(load_maze("circulatory")), Params(cells=500, loops=3), factory)
    gc.collect()
    assert made and made[0]() is None
