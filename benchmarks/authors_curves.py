"""The paper's authors' curves against cellsynth's ``--authors``, on their own networks.

Runs the authors' public code (GitHub ``anapervan/temp-bayesian-particles``, a checkout
given by ``--code``) and cellsynth's authors' dynamics (``--authors``, the gate backend)
on their random networks, with their population N = ⌊1/q + (log₂ n)²⌋ and p_fp = p_fn =
0, and compares the share of cells on a route through the target at mean loops 1, 2, 3
and 5 (the mean, over the runs, of each run's share; a run's mean loops are the loops its
cells have completed on average, a loop ending where a cell steps into the heart)::

    python benchmarks/authors_curves.py --code DIR [--runs 200] [--out docs/figures/authors]

Their ``run_simulation`` is run as it is written but for three textual changes made
when it is loaded, none of which changes a draw: ``[0]`` after the three
``np.random.choice(..., 1, p=...)`` calls (NumPy 2 no longer puts a one-element array
into an array element); a fixed number of steps instead of "until 98 % are counted"; and
a call after each step that reads every agent's policy and position. A run of theirs
that raises (their ``compare_policies`` can take a list for a node) is drawn again with
the next seed and counted in the table's ``failed`` column.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import re
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from cellsynth.compiler import AUTHORS_CELL, authors_network, compile_maze
from cellsynth.sim import AUTHORS_DEFAULTS, AUTHORS_PARAMS, Params, on_target_share, simulator

#: Their networks compared: (nodes, seed of numpy.random before their create_graph); the
#: first four are the ones the issue names, the rest the next seeds of sizes 8 to 12.
NETWORKS = ((8, 1), (10, 2), (10, 3), (12, 4), (9, 5), (11, 6), (12, 7), (8, 8), (10, 9),
            (11, 10))
#: The mean loops the shares are read at, and the agreement the issue asks for.
LOOPS = (1, 2, 3, 5)
TOLERANCE = 0.05


def _their_modules(code: Path) -> dict[str, Any]:
    """Their modules, ``run_simulation`` rebuilt with the changes of the module docstring."""
    sys.path.insert(0, str(code))
    main = importlib.import_module("main")
    source = textwrap.dedent(inspect.getsource(main.run_simulation))
    source = re.sub(r"(np\.random\.choice\([^\n]*?, 1, p=\[[^\]]*\]\))", r"\1[0]", source)
    source = source.replace("while target_pol_count < 0.98*N:", "for _step in range(STEPS):")
    source = source.replace("        target_count.append(target_pol_count)",
                            "        target_count.append(target_pol_count)\n"
                            "        OBSERVE(S, old_nodes, current_nodes)")
    source = source.replace("    record_results_csv(", "    return\n    record_results_csv(")
    source = source.replace('    print(f"Converged in', '    pass  # print(f"Converged in')
    namespace = dict(vars(main))
    exec(compile(source, str(code / "main.py"), "exec"), namespace)
    return {"main": main, "run": namespace["run_simulation"], "namespace": namespace,
            "graph": importlib.import_module("graph_generation"),
            "policy": importlib.import_module("policy_generation"),
            "utils": importlib.import_module("utils")}


def their_curve(code: dict[str, Any], n: int, seed: int, runs: int, steps: int
                ) -> tuple[np.ndarray, np.ndarray, int, int]:
    """(share on target, mean loops) per step, each (runs, steps), N, and the failed runs."""
    np.random.seed(seed)
    G, g, _, A, paths, _ = code["graph"].create_graph(n)
    target = str(np.random.choice(np.arange(1, n - 1)))
    pol = code["policy"]
    split_dict, splits, B = pol.analyze_graph(g)
    policy_bits = pol.define_policy_structure(split_dict)
    transitions, node_policies = pol.assign_policies_to_nodes(split_dict, policy_bits, g)
    full = pol.find_full_policies(node_policies, len(splits))
    routes = pol.find_node_paths(full, splits, g, transitions, policy_bits)
    q = code["utils"].chance_of_target(g, routes, target)
    N = int(1.0 / q + np.log2(n) ** 2)
    shares, loops = np.zeros((runs, steps)), np.zeros((runs, steps))
    failed, run, attempt = 0, 0, 0
    while run < runs:
        np.random.seed(10_000 * seed + attempt)
        attempt += 1
        seen: list[tuple[float, float]] = []
        done = np.zeros(N)

        def observe(S, old, now, seen=seen, done=done):
            on = [target in routes["".join(str(int(b)) for b in S[i, :-1]) + "s"]
                  for i in range(N)]
            done += [o != "0" and c == "0" for o, c in zip(old, now)]
            seen.append((float(np.mean(on)), float(done.mean())))
        code["namespace"].update(STEPS=steps, OBSERVE=observe)
        try:
            code["run"](n, G, g, A, split_dict, B, splits, policy_bits, transitions,
                        node_policies, full, routes, paths, target, q, N, True, "")
        except TypeError:                     # (the module docstring)
            failed += 1
            continue
        shares[run], loops[run] = np.array(seen).T
        run += 1
    return shares, loops, N, failed


def at_loops(shares: np.ndarray, loops: np.ndarray, k: float) -> float:
    """The mean over runs of each run's share at its first step of mean loops >= k."""
    picked = [s[np.argmax(m >= k)] if (m >= k).any() else s[-1] for s, m in zip(shares, loops)]
    return float(np.mean(picked))


def our_curve(n: int, seed: int, cells: int, runs: int, steps: int) -> list[float]:
    """cellsynth's ``--authors`` on the same network: the mean over ``runs`` seeds of the
    share on target at each of :data:`LOOPS` (the gate backend, a record each step)."""
    cm = compile_maze(authors_network(n, seed=seed), **AUTHORS_CELL)
    base = Params(cells=cells, loops=steps, record_every=1, **AUTHORS_DEFAULTS,
                  **AUTHORS_PARAMS)
    run = simulator("gate")
    got = np.zeros((runs, len(LOOPS)))
    for r in range(runs):
        history = run(cm, base.with_(seed=r)).at_loops(max(LOOPS))
        got[r] = on_target_share(history)[list(LOOPS)]
    return got.mean(axis=0).tolist()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--code", type=Path, help="the authors' checkout")
    parser.add_argument("--replot", type=Path, default=None,
                        help="only draw DIR/authors.png again from DIR/authors.json")
    parser.add_argument("--runs", type=int, default=200, help="runs a network, each side")
    parser.add_argument("--steps", type=int, default=120, help="steps a run")
    parser.add_argument("--networks", default=",".join(f"{n}:{g}" for n, g in NETWORKS),
                        help="NODES:SEED,... (default: NETWORKS, ten)")
    parser.add_argument("--out", type=Path, default=None, help="write authors.{md,json,png}")
    args = parser.parse_args()
    if args.replot is not None:
        _plot(json.loads((args.replot / "authors.json").read_text())["networks"],
              args.replot / "authors.png")
        return
    if args.code is None:
        parser.error("--code DIR is needed (a checkout of anapervan/temp-bayesian-particles)")
    networks = [tuple(int(v) for v in item.split(":")) for item in args.networks.split(",")]
    code = _their_modules(args.code.resolve())
    rows = []
    for n, seed in networks:
        shares, loops, N, failed = their_curve(code, n, seed, args.runs, args.steps)
        theirs = [at_loops(shares, loops, k) for k in LOOPS]
        ours = our_curve(n, seed, N, args.runs, args.steps)
        rows.append({"network": f"n{n}-g{seed}", "nodes": n, "seed": seed, "cells": N,
                     "failed": failed, "theirs": theirs, "ours": ours,
                     "within": [abs(a - b) <= TOLERANCE for a, b in zip(theirs, ours)],
                     "their_curve": shares.mean(axis=0).tolist(),
                     "their_loops": loops.mean(axis=0).tolist()})
        print(rows[-1]["network"], N, failed, [f"{a:.3f}/{b:.3f}" for a, b in
                                               zip(theirs, ours)], flush=True)
    report = _report(rows, args.runs)
    print(report)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "authors.md").write_text(report + "\n")
        (args.out / "authors.json").write_text(json.dumps(
            {"runs": args.runs, "steps": args.steps, "loops": LOOPS, "tolerance": TOLERANCE,
             "networks": rows}, indent=1) + "\n")
        _plot(rows, args.out / "authors.png")


def _report(rows: list[dict[str, Any]], runs: int) -> str:
    head = " | ".join(f"loop {k}: theirs / ours" for k in LOOPS)
    lines = [f"# The authors' code against cellsynth's --authors ({runs} runs each side)", "",
             f"Share of cells on a route through the target at mean loops {LOOPS}, p_fp = "
             f"p_fn = 0, their N cells; within {TOLERANCE} marked ✓.", "",
             f"| network | N | their failed runs | {head} |",
             "| --- | --: | --: |" + " --: |" * len(LOOPS)]
    for r in rows:
        cells = " | ".join(f"{a:.3f} / {b:.3f} {'✓' if ok else '✗'}"
                           for a, b, ok in zip(r["theirs"], r["ours"], r["within"]))
        lines.append(f"| {r['network']} | {r['cells']} | {r['failed']} | {cells} |")
    agree = sum(all(r["within"]) for r in rows)
    lines += ["", f"Networks where every reading is within {TOLERANCE}: {agree} of {len(rows)}."]
    return "\n".join(lines)


def _plot(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    columns = min(5, len(rows))
    lines = -(-len(rows) // columns)
    fig, axes = plt.subplots(lines, columns, figsize=(3.2 * columns, 2.9 * lines),
                             sharey=True, squeeze=False)
    for ax in axes.ravel()[len(rows):]:
        ax.set_visible(False)
    for ax, r in zip(axes.ravel(), rows):
        ax.plot(r["their_loops"], r["their_curve"], color="0.5", label="their code (mean)")
        ax.plot(LOOPS, r["theirs"], "o", color="0.3", label="their code at mean loop k")
        ax.plot(LOOPS, r["ours"], "s", mfc="none", color="C0", label="cellsynth --authors")
        ax.set_title(f"{r['network']}, N = {r['cells']}", fontsize=9)
        ax.set_xlabel("mean loops completed")
        ax.set_xlim(0, max(LOOPS) + 0.5)
        ax.set_xticks(range(0, max(LOOPS) + 1))
    for ax in axes[:, 0]:
        ax.set_ylabel("share on the target's route")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
