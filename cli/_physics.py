"""``cellsynth physics``: the ensemble under the loop model and transit physics, against
the particle filter (docs/studies.md, "Physics")."""

from __future__ import annotations

import argparse
import json
from typing import Any

from cellsynth import sim

from ._options import ProgressBar, add_report_options, count, output_dir

__all__ = ["add_physics"]


def add_physics(physics: argparse.ArgumentParser) -> None:
    physics.add_argument("-o", "--output", metavar="DIR", type=output_dir, required=True,
                         help="folder for the report and its figure")
    physics.add_argument("--seeds", type=count(1), default=5,
                         help="runs a side (ensemble and filter) per maze and physics "
                              "(default 5)")
    physics.add_argument("--cells", type=count(1), default=1000, help="M, the cells "
                         "(default 1000)")
    physics.add_argument("--loops", type=count(1), default=20, help="loops (default 20)")
    physics.add_argument("--mazes", default=",".join(sim.PHYSICS_MAZES),
                         help="which of the study's mazes, comma-separated (default: all: "
                              f"{', '.join(sim.PHYSICS_MAZES)})")
    add_report_options(physics)
    physics.set_defaults(handler=run_physics_command)


def run_physics_command(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth physics``: the study into ``args.output``."""
    mazes = tuple(m.strip() for m in args.mazes.split(",") if m.strip())
    for maze in mazes:
        if maze not in sim.PHYSICS_MAZES:
            raise sim.ScenarioError(f"--mazes names {maze!r}; the study's mazes are "
                                    f"{', '.join(sim.PHYSICS_MAZES)}")
    params = sim.Params(cells=args.cells, loops=args.loops)
    bar = ProgressBar(len(mazes), "physics")
    try:
        rows, curves = sim.physics_study(args.seeds, params, mazes, progress=bar)
    finally:
        bar.close()
    try:
        args.output.mkdir(parents=True, exist_ok=True)
        (args.output / "physics.md").write_text(
            sim.physics_report(rows, args.seeds, params, "markdown"))
        (args.output / "physics.json").write_text(
            sim.physics_report(rows, args.seeds, params, "json") + "\n")
    except OSError as error:
        raise sim.ScenarioError(f"Cannot write into {str(args.output)!r}: "
                                f"{error.strerror}") from None
    sim.plot_physics(curves, args.output / "physics.png")
    text = sim.physics_report(rows, args.seeds, params, args.format)
    if args.format != "json":
        text += f"\nTable and figure written to {args.output}"
    return text, json.loads(sim.physics_report(rows, args.seeds, params, "json"))
