"""Encounter rules in the compiled maze: the success register, B and the budget report."""

import json

import pytest

from cellsynth.compiler import (
    RULES,
    MazeError,
    budget_json,
    budget_report,
    check_rule,
    compile_maze,
    load_maze,
)


@pytest.fixture(scope="module")
def circulatory():
    return compile_maze(load_maze("circulatory"))


def test_the_paper_rule_is_the_default(circulatory):
    assert circulatory.rule == "paper" and tuple(RULES) == ("paper", "keep", "whole", "teach")


@pytest.mark.parametrize("rule, B, success, columns", [
    ("paper", 7, 2, (0, 1)), ("keep", 7, 2, (0, 1)), ("whole", 6, 1, (0, 0)),
    ("teach", 6, 1, (0, 0))])
def test_success_register_and_bit_budget_per_rule(circulatory, rule, B, success, columns):
    cm = circulatory.with_rule(rule)
    assert (cm.B, cm.success_bits, cm.success_columns) == (B, success, columns)
    assert cm.policy_bits == circulatory.policy_bits == 5
    assert cm.successful_listen == (rule != "keep")


def test_the_whole_rules_cost_one_success_bit_on_any_maze():
    cm = compile_maze(load_maze("vascular"), rule="whole")
    assert cm.I == 29 and cm.B == cm.policy_bits + 1


def test_with_rule_keeps_everything_else(circulatory):
    other = circulatory.with_rule("keep")
    assert other.loops == circulatory.loops and other.intersections == circulatory.intersections
    assert other != circulatory and other.with_rule("paper") == circulatory
    assert hash(other) != hash(circulatory)     # the synthesis cache keys on the maze


def test_unknown_rules_are_refused_in_one_line(circulatory):
    message = "Encounter rule 'voter' is not one of paper, keep, whole, teach"
    for call in (lambda: check_rule("voter"), lambda: circulatory.with_rule("voter"),
                 lambda: compile_maze(load_maze("two-path"), rule="voter")):
        with pytest.raises(MazeError) as error:
            call()
        assert str(error.value) == message


def test_budget_reports_the_rule(circulatory):
    data = budget_json(circulatory.with_rule("whole"))
    assert (data["rule"], data["success_bits"], data["B"]) == ("whole", 1, 6)
    assert json.loads(json.dumps(budget_json(circulatory)))["rule"] == "paper"
    text = budget_report(circulatory.with_rule("whole"))
    assert "one for the whole cell (rule whole)" in text
    assert "I, one per intersection" in budget_report(circulatory)
