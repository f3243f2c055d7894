"""The budget report: docs/formats.md's JSON, and the text and Markdown forms."""

import json

import pytest

from cellsynth.compiler import (
    CellsynthError,
    budget_json,
    budget_report,
    compare_encodings,
    compile_maze,
    parse_maze_json,
)


def test_circulatory_json_is_specs(circulatory):
    data = json.loads(budget_report(circulatory, "json"))
    assert data["maze"] == "circulatory"
    assert [{k: i[k] for k in ("node", "branches", "bits", "offset")}
            for i in data["intersections"]] == [
        {"node": 2, "branches": 7, "bits": 3, "offset": 0},
        {"node": 12, "branches": 4, "bits": 2, "offset": 3}]
    assert (data["policy_bits"], data["success_bits"], data["B"]) == (5, 2, 7)
    assert (data["loops"], data["trapped_policies"]) == (28, 0)
    assert len(data["walks"]["loops"]) == 28
    assert data["walks"]["loops"][0]["nodes"] == [2, 3, 10, 11, 12, 13, 14, 15, 1]


def three_way_maze():
    """Three 3-way intersections in series: the case where packing saves a bit."""
    nodes = [{"id": n} for n in ("s", "a", "b")]
    edges = [["s", "a"]] * 3 + [["a", "b"]] * 3 + [["b", "s"]] * 3
    return compile_maze(parse_maze_json(json.dumps(
        {"name": "three", "start": "s", "nodes": nodes, "edges": edges})))


def test_packing_saves_a_bit_for_three_three_way_intersections():
    cm = three_way_maze()
    fields, packed, onehot = compare_encodings(cm)
    assert (fields.policy_bits, packed.policy_bits, onehot.policy_bits) == (6, 5, 9)
    text = budget_report(cm)
    assert "Packing saves 1 bit: 8 instead of 9, at the cost of mixed-radix decode logic." in text
    assert cm.counts.loops == 27


def test_text_report_reads_at_a_glance(circulatory):
    lines = budget_report(circulatory).splitlines()
    assert lines[0] == "Maze 'circulatory': 24 nodes, 33 edges, start 1, targets 13"
    assert lines[2:5] == ["#  node  branches  bits  offset  unused codes  merge node",
                          "1  2            7     3       0             1  10",
                          "2  12           4     2       3             0  1"]
    assert "B             7   (the paper's Eq. 1)" in lines
    assert "loops         28  (exact: dynamic programming)" in lines


def test_markdown_report_has_tables(circulatory):
    md = budget_report(circulatory, "markdown")
    assert md.startswith("# Bit budget of maze 'circulatory'")
    assert "| 1 | 2 | 7 | 3 | 0 | 1 |" in md
    assert "| B | 7 | the paper's Eq. 1 |" in md


def test_trapped_walks_are_listed():
    cm = compile_maze(parse_maze_json(json.dumps({
        "name": "trap", "start": "s", "nodes": [{"id": "s"}, {"id": "a"}, {"id": "b"}],
        "edges": [["s", "a"], ["a", "b"], ["a", "s"], ["b", "a"], ["b", "s"]]})))
    data = budget_json(cm)
    assert data["loops"] == 2 and data["trapped_policies"] == 1
    assert data["walks"]["trapped"] == [
        {"pattern": "00", "policies": 1, "nodes": ["a", "b", "a"], "regions": [0, 1, 2]}]
    assert "00                      1  's' -> 'a' -> 'b' -> 'a'" in budget_report(cm)


def test_lower_bounds_are_said_so():
    from cellsynth.compiler import random_maze
    cm = compile_maze(random_maze(60, 30, seed=5, inner_cycles=20, window=3), max_steps=10)
    assert "LOWER BOUND: enumeration stopped after" in budget_report(cm)
    assert budget_json(cm)["counting"]["complete"] is False


def test_unknown_format(circulatory):
    with pytest.raises(CellsynthError, match=r"^Unknown format 'yaml'; expected one of text, "
                                             r"markdown, json$"):
        budget_report(circulatory, "yaml")


@pytest.mark.slow
def test_series_of_2000_intersections_reports_and_generates():
    # 2 000 two-way intersections in a row (parallel edges): 2^2000 loops, far past a float;
    # the text report shortens the count from its digits, and the cell's direction logic is
    # a balanced tree, so Amaranth does not recurse 2 000 deep.
    from cellsynth.hdl import Cell, generate_rtlil

    n = 2000
    edges = [[f"n{i}", f"n{i + 1}"] for i in range(n) for _ in range(2)] + [[f"n{n}", "n0"]]
    maze = parse_maze_json(json.dumps({"name": "series", "start": "n0",
                                       "nodes": [{"id": f"n{i}"} for i in range(n + 1)],
                                       "edges": edges}))
    cm = compile_maze(maze)
    assert cm.counts.loops == 2**2000
    text = budget_report(cm)
    assert "≈ 1.148e+602" in text and budget_report(cm, "markdown")
    assert "module \\cellsynth_cell" in generate_rtlil(Cell(cm))
