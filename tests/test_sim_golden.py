"""Golden histories: every backend's history for fixed seeds, pinned as a hash of its counts.

The cases cover the bundled mazes, a random maze with trapped policies and an inner cycle,
and the physics that change the draws (flips, decay, loss, both schedulers, a moving target,
zero initial success bits), under both credit rules. Model, gate and rtl must share one hash
(bit-exact backends); the count backend samples in count space and has hashes of its own.

History of the file: the ``region`` hashes were first the ones pinned before the credit rule
existed, unchanged when ``scope`` became the default (under ``credit = "region"`` every
backend drew and computed exactly as the earlier rule did; commit "Credit rule ..."). They
were regenerated once since, with the ``scope`` ones, when the harness moved from float32 to
float64 uniforms so that every probability is honoured to 2^-53 (the count backend, which
always drew in float64, kept its hashes), and once more when the harness's draws became
counter-based (docs/ensemble.md, "Randomness": a key per purpose and loop, an index per
event) so that they run compiled, on any number of threads, and skip nothing that matters
(the performance issue; the count backend, with its own numpy streams, kept its hashes).

Regenerate only where an issue changes the semantics on purpose::

    python tests/test_sim_golden.py --write
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from cellsynth.compiler import compile_maze, load_maze, random_maze
from cellsynth.sim import Params, simulator
from cellsynth.sim.engine import GateBackend, _harness

GOLDEN = Path(__file__).parent / "golden" / "histories.json"

MAZES = {
    "two-path": lambda: load_maze("two-path"),
    "four-path": lambda: load_maze("four-path"),
    "circulatory": lambda: load_maze("circulatory"),
    "random-14-3": lambda: random_maze(14, 3, seed=1, inner_cycles=1, max_branches=3),
}

PARAMS = {
    "default": Params(cells=130, loops=6, seed=3),
    "physics": Params(cells=97, loops=6, seed=5, p_flip=0.05, p_decay=0.3, p_lost=0.1,
                      rho=2.5),
    "sequential": Params(cells=64, loops=5, seed=8, scheduler="sequential", rho=3.0,
                         init_success="zero"),
    "moving": Params(cells=80, loops=8, seed=9, p_flip=0.02, p_decay=0.6, rho=0.7),
}

# (backend, cells): rtl is Amaranth's simulator, kept to a few cells; count runs a population.
BACKENDS = (("model", None), ("gate", None), ("model", 20), ("rtl", 20), ("count", 10**6))


def _params(cm, name: str, cells: int | None) -> Params:
    p = PARAMS[name]
    if name == "moving":   # from the maze's default target to its last node at loop 4
        p = p.with_(schedule=((1, cm.maze.targets or (cm.maze.nodes[5],)),
                              (4, (cm.maze.nodes[-1],))))
    elif not cm.maze.targets:
        p = p.with_(schedule=((1, (cm.maze.nodes[5],)),))
    return p if cells is None else p.with_(cells=cells)


def digest(counts: np.ndarray) -> str:
    """sha256 of the counts array as little-endian int64, with its shape."""
    data = np.ascontiguousarray(counts, dtype="<i8")
    return hashlib.sha256(repr(data.shape).encode() + data.tobytes()).hexdigest()[:32]


CREDITS = ("scope", "region")


def cases():
    for maze in MAZES:
        for params in PARAMS:
            for backend, cells in BACKENDS:
                for credit in CREDITS:
                    yield maze, params, backend, cells, credit


_COMPILED: dict = {}


def history_digest(maze: str, params: str, backend: str, cells: int | None,
                   credit: str, walks: str = "auto") -> str:
    if maze not in _COMPILED:
        _COMPILED[maze] = compile_maze(MAZES[maze]())
    cm = _COMPILED[maze]
    run = _params(cm, params, cells).with_(credit=credit)
    return digest(simulator(backend, walks=walks)(cm, run).counts)


def _key(maze: str, params: str, backend: str, cells: int | None, credit: str) -> str:
    return f"{maze}/{params}/{backend}" + (f"/{cells}" if cells else "") + f"/{credit}"


@pytest.fixture(scope="module")
def golden() -> dict[str, str]:
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("maze, params, backend, cells, credit", list(cases()))
def test_history_matches_golden(golden, maze, params, backend, cells, credit):
    key = _key(maze, params, backend, cells, credit)
    assert history_digest(maze, params, backend, cells, credit) == golden[key]


@pytest.mark.parametrize("maze, params, backend, cells, credit",
                         [c for c in cases() if c[2] != "count"])
def test_node_by_node_walks_match_the_tables(golden, maze, params, backend, cells, credit):
    # The golden hashes were made with walk tables; walking node by node (how every maze
    # past TABLE_POLICIES policies runs) must give the same history to the bit.
    key = _key(maze, params, backend, cells, credit)
    assert history_digest(maze, params, backend, cells, credit, walks="nodes") == golden[key]


@pytest.mark.parametrize("maze, params, backend, cells, credit",
                         [c for c in cases() if c[2] in ("model", "gate")])
def test_walks_by_path_match_the_tables(golden, maze, params, backend, cells, credit):
    # Numbering the walks by the branches they take (how a maze past TABLE_POLICIES
    # policies with every walk listed runs; random-14-3 has trapped walks) gives the same
    # history to the bit. (How walks are made is the harness's, not a backend's: rtl
    # would only repeat the model.)
    key = _key(maze, params, backend, cells, credit)
    assert history_digest(maze, params, backend, cells, credit, walks="paths") == golden[key]


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("maze, params, backend, cells, credit",
                         [c for c in cases() if c[2] in ("model", "gate")])
def test_histories_do_not_depend_on_threads(golden, monkeypatch, threads, maze, params,
                                            backend, cells, credit):
    # The gate backend's kernels split words across threads, the model's encounter its
    # pairs; with one-word blocks even these small ensembles are split, and the history
    # must not change. (A run of so few cells would use one thread: allowed more here.)
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"the machine runs at most {numba.config.NUMBA_NUM_THREADS} threads")
    monkeypatch.setattr(GateBackend, "block_words", 1)
    monkeypatch.setattr(_harness, "CELLS_PER_THREAD", 1)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        key = _key(maze, params, backend, cells, credit)
        assert history_digest(maze, params, backend, cells, credit) == golden[key]
    finally:
        numba.set_num_threads(before)


def test_bit_exact_backends_share_the_golden(golden):
    # Model and gate agree at full size, model and rtl at the rtl's few cells.
    for maze in MAZES:
        for params in PARAMS:
            for credit in CREDITS:
                model, gate = (golden[_key(maze, params, b, None, credit)]
                               for b in ("model", "gate"))
                small, rtl = (golden[_key(maze, params, b, 20, credit)]
                              for b in ("model", "rtl"))
                assert model == gate and small == rtl


def test_scope_and_region_credit_alike_where_the_paper_looks(golden):
    # On the paper's mazes with their default targets the two rules credit the same
    # decisions (docs/mazes.md), so the histories agree; on the random maze, whose
    # target sits behind reconverging branches, they do not.
    for maze, params, backend, cells, credit in cases():
        if credit == "scope" and params != "moving":
            same = (golden[_key(maze, params, backend, cells, "scope")]
                    == golden[_key(maze, params, backend, cells, "region")])
            assert same == (maze != "random-14-3"), (maze, params, backend)


if __name__ == "__main__" and "--write" in sys.argv:
    table = {_key(*case): history_digest(*case) for case in cases()}
    GOLDEN.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(table)} golden histories to {GOLDEN}")
