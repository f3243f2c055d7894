"""The files in examples/ stay valid: they load, compile and run."""

from pathlib import Path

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
    h = simulate(scenario.compiled, scenario.params.with_(cells=300, loops=3))
    assert ((h.alive + h.lost) == 300).all()


def test_rho_sweep_file():
    sweep = load_sweep(EXAMPLES / "rho-sweep.toml")
    assert len(list(sweep.tasks())) == 5 * 3 * 5
    assert sweep.base == Params(cells=1000, loops=15, p_fn=0.1)
