"""The study subcommands: ``bench``, ``sweep`` and ``paper``."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cellsynth import compiler, sim

from ._options import (
    ProgressBar,
    add_report_options,
    count,
    figure_file,
    numbers,
    output_dir,
    output_file,
    wholes,
)

__all__ = ["add_bench", "add_sweep", "add_paper", "add_routes", "add_rules"]


def add_bench(bench: argparse.ArgumentParser) -> None:
    bench.add_argument("source", metavar="MAZE", nargs="?", default="circulatory")
    bench.add_argument("--sizes", default="10000,1000000", help="ensemble sizes M")
    bench.add_argument("--cycles", type=count(1), default=8,
                       help="clock cycles each simulator runs the same stimulus for")
    bench.add_argument("--amaranth-cells", type=count(1), default=10_000,
                       help="most Amaranth instances simulated (default 10000)")
    bench.add_argument("--amaranth-cycles", type=count(1), default=2,
                       help="cycles Amaranth runs (default 2: it is slow)")
    bench.add_argument("--e2e-sizes", default="10000,1000000,10000000",
                       help="ensemble sizes of the end-to-end section (simulate, model and "
                            "gate); 0 leaves it out")
    bench.add_argument("--e2e-loops", type=count(1), default=30,
                       help="loops of each end-to-end run (default 30, simulate's default)")
    bench.add_argument("--ppsim-n", type=count(0), default=10**9,
                       help="population for count backend against ppsim (0: skip)")
    bench.add_argument("--large-cells", type=count(0), default=100_000,
                       help="cells of the large mazes' section (circulatory beside vascular "
                            "trees of up to 304 intersections, one thread; default 100000, "
                            "0 leaves it out)")
    bench.add_argument("--large-loops", type=count(1), default=10,
                       help="loops of each large-maze run (default 10)")
    bench.add_argument("--transit-cells", type=count(0), default=1_000_000,
                       help="cells of the transit section (transit beside the loop model on "
                            "the maze, gate, one thread; default 1000000, 0 leaves it out)")
    add_report_options(bench)
    bench.set_defaults(handler=run_bench_command)


def add_sweep(sweep: argparse.ArgumentParser) -> None:
    sweep.add_argument("sweep", metavar="SWEEP.toml", nargs="?", default=None)
    sweep.add_argument("--db", type=output_file, default=None,
                       help="results database (default: SWEEP.db beside the sweep file)")
    sweep.add_argument("--dask", metavar="ADDRESS", default=None,
                       help="run on a Dask cluster at ADDRESS ('local': a 2-worker LocalCluster)")
    sweep.add_argument("--workers", type=count(1), default=None, help="local pool size")
    sweep.add_argument("--spread", action="store_true",
                       help="with --dask: one run at a time, each one ensemble over every "
                            "worker of the cluster (model or gate, loop physics)")
    sweep.add_argument("--report", metavar="DB", type=Path, default=None,
                       help="summarize a sweep database instead of running")
    sweep.add_argument("--plot", type=figure_file, default=None, help="with --report: a figure")
    add_report_options(sweep)
    sweep.set_defaults(handler=run_sweep_command)


def add_paper(paper: argparse.ArgumentParser) -> None:
    paper.add_argument("-o", "--output", metavar="DIR", type=output_dir, required=True,
                       help="folder for the figures and their data")
    paper.add_argument("--seeds", type=count(1), default=5, help="seeds per experiment (default 5)")
    add_report_options(paper)
    paper.set_defaults(handler=run_paper_command)


def add_routes(routes: argparse.ArgumentParser) -> None:
    routes.add_argument("-o", "--output", metavar="DIR", type=output_dir, required=True,
                        help="folder for the report and its figures")
    routes.add_argument("--seeds", type=count(1), default=10, help="seeds per maze (default 10)")
    routes.add_argument("--cells", type=count(1), default=1000, help="M, the cells")
    routes.add_argument("--loops", type=count(1), default=30, help="loops")
    add_report_options(routes)
    routes.set_defaults(handler=run_routes_command)


def run_routes_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth routes``: the credit study into ``args.output``."""
    seeds = args.seeds
    params = sim.Params(cells=args.cells, loops=args.loops)
    bar = ProgressBar(len(sim.ROUTE_MAZES), "routes")
    try:
        rows, curves = sim.route_study(seeds, params, progress=bar)
    finally:
        bar.close()
    try:
        args.output.mkdir(parents=True, exist_ok=True)
        (args.output / "routes.md").write_text(sim.routes_report(rows, seeds, "markdown"))
        (args.output / "routes.json").write_text(sim.routes_report(rows, seeds, "json") + "\n")
    except OSError as error:
        raise sim.ScenarioError(f"Cannot write into {str(args.output)!r}: "
                                f"{error.strerror}") from None
    sim.plot_routes(curves, args.output / "routes.png")
    data = json.loads(sim.routes_report(rows, seeds, "json"))
    text = sim.routes_report(rows, seeds, args.format)
    if args.format != "json":
        text += f"\nTable and figure written to {args.output}"
    return text, data


def add_rules(rules: argparse.ArgumentParser) -> None:
    rules.add_argument("-o", "--output", metavar="DIR", type=output_dir, required=True,
                       help="folder for the report and its figures")
    rules.add_argument("--mazes", default=",".join(sim.RULE_MAZES),
                       help=f"mazes, comma-separated: files or names (default: "
                            f"{', '.join(sim.RULE_MAZES)})")
    rules.add_argument("--rules", default=",".join(compiler.STUDIED_RULES),
                       help="encounter rules compared, some of "
                            f"{', '.join(compiler.RULES)} (default: "
                            f"{','.join(compiler.STUDIED_RULES)}; teach is whole without a "
                            "timer)")
    rules.add_argument("--credits", default=",".join(compiler.CREDIT_RULES), help="credit rules")
    rules.add_argument("--schedulers", default="matching", help="schedulers, comma-separated")
    rules.add_argument("--rhos", default="1,10,100,1000", help="ρ values (default 1,10,100,1000)")
    rules.add_argument("--runs", type=count(1), default=30, help="runs a side (default 30)")
    rules.add_argument("--cells", type=count(1), default=1000, help="M, the cells")
    rules.add_argument("--loops", type=count(1), default=15, help="loops")
    rules.add_argument("--seed", type=count(0), default=0, help="seed of the first run")
    rules.add_argument("--backend", choices=("model", "gate", "rtl"), default="model",
                       help="the ensembles' backend (the same histories; default model)")
    add_report_options(rules)
    rules.set_defaults(handler=run_rules_command)


def _choices(text: str, allowed: Sequence[str], what: str) -> list[str]:
    chosen = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in chosen if v not in allowed]
    if bad or not chosen:
        raise sim.ScenarioError(f"{what} must be some of {', '.join(allowed)}, not {text!r}")
    return chosen


def _study_maze(name: str) -> compiler.CompiledMaze:
    if name in sim.RULE_MAZES:
        return sim.RULE_MAZES[name]()
    return compiler.compile_maze(compiler.load_maze(name))


def _shifted(bar: ProgressBar, offset: int, done: int) -> None:
    bar(offset + done)


def run_rules_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth rules``: the rule study into ``args.output``."""
    runs = args.runs
    if runs < 3:
        raise sim.ScenarioError(f"--runs must be at least 3 for the two-sample test, not {runs}")
    rules = _choices(args.rules, tuple(compiler.RULES), "--rules")
    credits = _choices(args.credits, compiler.CREDIT_RULES, "--credits")
    schedulers = _choices(args.schedulers, ("matching", "sequential"), "--schedulers")
    rhos = numbers(args.rhos, "--rhos")
    mazes = [_study_maze(m.strip()) for m in args.mazes.split(",") if m.strip()]
    if not mazes:
        raise sim.ScenarioError(f"--mazes names no maze: {args.mazes!r}")
    base = sim.Params(cells=args.cells, loops=args.loops, seed=args.seed)
    per_study = len(rules) * len(schedulers) * len(rhos)
    bar = ProgressBar(per_study * len(mazes) * len(credits), "rules")
    studies: list[sim.RuleStudy] = []
    try:
        for compiled in mazes:
            hardware = sim.rule_hardware(compiled, rules)       # once per maze, both credits
            for credit in credits:
                offset = len(studies) * per_study
                study = sim.rho_axis(compiled, base.with_(credit=credit), rhos, runs, rules=rules,
                                     schedulers=schedulers, backend=args.backend, hardware=False,
                                     progress=functools.partial(_shifted, bar, offset))
                studies.append(dataclasses.replace(study, hardware=hardware))
    finally:
        bar.close()
    try:
        args.output.mkdir(parents=True, exist_ok=True)
        (args.output / "rules.md").write_text(sim.rules_report(studies, "markdown"))
        (args.output / "rules.json").write_text(sim.rules_report(studies, "json") + "\n")
    except OSError as error:
        raise sim.ScenarioError(f"Cannot write into {str(args.output)!r}: "
                                f"{error.strerror}") from None
    sim.plot_rho_axis(studies, args.output / "rules.png")
    text = sim.rules_report(studies, args.format)
    if args.format != "json":
        text += f"\nTable and figure written to {args.output}"
    return text, json.loads(sim.rules_report(studies, "json"))


def run_bench_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth bench``."""
    sizes = tuple(wholes(args.sizes, "--sizes", 2))
    bar = ProgressBar(0, "bench")
    try:
        compiled = compiler.compile_maze(compiler.load_maze(args.source))
        data = sim.bench.run_bench(compiled, sizes, args.cycles, args.amaranth_cells,
                                   args.amaranth_cycles, args.ppsim_n,
                                   tuple(v for v in wholes(args.e2e_sizes, "--e2e-sizes") if v > 0),
                                   args.e2e_loops, args.large_cells, args.large_loops,
                                   args.transit_cells, stage=bar.stage)
    finally:
        bar.close()
    return sim.bench.bench_report(data, args.format), data


def run_sweep_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth sweep``: run a sweep file, or ``--report`` a database."""
    if args.report is not None:
        return sim.sweep_report(args.report, args.plot, args.format)
    if args.plot is not None:
        raise sim.ScenarioError("--plot draws a report: it goes with --report DB")
    if args.sweep is None:
        raise sim.ScenarioError("Give a sweep file, or --report DB")
    sweep = sim.load_sweep(args.sweep)
    db = args.db if args.db is not None else Path(args.sweep).with_suffix(".db")
    bar = ProgressBar(0, "sweep")
    try:
        counts = sim.run_sweep(sweep, db, dask=args.dask, workers=args.workers,
                               spread=args.spread, progress=bar)
    finally:
        bar.close()
    data = {"schema_version": compiler.SCHEMA_VERSION, "db": str(db), **counts}
    text = (f"Sweep {args.sweep}: {counts['ran']} runs done now, {counts['already']} found "
            f"done before, {counts['total']} in all; results in {db}")
    if counts["held"]:
        text += f" ({counts['held']} held by another process sweeping into it)"
    if counts["duplicates"]:
        text += (f" ({counts['duplicates']} duplicate grid point"
                 f"{'s' * (counts['duplicates'] != 1)} or seed{'s' * (counts['duplicates'] != 1)} "
                 f"collapsed)")
    if args.format == "json":
        text = json.dumps(data, indent=2)
    elif args.format == "markdown":
        text = f"# {text}"
    return text, data


def run_paper_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth paper``: the six experiments into ``args.output``."""
    seeds = args.seeds
    bar = ProgressBar(len(sim.EXPERIMENTS), "paper")
    try:
        claims = sim.run_paper(args.output, seeds, progress=bar)
    finally:
        bar.close()
    data = {"schema_version": compiler.SCHEMA_VERSION, "seeds": seeds,
            "claims": [c.as_json() for c in claims]}
    text = sim.claims_report(claims, seeds, args.format)
    if args.format != "json":
        text += f"\nFigures and claims written to {args.output}"
    return text, data
