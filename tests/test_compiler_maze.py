"""docs/mazes.md rejections: each one pinned to its message."""

import json

import pytest

from cellsynth.compiler import MazeError, parse_maze_json


def maze_text(**overrides):
    data = {"name": "m", "start": "s",
            "nodes": [{"id": "s"}, {"id": "a"}, {"id": "b"}],
            "edges": [["s", "a"], ["s", "b"], ["a", "s"], ["b", "s"]]}
    data.update(overrides)
    return json.dumps(data)


def rejects(message, **overrides):
    with pytest.raises(MazeError) as info:
        parse_maze_json(maze_text(**overrides))
    assert str(info.value) == message


def test_valid_maze_is_accepted():
    maze = parse_maze_json(maze_text())
    assert maze.nodes == ("s", "a", "b")
    assert maze.branches_of("s") == ("a", "b")


def test_duplicate_node():
    rejects("Node 'a' is listed more than once",
            nodes=[{"id": "s"}, {"id": "a"}, {"id": "a"}, {"id": "b"}])


def test_integer_and_string_ids_are_kept_and_must_read_apart():
    maze = parse_maze_json(maze_text(
        start=1, nodes=[{"id": 1}, {"id": "a"}, {"id": "b"}],
        edges=[[1, "a"], [1, "b"], ["a", 1], ["b", 1]]))
    assert maze.nodes == (1, "a", "b")
    # 1 and "1" would be two nodes to the maze and one to every report and --targets.
    rejects("Nodes 1 and '1' read alike as text; give them distinct names",
            start=1, nodes=[{"id": 1}, {"id": "1"}, {"id": "b"}],
            edges=[[1, "1"], [1, "b"], ["1", 1], ["b", 1]])


def test_edge_with_unknown_node():
    rejects("Edge #2 ('a' -> 'x') names unknown node 'x'",
            edges=[["s", "a"], ["s", "b"], ["a", "x"], ["b", "s"]])


def test_start_missing():
    data = json.loads(maze_text())
    del data["start"]
    with pytest.raises(MazeError, match=r"^Field 'start' is missing: a maze needs a start node$"):
        parse_maze_json(json.dumps(data))


def test_start_unknown():
    rejects("Start node 'q' is not a node of the maze", start="q")


def test_node_without_out_edge():
    rejects("Node 'b' has no out-edge: a cell there could never move on",
            edges=[["s", "a"], ["s", "b"], ["a", "s"]])


def test_node_unreachable_from_start():
    rejects("Node 'c' cannot be reached from start node 's'",
            nodes=[{"id": "s"}, {"id": "a"}, {"id": "b"}, {"id": "c"}],
            edges=[["s", "a"], ["s", "b"], ["a", "s"], ["b", "s"], ["c", "s"]])


def test_start_unreachable_from_node():
    rejects("Start node 's' cannot be reached from node 'b': a cell there could never "
            "come back", edges=[["s", "a"], ["s", "b"], ["a", "s"], ["b", "b"]])


@pytest.mark.parametrize("p", [-0.1, 1.5, "0.5", None, True, float("nan")])
def test_p_lost_not_in_unit_interval(p):
    # NaN is not strict JSON, but Python's json reads it; it must be refused too.
    nodes = [{"id": "s"}, {"id": "a", "p_lost": p}, {"id": "b"}]
    rejects(f"Node 'a' has p_lost {p!r}, which is not a number in [0, 1]", nodes=nodes)


def test_codes_not_zero_to_p_minus_one():
    rejects("Node 's' has branch codes [0, 2]; they must be exactly 0..1",
            edges=[{"from": "s", "to": "a", "code": 0}, {"from": "s", "to": "b", "code": 2},
                   ["a", "s"], ["b", "s"]])


def test_codes_repeated():
    rejects("Node 's' has branch codes [1, 1]; they must be exactly 0..1",
            edges=[{"from": "s", "to": "a", "code": 1}, {"from": "s", "to": "b", "code": 1},
                   ["a", "s"], ["b", "s"]])


def test_codes_on_some_edges_only():
    rejects("Node 's' gives a code on some of its out-edges but not on all of them",
            edges=[{"from": "s", "to": "a", "code": 1}, ["s", "b"], ["a", "s"], ["b", "s"]])


def test_codes_reorder_branches():
    maze = parse_maze_json(maze_text(
        edges=[{"from": "s", "to": "a", "code": 1}, {"from": "s", "to": "b", "code": 0},
               ["a", "s"], ["b", "s"]]))
    assert maze.branches_of("s") == ("b", "a")


def test_no_intersection():
    rejects("Maze 'm' has no intersection (no node with two or more out-edges): there is "
            "nothing to learn", nodes=[{"id": "s"}, {"id": "a"}], edges=[["s", "a"], ["a", "s"]])


def test_parallel_edges_are_distinct_branches():
    maze = parse_maze_json(maze_text(nodes=[{"id": "s"}, {"id": "a"}],
                                     edges=[["s", "a"], ["s", "a"], ["a", "s"]]))
    assert maze.branches_of("s") == ("a", "a")


def test_unknown_target():
    rejects("Target 'z' is not a node of the maze", targets=["z"])


def test_bad_json_names_line_and_column():
    with pytest.raises(MazeError) as info:
        parse_maze_json('{\n  "start": "s",\n  "nodes": [,]\n}')
    assert str(info.value) == "Not valid JSON at line 3, column 13: Expecting value"


@pytest.mark.parametrize("text, message", [
    ("", "Not valid JSON at line 1, column 1: Expecting value"),
    ("[]", "A maze must be a JSON object, not list"),
    ('{"start": "s", "edges": []}', "Field 'nodes' is missing"),
    ('{"start": "s", "nodes": {}, "edges": []}', "Field 'nodes' must be a list, not dict"),
    ('{"start": "s", "nodes": [], "edges": []}',
     "Field 'nodes' is empty: a maze needs at least one node"),
    ('{"start": "s", "nodes": ["s"], "edges": []}',
     "Node #0 must be an object with an 'id', not 's'"),
    ('{"start": "s", "nodes": [{}], "edges": []}', "Node #0 has no 'id'"),
    ('{"start": "s", "nodes": [{"id": [1]}], "edges": []}',
     "Node #0 has id [1], which is neither a string nor an integer"),
    ('{"start": true, "nodes": [{"id": 1}], "edges": []}',
     "Start node True is not a node of the maze"),
    ('{"start": 1, "nodes": [{"id": 1, "colour": 2}], "edges": []}',
     "Unknown field 'colour' in node 1; expected one of id, label, p_dwell, p_lost"),
    ('{"start": 1, "nodes": [{"id": 1}], "edges": [[1]]}', "Edge #0 must be [from, to], not [1]"),
    ('{"start": 1, "nodes": [{"id": 1}], "edges": [{"from": 1}]}', "Edge #0 has no 'to'"),
    ('{"start": 1, "nodes": [{"id": 1}], "edges": [{"from": 1, "to": 1, "code": "0"}]}',
     "Edge #0 has code '0', which is not an integer"),
    ('{"start": 1, "nodes": [{"id": 1}], "edges": [7]}',
     "Edge #0 must be [from, to] or an object, not 7"),
    ('{"start": 1, "nodes": [{"id": 1}], "edges": [], "target": [1]}',
     "Unknown field 'target' in maze; expected one of description, edges, name, nodes, "
     "start, targets"),
    ('{"name": 3, "start": 1, "nodes": [{"id": 1}], "edges": []}',
     "Field 'name' must be a non-empty string, not 3"),
    ('{"start": 1, "nodes": [{"id": 1}], "edges": [], "targets": 1}',
     "Field 'targets' must be a list of node ids, not 1"),
    ("[" * 100000, "Not valid JSON: nested too deeply"),
])
def test_malformed_json(text, message):
    with pytest.raises(MazeError) as info:
        parse_maze_json(text)
    assert str(info.value) == message


def test_huge_integer_ids_are_kept():
    big = 10**40
    maze = parse_maze_json(maze_text(start=big, nodes=[{"id": big}, {"id": "a"}, {"id": "b"}],
                                     edges=[[big, "a"], [big, "b"], ["a", big], ["b", big]]))
    assert maze.start == big
