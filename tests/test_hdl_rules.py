# amaranth: UnusedElaboratable=no
"""The encounter rules in hardware: each variant's truth table, its proof and its cost."""

import itertools

import pytest
from test_hdl_cell import field_mask, quiet, simulate

from cellsynth.compiler import compile_maze, load_maze
from cellsynth.hdl import Cell, build_cell, make_cell, policy_layout, port_widths


@pytest.fixture(scope="module")
def circulatory():
    return compile_maze(load_maze("circulatory"))


def test_keep_never_lets_a_successful_cell_listen(circulatory):
    cm = circulatory.with_rule("keep")
    own, rx = 0, (1 << cm.policy_bits) - 1
    steps, expected = [], []
    for k in (1, 2):
        bit = 1 << (cm.I - k)
        for mine, told, listen, valid in itertools.product((0, 1), repeat=4):
            steps.append({**quiet(cm), "policy": own, "success": bit * mine, "rx_policy": rx,
                          "rx_success": bit * told, "listen": listen, "rx_valid": valid})
            adopt = valid and told and not mine           # the coin plays no part
            expected.append((field_mask(cm, k) if adopt else own, bit * mine))
    got = [(policy, success) for _, policy, success in simulate(Cell(cm), steps)]
    assert got == expected


def test_whole_copies_the_whole_policy_on_one_success_bit(circulatory):
    cm = circulatory.with_rule("whole")
    full = (1 << cm.policy_bits) - 1
    steps, expected = [], []
    for mine, told, listen in itertools.product((0, 1), repeat=3):
        steps.append({**quiet(cm), "policy": 0, "success": mine, "rx_policy": full,
                      "rx_success": told, "listen": listen, "rx_valid": 1})
        expected.append((full if told and (not mine or listen) else 0, mine))
    # A detection with any credit sets the one bit.
    for credit, detect in itertools.product((0, 1), (0, 1)):
        steps.append({**quiet(cm), "policy": 0, "success": 0, "detect": detect,
                      "credit": credit})
        expected.append((0, int(bool(detect and credit))))
    got = [(policy, success) for _, policy, success in simulate(Cell(cm), steps)]
    assert got == expected


def test_whole_ports_and_layout(circulatory):
    cm = circulatory.with_rule("whole")
    widths = port_widths(cm)
    assert widths["success"] == widths["credit"] == widths["rx_success"] == 1
    assert len(Cell(cm).success) == 1 and len(make_cell(cm, "packed").success) == 1
    assert policy_layout(cm).splitlines()[-1].split() == ["success", "[0]", "all"]


@pytest.mark.parametrize("rule", ["paper", "keep", "whole"])
def test_every_rule_synthesizes_to_exactly_b_flip_flops_and_is_proved(circulatory, rule):
    cm = circulatory.with_rule(rule)
    synthesis = build_cell(cm, cmos=False)
    stats = synthesis.report()
    assert synthesis.equivalence == "proved"
    assert stats["flip_flops"] == cm.B


@pytest.mark.slow
def test_keep_drops_the_coin_and_whole_the_per_field_bits(circulatory):
    # Dropping the listen term and the second success bit can only remove logic.
    cost = {rule: build_cell(circulatory.with_rule(rule), cmos=False).report()["transistors"]
            for rule in ("paper", "keep", "whole")}
    assert cost["keep"] < cost["paper"] and cost["whole"] < cost["paper"]


@pytest.mark.parametrize("rule", ["paper", "keep", "whole"])
def test_the_charge_sets_the_bit_of_every_field_taken(circulatory, rule):
    # Field k taken (the rule's condition on the bits from before the edge) sets success
    # bit k; a detection on the same edge still ORs its credit in; nothing else changes.
    cm = circulatory.with_rule(rule).with_charge()
    listens = rule != "keep"
    full, S = (1 << cm.policy_bits) - 1, cm.success_bits
    steps, expected = [], []
    for mine, told, listen, detect in itertools.product(range(1 << S), range(1 << S),
                                                        (0, 1), (0, 1)):
        steps.append({**quiet(cm), "policy": 0, "success": mine, "rx_policy": full,
                      "rx_success": told, "listen": listen, "rx_valid": 1,
                      "detect": detect, "credit": 1})
        policy, charged = 0, 0
        for k in range(1, cm.I + 1):
            bit = 1 << (S - 1 - cm.success_columns[k - 1])
            if told & bit and (not mine & bit or (listens and listen)):
                policy |= field_mask(cm, k)
                charged |= bit
        expected.append((policy, mine | charged | (1 if detect else 0)))
    got = [(policy, success) for _, policy, success in simulate(Cell(cm), steps)]
    assert got == expected


def test_a_charged_cell_is_b_flip_flops_and_proved(circulatory):
    cm = circulatory.with_charge()
    synthesis = build_cell(cm, cmos=False)
    assert synthesis.equivalence == "proved"
    assert synthesis.report()["flip_flops"] == cm.B == 7
