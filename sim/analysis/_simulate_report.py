"""The ``cellsynth simulate`` report: a per-loop table for people, JSON for machines
(``docs/formats.md``)."""

from __future__ import annotations

import json

import numpy as np

from cellsynth.compiler import format_table
from cellsynth.sim.engine import History, key_value
from cellsynth.sim.engine._internal import MAX_TALLY

from ._metrics import on_target

__all__ = ["simulate_report", "ABRIDGED_BITS"]

#: Longer policy words are abridged in the text table.
ABRIDGED_BITS = 32
_HEAD, _TAIL = 12, 8


def _abridged(word: int, bits: int) -> str:
    text = format(word, f"0{bits}b")
    return text if bits <= ABRIDGED_BITS else f"{text[:_HEAD]}…{text[-_TAIL:]}"


def _dwell(p) -> str:
    return "authors" if p.dwell == "authors" else f"{p.p_dwell} where a node gives none"


def simulate_report(history: History, format: str = "text") -> str:
    """Per loop: alive, lost, the most common policy and the share on target policies.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.sim import Params, simulate
    >>> h = simulate(compile_maze(load_maze("two-path")), Params(cells=100, loops=2))
    >>> print(simulate_report(h).splitlines()[0])  # doctest: +NORMALIZE_WHITESPACE
    Maze 'two-path', backend model: 100 cells, 2 loops, seed 0, rho 1.0, scheduler matching,
    credit scope
    """
    if format == "json":
        return json.dumps(history.as_json(), indent=2)
    cm, p = history.compiled, history.params
    exact = all(t.exact for t in history.policies)
    on_targets = on_target(history) if exact else None
    transit = history.steps is not None and history.mean_loops is not None
    first: tuple[str, ...] = ("record", "step", "mean loops") if transit else ("loop",)
    rows: list[tuple[str, ...]] = [(*first, "alive", "lost", "top policy", "share",
                                    "on target")]
    for t, tally in enumerate(history.policies):
        alive = int(history.alive[t])
        if len(tally.counts):
            j = int(np.argmax(tally.counts))     # ties: the smaller word, as the keys sort
            word, share = _abridged(key_value(tally.keys[j]), cm.policy_bits), (
                tally.counts[j] / alive)
        else:
            word, share = "-", 0.0
        on = "?" if on_targets is None else f"{on_targets[t] / alive if alive else 0.0:.3f}"
        first = ((str(t), str(history.steps[t]), f"{history.mean_loops[t]:.2f}")  # type: ignore[index]
                 if transit else (str(t),))
        rows.append((*first, str(alive), str(p.cells - alive), word, f"{share:.3f}", on))
    head = (f"Maze {cm.maze.name!r}, backend {history.backend}: {p.cells} cells, {p.loops} "
            f"{'records' if transit else 'loops'}, seed {p.seed}, ")
    head += (f"transit (dwell {_dwell(p)}, meet {p.meet}, pairs {p.pairs}, p_meet "
             f"{p.p_meet}), credit {p.credit}" if transit else
             f"rho {p.rho}, scheduler {p.scheduler}, credit {p.credit}")
    table = format_table(rows[0], rows[1:], format == "markdown")
    if cm.policy_bits > ABRIDGED_BITS:
        table += (f"\n\nPolicy words of {cm.policy_bits} bits are shown by their first "
                  f"{_HEAD} and last {_TAIL} bits; the JSON has them whole.")
    if on_targets is None:
        table += (f"\n\nSome loop had more than {MAX_TALLY} distinct policy words, so the "
                  f"share on target (?) is not known.")
    return f"# {head}\n\n{table}" if format == "markdown" else f"{head}\n\n{table}"
