"""The simulation subcommands: ``simulate``, ``compare``, ``chain``, ``faults``, ``paper``.

Each takes a maze or a scenario file, with SPEC §5's parameters on the
command line overriding the scenario's; long runs show a progress bar when
standard error is a terminal.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from typing import Any

from cellsynth.compiler import CellsynthError, ScenarioError, compile_maze, load_maze

from ._backends import backend_named, run_named
from ._harness import simulate
from ._params import Params, resolve_nodes
from ._report import simulate_report
from ._scenario import Scenario, load_scenario

__all__ = ["run_simulate", "run_compare", "run_chain_command", "run_faults",
           "run_paper_command", "run_bench_command", "run_sweep_command", "progress_bar"]

_FLAGS = ("cells", "loops", "seed", "rho", "p_fp", "p_fn", "p_lost", "p_decay", "p_flip",
          "scheduler", "init_success")


def _scenario(args: argparse.Namespace, base: Params | None = None) -> Scenario:
    if str(args.source).endswith(".toml"):
        scenario = load_scenario(args.source)
    else:
        scenario = Scenario(compile_maze(load_maze(args.source)), base or Params())
    changes = {flag: getattr(args, flag) for flag in _FLAGS
               if getattr(args, flag, None) is not None}
    if args.targets is not None:
        names = [t.strip() for t in args.targets.split(",") if t.strip()]
        changes["schedule"] = ((1, resolve_nodes(scenario.compiled, names, "Target")),)
    backend = getattr(args, "backend", None) or scenario.backend
    return Scenario(scenario.compiled, scenario.params.with_(**changes), backend,
                    scenario.description)


class progress_bar:
    """A tqdm bar on standard error when it is a terminal; silent otherwise."""

    def __init__(self, total: int, label: str) -> None:
        self.bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, leave=False)

    def __call__(self, done: int) -> None:
        if self.bar is not None:
            self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _factory(scenario: Scenario, args: argparse.Namespace):
    """The backend, bound to a netlist file and a VCD trace where the options ask."""
    netlist, vcd = getattr(args, "netlist", None), getattr(args, "vcd", None)
    trace = None
    if vcd is not None:
        try:
            cells = [int(c) for c in str(args.trace_cells).split(",") if c.strip()]
        except ValueError:
            raise ScenarioError(f"--trace-cells must be cell numbers separated by commas, "
                                f"not {args.trace_cells!r}") from None
        bad = [c for c in cells if not 0 <= c < scenario.params.cells]
        if bad:
            raise ScenarioError(f"Traced cell {bad[0]!r} is not among the "
                                f"{scenario.params.cells} cells")
        trace = (vcd, cells)
    if scenario.backend == "gate" and (netlist is not None or trace is not None):
        from ._gate import gate_backend

        return gate_backend(netlist, trace=trace)
    if scenario.backend == "rtl" and trace is not None:
        from ._rtl import rtl_backend

        return rtl_backend(trace=trace)
    if netlist is not None or trace is not None:
        raise ScenarioError(f"--netlist and --vcd need the gate (or, for --vcd, the rtl) "
                            f"backend, not {scenario.backend!r}")
    return backend_named(scenario.backend)


def run_simulate(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth simulate``."""
    scenario = _scenario(args)
    bar = progress_bar(scenario.params.loops, f"{scenario.backend} x{scenario.params.cells}")
    try:
        if scenario.backend == "count" and args.netlist is None and args.vcd is None:
            history = run_named(scenario.compiled, scenario.params, "count", progress=bar)
        else:
            history = simulate(scenario.compiled, scenario.params, _factory(scenario, args),
                               progress=bar)
    finally:
        bar.close()
    return simulate_report(history, args.format), history.as_json()


def _numbers(text: str, what: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ScenarioError(f"{what} must be numbers separated by commas, not {text!r}") from None
    if not values:
        raise ScenarioError(f"{what} is empty")
    return values


def _positive(value: int, what: str) -> int:
    if value < 1:
        raise ScenarioError(f"{what} must be positive, not {value!r}")
    return value


def run_compare(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth compare``."""
    from ._compare import compare, comparison_report, save_comparison_plot

    rhos = _numbers(args.rhos, "--rho")
    scenario = _scenario(args, Params(loops=15))
    for rho in rhos:
        scenario.params.with_(rho=rho)        # validates each value
    if scenario.backend != "count":
        backend_named(scenario.backend)       # an unknown name fails before any work
    result = compare(scenario.compiled, scenario.params, scenario.backend, rhos,
                     _positive(args.seeds, "--seeds"))
    if args.plot is not None:
        save_comparison_plot(result, args.plot)
    return comparison_report(result, args.format), result.as_json()


def run_chain_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth chain``: the whole chain into ``args.output``."""
    from ._chain import run_chain

    scenario = _scenario(args, Params(loops=15))
    bar = progress_bar(4, "chain")
    try:
        text, data = run_chain(scenario.compiled, args.output, params=scenario.params,
                               seeds=_positive(args.seeds, "--seeds"), progress=bar)
    finally:
        bar.close()
    if args.format == "json":
        return json.dumps(data, indent=2), data
    return f"{text}\nWritten to {args.output}", data


def run_faults(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth faults``: the defect sweep at gate level."""
    from ._faults import defect_report, defect_sweep
    from ._gate import synthesized_netlist

    fractions = _numbers(args.fractions, "--fractions")
    if any(not 0 <= f <= 1 for f in fractions):
        raise ScenarioError(f"--fractions must lie in [0, 1], not {args.fractions!r}")
    scenario = _scenario(args, Params(loops=20))
    seeds = _positive(args.seeds, "--seeds")
    netlist = synthesized_netlist(scenario.compiled)
    net, fault = None, "one random stuck-at fault each"
    if args.net is not None:
        name, _, bit = args.net.rstrip("]").partition("[")
        try:
            net = netlist.net(name, int(bit or 0))
        except (ValueError, CellsynthError) as error:
            raise ScenarioError(f"--net {args.net!r}: {error}") from None
        fault = f"{args.net} stuck at {args.value if args.value is not None else 'random'}"
    rows = defect_sweep(scenario.compiled, scenario.params, netlist, fractions, seeds, net,
                        args.value)
    data = {"maze": scenario.compiled.maze.name, "params": scenario.params.as_dict(),
            "fault": fault, "rows": [asdict(r) for r in rows]}
    if args.format == "json":
        return json.dumps(data, indent=2), data
    return defect_report(scenario.compiled, rows, seeds, fault, args.format == "markdown"), data


def run_paper_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth paper``: the six experiments into ``args.output``."""
    from ._paper import EXPERIMENTS, claims_markdown, run_paper

    seeds = _positive(args.seeds, "--seeds")
    bar = progress_bar(len(EXPERIMENTS), "paper")
    try:
        claims = run_paper(args.output, seeds, progress=bar)
    finally:
        bar.close()
    data = {"seeds": seeds, "claims": [asdict(c) for c in claims]}
    if args.format == "json":
        return json.dumps(data, indent=2), data
    return f"{claims_markdown(claims, seeds)}\nFigures and claims written to {args.output}", data


def run_bench_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth bench``."""
    from ._bench import bench_report, run_bench

    sizes = tuple(int(v) for v in _numbers(args.sizes, "--sizes"))
    if any(v < 2 for v in sizes):
        raise ScenarioError(f"--sizes must be at least 2 cells each, not {args.sizes!r}")
    data = run_bench(compile_maze(load_maze(args.source)), sizes,
                     _positive(args.cycles, "--cycles"),
                     _positive(args.amaranth_cells, "--amaranth-cells"),
                     _positive(args.amaranth_cycles, "--amaranth-cycles"), max(args.ppsim_n, 0))
    if args.format == "json":
        return json.dumps(data, indent=2), data
    return bench_report(data), data


def run_sweep_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth sweep``: run a sweep file, or ``--report`` a database."""
    from pathlib import Path

    from ._sweep import load_sweep, run_sweep, sweep_report

    if args.report is not None:
        text, data = sweep_report(args.report, args.plot)
        return (json.dumps(data, indent=2) if args.format == "json" else text), data
    if args.sweep is None:
        raise ScenarioError("Give a sweep file, or --report DB")
    sweep = load_sweep(args.sweep)
    db = args.db if args.db is not None else Path(args.sweep).with_suffix(".db")
    bar = _SweepBar()
    try:
        counts = run_sweep(sweep, db, dask=args.dask, workers=args.workers, progress=bar)
    finally:
        bar.close()
    data = {"db": str(db), **counts}
    text = (f"Sweep {args.sweep}: {counts['ran']} runs done now, {counts['already']} found "
            f"done before, {counts['total']} in all; results in {db}")
    return (json.dumps(data, indent=2) if args.format == "json" else text), data


class _SweepBar(progress_bar):
    def __init__(self) -> None:
        super().__init__(0, "sweep")

    def __call__(self, done: int, total: int = 0) -> None:  # type: ignore[override]
        if self.bar is not None:
            self.bar.total = total
            self.bar.update(done - self.bar.n)
