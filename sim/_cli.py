"""``cellsynth simulate``: a scenario or a maze, command-line overrides, a progress bar."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from cellsynth.compiler import compile_maze, load_maze

from ._backends import backend_named
from ._harness import simulate
from ._params import resolve_nodes
from ._report import simulate_report
from ._scenario import Scenario, load_scenario

__all__ = ["run_simulate", "run_paper_command", "progress_bar"]

_FLAGS = {"cells": "cells", "loops": "loops", "seed": "seed", "rho": "rho", "p_fp": "p_fp",
          "p_fn": "p_fn", "p_lost": "p_lost", "p_decay": "p_decay", "p_flip": "p_flip",
          "scheduler": "scheduler", "init_success": "init_success"}


def _scenario(args: argparse.Namespace) -> Scenario:
    if str(args.source).endswith(".toml"):
        scenario = load_scenario(args.source)
    else:
        scenario = Scenario(compile_maze(load_maze(args.source)), _default_params())
    changes = {param: getattr(args, flag) for flag, param in _FLAGS.items()
               if getattr(args, flag) is not None}
    if args.targets is not None:
        names = [t.strip() for t in args.targets.split(",") if t.strip()]
        changes["schedule"] = ((1, resolve_nodes(scenario.compiled, names, "Target")),)
    params = scenario.params.with_(**changes)
    return Scenario(scenario.compiled, params, args.backend or scenario.backend,
                    scenario.description)


def _default_params():
    from ._params import Params

    return Params()


class progress_bar:
    """A tqdm bar on standard error when it is a terminal; silent otherwise."""

    def __init__(self, total: int, label: str) -> None:
        self.bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, unit="loop", leave=False)

    def __call__(self, done: int) -> None:
        if self.bar is not None:
            self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run_simulate(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """Run the simulation the command line asks for; returns (report text, JSON)."""
    scenario = _scenario(args)
    factory = backend_named(scenario.backend)
    bar = progress_bar(scenario.params.loops, f"{scenario.backend} x{scenario.params.cells}")
    try:
        history = simulate(scenario.compiled, scenario.params, factory, progress=bar)
    finally:
        bar.close()
    return simulate_report(history, args.format), history.as_json()


def run_paper_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth paper``: the six experiments into ``args.output``."""
    from dataclasses import asdict

    from cellsynth.compiler import ScenarioError

    from ._paper import EXPERIMENTS, claims_markdown, run_paper

    if args.seeds < 1:
        raise ScenarioError(f"--seeds must be positive, not {args.seeds!r}")
    bar = progress_bar(len(EXPERIMENTS), "paper")
    try:
        claims = run_paper(args.output, args.seeds, progress=bar)
    finally:
        bar.close()
    data = {"seeds": args.seeds, "claims": [asdict(c) for c in claims]}
    if args.format == "json":
        import json

        return json.dumps(data, indent=2), data
    text = claims_markdown(claims, args.seeds)
    return f"{text}\nFigures and claims written to {args.output}", data
