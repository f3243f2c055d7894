"""Scenario files (TOML): a maze, its targets and schedule, and the parameters of a run.

Keys (all optional except ``maze``; anything else is refused)::

    maze = "circulatory"        # bundled name, or a path relative to this file
    description = "..."
    backend = "model"
    cells = 1000                # and loops, seed, rho, p_fp, p_fn, p_lost, p_decay,
                                # p_flip, scheduler, init_success as in docs/ensemble.md
    targets = [13]              # overrides the maze's default targets
    [[schedule]]                # moving targets: from this loop on, these targets
    from = 11
    targets = [3]
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

from cellsynth.compiler import (
    AUTHORS_CELL,
    DEFAULT_RULE,
    RENAMED,
    RESETS,
    RULES,
    CompiledMaze,
    InputFileError,
    MazeError,
    cell_with_authors,
    compile_maze,
    did_you_mean,
    load_maze,
    read_input,
)

from .._errors import ScenarioError
from ._params import Params, check_targets, params_for_cell, resolve_nodes

__all__ = ["Scenario", "load_scenario", "scenario_from_dict", "bundled_scenarios"]

_PARAM_KEYS = {f.name for f in fields(Params)} - {"schedule"}
_KEYS = _PARAM_KEYS | {"maze", "description", "backend", "targets", "schedule", "rule",
                       "charge", "timer", "delta", "rerandomize", "authors", "reset"}


@dataclass(frozen=True)
class Scenario:
    """A compiled maze with the parameters to run on it."""

    compiled: CompiledMaze
    params: Params
    backend: str = "model"
    description: str = ""

    def __post_init__(self) -> None:
        check_targets(self.compiled, self.params)
        learnable = self.compiled.learnable(self.params.credit)
        schedule = self.params.schedule
        named = [t for _, targets in schedule for t in targets]
        if not schedule or schedule[0][0] > 1:
            named = [*self.compiled.maze.targets, *named]
        for target in dict.fromkeys(named):
            if target not in learnable:
                raise ScenarioError(
                    f"Target {target!r} can never be learned under credit "
                    f"{self.params.credit!r}: no walk's detection there credits a decision (it "
                    f"lies before the first intersection, or after every fan's merge node)")

def bundled_scenarios() -> tuple[str, ...]:
    """Names of the scenarios that ship with cellsynth (the paper's experiments).

    >>> bundled_scenarios()
    ('circulatory', 'four-path', 'moving-target', 'multiple-targets', 'rho-sweep', 'two-path')
    """
    folder = resources.files("cellsynth.sim.engine.config") / "scenarios"
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file (or a bundled one by name, e.g. ``moving-target``);
    errors are prefixed with the file's name."""
    path = Path(path)
    if not path.exists() and str(path) in bundled_scenarios():
        folder = resources.files("cellsynth.sim.engine.config") / "scenarios"
        path = Path(str(folder / f"{path}.toml"))
    elif not path.exists():
        raise ScenarioError(f"No scenario file or bundled scenario named {str(path)!r}"
                            f"{did_you_mean(path, bundled_scenarios())} "
                            f"(bundled: {', '.join(bundled_scenarios())})")
    try:
        data = tomllib.loads(read_input(path, "scenario"))
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None
    except InputFileError as error:
        raise ScenarioError(str(error)) from None
    try:
        return scenario_from_dict(data, path.parent)
    except (ScenarioError, MazeError) as error:
        raise ScenarioError(f"{path}: {error}") from None


def _cell(data: dict[str, Any]) -> dict[str, Any]:
    """The cell options of a scenario's keys (docs/formats.md), ``authors`` the authors'."""
    given = {key: data[key] for key in AUTHORS_CELL if key in data}
    rule = given.get("rule", DEFAULT_RULE)
    if not isinstance(rule, str) or rule not in RULES:
        hint = RENAMED.get(rule, f"must be one of {', '.join(RULES)}") \
            if isinstance(rule, str) else f"must be one of {', '.join(RULES)}"
        raise ScenarioError(f"Key 'rule' {hint}, not {rule!r}")
    for key in ("charge", "rerandomize", "authors"):
        if not isinstance(data.get(key, False), bool):
            raise ScenarioError(f"Key {key!r} must be true or false, not {data[key]!r}")
    for key in ("timer", "delta"):
        value = data.get(key, 0)
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise ScenarioError(f"Key {key!r} must be a whole number of steps, not {value!r}")
    reset = data.get("reset", "")
    if reset not in ("", *RESETS):
        raise ScenarioError(f"Key 'reset' must be one of {', '.join(RESETS)}, not {reset!r}")
    try:
        cell = cell_with_authors(given, bool(data.get("authors")), _spell)
    except MazeError as error:
        raise ScenarioError(str(error)) from None
    return {**cell, "reset": reset} if reset else cell


def _spell(key: str, value: Any) -> str:
    """A key as a scenario file spells it (``timer = 36``; the key alone for true)."""
    return key if value is True else f"{key} = {value!r}"


def scenario_from_dict(data: dict[str, Any], folder: Path = Path(".")) -> Scenario:
    """Build a scenario from parsed TOML; ``folder`` anchors a relative maze path.

    >>> s = scenario_from_dict({"maze": "two-path", "cells": 50, "targets": ["R"]})
    >>> s.params.cells, s.params.schedule
    (50, ((1, ('R',)),))
    """
    for key in data:
        if key not in _KEYS:
            raise ScenarioError(f"Unknown key {key!r}; expected some of "
                                f"{', '.join(sorted(_KEYS))}")
    if "maze" not in data:
        raise ScenarioError("Key 'maze' is missing")
    maze_name = str(data["maze"])
    local = folder / maze_name
    compiled = compile_maze(load_maze(local if local.is_file() else maze_name),
                            **_cell(data))
    schedule = []
    if "targets" in data:
        schedule.append((1, _targets(compiled, data["targets"], "targets")))
    entries = data.get("schedule", [])
    if not isinstance(entries, list):
        raise ScenarioError("Key 'schedule' must be an array of tables [[schedule]]")
    for entry in entries:
        if not isinstance(entry, dict) or set(entry) != {"from", "targets"}:
            raise ScenarioError(f"Each [[schedule]] needs exactly 'from' and 'targets', not "
                                f"{entry!r}")
        schedule.append((entry["from"], _targets(compiled, entry["targets"], "schedule target")))
    if len(schedule) > 1 and schedule[0][0] == schedule[1][0] == 1:
        raise ScenarioError("Give the loop-1 targets either as 'targets' or in [[schedule]], "
                            "not both")
    given = params_for_cell({k: data[k] for k in _PARAM_KEYS if k in data},
                            authors=bool(data.get("authors")), timer=bool(compiled.timer),
                            spell=_spell)
    params = Params(**given, schedule=tuple(schedule))
    return Scenario(compiled, params, str(data.get("backend", "model")),
                    str(data.get("description", "")))


def _targets(compiled: CompiledMaze, value: object, what: str) -> tuple:
    if not isinstance(value, list):
        raise ScenarioError(f"Key {what!r} must be a list of node ids, not {value!r}")
    return resolve_nodes(compiled, value, "Target")
