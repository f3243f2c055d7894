"""The bit-budget report (``cellsynth budget``) as text, Markdown or JSON.

The JSON form is docs/formats.md's and stable; extra keys (``policies``,
``counting``, ``encodings``, ``walks``) only add to it. Numbers that do not fit
a glance (more than 12 digits) are shortened in text and Markdown and kept
exact in JSON.
"""

from __future__ import annotations

import json
from typing import Any

from ._compile import CompiledMaze, Walk
from ._encoding_bits import compare_encodings, packing_note
from ._rules import WHOLE_RULES
from ._text import SCHEMA_VERSION, check_format, format_table

__all__ = ["budget_json", "budget_report"]

#: Trapped walks shown in text and Markdown reports before "… and N more".
_SHOWN_TRAPPED = 10


def budget_json(compiled: CompiledMaze) -> dict[str, Any]:
    """The budget as a JSON-ready dict (docs/formats.md's keys first).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> report = budget_json(compile_maze(load_maze("four-path")))
    >>> report["B"], report["intersections"][0]["branches"], report["loops"]
    (3, 4, 4)
    """
    counts = compiled.counts
    credit = compiled.credit_map()
    return {
        "schema_version": SCHEMA_VERSION,
        "maze": compiled.maze.name,
        "intersections": [
            {"node": i.node, "branches": i.P, "bits": i.bits, "offset": i.offset,
             "number": i.number, "unused_codes": i.unused_codes, "merge_node": m}
            for i, m in zip(compiled.intersections, compiled.merge_nodes)],
        "policy_bits": compiled.policy_bits,
        "success_bits": compiled.success_bits,
        "B": compiled.B,
        "rule": compiled.rule,
        "charge": compiled.charge,
        "timer": compiled.timer,
        "charge_load": compiled.charge_load if compiled.timer else None,
        "rerandomize": compiled.rerandomize,
        "loops": counts.loops,
        "trapped_policies": counts.trapped_policies,
        "policies": counts.total_policies,
        "counting": {"method": counts.method, "complete": counts.complete,
                     "steps": counts.steps},
        "credit": {"rule": "scope", "fixed": credit.fixed,
                   "walk_dependent": list(credit.walk_dependent()), "exact": credit.exact,
                   "complete": credit.complete},
        "encodings": [{"name": e.name, "policy_bits": e.policy_bits, "B": e.B}
                      for e in compare_encodings(compiled)],
        "walks": {"complete": compiled.listing_complete,
                  "loops": [_walk_json(compiled, w) for w in compiled.loops],
                  "trapped": [_walk_json(compiled, w) for w in compiled.trapped]},
    }


def _walk_json(compiled: CompiledMaze, walk: Walk) -> dict[str, Any]:
    return {"pattern": compiled.pattern(walk), "policies": compiled.policies_taking(walk),
            "nodes": list(walk.nodes), "regions": list(walk.regions)}


def budget_report(compiled: CompiledMaze, format: str = "text") -> str:
    """The budget for people (``text``, ``markdown``) or machines (``json``).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> print(budget_report(compile_maze(load_maze("two-path"))))  # doctest: +ELLIPSIS
    Maze 'two-path': 3 nodes, 4 edges, start 'hub', targets 'L'
    <BLANKLINE>
    #  node   branches  bits  offset  unused codes  merge node
    1  'hub'         2     1       0             0  'hub'
    <BLANKLINE>
    policy bits   1  (Σ ⌈log₂ P_i⌉)
    success bits  1  (I, one per intersection)
    B             2  (the paper's Eq. 1)
    ...
    """
    if check_format(format) == "json":
        return json.dumps(budget_json(compiled), indent=2)
    md = format == "markdown"
    parts = [_heading(compiled, md), _intersection_table(compiled, md),
             _totals(compiled, md), _credit_line(compiled), _encoding_table(compiled, md)]
    trapped = _trapped_list(compiled, md)
    if trapped:
        parts.append(trapped)
    return "\n\n".join(parts)


def _big(n: int) -> str:
    """``n`` in full up to 12 digits, else as ≈ d.ddde+N from its digits (loop counts can
    exceed what a float holds).

    >>> _big(123), _big(6786 * 10**109), _big(10**400)
    ('123', '≈ 6.786e+112', '≈ 1.000e+400')
    """
    if n < 10**12:
        return str(n)
    digits = str(n)
    mantissa = round(int(digits[:5]) / 10**4, 3)
    exponent = len(digits) - 1
    if mantissa >= 10:        # 9.9996 rounds up to 10.000
        mantissa, exponent = mantissa / 10, exponent + 1
    return f"≈ {mantissa:.3f}e+{exponent}"


def _heading(compiled: CompiledMaze, md: bool) -> str:
    maze = compiled.maze
    targets = ", ".join(repr(t) for t in maze.targets) or "none"
    line = (f"{len(maze.nodes)} nodes, {maze.edge_count} edges, start {maze.start!r}, "
            f"targets {targets}")
    return f"# Bit budget of maze {maze.name!r}\n\n{line}" if md else f"Maze {maze.name!r}: {line}"


def _intersection_table(compiled: CompiledMaze, md: bool) -> str:
    rows = [[str(i.number), repr(i.node), str(i.P), str(i.bits), str(i.offset),
             str(i.unused_codes), repr(m)]
            for i, m in zip(compiled.intersections, compiled.merge_nodes)]
    return format_table(["#", "node", "branches", "bits", "offset", "unused codes",
                         "merge node"], rows, md, "llrrrrl")


def _credit_line(compiled: CompiledMaze) -> str:
    """Whether a detection's credit set is a fixed function of the node (docs/mazes.md)."""
    cmap = compiled.credit_map()
    if not cmap.complete:
        return ("Credit sets (scope): not determined; the maze has more (node, open scopes) "
                "states than cellsynth explores.")
    if cmap.fixed:
        return ("Credit sets (scope): a fixed function of the node, so a marker per vessel "
                "segment can signal them.")
    nodes = cmap.walk_dependent()
    shown = ", ".join(repr(n) for n in nodes[:10]) + (", …" if len(nodes) > 10 else "")
    caveat = "" if cmap.exact else (" (at most: the maze without start has cycles, and "
                                    "paths that revisit a node are counted)")
    return (f"Credit sets (scope): depend on the walk at {len(nodes)} node"
            f"{'s' * (len(nodes) != 1)}{caveat}: {shown}.")


def _totals(compiled: CompiledMaze, md: bool) -> str:
    c = compiled.counts
    how = f"exact: {c.method}" if c.complete else (
        f"LOWER BOUND: enumeration stopped after {c.steps} steps ({c.method})")
    rows = [["policy bits", str(compiled.policy_bits), "Σ ⌈log₂ P_i⌉"],
            ["success bits", str(compiled.success_bits), _success_note(compiled)],
            ["B", str(compiled.B), "the paper's Eq. 1" if compiled.success_bits == compiled.I
             else "Σ ⌈log₂ P_i⌉ + the success bits"],
            ["loops", _big(c.loops), how],
            ["trapped", _big(c.trapped_policies),
             f"of {_big(c.total_policies)} policies"]]
    if md:
        return format_table(["quantity", "value", "note"], rows, md, "lrl")
    width = max(len(r[0]) for r in rows)
    vwidth = max(len(r[1]) for r in rows)
    return "\n".join(f"{r[0].ljust(width)}  {r[1].ljust(vwidth)}  ({r[2]})" for r in rows)


def _success_note(compiled: CompiledMaze) -> str:
    """What the success bits are, for the totals' table."""
    note = (f"one for the whole cell (rule {compiled.rule})"
            if compiled.rule in WHOLE_RULES else "I, one per intersection")
    if compiled.timer:
        each = "" if compiled.success_fields == 1 else "each "
        note = (f"{note.replace('one', 'a timer', 1)}, {each}{compiled.timer_bits} bits "
                f"counting {compiled.timer} steps")
    if compiled.charge:
        note += "; charged by the fields a listener takes"
        if compiled.timer:
            note += f" ({compiled.charge_load} steps)"
    if compiled.rerandomize:
        note += "; fresh codes at the start where unsuccessful"
    return note


def _encoding_table(compiled: CompiledMaze, md: bool) -> str:
    names = {"fields": "fields (paper)", "packed": "packed", "one-hot": "one-hot"}
    rows = [[names[e.name], str(e.policy_bits), str(e.success_bits), str(e.B)]
            for e in compare_encodings(compiled)]
    table = format_table(["encoding", "policy bits", "success bits", "B"], rows, md, "lrrr")
    return f"{table}\n\n{packing_note(compiled)}"


def _trapped_list(compiled: CompiledMaze, md: bool) -> str:
    if not compiled.trapped:
        return ""
    shown = compiled.trapped[:_SHOWN_TRAPPED]
    rows = [[compiled.pattern(w), _big(compiled.policies_taking(w)),
             " -> ".join(repr(n) for n in (compiled.maze.start,) + w.nodes)] for w in shown]
    table = format_table(["trapped pattern", "policies", "walk"], rows, md, "lrl")
    more = len(compiled.trapped) - len(shown)
    rest = "" if compiled.listing_complete and more == 0 else (
        f"\n\n… and more trapped walks ({_big(compiled.counts.trapped_policies)} "
        f"trapped policies in all)")
    return table + rest
