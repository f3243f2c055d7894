"""The ``cellsynth`` command line.

Every subcommand that reports takes ``--format text|markdown|json`` and
``--json FILE`` (the JSON form written to a file besides what is printed).
Bad input of any kind ends in one line on standard error and exit status 2;
an internal failure (a bug) exits 1 with its traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from pathlib import Path
from typing import Any, Callable, Sequence

from ._errors import CellsynthError

__all__ = ["main", "build_parser"]


class _UsageError(CellsynthError):
    """A command line argparse rejected."""


class _Parser(argparse.ArgumentParser):
    # argparse prints usage plus a message and exits; SPEC §8 wants one line and exit 2.
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _add_report_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--format", choices=("text", "markdown", "json"), default="text",
                        help="report format on standard output (default: text)")
    parser.add_argument("--json", metavar="FILE", type=Path,
                        help="also write the JSON report to FILE")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = _Parser(prog="cellsynth", description="Hardware-design toolchain for "
                     "synthetic cells that learn a cyclic maze.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    budget = sub.add_parser("budget", help="the bit budget of a maze and everything behind it")
    budget.add_argument("maze", metavar="MAZE", help="maze file or bundled maze name")
    budget.add_argument("--max-steps", type=int, default=200_000,
                        help="branch decisions to spend enumerating inside cycles "
                             "(default: 200000)")
    _add_report_options(budget)
    budget.set_defaults(handler=_budget)
    compile_ = sub.add_parser("compile", help="generate the cell, synthesize it to gates and "
                              "prove the two equivalent")
    compile_.add_argument("maze", metavar="MAZE", help="maze file or bundled maze name")
    compile_.add_argument("-o", "--output", metavar="DIR", type=Path, required=True,
                          help="folder for cell.il, cell.v, netlist.json, report.json, report.md")
    compile_.add_argument("--encodings", default="fields,packed,one-hot",
                          help="encodings synthesized side by side (default: all three)")
    compile_.add_argument("--no-prove", action="store_true",
                          help="skip the equivalence proof (equivalence: 'not checked')")
    _add_report_options(compile_)
    compile_.set_defaults(handler=_compile)
    for add in (_add_simulate, _add_compare, _add_chain, _add_faults, _add_bench, _add_sweep,
                _add_paper):
        add(sub)
    return parser


def _add_sim_params(parser: argparse.ArgumentParser, skip: tuple[str, ...] = ()) -> None:
    for flag, kind, what in (("--cells", int, "M"), ("--loops", int, "loops"),
                             ("--seed", int, "seed"), ("--rho", float, "rho"),
                             ("--p-fp", float, "false-positive probability"),
                             ("--p-fn", float, "false-negative probability"),
                             ("--p-lost", float, "global per-loop loss probability"),
                             ("--p-decay", float, "success-bit decay probability"),
                             ("--p-flip", float, "bit-flip probability")):
        if flag not in skip:
            parser.add_argument(flag, type=kind, default=None,
                                help=f"{what} (SPEC section 5 default)")
    parser.add_argument("--scheduler", choices=("matching", "sequential"), default=None)
    parser.add_argument("--init-success", choices=("random", "zero"), default=None)
    parser.add_argument("--targets", default=None, help="target nodes, comma-separated")


def _add_simulate(sub: Any) -> None:
    sim = sub.add_parser("simulate", help="simulate an ensemble of cells")
    sim.add_argument("source", metavar="MAZE-or-SCENARIO",
                     help="maze file, bundled maze name, or scenario .toml file")
    sim.add_argument("--backend", default=None, help="model, gate, rtl or count "
                     "(default: model)")
    sim.add_argument("--netlist", type=Path, default=None,
                     help="gate backend: the netlist.json to run (default: synthesize)")
    sim.add_argument("--vcd", type=Path, default=None, help="write a VCD waveform (gate, rtl)")
    sim.add_argument("--trace-cells", default="0", help="cells traced in the VCD, e.g. 0,17")
    _finish(sim, "run_simulate")


def _add_compare(sub: Any) -> None:
    compare = sub.add_parser("compare", help="an ensemble against the particle filter and the "
                             "Bayes limit for several rho")
    compare.add_argument("source", metavar="MAZE-or-SCENARIO")
    compare.add_argument("--backend", default="gate", help="cell backend (default: gate)")
    compare.add_argument("--rho", dest="rhos", default="0.1,1,10", help="rho values, "
                         "comma-separated (default: 0.1,1,10)")
    compare.add_argument("--seeds", type=int, default=5)
    compare.add_argument("--plot", type=Path, default=None, help="write the rho figure here")
    _finish(compare, "run_compare", skip=("--rho",))


def _add_chain(sub: Any) -> None:
    chain = sub.add_parser("chain", help="the whole chain: compile, prove, gate-level "
                           "ensemble, particle-filter check, report")
    chain.add_argument("source", metavar="MAZE", nargs="?", default="circulatory")
    chain.add_argument("-o", "--output", metavar="DIR", type=Path, required=True)
    chain.add_argument("--seeds", type=int, default=5)
    _finish(chain, "run_chain_command")


def _add_faults(sub: Any) -> None:
    faults = sub.add_parser("faults", help="how convergence degrades with defective cells")
    faults.add_argument("source", metavar="MAZE-or-SCENARIO")
    faults.add_argument("--fractions", default="0,0.05,0.1,0.2,0.3,0.5,0.7,0.9",
                        help="defective fractions, comma-separated")
    faults.add_argument("--seeds", type=int, default=3)
    faults.add_argument("--net", default=None, help="the net to hold, e.g. 'success[1]' or "
                        "'direction[0]' (default: a random net per defective cell)")
    faults.add_argument("--value", type=int, choices=(0, 1), default=None,
                        help="stuck-at value (default: random per defective cell)")
    _finish(faults, "run_faults")


def _add_bench(sub: Any) -> None:
    bench = sub.add_parser("bench", help="cell-cycles per second: gate backend against "
                           "Amaranth's simulator, Verilator and the model")
    bench.add_argument("source", metavar="MAZE", nargs="?", default="circulatory")
    bench.add_argument("--sizes", default="10000,1000000", help="ensemble sizes M")
    bench.add_argument("--cycles", type=int, default=8)
    bench.add_argument("--amaranth-cells", type=int, default=10_000,
                       help="most Amaranth instances simulated (default 10000)")
    bench.add_argument("--amaranth-cycles", type=int, default=2,
                       help="cycles Amaranth runs (default 2: it is slow)")
    bench.add_argument("--ppsim-n", type=int, default=10**9,
                       help="population for count backend against ppsim (0: skip)")
    _finish(bench, "run_bench_command", simulation=False)


def _add_sweep(sub: Any) -> None:
    sweep = sub.add_parser("sweep", help="a grid of parameters x seeds into SQLite, resumable")
    sweep.add_argument("sweep", metavar="SWEEP.toml", nargs="?", default=None)
    sweep.add_argument("--db", type=Path, default=None,
                       help="results database (default: SWEEP.db beside the sweep file)")
    sweep.add_argument("--dask", metavar="ADDRESS", default=None,
                       help="run on a Dask cluster at ADDRESS ('local': a 2-worker LocalCluster)")
    sweep.add_argument("--workers", type=int, default=None, help="local pool size")
    sweep.add_argument("--report", metavar="DB", type=Path, default=None,
                       help="summarize a sweep database instead of running")
    sweep.add_argument("--plot", type=Path, default=None, help="with --report: a figure")
    _finish(sweep, "run_sweep_command", simulation=False)


def _add_paper(sub: Any) -> None:
    paper = sub.add_parser("paper", help="run the paper's six experiments: figures and claims")
    paper.add_argument("-o", "--output", metavar="DIR", type=Path, required=True)
    paper.add_argument("--seeds", type=int, default=5, help="seeds per experiment (default 5)")
    _finish(paper, "run_paper_command", simulation=False)


def _finish(parser: argparse.ArgumentParser, handler: str, *, simulation: bool = True,
            skip: tuple[str, ...] = ()) -> None:
    """The options every simulation command shares, the report options, and the handler."""
    if simulation:
        _add_sim_params(parser, skip)
    _add_report_options(parser)
    parser.set_defaults(handler=_lazy(handler))


def _lazy(name: str) -> Callable[[argparse.Namespace], tuple[str, dict[str, Any]]]:
    """A handler living in cellsynth.sim, imported only when its command runs."""
    def handler(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
        from cellsynth.sim import _cli

        return getattr(_cli, name)(args)
    return handler


def _budget(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    from ._compile import compile_maze
    from ._load import load_maze
    from ._report import budget_json, budget_report

    compiled = compile_maze(load_maze(args.maze), max_steps=args.max_steps)
    return budget_report(compiled, args.format), budget_json(compiled)


def _compile(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    from ._build import compile_cell, write_artifacts
    from ._compile import compile_maze
    from ._load import load_maze

    known = ("fields", "packed", "one-hot")
    encodings = [e.strip() for e in args.encodings.split(",") if e.strip()]
    for encoding in encodings:
        if encoding not in known:
            raise CellsynthError(f"Unknown encoding {encoding!r}; expected some of "
                                 f"{', '.join(known)}")
    compiled = compile_maze(load_maze(args.maze))
    synthesis, report = compile_cell(compiled, encodings=encodings, prove=not args.no_prove)
    write_artifacts(compiled, synthesis, report, args.output)
    if args.format == "json":
        return json.dumps(report, indent=2), report
    return _compile_text(report, args.output, args.format == "markdown"), report


def _compile_text(report: dict[str, Any], out: Path, md: bool) -> str:
    from ._report import format_table

    rows = [("encoding", "flip-flops", "gates", "depth", "transistors", "equivalence")]
    for row in report["encodings"]:
        rows.append((row["encoding"], "-", "-", "-", "-", "skipped") if "skipped" in row else
                    (row["encoding"], str(row["flip_flops"]), str(row["gate_count"]),
                     str(row["logic_depth"]), str(row["transistors"]), row["equivalence"]))
    table = format_table(rows[0], rows[1:], md, "l" * 6)
    return (f"Cell for maze {report['maze']!r}: B = {report['B']}, {report['flip_flops']} "
            f"flip-flops, {report['gate_count']} gates, equivalence {report['equivalence']}\n\n"
            f"{table}\n\nWrote cell.il, cell.v, netlist.json, report.json, report.md to {out}")


def _emit(args: argparse.Namespace, text: str, data: dict[str, Any]) -> None:
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(data, indent=2) + "\n")
        except OSError as error:
            raise CellsynthError(f"Cannot write {str(args.json)!r}: {error.strerror}") from None
    print(text)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        handler: Callable[[argparse.Namespace], tuple[str, dict[str, Any]]] = args.handler
        text, data = handler(args)
        _emit(args, text, data)
        return 0
    except CellsynthError as error:
        print(f"cellsynth: error: {_one_line(str(error))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cellsynth: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception:  # a bug: say so, with the traceback for the report
        traceback.print_exc()
        print("cellsynth: internal error (a bug; please report it with the traceback above)",
              file=sys.stderr)
        return 1


def _one_line(message: str) -> str:
    return " ".join(message.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
