"""``cellsynth bench`` on a tiny ensemble: every simulator ends in the same states.

Speeds are printed by the command, never asserted here.
"""

import json

import numpy as np

from cellsynth.cli import main
from cellsynth.compiler import compile_maze, load_maze
from cellsynth.sim import stimulus, stimulus_ports


def test_stimulus_round_trips_through_the_packing():
    cm = compile_maze(load_maze("circulatory"))
    words = stimulus(cm, 500, 3, seed=1)
    ports = stimulus_ports(cm, words)
    assert ports["region"].max() == cm.I and ports["rx_policy"].max() == 31
    assert set(np.unique(ports["listen"])) == {0, 1}


def test_bench_agrees_across_simulators(capsys):
    code = main(["bench", "four-path", "--sizes", "130", "--cycles", "3", "--amaranth-cells",
                 "40", "--ppsim-n", "100000", "--e2e-sizes", "300", "--e2e-loops", "2",
                 "--format", "json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads(out)
    [row] = data["rows"]
    assert data["amaranth"]["agree"] is True and data["amaranth"]["cells"] == 40
    assert row.get("verilator_agrees", True) is True
    assert {"gate", "amaranth", "model", "limit"} <= set(row)
    assert data["ppsim"]["interactions"] == 50000 and data["ppsim"]["count"] > 0
    e2e = data["end_to_end"]          # one row per thread count the machine has (1, 2)
    assert [(r["cells"], r["loops"], r["threads"]) for r in e2e][:1] == [(300, 2, 1)]
    assert {r["threads"] for r in e2e} <= {1, 2} and len(e2e) in (1, 2)
    assert all(r["model"] > 0 and r["gate"] > 0 and r["gate_bytes_per_cell"] > 0 for r in e2e)
    assert all(1 <= r["runs"] <= 20 for r in e2e)    # the best of alternating runs
    assert data["kernel_ceiling"] > 0 and row["ceiling"] == data["kernel_ceiling"]
