"""Vascular trees: the arterial tree of a body, its capillary beds and the veins back.

:func:`vascular_tree` builds a maze shaped like a circulation: from the heart
(start) the aorta ``A`` splits level by level (``A0``, ``A01``, …) for
``depth`` levels of decisions, the last arteries feed capillary beds
(``C010``), each bed drains into its venule (``V010``), and venules merge
pairwise back up the mirrored venous tree (``V01``, ``V0``, ``V``) into the
heart. Every artery's fan reconverges at the vein of the same path, its merge
node, so a target in one bed lies ``depth`` decisions deep and a detection
there credits every one of them under the ``scope`` rule.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ._errors import MazeError
from ._maze import Maze, RawEdge, RawNode, build_maze, check_generated

__all__ = ["vascular_tree"]


def vascular_tree(depth: int, branching: int | Sequence[int] = 2, *,
                  p_lost: float = 0.0, targets: Sequence[str] = (),
                  name: str | None = None) -> Maze:
    """A vascular tree with ``depth`` levels of arterial splits.

    Parameters
    ----------
    depth : int
        Levels of decisions from the aorta to the capillary beds (≥ 1).
    branching : int or sequence of int
        Branches per artery: one number for every level, or one per level.
    p_lost : float
        Probability that a cell entering a capillary bed is lost there.
    targets : sequence of str
        Default targets, as node names (``"C010"`` is the bed reached by branches
        0, 1, 0); none by default.
    name : str, optional
        The maze's name (default ``vascular-<depth>-<branching>``).

    Examples
    --------
    >>> from cellsynth.compiler import compile_maze
    >>> cm = compile_maze(vascular_tree(3, targets=["C010"]))
    >>> cm.I, cm.B, cm.counts.loops
    (7, 14, 8)
    >>> cm.merge_nodes[:3]
    ('V', 'V0', 'V1')
    """
    levels = [branching] * depth if isinstance(branching, int) else list(branching)
    if depth < 1 or len(levels) != depth or any(b < 2 for b in levels):
        raise MazeError(f"A vascular tree needs depth >= 1 and at least 2 branches per "
                        f"level, not depth={depth!r}, branching={branching!r}")
    splits = [math.prod(levels[:level]) for level in range(depth + 1)]
    check_generated(1 + 2 * sum(splits[:-1]) + 2 * splits[-1],
                    f"A vascular tree of depth {depth} and branching {branching!r}")
    arteries = [""]
    for b in levels[:-1]:
        arteries += [p + str(c) for p in arteries if len(p) == len(arteries[-1])
                     for c in range(b)]
    beds = [p + str(c) for p in arteries if len(p) == depth - 1 for c in range(levels[-1])]
    nodes = (["H"] + [f"A{p}" for p in arteries] + [f"C{q}" for q in beds]
             + [f"V{q}" for q in sorted(set(beds) | set(arteries), key=lambda v: (-len(v), v))])
    edges = [("H", "A")]
    for p in arteries:
        child = "C" if len(p) == depth - 1 else "A"
        edges += [(f"A{p}", f"{child}{p}{c}") for c in range(levels[len(p)])]
    edges += [(f"C{q}", f"V{q}") for q in beds]
    edges += [(f"V{v}", f"V{v[:-1]}") for v in beds + arteries if v]
    edges.append(("V", "H"))
    raw_nodes = [RawNode(n, p_lost if n.startswith("C") else 0.0) for n in nodes]
    raw_edges = [RawEdge(i, u, v) for i, (u, v) in enumerate(edges)]
    label = "x".join(str(b) for b in levels)
    return build_maze(name or f"vascular-{depth}-{label}", "H", raw_nodes, raw_edges, targets)
