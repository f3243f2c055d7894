# amaranth: UnusedElaboratable=no
"""The cell in Amaranth's simulator: every port, against docs/cell.md written out by hand."""

import itertools
import pydoc
import re

import pytest
from amaranth.lib.wiring import Out
from amaranth.sim import Simulator

from cellsynth.compiler import CellsynthError, compile_maze, load_maze
from cellsynth.hdl import (
    ENCODINGS,
    PORTS,
    Cell,
    OneHotCell,
    PackedCell,
    cell_signature,
    make_cell,
    policy_layout,
)

MAZES = ["two-path", "four-path", "circulatory"]


def signal(cell, name):
    """A port by its flat name (docs/cell.md), or a register."""
    return cell.port(name) if name in PORTS else getattr(cell, name)


def simulate(cell, steps):
    """Run ``steps`` (each: registers to write, inputs to drive) one clock edge apiece.

    Returns, per step, the combinational ``direction``/``tx_*`` seen before the edge and
    the registers after it.
    """
    results = []

    async def bench(ctx):
        for step in steps:
            for name, value in step.items():
                ctx.set(signal(cell, name), value)
            before = {n: ctx.get(signal(cell, n)) for n in ("direction", "tx_policy",
                                                              "tx_success")}
            await ctx.tick()
            results.append((before, ctx.get(cell.policy), ctx.get(cell.success)))

    sim = Simulator(cell)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
    return results


def quiet(cm):
    return {"detect": 0, "credit": 0, "rx_valid": 0, "listen": 0, "rx_policy": 0,
            "rx_success": 0, "region": 0}


def field_mask(cm, k):
    i = cm.intersections[k - 1]
    return ((1 << i.bits) - 1) << i.lsb


def sbit(cm, k):
    return 1 << (cm.I - k)


@pytest.mark.parametrize("maze", MAZES)
def test_encounter_truth_table_per_field(maze):
    """Per field: own/partner success (4 cases) x listen x rx_valid, one field at a time."""
    cm = compile_maze(load_maze(maze))
    cell = Cell(cm)
    own_policy, rx_policy = 0, (1 << cm.policy_bits) - 1   # every field differs
    steps, expected = [], []
    for k in range(1, cm.I + 1):
        for mine, told, listen, valid in itertools.product((0, 1), repeat=4):
            success = sbit(cm, k) if mine else 0
            partner = sbit(cm, k) if told else 0
            steps.append({**quiet(cm), "policy": own_policy, "success": success,
                          "rx_policy": rx_policy, "rx_success": partner, "listen": listen,
                          "rx_valid": valid})
            adopt = valid and told and (not mine or listen)
            expected.append(((own_policy | field_mask(cm, k)) if adopt else own_policy, success))
    for (_, policy, success), (want_policy, want_success) in zip(simulate(cell, steps),
                                                                      expected):
        assert (policy, success) == (want_policy, want_success)


@pytest.mark.parametrize("maze", MAZES)
def test_all_fields_update_at_once_and_success_is_untouched(maze):
    cm = compile_maze(load_maze(maze))
    full = (1 << cm.I) - 1
    steps = [{**quiet(cm), "policy": 0, "success": 0, "rx_policy": (1 << cm.policy_bits) - 1,
              "rx_success": full, "rx_valid": 1}]
    [(_, policy, success)] = simulate(Cell(cm), steps)
    assert policy == (1 << cm.policy_bits) - 1 and success == 0


@pytest.mark.parametrize("maze", MAZES)
def test_detect_sets_the_credited_bits_in_every_region(maze):
    # docs/cell.md: on an edge with detect set, success |= credit; region plays no part.
    cm = compile_maze(load_maze(maze))
    regions = range(0, 1 << cm.region_bits)   # includes region 0 and values past I
    steps = [{**quiet(cm), "policy": 0, "success": s, "region": r, "detect": d, "credit": c}
             for r in regions for d in (0, 1) for c in range(1 << cm.I)
             for s in (0, 1 << (cm.I - 1))]
    results = simulate(Cell(cm), steps)
    for step, (_, policy, success) in zip(steps, results):
        assert policy == 0
        assert success == step["success"] | (step["credit"] if step["detect"] else 0)


@pytest.mark.parametrize("maze", MAZES)
def test_detect_and_encounter_on_one_edge_do_not_interfere(maze):
    cm = compile_maze(load_maze(maze))
    # Own bit 1 clear before the edge: the partner's field 1 is adopted although the
    # same edge's detection sets own bit 1.
    steps = [{**quiet(cm), "policy": 0, "success": 0, "region": 1, "detect": 1,
              "credit": sbit(cm, 1), "rx_valid": 1, "rx_policy": (1 << cm.policy_bits) - 1,
              "rx_success": sbit(cm, 1)}]
    [(_, policy, success)] = simulate(Cell(cm), steps)
    assert policy == field_mask(cm, 1) and success == sbit(cm, 1)


@pytest.mark.parametrize("maze", MAZES)
def test_direction_for_every_region_and_every_field_value(maze):
    cm = compile_maze(load_maze(maze))
    steps, expected = [], []
    for policy in range(1 << cm.policy_bits):   # includes field values >= P_i
        fields = cm.fields(policy)
        for r in range(1 << cm.region_bits):
            steps.append({**quiet(cm), "policy": policy, "success": 0, "region": r})
            expected.append(fields[r - 1] if 1 <= r <= cm.I else 0)
    results = simulate(Cell(cm), steps)
    for step, (before, _, _), want in zip(steps, results, expected):
        assert before["direction"] == want
        assert before["tx_policy"] == step["policy"]


def test_field_values_beyond_p_are_held_and_sent():
    cm = compile_maze(load_maze("circulatory"))
    word = cm.policy_word((7, 0))   # 7 is not a branch of node 2 (P = 7)
    steps = [{**quiet(cm), "policy": word, "success": 0b11, "region": 1}]
    [(before, policy, success)] = simulate(Cell(cm), steps)
    assert before["direction"] == 7 and before["tx_policy"] == word
    assert before["tx_success"] == 0b11 and policy == word and success == 0b11


def test_ports_follow_spec_section_4(circulatory):
    cell = Cell(circulatory)
    widths = {name: len(signal(cell, name)) for name in (
        "region", "direction", "detect", "rx_valid", "rx_policy", "rx_success", "listen",
        "tx_policy", "tx_success", "policy", "success")}
    assert widths == {"region": 2, "direction": 3, "detect": 1, "rx_valid": 1, "rx_policy": 5,
                      "rx_success": 2, "listen": 1, "tx_policy": 5, "tx_success": 2,
                      "policy": 5, "success": 2}
    flows = {name: member.flow for name, member in cell.signature.members.items()}
    assert [n for n, f in flows.items() if f == Out] == ["direction", "tx"]
    assert [n for n, (_, f) in cell.ports().items() if f == "out"] == ["direction", "tx_policy",
                                                                       "tx_success"]


def test_docstring_shows_the_layout(circulatory):
    cell = Cell(circulatory)
    assert "Register layout for maze 'circulatory'" in cell.__doc__
    assert "policy    [2:5]  1             2     7" in cell.__doc__
    assert policy_layout(circulatory).splitlines()[3] == "success   [1]    1             2     7"


@pytest.mark.parametrize("encoding", ["packed", "one-hot"])
def test_other_encodings_follow_the_same_rule(encoding):
    """Packed and one-hot cells: direction and the encounter rule in their own words."""
    cm = compile_maze(load_maze("circulatory"))
    cell = make_cell(cm, encoding)
    encode = _encoder(cm, encoding)
    own, other = encode((6, 1)), encode((2, 3))
    steps = [{**quiet(cm), "policy": own, "success": 0b00, "region": 1},
             {**quiet(cm), "policy": own, "success": 0b00, "region": 2},
             {**quiet(cm), "policy": own, "success": 0b10, "rx_valid": 1, "rx_policy": other,
              "rx_success": 0b11}]
    results = simulate(cell, steps)
    assert [r[0]["direction"] for r in results[:2]] == [6, 1]
    assert results[2][1] == encode((6, 3))   # field 2 adopted, field 1 kept (own bit set)


def _encoder(cm, encoding):
    ps = [i.P for i in cm.intersections]
    if encoding == "packed":
        return lambda fields: fields[0] * ps[1] + fields[1]
    return lambda fields: (1 << (fields[0] + ps[1])) | (1 << fields[1])


def test_encoding_classes():
    assert ENCODINGS == {"fields": Cell, "packed": PackedCell, "one-hot": OneHotCell}
    with pytest.raises(CellsynthError, match=r"^Unknown encoding 'gray'; expected one of "
                                             r"fields, packed, one-hot$"):
        make_cell(compile_maze(load_maze("two-path")), "gray")


def test_help_lists_every_port_with_its_width_and_meaning(circulatory):
    text = pydoc.render_doc(Cell, renderer=pydoc.plaintext)
    for member in cell_signature(circulatory).members:
        assert re.search(rf"^[ |]*{member} : (In|Out)\(", text, re.M), member
    for name in PORTS:   # the flat names, as generated files spell them
        flow, meaning = PORTS[name]
        assert flow in ("in", "out") and meaning
