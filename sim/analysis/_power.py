"""A gate-level run's switching activity as flows read it (SAIF), and the energy a cell
spends per loop and per detection on a standard-cell library.

:func:`saif` writes an :class:`~cellsynth.sim.Activity` as a backward SAIF file (the
format power tools read): one instance, the cell, that ran for every alive cell's clock
cycles one after another, so that each net's toggle count ``TC`` and its time at 1 ``T1``
are the ensemble's totals. :func:`library_power` runs the same counts through
:func:`~cellsynth.hdl.cell_power` on the cell mapped onto a library and gives the figures
a cell designer plans with: energy per cell per loop and per detection, in joules.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

from cellsynth.compiler import CompiledMaze, format_table, si
from cellsynth.hdl import (
    TOP,
    LibraryMapping,
    Netlist,
    Power,
    cell_power,
    mapped_nets,
    mapped_wires,
    parse_netlist,
)
from cellsynth.sim.engine import Activity, Params, gate_backend, simulate

__all__ = ["saif", "library_wires", "library_power", "energy_figures", "activity_report",
           "activity_json", "mapped_energy", "ENERGY_RUN"]

#: The run behind ``compile --liberty``'s energy figures: the default parameters
#: (docs/ensemble.md) at this size, enough cell-loops for three significant digits.
ENERGY_RUN = Params(cells=2000, loops=10, seed=0)


def _escaped(name: str) -> str:
    """A SAIF identifier: every character but letters, digits and ``_`` escaped."""
    return re.sub(r"([^A-Za-z0-9_])", r"\\\1", name)


def library_wires(mapping: LibraryMapping, gates: Netlist
                  ) -> dict[str, tuple[int | None, ...]]:
    """The mapped cell's named wires (as its Verilog names them), each bit the net of the
    library-gates netlist ``gates`` (``mapping.gates_json`` parsed) that carries it, None
    for a constant."""
    carried = _carried(mapping, gates)
    return {name: tuple(carried.get(b) if isinstance(b, int) else None for b in bits)
            for name, bits in mapped_wires(mapping).items()}


def _carried(mapping: LibraryMapping, gates: Netlist) -> dict[int, int]:
    """Each net of the mapped cell (its bit in ``mapping.netlist_json``) → the net of the
    library-gates netlist ``gates`` that carries it, where ``gates`` names it."""
    return {bit: gates.names[name][i] for bit, (name, i) in mapped_nets(mapping).items()
            if name in gates.names}


def saif(activity: Activity, wires: Mapping[str, Sequence[int | None]], clock_ns: float,
         design: str = TOP) -> str:
    """The SAIF text of ``activity`` for the wires ``wires`` (name → each bit's net in the
    run's netlist, None: a constant), the clock at ``clock_ns`` ns (times in ps).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.sim import Params, gate_backend, simulate
    >>> a = Activity()
    >>> _ = simulate(compile_maze(load_maze("two-path")), Params(cells=64, loops=2),
    ...              gate_backend(), activity=a)
    >>> text = saif(a, {"listen": a.netlist.names["listen"]}, 10.0)
    >>> print(text.splitlines()[-4])
        (listen (T0 2560000) (T1 0) (TX 0) (TC 128) (IG 0))
    """
    period = max(1, round(clock_ns * 1000))
    duration = activity.cycles * period
    lines = ["(SAIFILE", '(SAIFVERSION "2.0")', '(DIRECTION "backward")',
             f'(DESIGN "{design}")', '(VENDOR "cellsynth")', '(PROGRAM_NAME "cellsynth")',
             "(DIVIDER / )", "(TIMESCALE 1 ps)", f"(DURATION {duration})",
             f"(INSTANCE {_escaped(design)}", "  (NET"]
    for name, nets in wires.items():
        for i, net in enumerate(nets):
            label = _escaped(name if len(nets) == 1 else f"{name}[{i}]")
            high = 0 if net is None else int(activity.high[net]) * period
            toggles = 0 if net is None else int(activity.toggles[net])
            lines.append(f"    ({label} (T0 {duration - high}) (T1 {high}) (TX 0) "
                         f"(TC {toggles}) (IG 0))")
    lines += ["  )", ")", ")"]
    return "\n".join(lines) + "\n"


def library_power(activity: Activity, mapping: LibraryMapping, liberty: str,
                  clock_ns: float) -> Power:
    """One cell's power on the library at ``clock_ns`` ns, its nets toggling as the run
    ``activity`` measured them on the library-gates netlist (``mapping.gates_json``)."""
    rates = activity.rates()
    return cell_power(mapping, liberty, {b: float(rates[n]) for b, n in
                                         _carried(mapping, activity.netlist).items()}, clock_ns)


def energy_figures(activity: Activity, power: Power) -> dict[str, float | None]:
    """Energy per cell per loop and per detection (J) of a run whose cells spend
    ``power`` (at its clock): the run's energy over its cell-loops and its detections
    (leakage over the clock cycles the cells ran; None where there were none)."""
    energy = power.cycle_j * activity.cycles
    return {"per_cell_loop_j": energy / activity.cell_loops if activity.cell_loops else None,
            "per_detection_j": energy / activity.detections if activity.detections else None,
            "cycles_per_cell_loop": (activity.cycles / activity.cell_loops
                                     if activity.cell_loops else None)}


def activity_report(activity: Activity, power: Power | None, format: str) -> str:
    """The activity (and power and energy, where a library was given) as text or
    Markdown, for ``simulate``'s report."""
    a = activity.as_json()
    rows = [("clock cycles (alive cells, summed)", f"{a['cycles']:,}"),
            ("cell-loops", f"{a['cell_loops']:,}"), ("detections", f"{a['detections']:,}"),
            ("direction queries", f"{a['queries']:,}"), ("net toggles", f"{a['toggles']:,}")]
    if power is not None:
        e = energy_figures(activity, power)
        rows += [("clock, supply", f"{power.clock_ns:g} ns, {power.supply_v:g} V"),
                 ("switching power", si(power.switching_w, "W")),
                 ("internal power", si(power.internal_w, "W")),
                 ("leakage power", si(power.leakage_w, "W")),
                 ("energy per cell per loop", si(e["per_cell_loop_j"], "J")),
                 ("energy per detection", si(e["per_detection_j"], "J"))]
    title = "Activity" + (" and power" if power else "")
    markdown = format == "markdown"
    table = format_table(("quantity", "value"), rows, markdown, "lr")
    return f"## {title}\n\n{table}" if markdown else f"{title}:\n{table}"


def mapped_energy(compiled: CompiledMaze, mapping: LibraryMapping, liberty: str,
                  clock_ns: float, params: Params = ENERGY_RUN
                  ) -> tuple[Activity, Power, dict[str, Any]]:
    """The cell mapped onto a library (``mapping`` of ``liberty``'s text) run as a
    gate-level ensemble of ``params`` with its activity counted: the activity, the power
    at ``clock_ns`` ns, and the JSON ``compile`` reports (the run's size, the power, the
    energy figures). Raises :class:`~cellsynth.sim.ScenarioError` where the maze cannot
    count activity (no path listing)."""
    activity = Activity()
    simulate(compiled, params, gate_backend(parse_netlist(mapping.gates_json)),
             activity=activity)
    power = library_power(activity, mapping, liberty, clock_ns)
    run = {"cells": params.cells, "loops": params.loops, "seed": params.seed}
    return activity, power, {"run": run, **activity.as_json(), **power.report(),
                             **energy_figures(activity, power)}


def activity_json(activity: Activity, power: Power | None) -> dict[str, Any]:
    """The activity (and power and energy) as the JSON output carries it."""
    data: dict[str, Any] = activity.as_json()
    if power is not None:
        data["power"] = {**power.report(), **energy_figures(activity, power)}
    return data
