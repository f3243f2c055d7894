"""The command line against generated hostile input: for every input, exit status 2 with
exactly one line on standard error and no traceback, or exit 0 with a result that makes
sense. Values include 0, negatives, NaN, infinities, 10^20, wrong types and bad text."""

import contextlib
import io
import json
import math
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cellsynth.cli import main

NUMBERS = ["0", "-1", "1", "2", "0.5", "nan", "inf", "-inf", "1e20",
           "100000000000000000000", "", "x", "1e-300", "3"]
SETTINGS = settings(deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def judge(code: int, out: str, err: str) -> None:
    assert "Traceback" not in err, err
    if code == 2:
        assert out == "" and err.count("\n") == 1 and err.startswith("cellsynth: error: "), err
    else:
        # Success says nothing on standard error but, for a command past 2 s, its progress.
        assert code == 0 and all(re.match(r"cellsynth: (?!error:)[^:]+: ", line)
                                 for line in err.splitlines()), (code, err)


def sensible_history(out: str) -> None:
    data = json.loads(out)
    cells = data["params"]["cells"]
    for row in data["history"]:
        assert row["alive"] + row["lost"] == cells
        assert sum(row["states"].values()) == row["alive"] >= 0


@SETTINGS
@given(flags=st.lists(st.tuples(st.sampled_from(["--cells", "--loops", "--rho", "--p-fp",
                                                 "--p-fn", "--p-lost", "--p-decay",
                                                 "--p-flip", "--seed"]),
                                st.sampled_from(NUMBERS)), max_size=4),
       backend=st.sampled_from(["model", "gate", "count", "", "fpga"]))
def test_simulate_options(flags, backend):
    argv = ["simulate", "two-path", "--backend", backend, "--format", "json"]
    for flag, value in flags:
        argv += [flag, value]
    # Keep legitimately large runs short: a small default ensemble unless the draw says.
    if "--cells" not in argv:
        argv += ["--cells", "50"]
    if "--loops" not in argv:
        argv += ["--loops", "3"]
    code, out, err = run(argv)
    judge(code, out, err)
    if code == 0:
        sensible_history(out)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 10**20) | st.floats(allow_nan=True)
    | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                               max_size=4),
    max_leaves=12)

maze_like = st.fixed_dictionaries(
    {}, optional={"name": json_values, "start": st.sampled_from([0, 1, "a", None, [], 1.5]),
                  "nodes": st.lists(st.one_of(st.fixed_dictionaries(
                      {"id": st.sampled_from([0, 1, 2, "a", True, None, 1.5, []])},
                      optional={"p_lost": json_values, "label": json_values}), json_values),
                      max_size=4),
                  "edges": st.lists(st.one_of(
                      st.lists(st.sampled_from([0, 1, 2, "a", None]), max_size=3),
                      st.fixed_dictionaries({"from": st.sampled_from([0, 1, 2]),
                                             "to": st.sampled_from([0, 1, 2])},
                                            optional={"code": json_values}),
                      json_values), max_size=6),
                  "targets": json_values, "extra": json_values})


@SETTINGS
@given(maze=st.one_of(maze_like, json_values),
       command=st.sampled_from([["budget"], ["simulate", "--cells", "20", "--loops", "2"]]))
def test_malformed_maze_files(tmp_path_factory, maze, command):
    path = tmp_path_factory.mktemp("m") / "maze.json"
    path.write_text(json.dumps(maze))
    code, out, err = run([command[0], str(path), *command[1:], "--format", "json"])
    judge(code, out, err)
    if code == 0 and command[0] == "budget":
        assert json.loads(out)["B"] >= 2


def toml_value(value) -> str:
    if isinstance(value, float) and value != value:
        return "nan"
    if isinstance(value, float) and value in (float("inf"), float("-inf")):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, bool):
        return "true" if value else "false"
    return json.dumps(value)


#: A number past SMALL is merely large, not hostile, and one from LARGE on is refused
#: whatever it sets (cells and loops past memory, rho past the time limit, p_* past 1). In
#: between lie legitimately long runs (the time limit is a working day: rho = 10^7 was
#: accepted and ran for ten minutes), which are not what these tests are about, so a
#: number drawn there is moved to LARGE, its sign kept. At most SMALL cells, loops and
#: rounds, a run takes a second at most.
SMALL, LARGE = 100, 10**15


def hostile_number(x):
    if abs(x) <= SMALL or abs(x) >= LARGE:
        return x
    return type(x)(math.copysign(LARGE, x))


scenario_values = st.one_of(st.integers(-2, 10**20).map(hostile_number),
                            st.floats(allow_nan=True).map(
                                lambda x: x if math.isnan(x) else hostile_number(x)),
                            st.sampled_from(["x", "", "matching", "zero", "region", "gate"]),
                            st.booleans(), st.lists(st.sampled_from([13, 3, "x", -1]),
                                                    max_size=2))


@pytest.mark.parametrize("key", ["cells", "loops", "rho"])
@pytest.mark.parametrize("value", [LARGE, float(LARGE)])
def test_a_large_number_is_refused_in_one_line(tmp_path, key, value):
    # The premise of hostile_number: from LARGE on, a size is refused, not run.
    entries = {"cells": 40, "loops": 3, key: value}
    path = tmp_path / "scenario.toml"
    path.write_text('maze = "circulatory"\n'
                    + "".join(f"{k} = {toml_value(v)}\n" for k, v in entries.items()))
    code, out, err = run(["simulate", str(path), "--format", "json"])
    judge(code, out, err)
    assert code == 2


@SETTINGS
@given(entries=st.dictionaries(
    st.sampled_from(["maze", "cells", "loops", "seed", "rho", "p_fp", "p_fn", "p_lost",
                     "p_decay", "p_flip", "scheduler", "init_success", "credit", "backend",
                     "targets", "bogus"]), scenario_values, max_size=6),
       maze=st.sampled_from(["circulatory", "two-path", "nowhere", None]))
def test_hostile_scenario_files(tmp_path_factory, entries, maze):
    lines = [f"maze = {json.dumps(maze)}"] if maze else []
    # A legitimately huge ensemble is not what this test is about: keep the defaults small.
    entries = {"cells": 40, "loops": 3, **entries}
    lines += [f"{k} = {toml_value(v)}" for k, v in entries.items() if k != "maze"]
    path = tmp_path_factory.mktemp("s") / "scenario.toml"
    path.write_text("\n".join(lines) + "\n")
    code, out, err = run(["simulate", str(path), "--format", "json"])
    judge(code, out, err)
    if code == 0:
        sensible_history(out)


@pytest.mark.slow
@SETTINGS
@given(grid=st.dictionaries(st.sampled_from(["rho", "p_fp", "cells", "credit", "seed", "x"]),
                            st.lists(scenario_values, max_size=3), max_size=2),
       seeds=st.sampled_from([0, 1, 2, -1, "x", 10**20]))
def test_hostile_sweep_files(tmp_path_factory, grid, seeds):
    folder = tmp_path_factory.mktemp("w")
    lines = ['maze = "two-path"', "cells = 30", "loops = 2", f"seeds = {toml_value(seeds)}",
             "[grid]"] + [f"{k} = [{', '.join(toml_value(v) for v in vs)}]"
                          for k, vs in grid.items()]
    path = folder / "sweep.toml"
    path.write_text("\n".join(lines) + "\n")
    code, out, err = run(["sweep", str(path), "--workers", "1", "--format", "json"])
    judge(code, out, err)
    if code == 0:
        data = json.loads(out)
        assert data["ran"] + data["already"] == data["total"]


@pytest.mark.parametrize("argv, message", [
    (["bench", "--sizes", "nan"], "--sizes: each value must be a whole number, not 'nan'"),
    (["bench", "--sizes", "2.9"], "--sizes: each value must be a whole number, not '2.9'"),
    (["bench", "--e2e-sizes", "inf"],
     "--e2e-sizes: each value must be a whole number, not 'inf'"),
    (["maze", "vascular", "2", "--branching", "2.7"],
     "--branching: each value must be a whole number, not '2.7'"),
    (["maze", "network", "10", "--seed", "-1"],
     "argument --seed: must be at least 0, not '-1' (see 'cellsynth maze network --help')"),
    (["sweep", "--workers", "0"],
     "argument --workers: must be at least 1, not '0' (see 'cellsynth sweep --help')"),
    (["simulate", "two-path", "--cells", "2.5"],
     "argument --cells: must be a whole number, not '2.5' (see 'cellsynth simulate --help')"),
    (["simulate", "two-path", "--cells", "1e999999999"],
     "argument --cells: must be a whole number of a sensible size, not '1e999999999' (see "
     "'cellsynth simulate --help')"),
    (["simulate", "two-path", "--cells", "1e-999999999"],
     "argument --cells: must be a whole number of a sensible size, not '1e-999999999' (see "
     "'cellsynth simulate --help')"),
    (["compare", "two-path", "--seeds", "0"],
     "argument --seeds: must be at least 1, not '0' (see 'cellsynth compare --help')"),
    (["simulate", "two-path", "--rho", "1e308"],
     "This run would take about 10^308 years on the model backend (1000 cells x 30 loops x "
     "1e+308 encounter rounds); the limit is 8 hours. Use a smaller rho or fewer loops"),
])
def test_numbers_are_parsed_strictly_with_the_options_name(argv, message):
    code, out, err = run(argv)
    assert (code, out, err) == (2, "", f"cellsynth: error: {message}\n")


def test_a_count_written_exactly_as_a_power_of_ten_is_taken():
    code, out, _ = run(["simulate", "two-path", "--cells", "1e3", "--loops", "2.0", "--format",
                        "json"])
    assert code == 0 and json.loads(out)["params"]["cells"] == 1000


@pytest.mark.parametrize("argv, message", [
    (["simulate", "scenario:/dev/zero"],
     "scenario '/dev/zero' is not a regular file (a device); give a file"),
    (["sweep", "/dev/zero"], "sweep '/dev/zero' is not a regular file (a device); give a file"),
    (["simulate", "two-path", "--backend", "gate", "--netlist", "/dev/zero"],
     "netlist '/dev/zero' is not a regular file (a device); give a file"),
    (["budget", "/dev/zero"], "maze '/dev/zero' is not a regular file (a device); give a file"),
    (["maze", "vascular", "30"],
     "A vascular tree of depth 30 and branching 2 has 4,294,967,295 nodes; cellsynth "
     "generates mazes of at most 1,000,000 nodes"),
    (["maze", "vascular", "1", "--branching", "100000000"],
     "A vascular tree of depth 1 and branching 100000000 has 200,000,003 nodes; cellsynth "
     "generates mazes of at most 1,000,000 nodes"),
    (["maze", "network", "10000000", "--family", "spine"],
     "A random network of n=10000000 has 10,000,000 nodes; cellsynth generates mazes of at "
     "most 1,000,000 nodes"),
    (["maze", "network", "10000000"],
     "An authors' network needs 3 to 40 nodes (their search of its cycles grows "
     "exponentially), not 10000000"),
])
def test_readers_and_generators_are_bounded(argv, message):
    code, out, err = run(argv)
    assert (code, out, err) == (2, "", f"cellsynth: error: {message}\n")


@pytest.mark.parametrize("argv, message", [
    (["maze", "vascular", "2", "--name", ""], "A maze's name must be a non-empty string, not ''"),
    (["sweep", "--plot", "p.png", "s.toml"], "--plot draws a report: it goes with --report DB"),
])
def test_options_that_would_be_ignored_or_unloadable_are_refused(argv, message):
    code, out, err = run(argv)
    assert (code, out, err) == (2, "", f"cellsynth: error: {message}\n")


@pytest.mark.parametrize("argv, message", [
    (["compare", "two-path", "--seeds", "1e9"],
     "This comparison would take about 611 days: 5000000000 runs of 1000 cells x 15 loops on "
     "the gate backend; the limit is 8 hours. Use fewer --seeds or rho values"),
    (["paper", "-o", "{tmp}/p", "--seeds", "1e12"],
     "The paper's experiments would take about 10^3 years: 6e+12 runs of 1000 cells x 90 "
     "loops on the model backend; the limit is 8 hours. Use fewer --seeds"),
    (["rules", "-o", "{tmp}/r", "--runs", "1e9"], "This rule study would take about"),
    (["routes", "-o", "{tmp}/q", "--seeds", "1e9"], "The route study would take about"),
])
def test_a_count_of_runs_goes_through_the_time_estimate(tmp_path, argv, message):
    # Seeds multiply runs: a study that would run for years is refused as one run is.
    code, out, err = run([a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"cellsynth: error: {message}"), err


def test_an_address_that_is_no_address_is_one_line(tmp_path):
    pytest.importorskip("dask.distributed")
    sweep = tmp_path / "s.toml"
    sweep.write_text('maze = "two-path"\nseeds = 1\ncells = 100\nloops = 2\n')
    code, out, err = run(["sweep", str(sweep), "--db", str(tmp_path / "s.db"), "--dask",
                          "::::"])
    assert code == 2 and err.startswith("cellsynth: error: Cannot reach the Dask scheduler at "
                                        "'::::': invalid address")


def test_a_sweep_too_long_for_its_workers_is_refused_before_its_database(tmp_path):
    sweep = tmp_path / "big.toml"
    sweep.write_text('maze = "two-path"\nseeds = 1000000\ncells = 1000000\nloops = 30\n')
    code, out, err = run(["sweep", str(sweep), "--db", str(tmp_path / "big.db"),
                          "--workers", "2"])
    assert (code, out) == (2, "") and err.startswith(
        "cellsynth: error: This sweep on 2 worker(s) would take about 8.75 days: 500000 runs "
        "of 1000000 cells x 30 loops on the model backend; the limit is 8 hours.")
    assert not (tmp_path / "big.db").exists()
