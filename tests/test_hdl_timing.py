"""Static timing (hdl/_timing.py): the SDC, OpenSTA's report read back, the flip-flops named
by their registers; OpenSTA itself on OSU's 0.18 µm library where both are installed."""

import json
import os
from pathlib import Path

import pytest
from test_hdl_liberty import liberty

import cellsynth._hardware as hardware
from cellsynth.cli import main
from cellsynth.compiler import compile_maze, load_maze
from cellsynth.hdl import (
    STA_TOOLS,
    SynthesisError,
    build_cell,
    cell_sdc,
    find_opensta,
    map_to_liberty,
    static_timing,
    time_unit_ns,
)
from cellsynth.hdl._liberty import missing_cells
from cellsynth.hdl._timing import _registers, _worst_path

# OSU's 0.18 µm library: where CELLSYNTH_OSU018 says (.ci/silicon-tools unpacks it), else
# where Debian's qflow-tech-osu018 installs it.
OSU018 = Path(os.environ.get("CELLSYNTH_OSU018")
              or "/usr/share/qflow/tech/osu018/osu018_stdcells.lib")

# OpenSTA 2.0.17's report_checks on the circulatory cell mapped onto OSU018 at 10 ns.
REPORT = """OpenSTA 2.0.17 GITDIR-NOT Copyright (c) 2019, Parallax Software, Inc.
Startpoint: _54_ (rising edge-triggered flip-flop clocked by clk)
Endpoint: _55_ (rising edge-triggered flip-flop clocked by clk)
Path Group: clk
Path Type: max

   Delay     Time   Description
-----------------------------------------------------------
   0.000    0.000   clock clk (rise edge)
   0.181    0.181 v _54_/Q (DFFPOSX1)
   0.365    0.546 ^ _49_/Y (NOR2X1)
   0.000    0.546 ^ _55_/D (DFFPOSX1)
            0.546   data arrival time

  10.000   10.000   clock clk (rise edge)
  -0.188    9.812   library setup time
            9.812   data required time
-----------------------------------------------------------
            9.812   data required time
           -0.546   data arrival time
-----------------------------------------------------------
            9.266   slack (MET)
"""


@pytest.fixture(scope="module")
def mapped():
    cm = compile_maze(load_maze("circulatory"))
    return map_to_liberty(build_cell(cm, prove=False).rtlil, liberty(), prove=False)


def test_the_sdc_clocks_clk_and_constrains_every_other_port(mapped):
    sdc = cell_sdc(mapped.netlist_json, 5.0)
    assert "create_clock -name clk -period 5 [get_ports clk]" in sdc
    inputs = sdc.split("set_input_delay 0 -clock clk [get_ports {")[1].split("}")[0].split()
    outputs = sdc.split("set_output_delay 0 -clock clk [get_ports {")[1].split("}")[0].split()
    assert "clk" not in inputs and {"rst", "detect", "region[*]", "rx_policy[*]"} <= set(inputs)
    assert set(outputs) == {"direction[*]", "tx_policy[*]", "tx_success[*]"}
    # A library timed in picoseconds gets its period in picoseconds.
    assert "-period 5000 " in cell_sdc(mapped.netlist_json, 5.0, time_unit_ns('time_unit : "1ps";'))


def test_the_time_unit_is_the_librarys():
    assert time_unit_ns('library(l) { time_unit : "1ns"; }') == 1.0
    assert time_unit_ns('library(l) { time_unit : "100ps"; }') == pytest.approx(0.1)
    assert time_unit_ns("library(l) { }") == 1.0
    with pytest.raises(SynthesisError, match="time_unit '1us'"):
        time_unit_ns('library(l) { time_unit : "1us"; }')


def test_openstas_worst_path_is_read_with_the_registers_names():
    timing = _worst_path(REPORT, 10.0, 1.0, {"_54_": "success[1] (_54_)"})
    assert (timing.tool, timing.startpoint, timing.endpoint) == (
        "OpenSTA 2.0.17", "success[1] (_54_)", "_55_")
    assert timing.arrival_ns == pytest.approx(0.546) and timing.slack_ns == pytest.approx(9.266)
    # The least period is the clock less the slack: arrival plus the flip-flop's setup.
    assert timing.min_period_ns == pytest.approx(0.546 + 0.188)
    assert timing.max_mhz == pytest.approx(1000 / 0.734)
    with pytest.raises(SynthesisError, match="no timed path: 'Error: no library'"):
        _worst_path("Error: no library\n", 10.0, 1.0, {})


def test_every_flip_flop_is_named_by_its_register(mapped):
    names = _registers(mapped.netlist_json, liberty())
    module = json.loads(mapped.netlist_json)["modules"]["cellsynth_cell"]
    flops = [n for n, c in module["cells"].items() if c["type"] == "DFF"]
    assert sorted(names) == sorted(flops) and len(flops) == 7
    registers = sorted(name.split(" ")[0] for name in names.values())
    assert registers == sorted([f"policy[{i}]" for i in range(5)] + ["success[0]", "success[1]"])


def test_nothing_is_timed_when_asked_for_nothing(mapped):
    assert static_timing(mapped, liberty(), 10.0, "none") is None
    with pytest.raises(SynthesisError, match="clock period must be positive"):
        static_timing(mapped, liberty(), 0.0)


def test_the_command_lines_timing_options_are_checked_first(capsys, monkeypatch, tmp_path):
    assert hardware.STA_CHOICES == STA_TOOLS     # (named twice: the parser loads no hdl)
    for argv, message in [
            (["--clock-ns", "5"], "--clock-ns, --sta and --spice go with --liberty"),
            (["--liberty", "x.lib", "--clock-ns", "0"], "a positive clock period in ns, not '0'"),
            (["--liberty", "x.lib", "--clock-ns", "fast"], "a clock period in ns, not 'fast'")]:
        assert main(["compile", "two-path", "-o", str(tmp_path / "c"), *argv]) == 2
        assert message in capsys.readouterr().err
    monkeypatch.setattr(hardware.hdl, "find_opensta", lambda: None)
    assert main(["compile", "two-path", "-o", str(tmp_path / "c"), "--liberty", "x.lib",
                 "--sta", "opensta"]) == 2
    assert "apt-get install opensta" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def test_a_library_without_timing_data_maps_and_says_why_it_is_not_timed(capsys, tmp_path):
    (tmp_path / "tiny.lib").write_text(liberty())
    assert main(["compile", "two-path", "-o", str(tmp_path / "c"), "--encodings", "fields",
                 "--liberty", str(tmp_path / "tiny.lib"), "--format", "json"]) == 0
    lib = json.loads(capsys.readouterr().out)["liberty"]
    assert lib["timing"] is None and lib["clock_ns"] == 10.0
    assert lib["timing_note"].startswith(("OpenSTA is not installed", "OpenSTA could not time"))
    assert lib["power_note"] == ("not estimated: The Liberty file sets no nom_voltage, which "
                                 "power needs") and "power" not in lib
    assert "create_clock -name clk -period 10" in (tmp_path / "c" / "cell.sdc").read_text()
    assert "read_sdc cell.sdc" in (tmp_path / "c" / "sta.tcl").read_text()


def test_an_asynchronous_clear_is_a_false_path_and_needs_a_library_flip_flop(
        mapped, capsys, tmp_path):
    # --reset async: the SDC takes rst out of the timed paths; a library whose only
    # flip-flop has no clear is refused in one line that says so.
    assert "set_false_path -from [get_ports rst]" in cell_sdc(mapped.netlist_json, 5.0, 1.0,
                                                                True)
    assert "set_false_path" not in cell_sdc(mapped.netlist_json, 5.0)
    assert missing_cells(liberty(), clear=True) == [
        "flip-flop with a clear (an ff group with a clear, for --reset async)"]
    assert missing_cells(liberty()) == []
    (tmp_path / "min.lib").write_text(liberty())
    assert main(["compile", "two-path", "--reset", "async", "--liberty",
                 str(tmp_path / "min.lib"), "-o", str(tmp_path / "c")]) == 2
    assert "has no flip-flop with a clear" in capsys.readouterr().err


def test_opensta_times_the_cell_on_osu018(capsys, tmp_path):
    if find_opensta() is None or not OSU018.is_file():
        pytest.skip("OpenSTA or OSU018 missing (apt-get install opensta qflow-tech-osu018, "
                    "or CELLSYNTH_OSU018=FILE)")
    assert main(["compile", "circulatory", "-o", str(tmp_path / "c"), "--encodings", "fields",
                 "--liberty", str(OSU018), "--clock-ns", "5", "--sta", "opensta",
                 "--format", "json"]) == 0
    lib = json.loads(capsys.readouterr().out)["liberty"]
    timing = lib["timing"]
    assert lib["depth"] == 3 and timing["tool"].startswith("OpenSTA")
    # The package ships the cells' SPICE beside the library: 22 transistors a flip-flop.
    assert (lib["transistors"], lib["transistors_from"]) == (308, "osu018_stdcells.sp")
    # Flip-flop to flip-flop through the three cells of the deepest path, well inside 5 ns.
    assert timing["startpoint"].split(" ")[0].startswith(("policy[", "success["))
    assert 0 < timing["arrival_ns"] < timing["min_period_ns"] < 5.0
    assert timing["slack_ns"] == pytest.approx(5.0 - timing["min_period_ns"])


# The fast tier maps a plain cell and a cleared one (each flip-flop kind); the larger maze
# and the synchronous reset, Yosys builds of a few seconds each, are the full tier's.
@pytest.mark.parametrize(("maze", "reset", "flop"), [
    ("circulatory", "", "DFFPOSX1"),
    pytest.param("vascular", "", "DFFPOSX1", marks=pytest.mark.slow),
    pytest.param("circulatory", "sync", "DFFPOSX1", marks=pytest.mark.slow),
    ("circulatory", "async", "DFFSR")])
def test_the_cells_map_prove_and_simulate_on_osu018(maze, reset, flop):
    # OSU018: each cell mapped onto the library, proved equal to the RTL, and its mapping,
    # each library cell its own function, run as a gate-level ensemble: the history is the
    # synthesized netlist's. A clear maps onto the library's DFFSR, its set tied off.
    if not OSU018.is_file():
        pytest.skip("OSU018 missing (apt-get install qflow-tech-osu018, or "
                    "CELLSYNTH_OSU018=FILE)")
    from cellsynth.hdl import parse_netlist
    from cellsynth.sim import Params, simulate, simulator
    from cellsynth.sim.engine import gate_backend
    cm = compile_maze(load_maze(maze), reset=reset)
    mapping = map_to_liberty(build_cell(cm, prove=False).rtlil, OSU018.read_text())
    assert mapping.equivalence == "proved" and mapping.cells[flop] == cm.B
    assert mapping.asynchronous_reset == (reset == "async")
    p = Params(cells=400, loops=4, p_flip=0.01, p_decay=0.5)
    library = simulate(cm, p, gate_backend(parse_netlist(mapping.gates_json)))
    assert library.same(simulator("gate")(cm, p))
