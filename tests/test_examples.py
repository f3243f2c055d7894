"""The files in examples/ stay valid: they load, compile and run."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from cellsynth.compiler import compile_maze, load_maze
from cellsynth.sim import Params, load_scenario, load_sweep, simulate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_bifurcation_maze():
    cm = compile_maze(load_maze(EXAMPLES / "bifurcation.json"))
    assert cm.B == 5 and cm.counts.loops == 6
    # The explicit codes reorder the artery's branches.
    assert cm.maze.branches_of("artery") == ("bed-a", "bed-b", "bed-c")


def test_bifurcation_scenario_runs():
    scenario = load_scenario(EXAMPLES / "bifurcation.toml")
    assert scenario.params.schedule == ((1, ("bed-c",)), (16, ("lower",)))
    h = simulate(scenario.compiled, scenario.params.with_(cells=300, loops=17))
    assert ((h.alive + h.lost) == 300).all()


def test_rho_sweep_file():
    sweep = load_sweep(EXAMPLES / "rho-sweep.toml")
    assert len(list(sweep.tasks())) == 5 * 3 * 5
    assert sweep.base == Params(cells=1000, loops=15, p_fn=0.1)


def test_two_cells_in_a_users_design(tmp_path):
    # A clean environment: no YOSYS or AMARANTH_USE_YOSYS, and only the interpreter's own
    # folder on PATH, so no system Yosys can be what makes amaranth.back.verilog work.
    env = {k: v for k, v in os.environ.items() if k not in ("YOSYS", "AMARANTH_USE_YOSYS")}
    env["PATH"] = str(Path(sys.executable).parent)
    proc = subprocess.run([sys.executable, str(EXAMPLES / "two_cells.py"), str(tmp_path)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    # b starts on policy 00, a on the target policy 01; after a detects and they meet with
    # b listening, b holds 01 and its own success bit is still clear.
    assert lines[0].endswith("a: policy 01 success 0   b: policy 00 success 0")
    assert lines[2].endswith("a: policy 01 success 1   b: policy 01 success 0")
    text = (tmp_path / "pair.v").read_text()
    assert "module pair(" in text and "module \\pair.a " in text and "module \\pair.b " in text


@pytest.mark.slow
def test_readme_python_example_runs():
    # The README's "From Python" block is what a new user copies first: it must run.
    text = (EXAMPLES.parent / "README.md").read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["synthesis"].equivalence == "proved"
    assert namespace["history"].same(namespace["simulate"](namespace["cm"], namespace["p"]))


def test_every_link_in_the_readme_and_docs_resolves():
    # The README is a manual that links into docs/ for the detail; a moved page must not
    # leave a dead link behind.
    root = EXAMPLES.parent
    pages = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    dead = [(page.name, link) for page in pages
            for link in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text())
            if not link.startswith(("http://", "https://")) and not (page.parent / link).exists()]
    assert dead == []
