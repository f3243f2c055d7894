"""Option plumbing every subcommand shares: report formats, docs/ensemble.md's parameters,
scenarios built from options, number lists, and a progress bar for terminals."""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path
from typing import Any

from cellsynth import compiler, sim

__all__ = ["Handler", "add_report_options", "add_sim_params", "add_rule", "scenario_from_args",
           "numbers", "ProgressBar", "UsageError", "Parser", "output_file",
           "output_dir", "figure_file", "FIGURES", "whole", "count", "wholes"]

#: A subcommand: parsed options in, (what to print, the JSON report) out.
Handler = Callable[[argparse.Namespace], tuple[str, dict[str, Any]]]

_FLAGS = ("cells", "loops", "seed", "rho", "p_fp", "p_fn", "p_lost", "p_decay", "p_flip",
          "scheduler", "init_success", "credit", "physics", "p_dwell", "dwell", "meet",
          "pairs", "p_meet", "record_every")


class UsageError(compiler.CellsynthError):
    """A command line argparse rejected."""


#: argparse's message for a value outside an option's choices (its wording since 3.9).
_INVALID_CHOICE = re.compile(r"invalid choice: '(?P<value>[^']*)' \(choose from (?P<known>.*)\)$")


class _Formatter(argparse.HelpFormatter):
    """Help that ends with each option's default, where it has one its text does not
    already state (None and off flags have none to state)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        none = default is None or default is False or default == argparse.SUPPRESS
        if action.option_strings and not none and "default" not in text:
            text += f" (default: {default})" if text else f"default: {default}"
        return text.replace("%", "%%")


class Parser(argparse.ArgumentParser):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    # argparse prints usage plus a message and exits; docs/formats.md wants one line and exit 2.
    def error(self, message: str) -> None:  # type: ignore[override]
        found = _INVALID_CHOICE.search(message)
        if found:
            known = [k.strip().strip("'") for k in found["known"].split(",")]
            message = message[:found.start()] + (f"invalid choice: {found['value']!r}"
                                                 f"{compiler.did_you_mean(found['value'], known)} "
                                                 f"(choose from {found['known']})")
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _writable_folder(folder: Path) -> bool:
    # Permission bits say nothing for root or on a read-only file system: try it.
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def _creatable(path: Path) -> str | None:
    """Why ``path`` could not be created as a file or folder, or None when it could: its
    nearest existing ancestor must be a folder that takes a new file."""
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                return f"{str(parent)!r} is a file, not a folder"
            if not _writable_folder(parent):
                return f"the folder {str(parent)!r} is not writable"
            return None
    return None


def output_file(text: str) -> Path:
    """An argparse type for a file cellsynth will write: checked before any work starts, so a
    bad path costs one line and no computation. Missing folders are created on writing."""
    if not text:
        raise argparse.ArgumentTypeError("an empty path names no file")
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f"{text!r} is not writable")
    why = None if path.exists() else _creatable(path)
    if why is not None:
        raise argparse.ArgumentTypeError(f"cannot write {text!r}: {why}")
    return path


#: The image formats a figure option writes (matplotlib's, less the raw buffers and those
#: that need more than matplotlib brings).
FIGURES = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")


def figure_file(text: str) -> Path:
    """An argparse type for a figure cellsynth will write (:func:`output_file`), its format
    known from its suffix before any work starts."""
    path = output_file(text)
    if path.suffix.lower().removeprefix(".") not in FIGURES:
        raise argparse.ArgumentTypeError(
            f"{text!r} names no image format cellsynth writes: end it in "
            f"{', '.join('.' + f for f in FIGURES[:-1])} or .{FIGURES[-1]}")
    return path


def output_dir(text: str) -> Path:
    """An argparse type for a folder cellsynth will write into (created if missing),
    checked before any work starts."""
    if not text:
        raise argparse.ArgumentTypeError("an empty path names no folder (use '.' for this one)")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file, not a folder")
    if path.is_dir() and not _writable_folder(path):
        raise argparse.ArgumentTypeError(f"the folder {text!r} is not writable")
    why = None if path.exists() else _creatable(path)
    if why is not None:
        raise argparse.ArgumentTypeError(f"cannot create {text!r}: {why}")
    return path


def add_report_options(parser: argparse.ArgumentParser) -> None:
    """``--format`` and ``--json``, which every reporting subcommand takes."""
    parser.add_argument("--format", choices=compiler.FORMATS, default="text",
                        help="report format on standard output (default: text)")
    parser.add_argument("--json", metavar="FILE", type=output_file,
                        help="also write the JSON report to FILE")


def rule_name(text: str) -> str:
    """An argparse type: an encounter rule's name (one that was renamed says so)."""
    if text in compiler.RENAMED:
        raise argparse.ArgumentTypeError(f"{text!r} {compiler.RENAMED[text]}")
    if text not in compiler.RULES:
        raise argparse.ArgumentTypeError(f"invalid choice: {text!r} (choose from "
                                         f"{', '.join(compiler.RULES)})")
    return text


def add_rule(parser: argparse.ArgumentParser) -> None:
    """The cell's options (docs/cell.md): its encounter rule, the charge, a timer, fresh
    codes, and ``--authors``, all of the authors' at once."""
    group = parser.add_argument_group("the cell (docs/cell.md)")
    group.add_argument("--rule", type=rule_name, default=None, metavar="RULE",
                       help="the encounter rule: paper (the default), keep (successful "
                            "cells never listen), whole (one success bit, the whole policy "
                            "copied) or teach (as whole, a successful listener copying only "
                            "a policy unlike its own: the authors' encounter)")
    group.add_argument("--charge", action="store_true", default=None,
                       help="a listener that takes a field sets that field's success, so "
                            "it tells the route on at once (no extra bits)")
    group.add_argument("--timer", type=count(1), default=None, metavar="L",
                       help="each success field a timer of L steps (ceil(log2(L + 1)) "
                            "bits): loaded by a detection, counted down each step (each "
                            "loop under the loop model); successful while not at 0; "
                            "--p-decay then defaults to 0")
    group.add_argument("--delta", type=count(1), default=None, metavar="STEPS",
                       help="with --timer and --charge: what a charge loads (default L)")
    group.add_argument("--rerandomize", action="store_true", default=None,
                       help="a cell at the start takes a fresh random code for every field "
                            "it is not successful on")
    group.add_argument("--reset", choices=compiler.RESETS, default=None,
                       help="how the flip-flops reset: sync (on a clock edge), async (a "
                            "flip-flop with a clear) or none on the policy flip-flops, which "
                            "the programming encounter sets (default: none, or sync for a "
                            "charged cell: the least logic)")
    group.add_argument("--authors", action="store_true", default=None,
                       help="the paper's authors' cell and dynamics at once: rule teach, "
                            "charge, timer 36, delta 12, rerandomize; transit, dwell "
                            "authors, meetings everywhere, every pair, p_meet 1; p_fp, p_fn "
                            "and p_decay 0 and no cell successful at first unless given "
                            "(docs/transit.md)")


def _spell(name: str, value: Any) -> str:
    """An option as the command line spells it (``--timer 36``; a flag alone for True)."""
    flag = "--" + name.replace("_", "-")
    return flag if value is True else f"{flag} {value}"


def cell_options(args: argparse.Namespace) -> dict[str, Any]:
    """The cell options the command line gives, as :func:`~cellsynth.compiler.compile_maze`
    takes them (``--authors``: the authors' cell, which a contradicting option may not
    change)."""
    given = {name: getattr(args, name, None) for name in compiler.AUTHORS_CELL}
    given = {name: value for name, value in given.items() if value is not None}
    cell = compiler.cell_with_authors(given, bool(getattr(args, "authors", None)), _spell)
    if "delta" in cell and not cell.get("charge"):
        raise compiler.CellsynthError("--delta is what a charge loads into a timer: it needs "
                                      "--charge (and --timer)")
    if getattr(args, "reset", None) is not None:
        cell["reset"] = args.reset
    return cell


def add_sim_params(parser: argparse.ArgumentParser, skip: tuple[str, ...] = (),
                   base: sim.Params | None = None) -> None:
    """docs/ensemble.md's parameters as options; unset ones keep the scenario's value, and
    for a maze ``base``'s (the command's own defaults; None: docs/ensemble.md's)."""
    base = base or sim.Params()

    def default(name: str) -> str:
        return f"(default: the scenario's, else {getattr(base, name)})"

    for flag, kind, what in (("--cells", count(), "M, the cells"), ("--loops", count(), "loops"),
                             ("--seed", count(0), "seed"),
                             ("--rho", float, "rho, encounters a cell a loop"),
                             ("--p-fp", float, "false-positive probability"),
                             ("--p-fn", float, "false-negative probability"),
                             ("--p-lost", float, "global per-loop loss probability"),
                             ("--p-decay", float, "success-bit decay probability"),
                             ("--p-flip", float, "bit-flip probability")):
        if flag not in skip:
            parser.add_argument(flag, type=kind, default=None,
                                help=f"{what} {default(flag[2:].replace('-', '_'))}")
    parser.add_argument("--scheduler", choices=sim.SCHEDULERS, default=None,
                        help="who meets: matching (random matchings, ceil(rho) rounds) or "
                             f"sequential (random pairs in turn) {default('scheduler')}")
    parser.add_argument("--init-success", choices=sim.INIT_SUCCESS, default=None,
                        help="initial success bits: random (fair coins) or zero "
                             f"{default('init_success')}")
    parser.add_argument("--credit", choices=compiler.CREDIT_RULES, default=None,
                        help="which decisions a detection credits: scope (every open "
                             "decision) or region (the last one only) "
                             f"{default('credit')}")
    parser.add_argument("--targets", default=None, help="target nodes, comma-separated")
    add_rule(parser)
    add_transit_params(parser, default)


def add_transit_params(parser: argparse.ArgumentParser, default: Callable[[str], str]) -> None:
    """docs/transit.md's parameters: how cells move, and where and whom they meet."""
    group = parser.add_argument_group("transit physics (docs/transit.md)")
    group.add_argument("--physics", choices=sim.PHYSICS, default=None,
                       help="loop (a whole loop at a time, cells meeting at start: the "
                            "paper's model) or transit (a step at a time, cells meeting "
                            f"where they are) {default('physics')}")
    group.add_argument("--p-dwell", type=float, default=None,
                       help="chance a cell at a node stays a step, where the node gives "
                            f"none {default('p_dwell')}")
    group.add_argument("--dwell", choices=sim.DWELL, default=None,
                       help="given (the nodes' own p_dwell, else --p-dwell) or authors "
                            f"(1/(out-degree + 1) at every node) {default('dwell')}")
    group.add_argument("--meet", choices=sim.MEET, default=None,
                       help=f"where cells meet: at every node or at start {default('meet')}")
    group.add_argument("--pairs", choices=sim.PAIRS, default=None,
                       help="who meets at a node: a random matching, or every pair in a "
                            f"random order {default('pairs')}")
    group.add_argument("--p-meet", type=float, default=None,
                       help=f"chance a pair meets {default('p_meet')}")
    group.add_argument("--record-every", type=count(1), default=None,
                       help="steps between records (default: the scenario's, else the "
                            "maze's shortest loop in steps)")


def scenario_from_args(args: argparse.Namespace, base: sim.Params | None = None) -> sim.Scenario:
    """The scenario a maze or scenario file names, with the options' parameters applied."""
    source = str(args.source)
    changes: dict[str, Any] = {flag: getattr(args, flag) for flag in _FLAGS
                               if getattr(args, flag, None) is not None}
    cell = cell_options(args)
    changes = sim.params_for_cell(changes, authors=bool(getattr(args, "authors", None)),
                                  timer="timer" in cell, spell=_spell)
    if _names_scenario(source):
        scenario = sim.load_scenario(source.removeprefix("scenario:"))
    else:
        # The options' values checked before the maze is read and compiled: a bad one costs
        # a line, not the compiler's start.
        (base or sim.Params()).with_(**changes)
        scenario = sim.Scenario(compiler.compile_maze(compiler.load_maze(source)),
                                base or sim.Params())
    if args.targets is not None:
        names = [t.strip() for t in args.targets.split(",") if t.strip()]
        if not names:
            raise sim.ScenarioError(f"--targets names no node: {args.targets!r}")
        changes["schedule"] = ((1, sim.resolve_nodes(scenario.compiled, names, "Target")),)
    backend = getattr(args, "backend", None)
    backend = scenario.backend if backend is None else backend
    compiled = scenario.compiled.with_cell(cell)
    return sim.Scenario(compiled, scenario.params.with_(**changes), backend, scenario.description)


def _names_scenario(source: str) -> bool:
    """The rule for MAZE-or-SCENARIO: a ``.toml`` file or ``scenario:NAME`` is a scenario;
    a bundled maze's name is that maze (``circulatory``), even where a bundled scenario
    shares it; a name only a bundled scenario has (``moving-target``) is that scenario."""
    if source.endswith(".toml") or source.startswith("scenario:"):
        return True
    # (The maze names asked first: the scenarios' names cost the compiler's start.)
    return source not in compiler.bundled_mazes() and not Path(source).exists() and (
        source in sim.bundled_scenarios())


def numbers(text: str, what: str) -> list[float]:
    """A comma-separated list of numbers, or a one-line error naming the option."""
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise sim.ScenarioError(f"{what} must be numbers separated by commas, not "
                                f"{text!r}") from None
    if not values:
        raise sim.ScenarioError(f"{what} is empty")
    return values


def whole(text: str, least: int = 0) -> int:
    """The whole number ``text`` spells (digits, or exactly, as ``1e6`` or ``2.0``), at least
    ``least``; anything else (``2.7``, ``nan``, ``inf``, ``x``) raises ValueError saying so.

    >>> whole("1e6"), whole("12")
    (1000000, 12)
    """
    text = text.strip()
    _, _, exponent = text.lower().partition("e")
    if exponent.lstrip("+-").isdigit() and abs(int(exponent)) > 300:
        raise ValueError(f"must be a whole number of a sensible size, not {text!r}")
    try:
        exact = Fraction(text)         # 1e30 exactly, not rounded through a float
    except (ValueError, ZeroDivisionError):
        raise ValueError(f"must be a whole number, not {text!r}") from None
    if exact.denominator != 1 or "/" in text:
        raise ValueError(f"must be a whole number, not {text!r}")
    value = int(exact)
    if value < least:
        raise ValueError(f"must be at least {least}, not {text!r}")
    return value


def count(least: int = 0) -> Callable[[str], int]:
    """An argparse type: :func:`whole` numbers of at least ``least``."""
    def parse(text: str) -> int:
        try:
            return whole(text, least)
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
    parse.__name__ = "count"
    return parse


def wholes(text: str, what: str, least: int = 0) -> list[int]:
    """A comma-separated list of :func:`whole` numbers, or a one-line error naming the
    option."""
    try:
        values = [whole(v, least) for v in text.split(",") if v.strip()]
    except ValueError as error:
        raise sim.ScenarioError(f"{what}: each value {error}") from None
    if not values:
        raise sim.ScenarioError(f"{what} is empty")
    return values


class ProgressBar:
    """Progress on standard error: a tqdm bar on a terminal; elsewhere (a log file, CI) a
    line now and then, ``cellsynth: LABEL: 3/10`` or ``cellsynth: LABEL: STAGE``, once the
    command has run :data:`QUIET_SECONDS` (a quick command prints nothing) and at most
    every :data:`LINE_SECONDS`, stages always."""

    #: A command quicker than this prints no progress lines off a terminal.
    QUIET_SECONDS = 2.0
    #: Least time between two count lines off a terminal.
    LINE_SECONDS = 5.0

    def __init__(self, total: int, label: str) -> None:
        self.bar: Any = None
        self.label, self.total, self.done = label, total, 0
        self.start = time.monotonic()
        self.last = self.start - self.LINE_SECONDS       # the first line may come at once
        self.spoke = False
        if sys.stderr.isatty():
            # Imported only for a bar on a terminal: tqdm is slow to import beside a quick
            # command's own work, and most runs off a terminal never need it.
            from tqdm import tqdm
            self.bar = tqdm(total=total, desc=label, leave=False)

    def __call__(self, done: int, total: int | None = None) -> None:
        if total is not None:
            self.total = total
        self.done = done
        if self.bar is not None:
            self.bar.total = self.total
            self.bar.update(done - self.bar.n)
            return
        now = time.monotonic()
        if now - self.start >= self.QUIET_SECONDS and now - self.last >= self.LINE_SECONDS:
            self._line(f"{done}/{self.total}" if self.total else f"{done}")

    def stage(self, name: str) -> None:
        """A stage begins (``synthesis``, ``proof``): on a terminal the bar's text, else a
        line once the command has run a while."""
        if self.bar is not None:
            self.bar.set_description(f"{self.label}: {name}")
        elif time.monotonic() - self.start >= self.QUIET_SECONDS:
            self._line(name)

    def _line(self, text: str) -> None:
        print(f"cellsynth: {self.label}: {text}", file=sys.stderr, flush=True)
        self.last, self.spoke = time.monotonic(), True

    def close(self) -> None:
        """The command is over: "done" off a terminal, where lines were written and the
        work ended (called from a ``finally``, it says nothing while an error or an
        interrupt is on its way out)."""
        if self.bar is not None:
            self.bar.close()
        elif self.spoke and sys.exc_info()[0] is None and (not self.total or
                                                           self.done >= self.total):
            self._line("done")
