"""Power and energy from a library's tables: a hand-worked library, and OSU018."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest

from cellsynth.compiler import compile_maze, load_maze
from cellsynth.hdl import LibraryMapping, build_cell, cell_power, map_to_liberty, mapped_nets

OSU018 = Path(os.environ.get("CELLSYNTH_OSU018")
              or "/usr/share/qflow/tech/osu018/osu018_stdcells.lib")

TINY = """library(tiny) {
  time_unit : "1ns"; voltage_unit : "1V"; leakage_power_unit : "1nW";
  capacitive_load_unit (1,pf); nom_voltage : 2.0;
  cell(INV) { cell_leakage_power : 1.5;
    pin(A) { direction : input; capacitance : 0.01; }
    pin(Y) { direction : output; function : "!A";
      internal_power() { related_pin : "A";
        rise_power(t) { index_1 ("0.0, 0.1"); index_2 ("0.1, 1.0");
                        values ("0.02, 0.9", "0.04, 0.9"); }
        fall_power(t) { index_1 ("0.0, 0.1"); index_2 ("0.1, 1.0");
                        values ("0.06, 0.9", "0.08, 0.9"); } } } }
  cell(DFF) { cell_leakage_power : 4; ff(IQ, IQN) { next_state : "D"; clocked_on : "CLK"; }
    pin(CLK) { direction : input; capacitance : 0.03; clock : true;
      internal_power() { rise_power(s) { index_1 ("0.1, 1.0"); values ("0.1, 0.5"); }
                         fall_power(s) { index_1 ("0.1, 1.0"); values ("0.3, 0.5"); } } }
    pin(D) { direction : input; capacitance : 0.02; }
    pin(Q) { direction : output; function : "IQ"; } }
}"""


def _tiny_mapping() -> LibraryMapping:
    # clk (bit 2) and a (bit 3) in; an inverter a -> n (bit 4); a flip-flop n -> q (bit 5).
    module = {"ports": {"clk": {"direction": "input", "bits": [2]},
                        "a": {"direction": "input", "bits": [3]},
                        "q": {"direction": "output", "bits": [5]}},
              "cells": {"u1": {"type": "INV", "connections": {"A": [3], "Y": [4]}},
                        "u2": {"type": "DFF", "connections": {"CLK": [2], "D": [4], "Q": [5]}}},
              "netnames": {"n": {"bits": [4]}}}
    text = json.dumps({"modules": {"cellsynth_cell": module}})
    return LibraryMapping("tiny", "", text, 0.0, 0.0, {}, 1, "not checked", "")


def test_power_of_a_hand_worked_library():
    power = cell_power(_tiny_mapping(), TINY, {3: 0.5, 4: 0.5, 5: 0.25}, 10.0)
    # Switching: ½·V²·C·rate summed (loads: a drives INV.A, n drives DFF.D, clk the CLK
    # pin twice a cycle; q drives nothing), over the 10 ns cycle.
    assert power.switching_w == pytest.approx(0.5 * 4 * (0.01 * 0.5 + 0.02 * 0.5 + 0.03 * 2)
                                              * 1e-12 / 10e-9)
    # Internal: the inverter's output at its load (0.02 pF, between the table's loads 0 and
    # 0.1) and the sharpest transition, mean of rise (0.024) and fall (0.064), half a
    # toggle a cycle; the flip-flop's clock, a rise (0.1) and a fall (0.3) a cycle.
    assert power.internal_w == pytest.approx((0.044 * 0.5 + 0.4) * 1e-12 / 10e-9)
    assert power.leakage_w == pytest.approx(5.5e-9)
    assert power.supply_v == 2.0
    assert power.cycle_j == pytest.approx(power.total_w * 10e-9)


def test_every_mapped_net_is_named_in_the_library_gates():
    if not OSU018.is_file():
        pytest.skip("OSU018 missing (apt-get install qflow-tech-osu018, or "
                    "CELLSYNTH_OSU018=FILE)")
    from cellsynth.hdl import parse_netlist
    liberty = OSU018.read_text()
    compiled = compile_maze(load_maze("circulatory"))
    mapping = map_to_liberty(build_cell(compiled, cmos=False).rtlil, liberty, prove=False)
    gates = parse_netlist(mapping.gates_json)
    named = mapped_nets(mapping)
    module = json.loads(mapping.netlist_json)["modules"]["cellsynth_cell"]
    driven = {b for c in module["cells"].values() for bits in c["connections"].values()
              for b in bits if isinstance(b, int)}
    assert driven <= set(named)
    assert all(name in gates.names for name, _ in named.values())
    # Leakage is the instances' own; at rest, only the clock costs energy: seven
    # DFFPOSX1 clock pins, a rise (0.006865 pJ) and a fall (0.11034 pJ) a cycle each.
    idle = cell_power(mapping, liberty, {}, 10.0)
    assert idle.internal_w == pytest.approx(7 * (0.006865 + 0.11034) * 1e-12 / 10e-9)
    leakage = {name: float(value) for name, value in re.findall(
        r"cell \((\w+)\) \{[^{]*?cell_leakage_power : ([\d.]+);", liberty)}
    assert idle.leakage_w == pytest.approx(
        sum(n * leakage[kind] for kind, n in mapping.cells.items()) * 1e-9)


def test_compile_reports_the_energy_on_osu018(capsys, tmp_path):
    # compile --liberty runs the mapping as a gate-level ensemble (sim.ENERGY_RUN) and
    # reports its power and energy in report.json and report.md, its activity as SAIF.
    if not OSU018.is_file():
        pytest.skip("OSU018 missing (apt-get install qflow-tech-osu018, or "
                    "CELLSYNTH_OSU018=FILE)")
    from cellsynth.cli import main
    out = tmp_path / "c"
    assert main(["compile", "circulatory", "-o", str(out), "--encodings", "fields",
                 "--liberty", str(OSU018), "--sta", "none", "--format", "json"]) == 0
    power = json.loads(capsys.readouterr().out)["liberty"]["power"]
    assert power["run"] == {"cells": 2000, "loops": 10, "seed": 0}
    assert power["cell_loops"] == 2000 * 10 and power["clock_ns"] == 10.0
    # Circulatory's loop has three clock edges: two detect pulses and an encounter.
    assert power["cycles_per_cell_loop"] == 3.0
    assert power["per_cell_loop_j"] == pytest.approx(power["cycle_j"] * 3)
    assert power["per_detection_j"] == pytest.approx(
        power["cycle_j"] * power["cycles"] / power["detections"])
    assert power["leakage_w"] < 1e-3 * power["internal_w"]
    assert "| energy per cell per loop |" in (out / "report.md").read_text()
    saif = (out / "activity.saif").read_text()
    assert f"(DURATION {power['cycles'] * 10_000})" in saif and "(_" in saif
