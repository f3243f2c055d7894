"""Golden histories: every backend's history for fixed seeds, pinned as its per-loop counts.

The cases cover the bundled mazes, a random maze with trapped policies and an inner cycle,
and the physics that change the draws (flips, decay, loss, both schedulers, a moving target,
zero initial success bits), under both credit rules. Model, gate and rtl must share one
history (bit-exact backends); the count backend samples in count space and has histories
of its own. Each history is kept as its alive cells and occupied state words per loop
(``tests/golden/histories.json.gz``, one copy of each distinct history), so that a case
that fails says where two histories part: the loop, then the intersection's node and code
whose count differs, or the state word.

The authors' cell (docs/cell.md, "The authors' features": timer, fresh codes, teach, the
charge) has cases of its own under both physics, model = gate = rtl.

Regenerate only where an issue changes the semantics on purpose::

    python tests/test_sim_golden.py --write           # every case
    python tests/test_sim_golden.py --write-new       # only the cases the file lacks
"""

from __future__ import annotations

import gzip
import hashlib
import json
import sys
from pathlib import Path

import numba
import pytest

from cellsynth.compiler import AUTHORS_CELL, compile_maze, load_maze, random_maze
from cellsynth.sim import Params, simulator
from cellsynth.sim.engine import Execution, key_value

GOLDEN = Path(__file__).parent / "golden" / "histories.json.gz"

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

CREDITS = ("scope", "region")


def _params(cm, name: str, cells: int | None) -> Params:
    p = PARAMS[name]
    if name == "moving":   # from the maze's default target to its last node at loop 4
        p = p.with_(schedule=((1, cm.maze.targets or (cm.maze.nodes[5],)),
                              (4, (cm.maze.nodes[-1],))))
    elif not cm.maze.targets:
        p = p.with_(schedule=((1, (cm.maze.nodes[5],)),))
    return p if cells is None else p.with_(cells=cells)


def cases():
    for maze in MAZES:
        for params in PARAMS:
            for backend, cells in BACKENDS:
                for credit in CREDITS:
                    yield maze, params, backend, cells, credit


_COMPILED: dict = {}


def _compiled(maze: str):
    if maze not in _COMPILED:
        _COMPILED[maze] = compile_maze(MAZES[maze]())
    return _COMPILED[maze]


#: The authors' cell under the loop model (decay below 1, so timers outlast a loop) and
#: under their dynamics with the paper's sensing.
AUTHORS = {
    "authors-loop": Params(cells=90, loops=6, seed=4, p_decay=0.3, p_flip=0.02, rho=1.5),
    "authors-transit": Params(cells=60, loops=4, seed=6, physics="transit", dwell="authors",
                              pairs="all", p_decay=0.0, init_success="zero", p_lost=0.02,
                              record_every=6),
}


def authors_cases():
    for maze in ("circulatory", "random-14-3"):
        for params in AUTHORS:
            for backend, cells in (("model", None), ("gate", None), ("rtl", 16)):
                yield maze, params, backend, cells


def _authors_key(maze: str, params: str, backend: str, cells: int | None) -> str:
    return f"{maze}/{params}/{backend}" + (f"/{cells}" if cells else "") + "/authors"


def run_authors_case(maze: str, params: str, backend: str, cells: int | None) -> dict:
    cm = compile_maze(MAZES[maze](), **AUTHORS_CELL)
    run = AUTHORS[params]
    if not cm.maze.targets:
        run = run.with_(schedule=((1, (cm.maze.nodes[5],)),))
    return recorded(simulator(backend)(cm, run if cells is None else run.with_(cells=cells)))


def recorded(history) -> dict:
    """A history as the golden file keeps it: per loop the alive cells and every occupied
    state word (its binary string) with its count."""
    B = history.compiled.B
    return {"alive": [int(a) for a in history.alive],
            "states": [{format(key_value(k), f"0{B}b"): int(n)
                        for k, n in zip(t.keys, t.counts)} for t in history.states]}


def run_case(maze: str, params: str, backend: str, cells: int | None, credit: str,
             walks: str = "auto", execution: Execution | None = None) -> dict:
    cm = _compiled(maze)
    run = _params(cm, params, cells).with_(credit=credit)
    return recorded(simulator(backend, walks=walks, execution=execution)(cm, run))


def _fields(cm, states: dict[str, int]) -> dict[tuple[int, int], int]:
    """Cells per (intersection, code) of a loop's states."""
    out: dict[tuple[int, int], int] = {}
    for word, n in states.items():
        policy = int(word, 2) >> cm.success_bits
        for k, code in enumerate(cm.fields(policy)):
            out[k, code] = out.get((k, code), 0) + n
    return out


def first_difference(cm, expected: dict, got: dict) -> str | None:
    """Where ``got`` first parts from ``expected`` (None: nowhere): the loop, and there the
    alive count, a node's code, or a state word, with both counts."""
    for t, (want, have) in enumerate(zip(expected["states"], got["states"])):
        if expected["alive"][t] != got["alive"][t]:
            return f"loop {t}: {got['alive'][t]} cells alive against {expected['alive'][t]}"
        fw, fh = _fields(cm, want), _fields(cm, have)
        for k, code in sorted(set(fw) | set(fh)):
            if fw.get((k, code), 0) != fh.get((k, code), 0):
                node = cm.intersections[k].node
                return (f"loop {t}, node {node}, code {code}: {fh.get((k, code), 0)} cells "
                        f"against {fw.get((k, code), 0)}")
        for word in sorted(set(want) | set(have)):
            if want.get(word, 0) != have.get(word, 0):
                return (f"loop {t}, state {word}: {have.get(word, 0)} cells against "
                        f"{want.get(word, 0)}")
    if len(expected["states"]) != len(got["states"]):
        return f"{len(got['states'])} records against {len(expected['states'])}"
    return None


def _key(maze: str, params: str, backend: str, cells: int | None, credit: str) -> str:
    return f"{maze}/{params}/{backend}" + (f"/{cells}" if cells else "") + f"/{credit}"


def load_golden() -> dict[str, dict]:
    """Every case's golden history, by case key."""
    data = json.loads(gzip.decompress(GOLDEN.read_bytes()))
    return {key: data["histories"][ref] for key, ref in data["cases"].items()}


def write_golden(histories: dict[str, dict]) -> None:
    """The golden file: each distinct history once, by its digest, and each case's."""
    stored, cases = {}, {}
    for key, history in sorted(histories.items()):
        text = json.dumps(history, sort_keys=True)
        ref = hashlib.sha256(text.encode()).hexdigest()[:16]
        stored[ref], cases[key] = history, ref
    text = json.dumps({"cases": cases, "histories": stored}, sort_keys=True, indent=0)
    GOLDEN.write_bytes(gzip.compress(text.encode() + b"\n", mtime=0))


@pytest.fixture(scope="module")
def golden() -> dict[str, dict]:
    return load_golden()


def _check(golden, case, walks: str = "auto", execution: Execution | None = None) -> None:
    maze = case[0]
    difference = first_difference(_compiled(maze), golden[_key(*case)],
                                  run_case(*case, walks, execution))
    assert difference is None, f"{_key(*case)} ({walks}): {difference}"


def tiered(found) -> list:
    """The cases, the million-cell count runs on the larger mazes and the sequential
    scheduler's (pair by pair, seconds each) in the full tier. Of those sequential runs,
    the region-credit ones are left out where the two credit rules agree on the maze
    (every maze but random-14-3, as test_scope_and_region_credit_alike_where_the_paper_looks
    holds their golden histories to): they would repeat the scope run's minute."""
    kept = []
    for c in found:
        if c[1:4] == ("sequential", "count", 10**6) and c[4] == "region" and (
                c[0] != "random-14-3"):
            continue
        slow = c[2] == "count" and (c[0] in ("circulatory", "random-14-3")
                                     or c[1] == "sequential")
        kept.append(pytest.param(*c, marks=pytest.mark.slow) if slow else c)
    return kept


def variants(found) -> list:
    """The cases a way of walking or a thread count is checked on: all in the full tier,
    the default and physics parameters in the fast one."""
    return [c if c[1] in ("default", "physics") else pytest.param(*c, marks=pytest.mark.slow)
            for c in found]


@pytest.mark.parametrize("maze, params, backend, cells, credit", tiered(cases()))
def test_history_matches_golden(golden, maze, params, backend, cells, credit):
    _check(golden, (maze, params, backend, cells, credit))


@pytest.mark.parametrize("maze, params, backend, cells, credit",
                         variants(c for c in cases() if c[2] != "count"))
def test_node_by_node_walks_match_the_tables(golden, maze, params, backend, cells, credit):
    # The golden histories were made with walk tables; walking node by node (how every maze
    # past TABLE_POLICIES policies runs) must give the same history to the bit.
    _check(golden, (maze, params, backend, cells, credit), "nodes")


@pytest.mark.parametrize("maze, params, backend, cells, credit",
                         variants(c for c in cases() if c[2] in ("model", "gate")))
def test_walks_by_path_match_the_tables(golden, maze, params, backend, cells, credit):
    # Numbering the walks by the branches they take (how a maze past TABLE_POLICIES
    # policies with every walk listed runs; random-14-3 has trapped walks) gives the same
    # history to the bit. (How walks are made is the harness's, not a backend's: rtl
    # would only repeat the model.)
    _check(golden, (maze, params, backend, cells, credit), "paths")


@pytest.mark.parametrize("threads", [1, pytest.param(2, marks=pytest.mark.threads)])
@pytest.mark.parametrize("maze, params, backend, cells, credit",
                         variants(c for c in cases() if c[2] in ("model", "gate")))
def test_histories_do_not_depend_on_threads(golden, threads, maze, params, backend, cells,
                                            credit):
    # The gate backend's kernels split words across threads; with one-word blocks even
    # these small ensembles are split, and the history must not change. (A run of so few
    # cells would use one thread: allowed more here.)
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"the machine runs at most {numba.config.NUMBA_NUM_THREADS} threads")
    _check(golden, (maze, params, backend, cells, credit),
           execution=Execution(threads=threads, cells_per_thread=1, block_words=1))


@pytest.mark.parametrize("maze, params, backend, cells", list(authors_cases()))
def test_the_authors_cell_matches_golden(golden, maze, params, backend, cells):
    cm = compile_maze(MAZES[maze](), **AUTHORS_CELL)
    difference = first_difference(cm, golden[_authors_key(maze, params, backend, cells)],
                                  run_authors_case(maze, params, backend, cells))
    assert difference is None, f"{_authors_key(maze, params, backend, cells)}: {difference}"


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
    for maze in ("circulatory", "random-14-3"):
        for params in AUTHORS:
            assert (golden[_authors_key(maze, params, "model", None)]
                    == golden[_authors_key(maze, params, "gate", None)])


def test_scope_and_region_credit_alike_where_the_paper_looks(golden):
    # On the paper's mazes with their default targets the two rules credit the same
    # decisions (docs/mazes.md), so the histories agree; on the random maze, whose
    # target sits behind reconverging branches, they do not.
    for maze, params, backend, cells, credit in cases():
        if credit == "scope" and params != "moving":
            same = (golden[_key(maze, params, backend, cells, "scope")]
                    == golden[_key(maze, params, backend, cells, "region")])
            assert same == (maze != "random-14-3"), (maze, params, backend)


def test_a_perturbed_history_says_where_it_parts(golden):
    # One cell of loop 4 moved from one state to another, as a wrong draw would move it:
    # the message names the loop, the intersection's node and code, and both counts.
    cm = _compiled("circulatory")
    expected = golden[_key("circulatory", "default", "gate", None, "scope")]
    got = json.loads(json.dumps(expected))
    states = got["states"][4]
    word = max(states, key=lambda w: (states[w], w))
    moved = format(int(word, 2) ^ (0b001 << (cm.B - 3)), f"0{cm.B}b")   # node 2's low bit
    states[word] -= 1
    states[moved] = states.get(moved, 0) + 1
    code = cm.fields(int(word, 2) >> cm.success_bits)[0]
    low = min(code, code ^ 1)                  # the first of the two codes that differ
    before = _fields(cm, expected["states"][4])[0, low]
    after = before - 1 if low == code else before + 1
    assert first_difference(cm, expected, got) == (
        f"loop 4, node 2, code {low}: {after} cells against {before}")
    got["alive"][2] -= 1
    assert first_difference(cm, expected, got) == (
        f"loop 2: {expected['alive'][2] - 1} cells alive against {expected['alive'][2]}")


def _all_cases() -> dict[str, tuple]:
    """Every case's key, with the function and arguments that run it."""
    found: dict[str, tuple] = {_key(*c): (run_case, c) for c in cases()}
    found.update({_authors_key(*c): (run_authors_case, c) for c in authors_cases()})
    return found


if __name__ == "__main__" and ("--write" in sys.argv or "--write-new" in sys.argv):
    kept = load_golden() if "--write-new" in sys.argv else {}
    histories = {key: kept[key] if key in kept else run(*case)
                 for key, (run, case) in _all_cases().items()}
    write_golden(histories)
    print(f"wrote {len(histories)} golden histories ({len(histories) - len(kept)} new) to "
          f"{GOLDEN}")
