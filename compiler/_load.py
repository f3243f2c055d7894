"""Reading mazes: the native JSON format, GraphML and GML, and the bundled mazes.

Every loader turns its file into :class:`RawNode` and :class:`RawEdge` records
and hands them to :func:`build_maze`, so each format is held to the same rules.
Errors from a file are prefixed with the file's name.

JSON keys accepted (anything else is rejected, to catch typos such as
``"target"``): top level ``name``, ``description``, ``start``, ``nodes``,
``edges``, ``targets``; a node ``id``, ``p_lost``, ``p_dwell``, ``label``; an edge
object ``from``, ``to``, ``code``, ``length``. GraphML and GML carry ``start``,
``name`` and ``targets`` (comma-separated) as graph attributes, ``p_lost``,
``p_dwell`` and ``label`` as node attributes and ``code`` and ``length`` as edge
attributes; there, where every value may be text, a number written as text is read
as a number.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

from ._bundled import bundled_mazes, bundled_text
from ._errors import MazeError
from ._files import InputFileError, check_input, read_input
from ._maze import Maze, RawEdge, RawNode, build_maze
from ._networkx import nx
from ._text import did_you_mean

__all__ = ["load_maze", "parse_maze_json", "dump_maze_json"]

_TOP_KEYS = {"name", "description", "start", "nodes", "edges", "targets"}
_NODE_KEYS = {"id", "p_lost", "p_dwell", "label"}
_EDGE_KEYS = {"from", "to", "code", "length"}


def load_maze(source: str | os.PathLike[str]) -> Maze:
    """Load a maze from a file (``.json``, ``.graphml``, ``.gml``) or by bundled name.

    A name of a bundled maze wins unless a file of that name exists.

    >>> load_maze("circulatory").nodes[:3]
    (1, 2, 3)
    """
    path = Path(source)
    if not path.exists() and str(source) in bundled_mazes():
        return parse_maze_json(bundled_text(str(source)), str(source))
    if not path.exists():
        known = ", ".join(bundled_mazes())
        raise MazeError(f"No maze file or bundled maze named {str(source)!r}"
                        f"{did_you_mean(source, bundled_mazes())} (bundled: {known})")
    suffix = path.suffix.lower()
    try:
        check_input(path, "maze")
        if suffix == ".json":
            text = read_input(path, "maze")
    except InputFileError as error:
        raise MazeError(str(error)) from None
    try:
        if suffix == ".json":
            return parse_maze_json(text, path.stem)
        if suffix in (".graphml", ".gml"):
            return _load_networkx(path, suffix)
    except MazeError as error:
        raise MazeError(f"{path}: {error}") from None
    raise MazeError(f"{path}: unknown maze format {suffix!r}; use .json, .graphml or .gml")


def parse_maze_json(text: str, default_name: str = "maze") -> Maze:
    """Parse and validate a maze in cellsynth's JSON format.

    >>> maze = parse_maze_json('{"start": 0, "nodes": [{"id": 0}, {"id": 1}, {"id": 2}],'
    ...                        ' "edges": [[0, 1], [0, 2], [1, 0], [2, 0]]}', "tiny")
    >>> maze.name, maze.branches_of(0)
    ('tiny', (1, 2))
    >>> parse_maze_json('{"start": 0,\\n "nodes": [}')
    Traceback (most recent call last):
    ...
    cellsynth.compiler._errors.MazeError: Not valid JSON at line 2, column 12: Expecting value
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise MazeError(f"Not valid JSON at line {error.lineno}, column {error.colno}: "
                        f"{error.msg}") from None
    except RecursionError:
        raise MazeError("Not valid JSON: nested too deeply") from None
    except ValueError as error:  # e.g. an integer of more digits than Python will convert
        raise MazeError(f"Not valid JSON: {error}") from None
    if not isinstance(data, dict):
        raise MazeError(f"A maze must be a JSON object, not {type(data).__name__}")
    _reject_unknown(data, _TOP_KEYS, "maze")
    nodes = [_json_node(i, raw) for i, raw in enumerate(_json_list(data, "nodes"))]
    edges = [_json_edge(i, raw) for i, raw in enumerate(_json_list(data, "edges"))]
    targets = data.get("targets", [])
    if not isinstance(targets, list):
        raise MazeError(f"Field 'targets' must be a list of node ids, not {targets!r}")
    return build_maze(data.get("name", default_name), data.get("start"), nodes, edges, targets)


def dump_maze_json(maze: Maze) -> str:
    """The maze in cellsynth's JSON format (what :func:`parse_maze_json` reads back).

    >>> maze = load_maze("two-path")
    >>> parse_maze_json(dump_maze_json(maze)) == maze
    True
    """
    nodes = []
    labels = maze.labels or [None] * len(maze.nodes)
    for node, p, dwell, label in zip(maze.nodes, maze.p_lost, maze.p_dwell, labels):
        entry: dict[str, Any] = {"id": node}
        if p:
            entry["p_lost"] = p
        if dwell is not None:
            entry["p_dwell"] = dwell
        if label is not None:
            entry["label"] = label
        nodes.append(entry)
    edges: list[Any] = []
    for u, succ, lengths in zip(maze.nodes, maze.branches, maze.lengths):
        edges += [[u, v] if steps == 1 else {"from": u, "to": v, "length": steps}
                  for v, steps in zip(succ, lengths)]
    data = {"name": maze.name, "start": maze.start, "nodes": nodes, "edges": edges,
            "targets": list(maze.targets)}
    return json.dumps(data, indent=1)


def _reject_unknown(data: dict, allowed: set[str], where: str) -> None:
    for key in data:
        if key not in allowed:
            raise MazeError(f"Unknown field {key!r} in {where}; expected one of "
                            f"{', '.join(sorted(allowed))}")


def _json_list(data: dict, key: str) -> list[Any]:
    if key not in data:
        raise MazeError(f"Field {key!r} is missing")
    value = data[key]
    if not isinstance(value, list):
        raise MazeError(f"Field {key!r} must be a list, not {type(value).__name__}")
    return value


def _json_node(position: int, raw: object) -> RawNode:
    if not isinstance(raw, dict):
        raise MazeError(f"Node #{position} must be an object with an 'id', not {raw!r}")
    if "id" not in raw:
        raise MazeError(f"Node #{position} has no 'id'")
    _reject_unknown(raw, _NODE_KEYS, f"node {raw['id']!r}")
    label = raw.get("label")
    if label is not None and not isinstance(label, str):
        raise MazeError(f"Node {raw['id']!r} has label {label!r}, which is not a string")
    return RawNode(raw["id"], raw.get("p_lost", 0.0), label, raw.get("p_dwell"))


def _json_edge(position: int, raw: object) -> RawEdge:
    if isinstance(raw, list):
        if len(raw) != 2:
            raise MazeError(f"Edge #{position} must be [from, to], not {raw!r}")
        return RawEdge(position, raw[0], raw[1])
    if isinstance(raw, dict):
        _reject_unknown(raw, _EDGE_KEYS, f"edge #{position}")
        for key in ("from", "to"):
            if key not in raw:
                raise MazeError(f"Edge #{position} has no {key!r}")
        code = raw.get("code")
        if code is not None and (not isinstance(code, int) or isinstance(code, bool)):
            raise MazeError(f"Edge #{position} has code {code!r}, which is not an integer")
        return RawEdge(position, raw["from"], raw["to"], code, raw.get("length", 1))
    raise MazeError(f"Edge #{position} must be [from, to] or an object, not {raw!r}")


def _load_networkx(path: Path, suffix: str) -> Maze:
    graph = _read_networkx(path, suffix)
    if not graph.is_directed():
        raise MazeError("the graph is undirected; a maze is a directed graph")
    if suffix == ".graphml":
        _check_declared(path)
    ids = list(graph.nodes)
    nodes = [RawNode(n, _number(graph.nodes[n].get("p_lost", 0.0)),
                     _text(graph.nodes[n].get("label")), _number(graph.nodes[n].get("p_dwell")))
             for n in ids]
    edges = [RawEdge(i, u, v, _code(data.get("code")), _code(data.get("length", 1)))
             for i, (u, v, data) in enumerate(graph.edges(data=True))]
    start = _match_id(graph.graph.get("start"), ids)
    raw_targets = graph.graph.get("targets", "")
    targets = [_match_id(t.strip(), ids) for t in str(raw_targets).split(",") if t.strip()]
    return build_maze(str(graph.graph.get("name", path.stem)), start, nodes, edges, targets)


def _check_declared(path: Path) -> None:
    """docs/mazes.md refuses an edge to an unknown node; networkx would add the node. A
    graph nested inside a node (GraphML's hierarchy) is refused too: networkx drops it."""
    root = ElementTree.parse(path).getroot()
    local = {element: element.tag.rpartition("}")[2] for element in root.iter()}
    for element, tag in local.items():
        if tag == "node" and any(local.get(child) == "graph" for child in element):
            raise MazeError(f"Node {element.get('id')!r} holds a nested graph; a maze is one "
                            f"flat graph (put its nodes and edges in the top graph)")
    declared = {e.get("id") for e, tag in local.items() if tag == "node"}
    edges = [e for e, tag in local.items() if tag == "edge"]
    for position, edge in enumerate(edges):
        for end in (edge.get("source"), edge.get("target")):
            if end not in declared:
                raise MazeError(f"Edge #{position} ({edge.get('source')!r} -> "
                                f"{edge.get('target')!r}) names unknown node {end!r}")


def _read_networkx(path: Path, suffix: str) -> Any:

    try:
        if suffix == ".graphml":
            return nx.read_graphml(path, force_multigraph=True)
        try:
            return nx.read_gml(path, label="label")
        except nx.NetworkXError:
            return nx.read_gml(path, label="id")
    except Exception as error:  # networkx and its XML parser raise many kinds
        message = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        if (suffix == ".gml" and "duplicated" in message
                and not re.search(rb"\bdirected\s+1\b", path.read_bytes())):
            # networkx read the file as undirected, where a second parallel edge is a
            # "duplicate": say what is wrong instead.
            raise MazeError("the GML graph is undirected ('directed 1' is missing); a maze "
                            "is a directed graph") from None
        raise MazeError(f"not a readable {suffix[1:].upper()} file: {message}") from None


def _match_id(value: object, ids: list[Any]) -> object:
    # GraphML ids are always text while a GML start may be a number: match by text.
    if value is None or value in ids:
        return value
    by_text = {str(n): n for n in ids}
    return by_text.get(str(value), value)


def _number(value: object) -> object:
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def _code(value: object) -> object:
    value = _number(value)
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def _text(value: object) -> str | None:
    return None if value is None else str(value)
