"""The ``cellsynth`` command line (the top layer: it only parses, calls and prints).

Every subcommand that reports takes ``--format text|markdown|json`` and
``--json FILE`` (the JSON form written to a file besides what is printed).
Bad input of any kind ends in one line on standard error and exit status 2;
an internal failure (a bug) exits 1 with its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import traceback
from collections.abc import Callable, Sequence
from typing import Any

from cellsynth import compiler

from . import __version__
from ._options import Handler, Parser
from ._paths import check_paths
from ._warm import notice_first_run

__all__ = ["main", "build_parser"]


#: Each command: its one-line help, and the function that adds its arguments to its parser
#: as ``module:function`` within this package, imported only for the command that runs
#: (a command's module loads what its handlers need).
COMMANDS: dict[str, tuple[str, str]] = {
    "maze": ("generate a maze: a vascular tree, a random network or a random maze, as a JSON "
             "file", "_mazes:add_maze"),
    "budget": ("the bit budget of a maze and everything behind it", "_hardware:add_budget"),
    "compile": ("generate the cell, synthesize it to gates and prove the two equivalent",
                "_hardware:add_compile"),
    "simulate": ("simulate an ensemble of cells", "_simulation:add_simulate"),
    "compare": ("an ensemble against the particle filter and the Bayes limit for several rho",
                "_simulation:add_compare"),
    "chain": ("the whole chain: compile, prove, gate-level ensemble, particle-filter check, "
              "report", "_simulation:add_chain"),
    "faults": ("how convergence degrades with defective cells", "_simulation:add_faults"),
    "bench": ("cell-cycles per second: gate backend against Amaranth's simulator, Verilator "
              "and the model", "_studies:add_bench"),
    "sweep": ("a grid of parameters x seeds into SQLite, resumable", "_studies:add_sweep"),
    "paper": ("run the paper's six experiments: figures and claims", "_studies:add_paper"),
    "routes": ("do ensembles learn routes several decisions deep? Both credit rules on "
               "vascular trees and random networks", "_studies:add_routes"),
    "rules": ("the encounter rules compared: gates, transistors, and the two-sample test "
              "against the particle filter along ρ", "_studies:add_rules"),
    "physics": ("the loop model against transit physics: loops to convergence and the "
                "two-sample verdicts against the filter", "_physics:add_physics"),
    "warm": ("prepare everything a first run would (Yosys, the simulation kernels) once, so "
             "that later commands start at once", "_warm:add_warm"),
}


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser: every command, with the arguments of each command that
    ``argv`` may run (default: of every command).

    A command's arguments name choices and defaults from the layers below, and loading
    those costs more than most commands' own work; so a command line gets the arguments
    of the command it names, and ``--version``, ``--help`` or a mistyped command none.
    """
    parser = Parser(prog="cellsynth", description="Hardware-design toolchain for "
                    "synthetic cells that learn a cyclic maze.")
    parser.add_argument("--version", action="version", version=f"cellsynth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    # The top level takes no option with a value, so the first word not an option is the
    # command.
    named = None if argv is None else next((a for a in argv if not a.startswith("-")), "")
    for name, (help_, add) in COMMANDS.items():
        command = sub.add_parser(name, help=help_)
        if named is None or named == name:
            _adder(add)(command)
    return parser


def _adder(where: str) -> Callable[[argparse.ArgumentParser], None]:
    """The function ``module:function`` of :data:`COMMANDS` names."""
    module, _, function = where.partition(":")
    adder: Callable[[argparse.ArgumentParser], None] = getattr(
        importlib.import_module(f".{module}", __package__), function)
    return adder


def _emit(args: argparse.Namespace, text: str, data: dict[str, Any]) -> None:
    if args.json is not None:
        try:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(data, indent=2) + "\n")
        except OSError as error:
            raise compiler.CellsynthError(f"Cannot write {str(args.json)!r}: "
                                          f"{error.strerror}") from None
    print(text)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        argv = sys.argv[1:] if argv is None else list(argv)
        args = build_parser(argv).parse_args(argv)
        check_paths(args)
        notice_first_run(args)
        handler: Handler = args.handler
        text, data = handler(args)
        _emit(args, text, data)
        return 0
    except compiler.CellsynthError as error:
        print(f"cellsynth: error: {_one_line(str(error))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cellsynth: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as error:
        # The machine refused a file operation (a full disk, a path that changed since the
        # options were checked): the user's to fix, so one line, not a traceback.
        where = f" {str(error.filename)!r}" if error.filename else ""
        print(f"cellsynth: error: Cannot use{where}: {_one_line(error.strerror or str(error))}",
              file=sys.stderr)
        return 2
    except Exception:  # a bug: say so, with the traceback for the report
        traceback.print_exc()
        print("cellsynth: internal error (a bug; please report it with the traceback above)",
              file=sys.stderr)
        return 1


def _one_line(message: str) -> str:
    return " ".join(message.split())
