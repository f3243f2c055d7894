"""No output replaces an input (`cellsynth._paths`): each clash refused in one line, before any
work, the input left as it was."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import matplotlib
import pytest

from cellsynth._options import FIGURES
from cellsynth.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

SWEEP = """maze = "two-path"
backend = "model"
seeds = 1
cells = 50
loops = 2
[grid]
rho = [0.1, 1.0]
"""


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A folder with a maze, a scenario naming a maze beside it, a sweep file and its
    database, made once."""
    where = tmp_path_factory.mktemp("inputs")
    here = Path.cwd()
    os.chdir(where)
    try:
        assert main(["maze", "vascular", "2", "-o", "m.json"]) == 0
        shutil.copy(EXAMPLES / "bifurcation.toml", "b.toml")
        shutil.copy(EXAMPLES / "bifurcation.json", "bifurcation.json")
        Path("sw.toml").write_text(SWEEP)
        assert main(["sweep", "sw.toml", "--db", "s.db", "--workers", "1"]) == 0
        Path("D").mkdir()
        shutil.copy("m.json", "D/report.json")
    finally:
        os.chdir(here)
    return where


@pytest.fixture
def folder(made, tmp_path, monkeypatch):
    """A fresh copy of :func:`made` as the working folder."""
    shutil.copytree(made, tmp_path / "work")
    monkeypatch.chdir(tmp_path / "work")
    return tmp_path / "work"


def _refused(capsys, argv: list[str]) -> str:
    before = {p: p.read_bytes() for p in Path(".").rglob("*") if p.is_file()}
    assert main(argv) == 2
    after = {p: p.read_bytes() for p in Path(".").rglob("*") if p.is_file()}
    assert after == before                      # nothing written, nothing replaced
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    return err.removeprefix("cellsynth: error: ").strip()


@pytest.mark.parametrize("argv, message", [
    (["sweep", "sw.toml", "--db", "s.db", "--json", "s.db"],
     "--json 's.db' is --db 's.db': writing it would replace the input; name another file"),
    (["sweep", "--report", "s.db", "--json", "s.db"],
     "--json 's.db' is --report 's.db': writing it would replace the input; name another file"),
    (["sweep", "--report", "s.db", "--plot", "s.db.png", "--json", "s.db.png"],
     "--json and --plot both name 's.db.png'; give each output its own file"),
    (["budget", "m.json", "--json", "m.json"],
     "--json 'm.json' is MAZE 'm.json': writing it would replace the input; name another file"),
    (["simulate", "m.json", "--json", "m.json"],
     "--json 'm.json' is MAZE-or-SCENARIO 'm.json': writing it would replace the input; "
     "name another file"),
    (["simulate", "m.json", "--backend", "gate", "--vcd", "m.json"],
     "--vcd 'm.json' is MAZE-or-SCENARIO 'm.json': writing it would replace the input; "
     "name another file"),
    (["simulate", "b.toml", "--json", "bifurcation.json"],
     "--json 'bifurcation.json' is the maze 'bifurcation.json' of 'b.toml': writing it would "
     "replace the input; name another file"),
    (["compile", "m.json", "-o", "E", "--json", "m.json"],
     "--json 'm.json' is MAZE 'm.json': writing it would replace the input; name another file"),
    (["compile", "D/report.json", "-o", "D"],
     "MAZE 'D/report.json' lies in the output folder 'D', whose files compile writes; choose "
     "another folder for -o or move the input out of it"),
    (["compile", "two-path", "-o", ""],
     "argument -o/--output: an empty path names no folder (use '.' for this one) (see "
     "'cellsynth compile --help')"),
    (["maze", "vascular", "2", "-o", ""],
     "argument -o/--output: an empty path names no file (see 'cellsynth maze vascular "
     "--help')"),
])
def test_an_output_that_would_replace_an_input_is_refused(folder, capsys, argv, message):
    assert _refused(capsys, argv) == message


def test_links_are_the_file_they_name(folder, capsys):
    os.link("m.json", "hard.json")
    os.symlink("m.json", "soft.json")
    assert _refused(capsys, ["budget", "m.json", "--json", "hard.json"]).startswith(
        "--json 'hard.json' is MAZE 'm.json'")
    assert _refused(capsys, ["budget", "soft.json", "--json", "m.json"]).startswith(
        "--json 'm.json' is MAZE 'soft.json'")


def test_outputs_beside_the_inputs_are_written(folder, capsys):
    assert main(["budget", "m.json", "--json", "out/b.json"]) == 0
    assert main(["sweep", "sw.toml", "--db", "s.db", "--json", "s.json", "--workers", "1"]) == 0
    assert Path("out/b.json").is_file() and Path("s.json").is_file()


@pytest.mark.parametrize("argv", [
    ["simulate", "two-path", "--density", "d.txt"],
    ["compare", "two-path", "--plot", "c.xyz"],
    ["sweep", "--report", "s.db", "--plot", "p.xyz"],
])
def test_a_figure_suffix_is_checked_before_any_work(folder, capsys, argv):
    message = _refused(capsys, argv)
    assert "names no image format cellsynth writes: end it in .png, .pdf" in message


def test_the_figure_formats_are_matplotlibs():
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure = plt.figure()
    try:
        assert set(FIGURES) <= set(figure.canvas.get_supported_filetypes())
    finally:
        plt.close(figure)
