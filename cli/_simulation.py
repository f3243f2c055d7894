"""The simulation subcommands: ``simulate``, ``compare``, ``chain`` and ``faults``.

Each takes a maze or a scenario file, with docs/ensemble.md's parameters on the
command line overriding the scenario's; long runs show a progress bar when
standard error is a terminal.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

from cellsynth import compiler, hdl, sim

from ._hardware import positive_ns
from ._options import (
    ProgressBar,
    add_report_options,
    add_sim_params,
    count,
    figure_file,
    numbers,
    output_dir,
    output_file,
    scenario_from_args,
)

__all__ = ["add_simulate", "add_compare", "add_chain", "add_faults"]


#: What ``compare`` and ``chain`` run for a maze, where docs/ensemble.md's defaults differ:
#: 15 loops, time enough to converge at the rho they compare. ``faults`` runs 20.
COMPARE_BASE = sim.Params(loops=15)
FAULTS_BASE = sim.Params(loops=20)


def add_simulate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", metavar="MAZE-or-SCENARIO",
                        help="maze file, bundled maze name, or scenario .toml file")
    parser.add_argument("--backend", default=None, help="model, gate, rtl or count "
                        "(default: model)")
    parser.add_argument("--netlist", type=Path, default=None,
                        help="gate or count backend: the netlist.json to run (default: "
                             "synthesize)")
    parser.add_argument("--unproved", action="store_true",
                        help="run a --netlist without proving it equivalent to the maze's cell")
    parser.add_argument("--vcd", type=output_file, default=None,
                        help="write a VCD waveform (gate, rtl)")
    parser.add_argument("--trace-cells", default=None,
                        help="with --vcd: the cells traced, e.g. 0,17 (default 0)")
    parser.add_argument("--threads", type=count(1), default=None,
                        help="threads the run uses at most (default: CELLSYNTH_THREADS, else "
                             "the CPUs free to the process); never changes the history")
    parser.add_argument("--walks", choices=sim.WALKS, default="auto",
                        help="how walks are computed: tables for small mazes, by path where "
                             "the compiler listed every walk, else node by node (auto); or "
                             "always tables, paths or nodes; the history is the same")
    parser.add_argument("--workers", type=count(1), default=None,
                        help="run the one ensemble over N local worker processes (a Dask "
                             "cluster made for the run; 1: this process); the history is the "
                             "same (default: one process, no partitions)")
    parser.add_argument("--cluster", metavar="ADDRESS", default=None,
                        help="run the one ensemble on the existing Dask cluster whose "
                             "scheduler is at ADDRESS (tcp://host:8786), a partition a worker "
                             "unless --workers says")
    parser.add_argument("--checkpoint", metavar="DIR", type=Path, default=None,
                        help="with --workers or --cluster: keep the last completed loop in "
                             "DIR, and resume the run DIR holds from it")
    parser.add_argument("--density", type=figure_file, default=None,
                        help="write the density plot (where the cells walk) at loops 0, T/4, "
                             "T/2 and T here (.png)")
    parser.add_argument("--animate", type=output_file, default=None,
                        help="write the density over every loop as an animation here (.gif, "
                             "or .mp4 where ffmpeg is installed)")
    parser.add_argument("--activity", metavar="FILE.saif", type=output_file, default=None,
                        help="gate backend: count every net's toggles over all cells and "
                             "write them here as SAIF (the cells walk by path; the history "
                             "is the same)")
    parser.add_argument("--liberty", metavar="FILE", type=Path, default=None,
                        help="with --activity: run the cell mapped onto this standard-cell "
                             "library, name the SAIF's nets as the mapped Verilog does, and "
                             "report power and energy per loop and per detection")
    parser.add_argument("--clock-ns", type=positive_ns, default=None,
                        help="with --activity: the clock period of the SAIF's times and the "
                             "power (default: 10)")
    add_sim_params(parser)
    add_report_options(parser)
    parser.set_defaults(handler=run_simulate)


def add_compare(comp: argparse.ArgumentParser) -> None:
    comp.add_argument("source", metavar="MAZE-or-SCENARIO")
    comp.add_argument("--backend", default="gate", help="cell backend (default: gate)")
    comp.add_argument("--rho", dest="rhos", default=None, help="rho values, "
                      "comma-separated (default: 0.1,1,10); under --physics transit, "
                      "p_meet values (default: 0.1,0.5,1)")
    comp.add_argument("--seeds", type=count(1), default=5,
                      help="independent runs a side (ensemble and filter) at each rho")
    comp.add_argument("--plot", type=figure_file, default=None, help="write the rho figure here")
    add_sim_params(comp, skip=("--rho",), base=COMPARE_BASE)
    add_report_options(comp)
    comp.set_defaults(handler=run_compare)


def add_chain(chain: argparse.ArgumentParser) -> None:
    chain.add_argument("source", metavar="MAZE", nargs="?", default="circulatory")
    chain.add_argument("-o", "--output", metavar="DIR", type=output_dir, required=True,
                       help="folder for the cell, the netlist, the report and its figures")
    chain.add_argument("--seeds", type=count(1), default=5,
                       help="independent runs a side (ensemble and filter) at each rho")
    add_sim_params(chain, base=COMPARE_BASE)
    add_report_options(chain)
    chain.set_defaults(handler=run_chain_command)


def add_faults(faults: argparse.ArgumentParser) -> None:
    faults.add_argument("source", metavar="MAZE-or-SCENARIO")
    faults.add_argument("--fractions", default="0,0.05,0.1,0.2,0.3,0.5,0.7,0.9",
                        help="defective fractions, comma-separated")
    faults.add_argument("--seeds", type=count(1), default=3,
                        help="runs at each defective fraction")
    faults.add_argument("--net", default=None, help="the net to hold, e.g. 'success[1]' or "
                        "'direction[0]' (default: a random net per defective cell)")
    faults.add_argument("--value", type=int, choices=(0, 1), default=None,
                        help="stuck-at value (default: random per defective cell)")
    add_sim_params(faults, base=FAULTS_BASE)
    add_report_options(faults)
    faults.set_defaults(handler=run_faults)


def _simulator(scenario: sim.Scenario, args: argparse.Namespace,
               netlist: hdl.Netlist | None, activity: sim.Activity | None = None
               ) -> sim.Simulator:
    """The scenario's simulator, bound to the checked netlist and a VCD trace where asked."""
    trace = None
    if args.trace_cells is not None and args.vcd is None:
        raise sim.ScenarioError("--trace-cells goes with --vcd")
    if args.vcd is not None:
        try:
            cells = [int(c) for c in str(args.trace_cells or "0").split(",") if c.strip()]
        except ValueError:
            raise sim.ScenarioError(f"--trace-cells must be cell numbers separated by commas, "
                                    f"not {args.trace_cells!r}") from None
        bad = [c for c in cells if not 0 <= c < scenario.params.cells]
        if bad:
            raise sim.ScenarioError(f"Traced cell {bad[0]!r} is not among the "
                                    f"{scenario.params.cells} cells")
        trace = (args.vcd, cells)
    spread = {"workers": args.workers, "cluster": args.cluster, "checkpoint": args.checkpoint}
    if any(v is not None for v in spread.values()):
        if args.threads is not None:
            raise sim.ScenarioError("--threads sets one process's threads; a distributed run "
                                    "gives each worker its share of the CPUs")
        if args.checkpoint is not None and args.workers is None and args.cluster is None:
            raise sim.ScenarioError("--checkpoint goes with --workers or --cluster")
        return sim.simulator(scenario.backend, netlist=netlist, trace=trace, walks=args.walks,
                             activity=activity, **spread)
    return sim.simulator(scenario.backend, netlist=netlist, trace=trace, walks=args.walks,
                         execution=sim.Execution(threads=args.threads), activity=activity)


def _netlist_check(scenario: sim.Scenario, args: argparse.Namespace
                   ) -> tuple[hdl.Netlist | None, dict[str, str] | None]:
    """A ``--netlist`` is untrusted: read and parsed once (malformed is one line), and proved
    equivalent to the maze's cell before it runs, unless ``--unproved`` says to run it as it
    is. Returns the netlist and what the output says of it."""
    if args.netlist is None:
        if args.unproved:
            raise sim.ScenarioError("--unproved goes with --netlist")
        return None, None
    text = compiler.read_input(args.netlist, "netlist")
    netlist = hdl.parse_netlist(text)
    if not args.unproved:
        hdl.prove_netlist(scenario.compiled, text)
    return netlist, {"file": str(args.netlist),
                     "equivalence": "not checked" if args.unproved else "proved"}


def run_simulate(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth simulate``."""
    scenario = scenario_from_args(args)
    if args.animate is not None and args.animate.suffix not in sim.ANIMATIONS:
        raise sim.ScenarioError(f"--animate writes {' or '.join(sim.ANIMATIONS)}, not "
                                f"{args.animate.name!r}")
    if args.animate is not None and args.animate.suffix == ".mp4" and not sim.can_write_mp4():
        raise sim.ScenarioError("--animate writes MP4 through ffmpeg, which is not installed; "
                                "write a .gif")
    mapping, liberty = _activity_check(scenario, args)
    netlist, checked = _netlist_check(scenario, args)
    if mapping is not None:
        netlist = hdl.parse_netlist(mapping.gates_json)
        checked = {"file": f"{args.liberty} (the cell mapped onto {mapping.library})",
                   "equivalence": mapping.equivalence}
    activity = None if args.activity is None else sim.Activity()
    run = _simulator(scenario, args, netlist, activity)
    bar = ProgressBar(scenario.params.loops,
                      f"simulate ({scenario.backend}, {scenario.params.cells} cells)")
    try:
        history = run(scenario.compiled, scenario.params, progress=bar)
    finally:
        bar.close()
    loops = scenario.params.loops
    if args.density is not None:
        sim.plot_density(history, sorted({0, loops // 4, loops // 2, loops}), args.density)
    if args.animate is not None:
        sim.animate_density(history, args.animate)
    data = history.as_json()
    if checked is not None:
        data["netlist"] = checked
    power = None
    if activity is not None:
        power = _write_activity(activity, args, mapping, liberty)
        data["activity"] = {"file": str(args.activity), **sim.activity_json(activity, power)}
    if args.format == "json":
        return json.dumps(data, indent=2), data
    text = sim.simulate_report(history, args.format)
    if checked is not None:
        text += (f"\n\nNetlist {checked['file']}: equivalence to the maze's cell "
                 f"{checked['equivalence']}")
    if activity is not None:
        text += f"\n\n{sim.activity_report(activity, power, args.format)}"
        text += f"\n\nWrote the activity to {args.activity}"
    return text, data


def _activity_check(scenario: sim.Scenario, args: argparse.Namespace
                    ) -> tuple[hdl.LibraryMapping | None, str | None]:
    """``--activity``'s options checked before any work; with ``--liberty``, the cell
    mapped onto the library (proved equivalent), and the library's text."""
    if args.activity is None:
        if args.liberty is not None or args.clock_ns is not None:
            raise sim.ScenarioError("--liberty and --clock-ns go with --activity")
        return None, None
    if scenario.backend != "gate":
        raise sim.ScenarioError(f"--activity counts the gate backend's nets; the backend is "
                                f"{scenario.backend!r}")
    if args.liberty is None:
        return None, None
    if args.netlist is not None:
        raise sim.ScenarioError("--liberty runs the cell mapped onto the library; it takes "
                                "no --netlist")
    liberty = compiler.read_input(args.liberty, "Liberty file")
    rtlil = hdl.build_cell(scenario.compiled, cmos=False).rtlil
    return hdl.map_to_liberty(rtlil, liberty), liberty


def _write_activity(activity: sim.Activity, args: argparse.Namespace,
                    mapping: hdl.LibraryMapping | None, liberty: str | None
                    ) -> hdl.Power | None:
    """The SAIF written (the mapped cell's wires, else the run's netlist's), and the power
    on the library where one was given."""
    clock = args.clock_ns or hdl.DEFAULT_CLOCK_NS
    wires = (activity.netlist.names if mapping is None
             else sim.library_wires(mapping, activity.netlist))
    args.activity.parent.mkdir(parents=True, exist_ok=True)
    args.activity.write_text(sim.saif(activity, wires, clock, hdl.TOP))
    if mapping is None or liberty is None:
        return None
    return sim.library_power(activity, mapping, liberty, clock)


def run_compare(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth compare``."""
    scenario = scenario_from_args(args, COMPARE_BASE)
    axis = sim.axis_of(scenario.params)
    given = args.rhos or ("0.1,0.5,1" if scenario.params.transit else "0.1,1,10")
    rhos = numbers(given, "--rho")
    for rho in rhos:
        scenario.params.with_(**{axis: rho})  # validates each value before any work
    sim.at_loops(scenario.compiled, scenario.params)
    sim.simulator(scenario.backend)               # an unknown name fails before any work
    bar = ProgressBar(args.seeds * (len(rhos) + 2), "compare")
    try:
        result = sim.compare(scenario.compiled, scenario.params, scenario.backend, rhos,
                             args.seeds, progress=bar)
    finally:
        bar.close()
    if args.plot is not None:
        sim.save_comparison_plot(result, args.plot)
    return sim.comparison_report(result, args.format), result.as_json()


def run_chain_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth chain``: the whole chain into ``args.output``."""
    scenario = scenario_from_args(args, COMPARE_BASE)
    bar = ProgressBar(4, "chain")
    try:
        reports, data = sim.run_chain(scenario.compiled, args.output, params=scenario.params,
                                      seeds=args.seeds, progress=bar)
    finally:
        bar.close()
    if args.format == "json":
        return json.dumps(data, indent=2), data
    return f"{reports[args.format]}\nWritten to {args.output}", data


def run_faults(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth faults``: the defect sweep at gate level."""
    fractions = numbers(args.fractions, "--fractions")
    if any(not 0 <= f <= 1 for f in fractions):
        raise sim.ScenarioError(f"--fractions must lie in [0, 1], not {args.fractions!r}")
    scenario = scenario_from_args(args, FAULTS_BASE)
    seeds = args.seeds
    netlist = hdl.synthesized_netlist(scenario.compiled)
    net, fault = None, "one random stuck-at fault each"
    if args.net is not None:
        name, _, bit = args.net.rstrip("]").partition("[")
        try:
            net = netlist.net(name, int(bit or 0))
        except (ValueError, compiler.CellsynthError) as error:
            raise sim.ScenarioError(f"--net {args.net!r}: {error}") from None
        fault = f"{args.net} stuck at {args.value if args.value is not None else 'random'}"
    bar = ProgressBar(len(fractions) * seeds, "faults")
    try:
        rows = sim.defect_sweep(scenario.compiled, scenario.params, netlist, fractions, seeds, net,
                                args.value, progress=bar)
    finally:
        bar.close()
    data = {"schema_version": compiler.SCHEMA_VERSION, "maze": scenario.compiled.maze.name,
            "params": scenario.params.as_dict(),
            "fault": fault, "rows": [asdict(r) for r in rows]}
    if args.format == "json":
        return json.dumps(data, indent=2), data
    return sim.defect_report(scenario.compiled, rows, seeds, fault, args.format), data
