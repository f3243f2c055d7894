"""The ``cellsynth`` command line (the top layer: it only parses, calls and prints).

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
from collections.abc import Sequence
from typing import Any

from cellsynth.compiler import CellsynthError

from . import __version__
from ._hardware import add_budget, add_compile
from ._mazes import add_maze
from ._options import Handler, Parser
from ._paths import check_paths
from ._physics import add_physics
from ._simulation import add_chain, add_compare, add_faults, add_simulate
from ._studies import add_bench, add_paper, add_routes, add_rules, add_sweep
from ._warm import add_warm, notice_first_run

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = Parser(prog="cellsynth", description="Hardware-design toolchain for "
                    "synthetic cells that learn a cyclic maze.")
    parser.add_argument("--version", action="version", version=f"cellsynth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for add in (add_maze, add_budget, add_compile, add_simulate, add_compare, add_chain, add_faults,
                add_bench, add_sweep, add_paper, add_routes, add_rules, add_physics, add_warm):
        add(sub)
    return parser


def _emit(args: argparse.Namespace, text: str, data: dict[str, Any]) -> None:
    if args.json is not None:
        try:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(data, indent=2) + "\n")
        except OSError as error:
            raise CellsynthError(f"Cannot write {str(args.json)!r}: {error.strerror}") from None
    print(text)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        check_paths(args)
        notice_first_run(args)
        handler: Handler = args.handler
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
