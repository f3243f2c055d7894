"""The gate backend's per-step plans against the whole netlist, evaluated plainly.

A plan is the netlist partially evaluated with the inputs its step does not drive held at
their values (sim/engine/backends/gate/_plans.py), and where a step's inputs are the same
for every cell, specialized further (a direction query with one region, a detection edge
whose credit sets leave some success columns out). Here every gate of the netlist is
evaluated in numpy, one gate at a time over lane words of random values, and each plan,
run by the compiled kernel on the same lanes, must give the same outputs and the same
next states, lane for lane.
"""

import numpy as np
import pytest

from cellsynth.compiler import compile_maze, load_maze, vascular_tree
from cellsynth.sim.engine._internal import evaluate
from cellsynth.sim.engine.backends.gate import STEP_INPUTS, Faults, Wiring, wiring_for

_ONES = np.uint64(0xFFFF_FFFF_FFFF_FFFF)
_WORDS = 4


def _gate(kind, x):
    """The gate ``kind`` over lane words, as its name says (MUX: s ? b : a)."""
    if kind == "NOT":
        return ~x[0]
    if kind == "MUX":
        a, b, s = x
        return (a & ~s) | (b & s)
    p, q = x
    return {"AND": p & q, "NAND": ~(p & q), "OR": p | q, "NOR": ~(p | q), "XOR": p ^ q,
            "XNOR": ~(p ^ q), "ANDNOT": p & ~q, "ORNOT": p | ~q}[kind]


def _reference(netlist, nets):
    """Every gate in order, then every flip-flop's next state: (nets, next Q rows)."""
    nets = nets.copy()
    for gate in netlist.gates:
        nets[gate.output] = _gate(gate.kind, [nets[i] for i in gate.inputs])
    return nets, np.array([nets[f.d] for f in netlist.flops])


def _lanes(netlist, held, rng):
    """Random lanes on every net but the constants (row 0 zeros, row 1 ones) and the held
    inputs (net -> 0 or 1)."""
    nets = rng.integers(0, 2**64, size=(netlist.nets, _WORDS), dtype=np.uint64)
    nets[0], nets[1] = 0, _ONES
    for net, value in held.items():
        nets[net] = _ONES if value else 0
    return nets


def _run(plan, nets):
    out = nets.copy()
    no_faults = Faults(np.zeros(0, dtype=np.int64), np.zeros((0, _WORDS), dtype=np.uint64),
                       np.zeros((0, _WORDS), dtype=np.uint64))
    evaluate(out, plan, no_faults, _WORDS)
    return out


def _held(netlist, driven, rst=0, **fixed):
    """The inputs a step holds: every one but ``driven`` (and the clock) at 0, ``rst`` at
    ``rst``, and the bits of ``fixed`` (name -> {bit: value})."""
    held = {net: (rst if name == "rst" else 0) for name, nets in netlist.inputs.items()
            if name not in driven and name != "clk" for net in nets}
    for name, bits in fixed.items():
        held.update({netlist.inputs[name][j]: v for j, v in bits.items()})
    return held


MAZES = {
    "two-path": lambda: load_maze("two-path"),
    "circulatory": lambda: load_maze("circulatory"),
    "vascular": lambda: load_maze("vascular"),
    "tree-93": lambda: vascular_tree(4, (3, 3, 3, 2), targets=("C1201",)),
}


@pytest.fixture(scope="module", params=list(MAZES))
def wiring(request):
    return wiring_for(compile_maze(MAZES[request.param]()), None, (), packed=False)


def test_each_step_plan_is_the_netlist_with_its_other_inputs_held(wiring):
    netlist, rng = wiring.netlist, np.random.default_rng(1)
    steps = {"direction": ("region",), "detect": ("detect", "credit"),
             "encounter": ("rx_valid", "rx_policy", "rx_success", "listen"), "reset": ()}
    for step, driven in steps.items():
        held = _held(netlist, driven, rst=1 if step == "reset" else 0)
        nets = _lanes(netlist, held, rng)
        expected, next_q = _reference(netlist, nets)
        got = _run(wiring.plans[step], nets)
        if step == "direction":
            direction = expected[list(netlist.outputs["direction"])]
            assert (got[wiring.direction_nets] == direction).all()
        else:
            assert (got[[f.q for f in netlist.flops]] == next_q).all(), step


def test_a_query_with_one_region_is_the_direction_output_for_that_region(wiring):
    netlist, rng = wiring.netlist, np.random.default_rng(2)
    width = len(netlist.inputs["region"])
    for region in range(min(1 << width, 64)):
        fixed = wiring.query(region)
        if fixed is None:
            pytest.skip("the netlist is too large for a plan a region")
        plan, port = fixed
        held = _held(netlist, (), region={j: (region >> j) & 1 for j in range(width)})
        nets = _lanes(netlist, held, rng)
        expected, _ = _reference(netlist, nets)
        direction = expected[list(netlist.outputs["direction"])]
        assert (_run(plan, nets)[port] == direction).all(), region


def test_a_detection_edge_holds_the_columns_no_credit_set_has(wiring):
    netlist, rng = wiring.netlist, np.random.default_rng(3)
    credit = netlist.inputs["credit"]                  # bit j is success column S − 1 − j
    S = len(credit)
    for _ in range(8):
        credited = rng.random(S) < 0.5
        held = _held(netlist, ("detect", "credit"),
                     credit={j: 0 for j in range(S) if not credited[S - 1 - j]})
        nets = _lanes(netlist, held, rng)
        _, next_q = _reference(netlist, nets)
        got = _run(wiring.detect(credited), nets)
        assert (got[[f.q for f in netlist.flops]] == next_q).all()


def _on_rows(packed, netlist, nets, step, rng):
    """The lanes of the nets that outlive a plan (the constants, the state's flip-flops, the
    step's inputs) on the rows a packed wiring gives them; every other row random."""
    rows = rng.integers(0, 2**64, size=(packed.rows, _WORDS), dtype=np.uint64)
    rows[0], rows[1] = 0, _ONES
    rows[packed.state_nets] = nets[list(netlist.registers["success"] +
                                        netlist.registers["policy"])]
    for name in STEP_INPUTS[step]:
        rows[packed.wires[name]] = nets[list(netlist.inputs[name])]
    return rows


def _next_state(netlist, next_q):
    """The flip-flops' next states (in the netlist's order) in the state word's order."""
    order = {f.q: j for j, f in enumerate(netlist.flops)}
    return next_q[[order[q] for q in netlist.registers["success"] + netlist.registers["policy"]]]


def test_packed_plans_compute_the_same_on_fewer_rows(wiring):
    # Every plan of a packed wiring, its nets on shared rows, against the whole netlist:
    # the direction output, and the next state of every flip-flop.
    netlist, rng = wiring.netlist, np.random.default_rng(4)
    packed = Wiring.of(netlist, packed=True)
    assert packed.rows < netlist.nets
    S = len(netlist.inputs["credit"])
    credited = rng.random(S) < 0.5
    plans = {step: packed.plans[step] for step in ("direction", "detect", "encounter", "reset")}
    plans["credited"] = packed.detect(credited)
    for step, plan in plans.items():
        fixed = {"credit": {j: 0 for j in range(S) if not credited[S - 1 - j]}}
        driven = STEP_INPUTS["detect" if step == "credited" else step]
        held = _held(netlist, driven, rst=1 if step == "reset" else 0,
                     **(fixed if step == "credited" else {}))
        nets = _lanes(netlist, held, rng)
        expected, next_q = _reference(netlist, nets)
        got = _run(plan, _on_rows(packed, netlist, nets, "detect" if step == "credited"
                                  else step, rng))
        if step == "direction":
            direction = expected[list(netlist.outputs["direction"])]
            assert (got[packed.direction_nets] == direction).all()
        else:
            assert (got[packed.state_nets] == _next_state(netlist, next_q)).all(), step
    region = 1
    query = packed.query(region)
    if query is not None:
        held = _held(netlist, (), region={j: (region >> j) & 1
                                          for j in range(len(netlist.inputs["region"]))})
        nets = _lanes(netlist, held, rng)
        expected, _ = _reference(netlist, nets)
        plan, port = query
        assert (_run(plan, _on_rows(packed, netlist, nets, "reset", rng))[port]
                == expected[list(netlist.outputs["direction"])]).all()


def test_every_simplification_is_the_gate_on_every_assignment():
    # Inputs a constant, a net or a net's complement (nets 5 and 6); a simplified value,
    # where there is one, must be the gate's output for all four values of the two nets.
    from itertools import product

    from cellsynth.sim.engine.backends.gate._plans import _simplified

    values = [(0, False), (1, False), (5, False), (5, True), (6, False), (6, True)]
    one = np.array([_ONES])

    def lanes(v, x):
        word = one if v[0] == 1 else (one * 0 if v[0] == 0 else (one if x[v[0]] else one * 0))
        return ~word if v[1] else word

    arity = {"NOT": 1, "MUX": 3}
    simplified = 0
    for kind in ("NOT", "AND", "NAND", "OR", "NOR", "XOR", "XNOR", "ANDNOT", "ORNOT", "MUX"):
        for ins in product(values, repeat=arity.get(kind, 2)):
            out = _simplified(kind, ins)
            if out is None:
                continue
            simplified += 1
            for bits in product((0, 1), repeat=2):
                x = {5: bits[0], 6: bits[1]}
                assert (_gate(kind, [lanes(v, x) for v in ins]) == lanes(out, x)).all(), \
                    (kind, ins, out)
    assert simplified > 100
