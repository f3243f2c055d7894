"""Routes several decisions deep are learned under the ``scope`` credit rule, not under
``region`` (docs/mazes.md, "Credit"), by the ensemble and by the Bayes limit alike."""

import json

import numpy as np
import pytest

from cellsynth.cli import main
from cellsynth.compiler import compile_maze, load_maze, vascular_tree
from cellsynth.sim import (
    GateBackend,
    Params,
    StateLayout,
    bayes_limit,
    particle_filter,
    simulate,
    target_policies,
)
from cellsynth.sim.engine._internal import walk_tables


@pytest.fixture(scope="module")
def tree():
    # Three levels of binary splits; the target is one of the eight capillary beds, so its
    # route takes three decisions (A, A0, A01).
    return compile_maze(vascular_tree(3, targets=["C010"]))


def on_route(cm, distribution):
    return float(distribution[target_policies(cm, ["C010"])].sum())


def test_scope_learns_the_route_and_region_does_not(tree):
    # p_fp = p_fn = 0.1, rho = 1, 1000 cells, 10 seeds (the experiment).
    #
    # Thresholds. Under region the root's and A0's success bits are set only by false
    # positives (their regions hold no bed), whatever their field says, so those two fields
    # are neutral: the Bayes limit keeps them uniform and the on-route share is at most 1/4.
    # In the ensemble they drift: about 0.9 x 0.1 x 1000 = 90 cells a loop copy a field from
    # a donor, 2 700 copies in 30 loops, so each field's frequency moves by about
    # sqrt(0.25 x 2 x 2700) / 1000 = 0.04 (one SD) and the share stays near 0.25 +- 0.03;
    # 0.95 is more than 20 SDs away. Under scope the Bayes limit reaches 1 - 1e-6 by loop
    # 30, and the ensemble follows it; the issue asks for >= 95 % in at least 9 seeds of 10.
    shares = {}
    for credit in ("scope", "region"):
        shares[credit] = []
        for seed in range(10):
            h = simulate(tree, Params(cells=1000, loops=30, seed=seed, credit=credit))
            shares[credit].append(on_route(tree, h.policy_distribution()[-1]))
    assert sum(s >= 0.95 for s in shares["scope"]) >= 9
    assert max(shares["region"]) < 0.5
    assert abs(np.mean(shares["region"]) - 0.25) < 0.1
    scope = bayes_limit(tree, Params(loops=30, credit="scope")).distribution[-1]
    region = bayes_limit(tree, Params(loops=30, credit="region")).distribution[-1]
    assert on_route(tree, scope) > 1 - 1e-6
    assert on_route(tree, region) <= 0.25 + 1e-9


def test_gate_level_ensemble_learns_the_route_too(tree):
    p = Params(cells=500, loops=20, seed=3)
    h = simulate(tree, p, GateBackend)
    assert h.same(simulate(tree, p))
    assert on_route(tree, h.policy_distribution()[-1]) > 0.95


def test_filter_uses_the_same_credit_sets(tree):
    # Under scope the filter converges as the Bayes limit does. Under region its two
    # uninformed fields drift as a Wright-Fisher process with about 200 donors a loop
    # (10 % false positives of 2000), about 0.19 SD each by loop 30, so the route share
    # (their product times the learned last decision) stays far from 1.
    scope = particle_filter(tree, Params(cells=2000, loops=30, seed=1, credit="scope"))
    region = particle_filter(tree, Params(cells=2000, loops=30, seed=1, credit="region"))
    assert on_route(tree, scope.distribution[-1]) > 0.95
    assert on_route(tree, region.distribution[-1]) < 0.9


def test_success_probability_combines_the_segments(tree):
    # Under scope the bed's segment credits A, A0 and A01 at once, so each bit is set with
    # the one detection probability; a bit credited by several segments combines them.
    t = walk_tables(tree, "scope")
    policy = int(np.flatnonzero(target_policies(tree, ["C010"]))[0])
    j = t.raw_index(StateLayout(tree))[policy]
    d = t.success_probability(["C010"], 0.1, 0.1)[j]
    # Segments on the route: A0 {A}, A01 {A, A0}, bed {A, A0, A01}, V01 {A, A0}, V0 {A}.
    miss = {1: 0.9 ** 4 * 0.1, 2: 0.9 ** 2 * 0.1, 5: 0.1}
    for k, m in miss.items():
        assert d[k - 1] == pytest.approx(1 - m)


def test_paper_mazes_credit_alike(bundled):
    # On the paper's mazes and default targets both rules credit the same decisions, so the
    # Bayes limits coincide.
    a = bayes_limit(bundled, Params(loops=10, credit="scope")).distribution
    b = bayes_limit(bundled, Params(loops=10, credit="region")).distribution
    assert np.allclose(a, b)


def test_circulatory_targets_after_the_lung_merge_credit_nothing():
    cm = compile_maze(load_maze("circulatory"))
    t = walk_tables(cm, "scope")
    p = t.detect_probability([10], 0.1, 0.1)
    # Node 10 is node 2's merge node: no slot holds it, so detections there never happen.
    assert not (p == 0.9).any()


@pytest.mark.slow
def test_routes_command_writes_table_and_figure(tmp_path):
    assert main(["routes", "-o", str(tmp_path), "--seeds", "1", "--cells", "300",
                 "--loops", "12", "--format", "json"]) == 0
    data = json.loads((tmp_path / "routes.json").read_text())
    rows = {(r["maze"], r["credit"]): r for r in data["rows"]}
    tree = rows[("vascular 3 levels (binary)", "scope")]
    assert tree["decisions"] == 3 and tree["chance"] == 0.125 and tree["bayes"] > 0.99
    assert rows[("vascular 3 levels (binary)", "region")]["bayes"] == pytest.approx(0.25)
    assert (tmp_path / "routes.png").stat().st_size > 20_000
    table = (tmp_path / "routes.md").read_text()
    assert "| vascular 3 levels (binary) | C010 | 3 | scope |" in table
