"""Loading mazes from files: JSON, GraphML, GML, bundled names, and broken files."""

import networkx as nx
import pytest

from cellsynth.compiler import MazeError, bundled_mazes, compile_maze, load_maze


def test_bundled_names():
    assert bundled_mazes() == ("circulatory", "four-path", "two-path", "vascular")


def test_bundled_mazes_follow_spec_section_7():
    circ = load_maze("circulatory")
    assert circ.start == 1 and circ.nodes == tuple(range(1, 25)) and circ.targets == (13,)
    assert circ.branches_of(2) == tuple(range(3, 10))
    assert circ.branches_of(12) == (13, 16, 19, 22)
    assert all(circ.branches_of(k) == (10,) for k in range(3, 10))
    assert [circ.branches_of(k) for k in (15, 18, 21, 24)] == [(1,)] * 4
    four = load_maze("four-path")
    assert four.branches_of("hub") == ("A", "T", "J", "C")
    assert four.p_lost[four.index("J")] == 0.5 and four.targets == ("T",)
    two = load_maze("two-path")
    assert two.branches_of("hub") == ("L", "R") and two.targets == ("L",)


def test_json_file_errors_are_prefixed_with_the_path(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"start": 1}')
    with pytest.raises(MazeError, match=r"bad\.json: Field 'nodes' is missing$"):
        load_maze(path)


def test_unknown_name():
    with pytest.raises(MazeError, match=r"^No maze file or bundled maze named 'nowhere' "
                       r"\(bundled: circulatory, four-path, two-path, vascular\)$"):
        load_maze("nowhere")


def test_unknown_suffix(tmp_path):
    path = tmp_path / "maze.txt"
    path.write_text("{}")
    with pytest.raises(MazeError, match=r"unknown maze format '\.txt'; use \.json, "
                                        r"\.graphml or \.gml$"):
        load_maze(path)


def test_binary_file(tmp_path):
    path = tmp_path / "maze.json"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(MazeError, match=r"not UTF-8 text \(byte 0\)$"):
        load_maze(path)


def _two_path_graph():
    g = nx.MultiDiGraph(start="hub", name="two", targets="L")
    g.add_nodes_from(["hub", "L", "R"])
    g.nodes["R"]["p_lost"] = 0.25
    g.add_edges_from([("hub", "L"), ("hub", "R"), ("L", "hub"), ("R", "hub")])
    return g


def test_graphml_round_trip(tmp_path):
    path = tmp_path / "two.graphml"
    nx.write_graphml(_two_path_graph(), path)
    maze = load_maze(path)
    assert maze.name == "two" and maze.start == "hub" and maze.targets == ("L",)
    assert maze.branches_of("hub") == ("L", "R")
    assert maze.p_lost == (0.0, 0.0, 0.25)
    assert compile_maze(maze).B == 2


def test_gml_with_codes_and_integer_ids(tmp_path):
    g = nx.MultiDiGraph(start=0)
    g.add_nodes_from([0, 1, 2])
    g.add_edge(0, 1, code=1)
    g.add_edge(0, 2, code=0)
    g.add_edges_from([(1, 0), (2, 0)])
    path = tmp_path / "m.gml"
    nx.write_gml(g, path)
    maze = load_maze(path)
    assert maze.branches_of(maze.start) == tuple(maze.nodes[i] for i in (2, 1))


def test_undirected_graphml_is_rejected(tmp_path):
    path = tmp_path / "u.graphml"
    nx.write_graphml(nx.Graph([("a", "b")]), path)
    with pytest.raises(MazeError, match=r"u\.graphml: the graph is undirected; a maze is a "
                                        r"directed graph$"):
        load_maze(path)


def test_a_graph_nested_in_a_node_is_refused_not_dropped(tmp_path):
    path = tmp_path / "nested.graphml"
    path.write_text(
        '<?xml version="1.0"?><graphml xmlns="http://graphml.graphdrawing.org/xmlns">'
        '<graph id="G" edgedefault="directed"><node id="s"/>'
        '<node id="a"><graph id="in" edgedefault="directed"><node id="a1"/></graph></node>'
        '<node id="b"/><edge source="s" target="a"/><edge source="s" target="b"/>'
        '<edge source="a" target="s"/><edge source="b" target="s"/></graph></graphml>')
    with pytest.raises(MazeError, match=r"nested\.graphml: Node 'a' holds a nested graph; a "
                                        r"maze is one flat graph"):
        load_maze(path)


def test_graphml_without_start(tmp_path):
    g = _two_path_graph()
    del g.graph["start"]
    path = tmp_path / "nostart.graphml"
    nx.write_graphml(g, path)
    with pytest.raises(MazeError, match=r"Field 'start' is missing"):
        load_maze(path)


@pytest.mark.parametrize("suffix, text", [
    (".graphml", "<graphml><graph"),
    (".graphml", ""),
    (".gml", "graph [ node [ id 0 ] edge [ source 0 target 9 ] ]"),
    (".gml", "this is not gml"),
])
def test_broken_networkx_files(tmp_path, suffix, text):
    path = tmp_path / f"broken{suffix}"
    path.write_text(text)
    with pytest.raises(MazeError, match=rf"broken\{suffix}: not a readable {suffix[1:].upper()} "
                                        rf"file: .+"):
        load_maze(path)


_TRANSIT = ('{{"start": 0, "nodes": [{{"id": 0}}, {{"id": 1{dwell}}}, {{"id": 2}}], '
            '"edges": [[0, 1], {{"from": 0, "to": 2, "length": {length}}}, [1, 0], [2, 0]]}}')


def test_edge_lengths_and_dwell_chances_are_read_and_written_back():
    from cellsynth.compiler import dump_maze_json, parse_maze_json

    maze = parse_maze_json(_TRANSIT.format(dwell=', "p_dwell": 0.25', length=3))
    assert maze.lengths == ((1, 3), (1,), (1,)) and maze.p_dwell == (None, 0.25, None)
    assert maze.shortest_loop() == 2
    assert parse_maze_json(dump_maze_json(maze)) == maze


@pytest.mark.parametrize("dwell, length, words", [
    ("", "0", "has length 0, which is not a whole number of steps from 1 to 2147483647"),
    ("", "100000000000000000000", "has length 100000000000000000000"),
    ("", "-2", "has length -2"),
    ("", "2.5", "has length 2.5"),
    ("", "true", "has length True"),
    ("", '"3"', "has length '3'"),
    (', "p_dwell": 1.0', "1", "has p_dwell 1.0, which is not a number in [0, 1)"),
    (', "p_dwell": -0.1', "1", "has p_dwell -0.1"),
])
def test_bad_lengths_and_dwell_chances_name_the_edge_or_node(dwell, length, words):
    from cellsynth.compiler import parse_maze_json

    with pytest.raises(MazeError) as error:
        parse_maze_json(_TRANSIT.format(dwell=dwell, length=length))
    assert words in str(error.value)


def test_graphml_carries_lengths_and_dwell(tmp_path):
    graph = nx.MultiDiGraph(start="a")
    graph.add_node("a")
    graph.add_node("b", p_dwell=0.5)
    graph.add_edge("a", "b", length=4)
    graph.add_edge("a", "a")
    graph.add_edge("b", "a")
    path = tmp_path / "m.graphml"
    nx.write_graphml(graph, path)
    maze = load_maze(path)
    assert maze.lengths[0] == (4, 1) and maze.p_dwell[1] == 0.5
