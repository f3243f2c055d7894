"""``cellsynth bench`` on a tiny ensemble: every simulator ends in the same states.

Speeds are printed by the command, never asserted here.
"""

import json

import numpy as np
import pytest

from cellsynth.cli import main
from cellsynth.compiler import compile_maze, load_maze
from cellsynth.sim.bench import stimulus, stimulus_ports
from cellsynth.sim.bench._bench import E2E_LEAST, E2E_RUNS, _end_to_end_lines, _machine_lines
from cellsynth.sim.bench._large import large_lines, large_mazes


def test_stimulus_round_trips_through_the_packing():
    cm = compile_maze(load_maze("circulatory"))
    words = stimulus(cm, 500, 3, seed=1)
    ports = stimulus_ports(cm, words)
    assert ports["region"].max() == cm.I and ports["rx_policy"].max() == 31
    assert set(np.unique(ports["listen"])) == {0, 1}


@pytest.mark.slow
def test_bench_agrees_across_simulators(capsys):
    code = main(["bench", "four-path", "--sizes", "130", "--cycles", "3", "--amaranth-cells",
                 "40", "--ppsim-n", "100000", "--e2e-sizes", "300", "--e2e-loops", "2",
                 "--large-cells", "0", "--transit-cells", "500", "--format", "json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads(out)
    [row] = data["rows"]
    assert data["amaranth"]["agree"] is True and data["amaranth"]["cells"] == 40
    assert row.get("verilator_agrees", True) is True
    assert {"gate", "amaranth", "model", "limit"} <= set(row)
    assert data["ppsim"]["interactions"] == 50000 and data["ppsim"]["count"] > 0
    # Like for like: the count backend's sequential scheduler at the same (small) n.
    assert data["ppsim"]["sequential_n"] == 100000 and data["ppsim"]["count_sequential"] > 0
    e2e = data["end_to_end"]          # one row per thread count the machine has (1, 2)
    assert [(r["cells"], r["loops"], r["threads"]) for r in e2e][:1] == [(300, 2, 1)]
    assert {r["threads"] for r in e2e} <= {1, 2} and len(e2e) in (1, 2)
    assert all(r["model"] > 0 and r["gate"] > 0 and r["gate_bytes_per_cell"] > 0 for r in e2e)
    assert all(E2E_LEAST <= r["runs"] <= E2E_RUNS for r in e2e)   # the best of runs in turn
    assert data["kernel_ceiling"] > 0 and row["ceiling"] == data["kernel_ceiling"]
    machine = data["machine"]         # the machine's own scaling, on 1 and up to 2 threads
    assert machine["threads"] in (1, 2) and all(rate > 0 for rate in machine["compute"])
    [stream] = machine["stream"]
    assert stream["cells"] == 300 and stream["bytes"] == 16 * 300
    assert len(stream["rates"]) == 2 and all(rate > 0 for rate in stream["rates"])
    [exchange] = machine["exchange"]
    assert exchange["cells"] == 300 and len(exchange["rates"]) == 2
    assert all(rate > 0 for rate in exchange["rates"])
    transit = data["transit"]         # transit beside the loop model, both measured
    assert transit["cells"] == 500 and transit["steps_per_record"] == 2
    assert transit["transit"] > 0 and transit["loop"] > 0


def test_the_machines_scaling_is_printed_beside_the_runs():
    # Sizes below two threads' worth of cells (the run uses one) are left out.
    machine = {"threads": 2, "compute": [1e10, 1.9e10],
               "stream": [{"cells": 10_000, "bytes": 160_000, "rates": [4e10, 4e10]},
                          {"cells": 1_000_000, "bytes": 16_000_000, "rates": [1e10, 1.8e10]}],
               "exchange": [{"cells": 10_000, "rates": [1e9, 1e9]},
                            {"cells": 1_000_000, "rates": [2e8, 3.5e8]}]}
    rows = [{"cells": 1_000_000, "threads": t, "gate": g, "model": m}
            for t, g, m in ((1, 1e8, 5e7), (2, 1.7e8, 8e7))]
    assert _machine_lines(machine, rows) == [
        "The machine's own scaling on 2 threads, measured in this run (where the cores are "
        "free: x2): the gate kernel, a cache-resident block of its own a thread, x1.90; at "
        "1,000,000 cells a copy of 16 bytes a cell x1.80, a random gather of a byte a cell, "
        "written by the threads in shares (an encounter's access) x1.75, gate x1.70, model "
        "x1.60."]
    # A machine measured before the exchange reference: its lines as before.
    old = {k: v for k, v in machine.items() if k != "exchange"}
    assert "gather" not in _machine_lines(old, rows)[0]
    assert _machine_lines(None, rows) == [] and _machine_lines({**machine, "threads": 1}, []) == []


def test_two_threads_are_printed_as_a_share_of_linear():
    rows = [{"cells": 1_000_000, "loops": 30, "threads": t, "gate": g, "model": m,
             "model_bytes_per_cell": 15, "gate_bytes_per_cell": 18}
            for t, g, m in ((1, 1e8, 5e7), (2, 1.8e8, 9.5e7))]
    targets = _end_to_end_lines(rows, md=False)[-2]
    assert " Two threads: gate x1.80 (90% of linear), model x1.90 (95%) (" in targets


@pytest.mark.slow
def test_large_mazes_are_measured_beside_circulatory():
    # Every maze with both backends, one thread, and the reading names the largest.
    rows = large_mazes(cells=500, loops=2, runs=1, mazes=("circulatory", "vascular"))
    assert [(r["maze"], r["B"], r["cells"], r["loops"]) for r in rows] == [
        ("circulatory", 7, 500, 2), ("vascular", 59, 500, 2)]
    assert all(r["model"] > 0 and r["gate"] > 0 and r["gate_bytes_per_cell"] > 0 for r in rows)
    text = "\n".join(large_lines(rows, md=False))
    assert "vascular (B = 59)" in text and "of circulatory's" in text


def test_the_transit_section_reads_a_record_against_a_loop():
    from cellsynth.sim.bench._transit import transit_lines

    row = {"maze": "circulatory", "cells": 1_000_000, "records": 3, "steps_per_record": 9,
           "loop": 9e7, "transit": 1.5e7}
    [blank, line] = transit_lines(row)
    assert "1.5e+07 cell-steps/s" in line and "a record costs 54.0 loops" in line
    assert "measured 150% of it" in line and transit_lines(None) == []
