"""``cellsynth simulate`` and ``cellsynth paper``: output, scenarios, and one-line errors."""

import json

import pytest

from cellsynth.cli import main
from cellsynth.compiler import SCHEMA_VERSION
from cellsynth.sim import bundled_scenarios, load_scenario


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_json_follows_spec(capsys):
    code, out, err = run(capsys, "simulate", "circulatory", "--cells", "300", "--loops", "4",
                         "--format", "json", "--p-lost", "0.05")
    # (standard error holds progress lines at most: on a cold cache the kernels compile)
    assert code == 0 and all(line.startswith("cellsynth: simulate (") for line in err.splitlines())
    data = json.loads(out)
    assert set(data) == {"schema_version", "maze", "backend", "params", "history"}
    assert data["schema_version"] == SCHEMA_VERSION == 1
    assert data["backend"] == "model" and data["params"]["p_lost"] == 0.05
    assert [h["loop"] for h in data["history"]] == [0, 1, 2, 3, 4]
    for h in data["history"]:
        assert h["alive"] + h["lost"] == 300
        assert sum(h["states"].values()) == sum(h["policies"].values()) == h["alive"]
        assert all(len(k) == 7 for k in h["states"]) and all(len(k) == 5 for k in h["policies"])


def test_simulate_is_reproducible(capsys):
    argv = ("simulate", "four-path", "--cells", "200", "--loops", "3", "--format", "json",
            "--scheduler", "sequential", "--seed", "4")
    assert run(capsys, *argv)[1] == run(capsys, *argv)[1]


def test_targets_option(capsys):
    code, out, _ = run(capsys, "simulate", "circulatory", "--cells", "200", "--loops", "2",
                       "--targets", "20,3", "--format", "json")
    assert json.loads(out)["params"]["schedule"] == [{"from": 1, "targets": [20, 3]}]


def test_bundled_scenarios_load():
    assert bundled_scenarios() == ("circulatory", "four-path", "moving-target",
                                   "multiple-targets", "rho-sweep", "two-path")
    moving = load_scenario("moving-target")
    assert moving.params.schedule == ((1, (13,)), (31, (3,)), (61, (20,)))
    assert moving.params.p_flip > 0 and moving.params.p_decay < 1


def test_scenario_file_with_overrides(capsys, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('maze = "two-path"\ncells = 100\nloops = 2\nrho = 3.0\n')
    code, out, _ = run(capsys, "simulate", str(path), "--loops", "3", "--format", "json")
    params = json.loads(out)["params"]
    assert (params["cells"], params["loops"], params["rho"]) == (100, 3, 3.0)


BAD_SCENARIOS = {
    "unknown maze": ('maze = "nowhere"\n', "No maze file or bundled maze named 'nowhere'"),
    "unknown target": ('maze = "circulatory"\ntargets = [99]\n',
                       "Target 99 is not a node of maze 'circulatory'"),
    "probability": ('maze = "two-path"\np_fn = -0.5\n',
                    "Parameter 'p_fn' is -0.5, not a probability in [0, 1]"),
    "cells": ('maze = "two-path"\ncells = 0\n', "Parameter 'cells' is 0, not a positive integer"),
    "loops": ('maze = "two-path"\nloops = -3\n',
              "Parameter 'loops' is -3, not a positive integer"),
    "order": ('maze = "circulatory"\n[[schedule]]\nfrom = 5\ntargets = [3]\n'
              '[[schedule]]\nfrom = 2\ntargets = [13]\n',
              "Target schedule is out of order: loop 2 comes after loop 5"),
    "unknown key": ('maze = "two-path"\nceels = 10\n', "Unknown key 'ceels'"),
    "not toml": ('maze = \n', "not valid TOML"),
    "scheduler": ('maze = "two-path"\nscheduler = "random"\n',
                  "Scheduler 'random' is not one of matching, sequential"),
    "no maze": ('cells = 10\n', "Key 'maze' is missing"),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENARIOS))
def test_bad_scenarios_give_one_line_and_exit_2(capsys, tmp_path, case):
    text, message = BAD_SCENARIOS[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, out, err = run(capsys, "simulate", str(path))
    assert code == 2 and out == "" and err.count("\n") == 1
    assert message in err and err.startswith("cellsynth: error: ")


@pytest.mark.parametrize("argv, message", [
    (["--cells", "0"], "Parameter 'cells' is 0"),
    (["--loops", "0"], "Parameter 'loops' is 0"),
    (["--p-fp", "1.5"], "Parameter 'p_fp' is 1.5"),
    (["--rho", "-1"], "Parameter 'rho' is -1.0"),
    (["--targets", "nowhere"], "Target 'nowhere' is not a node"),
    (["--backend", "quantum"], "Unknown backend 'quantum'"),
    (["--cells", "many"], "argument --cells: must be a whole number, not 'many'"),
])
def test_bad_options_give_one_line_and_exit_2(capsys, argv, message):
    code, out, err = run(capsys, "simulate", "two-path", *argv)
    assert code == 2 and out == "" and err.count("\n") == 1 and message in err


@pytest.mark.slow
def test_paper_writes_figures_and_claims(capsys, tmp_path):
    code, out, err = run(capsys, "paper", "-o", str(tmp_path), "--seeds", "2")
    assert code == 0
    claims = json.loads((tmp_path / "claims.json").read_text())
    assert [c["experiment"] for c in claims] == ["two-path", "four-path", "four-path",
                                                  "rho-sweep", "circulatory",
                                                  "multiple-targets", "moving-target"]
    for c in claims:
        assert (tmp_path / c["figure"]).stat().st_size > 10_000
        assert c["low"] <= c["median"] <= c["high"]
        if c["experiment"] == "rho-sweep":    # one two-sample test over 30 runs a side
            assert (c["runs"], c["share"]) == (30, None) and "two-sample test" in c["note"]
        else:                                 # a share of the seeds
            assert c["runs"] == 2 and c["share"] in (0.0, 0.5, 1.0)
    assert "two-path          every cell has the target policy by the ninth iterate" in out
    assert ("| two-path | every cell has the target policy by the ninth iterate"
            in (tmp_path / "claims.md").read_text())


def test_bundled_scenarios_by_name(capsys):
    # A name only a bundled scenario has is that scenario; a bundled maze's name is the
    # maze; scenario:NAME forces the scenario (README, "Gate-level ensembles").
    code, out, _ = run(capsys, "simulate", "moving-target", "--cells", "200", "--format",
                       "json")
    assert code == 0 and json.loads(out)["params"]["schedule"][0]["targets"] == [13]
    code, out, _ = run(capsys, "simulate", "circulatory", "--loops", "2", "--format", "json")
    assert json.loads(out)["params"]["schedule"] == []
    code, out, _ = run(capsys, "simulate", "scenario:circulatory", "--loops", "2", "--format",
                       "json")
    assert code == 0 and json.loads(out)["params"]["schedule"] != []
    code, out, err = run(capsys, "simulate", "scenario:nope")
    assert code == 2 and err == ("cellsynth: error: No scenario file or bundled scenario named "
                                 "'nope' (bundled: circulatory, four-path, moving-target, "
                                 "multiple-targets, rho-sweep, two-path)\n")


def test_a_given_netlist_is_proved_or_refused(capsys, tmp_path):
    # A netlist passed with --netlist is untrusted: it runs only once proved equivalent to
    # the maze's cell, unless --unproved says to run it as it is (and the output says so).
    assert main(["compile", "two-path", "-o", str(tmp_path), "--encodings", "fields"]) == 0
    good = tmp_path / "netlist.json"
    text = good.read_text()
    bad = tmp_path / "bad.json"
    bad.write_text(text.replace('"$_AND_"', '"$_OR_"', 1))
    capsys.readouterr()
    code, out, err = run(capsys, "simulate", "two-path", "--backend", "gate", "--netlist",
                         str(good), "--loops", "2", "--format", "json")
    assert code == 0 and json.loads(out)["netlist"]["equivalence"] == "proved"
    code, out, err = run(capsys, "simulate", "two-path", "--backend", "gate", "--netlist",
                         str(bad), "--loops", "2")
    assert code == 2 and err.startswith("cellsynth: error: The netlist is not the cell of "
                                        "maze 'two-path': Yosys failed: ERROR: Found ")
    code, out, err = run(capsys, "simulate", "two-path", "--backend", "gate", "--netlist",
                         str(bad), "--loops", "2", "--unproved")
    assert code == 0 and out.rstrip().endswith("equivalence to the maze's cell not checked")
    code, _, err = run(capsys, "simulate", "four-path", "--backend", "gate", "--netlist",
                       str(good))
    assert code == 2 and "not the cell of maze 'four-path'" in err


@pytest.mark.parametrize("content, message", [
    (b"\xde\xad\xbe\xef", "is not UTF-8 text"),
    (b"[]", "Not a Yosys JSON netlist with module 'cellsynth_cell'"),
    (b'{"modules": {"cellsynth_cell": []}}', "Not a Yosys JSON netlist"),
    (b'{"modules": {"cellsynth_cell": {"ports": [1]}}}', "'ports' is missing or not an object"),
    (b'{"modules": {"cellsynth_cell": {"ports": {"a": {"direction": "input", "bits": [[2]]}}}}}',
     "port 'a': bits must be a list of net numbers"),
    (b'{"modules": {"cellsynth_cell": {"ports": {}, "cells": {"g": {"type": "$_AND_", '
     b'"connections": {"A": [2]}}}}}}', "cell 'g' pin 'B': bits must be"),
    (b"[" * 100_000 + b"]" * 100_000, "Not a Yosys JSON netlist"),
])
def test_malformed_netlists_are_one_line(capsys, tmp_path, content, message):
    path = tmp_path / "n.json"
    path.write_bytes(content)
    for extra in ([], ["--unproved"]):
        code, out, err = run(capsys, "simulate", "two-path", "--backend", "gate", "--netlist",
                             str(path), *extra)
        assert code == 2 and out == "" and err.count("\n") == 1 and message in err


@pytest.mark.parametrize("argv, message", [
    (["simulate", "two-path", "--targets", ","], "--targets names no node: ','"),
    (["simulate", "two-path", "--backend", ""], "Unknown backend ''; expected one of"),
    (["simulate", "two-path", "--trace-cells", "0,1"], "--trace-cells goes with --vcd"),
    (["simulate", "two-path", "--unproved"], "--unproved goes with --netlist"),
    (["faults", "two-path", "--net", "success[-1]"], "there is no bit -1"),
    (["simulate", "moving-target", "--loops", "40"],
     "Target schedule entry from loop 61 comes after the last loop (40): it would never apply"),
    (["simulate", "circulatory", "--targets", "10"],
     "Target 10 can never be learned under credit 'scope'"),
    (["simulate", "circulatory", "--targets", "2", "--credit", "region"],
     "Target 2 can never be learned under credit 'region'"),
])
def test_inputs_that_mean_nothing_are_refused(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == "" and err.count("\n") == 1 and message in err


def test_python_params_naming_no_node_are_refused(circulatory):
    from cellsynth.sim import Params, ScenarioError, particle_filter, simulate

    p = Params(cells=10, loops=2, schedule=((1, ("heart",)),))
    for run_ in (simulate, particle_filter):
        with pytest.raises(ScenarioError, match=r"^Target 'heart' is not a node of maze "
                                                r"'circulatory'$"):
            run_(circulatory, p)


def test_graph_files_that_a_maze_cannot_be(tmp_path):
    from cellsynth.compiler import MazeError, load_maze

    graphml = tmp_path / "undeclared.graphml"
    graphml.write_text(
        '<?xml version="1.0"?><graphml xmlns="http://graphml.graphdrawing.org/xmlns">'
        '<key id="s" for="graph" attr.name="start" attr.type="string"/>'
        '<graph edgedefault="directed"><data key="s">a</data><node id="a"/><node id="b"/>'
        '<edge source="a" target="b"/><edge source="a" target="b"/>'
        '<edge source="b" target="c"/><edge source="c" target="a"/></graph></graphml>')
    with pytest.raises(MazeError, match=r"Edge #2 \('b' -> 'c'\) names unknown node 'c'$"):
        load_maze(graphml)
    gml = tmp_path / "undirected.gml"
    gml.write_text("graph [ node [ id 0 ] node [ id 1 ] edge [ source 0 target 1 ] "
                   "edge [ source 0 target 1 ] edge [ source 1 target 0 ] start 0 ]")
    with pytest.raises(MazeError, match=r"the GML graph is undirected \('directed 1' is "
                                        r"missing\); a maze is a directed graph$"):
        load_maze(gml)


@pytest.mark.slow
def test_simulate_draws_the_density_and_animates_it(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", "circulatory", "--cells", "200", "--loops", "4",
                       "--density", str(tmp_path / "d.png"), "--animate",
                       str(tmp_path / "a.gif"), "--walks", "nodes")
    assert code == 0, err
    assert (tmp_path / "d.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "a.gif").read_bytes()[:6] == b"GIF89a"


def test_animation_formats_are_checked_first(capsys, tmp_path, monkeypatch):
    code, _, err = run(capsys, "simulate", "two-path", "--animate", str(tmp_path / "a.avi"))
    assert code == 2 and err == "cellsynth: error: --animate writes .gif or .mp4, not 'a.avi'\n"
    # MP4 without ffmpeg: refused before the run, not after it.
    from cellsynth import _simulation
    monkeypatch.setattr(_simulation.sim, "can_write_mp4", lambda: False)
    code, _, err = run(capsys, "simulate", "two-path", "--animate", str(tmp_path / "a.mp4"))
    assert code == 2 and err == ("cellsynth: error: --animate writes MP4 through ffmpeg, which "
                                 "is not installed; write a .gif\n")


def test_a_large_maze_reports_abridged_policies(capsys, tmp_path):
    maze = tmp_path / "v.json"
    assert run(capsys, "maze", "vascular", "4", "--branching", "3,3,3,2", "--targets",
               "C1201", "-o", str(maze))[0] == 0
    code, out, err = run(capsys, "simulate", str(maze), "--cells", "300", "--loops", "2")
    assert code == 0, err
    assert "Policy words of 53 bits are shown by their first 12 and last 8 bits" in out
    assert "…" in out.splitlines()[3]


def test_simulate_writes_the_activity(capsys, tmp_path):
    saif = tmp_path / "out" / "act.saif"
    code, out, _ = run(capsys, "simulate", "circulatory", "--backend", "gate", "--cells", "200",
                       "--loops", "3", "--activity", str(saif), "--format", "json")
    assert code == 0
    data = json.loads(out)["activity"]
    assert data["file"] == str(saif) and data["cell_loops"] == 600 and "power" not in data
    text = saif.read_text()
    assert text.startswith("(SAIFILE") and f"(DURATION {data['cycles'] * 10000})" in text
    code, out, _ = run(capsys, "simulate", "circulatory", "--backend", "gate", "--cells", "200",
                       "--loops", "3", "--activity", str(saif), "--format", "markdown")
    assert code == 0 and "## Activity" in out and "| net toggles |" in out


@pytest.mark.parametrize("argv, message", [
    (["--liberty", "x.lib"], "go with --activity"),
    (["--clock-ns", "5"], "go with --activity"),
    (["--activity", "a.saif"], "counts the gate backend's nets"),
    (["--activity", "a.saif", "--backend", "gate", "--liberty", "x.lib", "--netlist", "n.json"],
     "takes no --netlist"),
])
def test_activity_options_are_checked(capsys, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "simulate", "two-path", "--cells", "10", *argv)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_simulate_reports_energy_on_osu018(capsys, tmp_path):
    from test_hdl_power import OSU018
    if not OSU018.is_file():
        pytest.skip("OSU018 missing (apt-get install qflow-tech-osu018, or "
                    "CELLSYNTH_OSU018=FILE)")
    saif = tmp_path / "act.saif"
    code, out, _ = run(capsys, "simulate", "circulatory", "--backend", "gate", "--cells", "500",
                       "--loops", "4", "--activity", str(saif), "--liberty", str(OSU018),
                       "--clock-ns", "5", "--format", "json")
    assert code == 0
    data = json.loads(out)
    assert data["netlist"]["equivalence"] == "proved"
    power = data["activity"]["power"]
    assert power["clock_ns"] == 5 and power["supply_v"] == 1.8
    assert power["leakage_w"] < power["internal_w"] and power["switching_w"] > 0
    loops, detections = data["activity"]["cell_loops"], data["activity"]["detections"]
    energy = power["cycle_j"] * data["activity"]["cycles"]
    assert power["per_cell_loop_j"] == pytest.approx(energy / loops)
    assert power["per_detection_j"] == pytest.approx(energy / detections)
    assert "(_" in saif.read_text()            # the mapped Verilog's nets (_12_, …)
