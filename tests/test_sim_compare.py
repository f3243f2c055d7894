"""The mission's central check: the gate-level ensemble against the particle filter."""

import json

import numpy as np
import pytest

from cellsynth.cli import main
from cellsynth.compiler import compile_maze, load_maze
from cellsynth.hdl import synthesized_netlist
from cellsynth.sim import GateBackend, Params, compare, random_defects


@pytest.fixture(scope="module")
def comparison():
    four = compile_maze(load_maze("four-path"))
    return compare(four, Params(cells=1000, loops=10, p_fp=0.1, p_fn=0.1), GateBackend,
                   (0.1, 1.0, 10.0), seeds=6)


def test_gate_ensemble_approaches_the_filter_as_rho_grows(comparison):
    # The floor is the mean TV distance between two independent 1000-particle filters:
    # the sampling error at M = 1000 (mean over 6 seeds, relative noise ~15 %). At rho = 10
    # the gate-level ensemble must lie within 3 floors of the filter; at rho = 0.1 it must
    # be clearly farther (over 10 floors); rho = 1 lies in between.
    floor = np.mean(comparison.floor)
    tv = {rho: np.mean(v) for rho, v in comparison.to_filter.items()}
    assert tv[10.0] < 3 * floor
    assert tv[0.1] > 10 * floor
    assert tv[10.0] < tv[1.0] < tv[0.1]


def test_comparison_json(comparison):
    data = comparison.as_json()
    assert data["backend"] == "gate" and data["seeds"] == 6
    assert [r["rho"] for r in data["rho"]] == [0.1, 1.0, 10.0]
    assert len(data["rho"][0]["fields_to_filter"]) == 1


def test_random_defects_hit_the_asked_fraction():
    netlist = synthesized_netlist(compile_maze(load_maze("circulatory")))
    faults = random_defects(netlist, 10000, 0.3, np.random.default_rng(1))
    defective = np.zeros(10000, bool)
    for f in faults:
        assert not (defective & f.cells).any()      # one fault per defective cell
        defective |= f.cells
    # Binomial(10000, 0.3): sd 46; five of them either side.
    assert abs(defective.sum() - 3000) < 5 * 46


@pytest.mark.slow
def test_chain_command_runs_the_mission(capsys, tmp_path):
    code = main(["chain", "circulatory", "-o", str(tmp_path), "--seeds", "3", "--cells", "400",
                 "--loops", "8"])
    out, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["cell"]["equivalence"] == "proved" and data["cell"]["flip_flops"] == 7
    assert data["gate_equals_model"] is True
    for name in ("states.png", "density.png", "rho.png", "report.md", "cell/netlist.json"):
        assert (tmp_path / name).exists()
    # Node 2's field is neutral on the circulatory maze: no whole-word distance anywhere,
    # the two-sample test on field 2 instead, and its drift by homozygosity.
    comparison = data["comparison"]
    assert comparison["neutral_fields"] == ["2"] and comparison["floor"] is None
    assert all(r["to_filter"] is None and r["to_bayes"] is None for r in comparison["rho"])
    assert [r["rho"] for r in comparison["two_sample"]["rho"]] == [0.1, 1.0, 10.0]
    report = (tmp_path / "report.md").read_text()
    assert "Two-sample test, 3 runs a side" in report and "homozygosity" in report
    assert "field by field" in report
    # Standard output is plain text in the default format; report.md is the Markdown form.
    assert "ensemble and the behavioural model for the same seed: identical." in out
    assert "**" not in out and "**identical**" in (tmp_path / "report.md").read_text()


def test_faults_command(capsys):
    code = main(["faults", "two-path", "--net", "success[0]", "--value", "1", "--fractions",
                 "0,1", "--seeds", "1", "--format", "json"])
    out, _ = capsys.readouterr()
    rows = json.loads(out)["rows"]
    assert code == 0 and rows[0]["share"][0] == 1.0 and rows[1]["share"][0] < 0.9


def test_faults_bad_net(capsys):
    code = main(["faults", "two-path", "--net", "nowhere[0]"])
    _, err = capsys.readouterr()
    assert code == 2 and err == ("cellsynth: error: --net 'nowhere[0]': The netlist has no wire "
                                 "'nowhere'\n")


def test_vcd_option(capsys, tmp_path):
    path = tmp_path / "w.vcd"
    code = main(["simulate", "two-path", "--backend", "gate", "--cells", "30", "--loops", "2",
                 "--vcd", str(path), "--trace-cells", "0,29"])
    capsys.readouterr()
    assert code == 0 and "$scope module cell29 $end" in path.read_text()
    code = main(["simulate", "two-path", "--vcd", str(path)])
    _, err = capsys.readouterr()
    assert code == 2 and err == ("cellsynth: error: The model backend takes no VCD trace (only "
                                 "gate, rtl do)\n")


@pytest.mark.slow
def test_chain_with_fewer_than_five_loops(capsys, tmp_path):
    code = main(["chain", "two-path", "-o", str(tmp_path), "--seeds", "1", "--cells", "100",
                 "--loops", "3"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert (tmp_path / "density.png").exists()


def test_a_neutral_field_is_reported_by_its_drift_not_by_whole_words():
    # Circulatory with the target in the leg: node 2's field carries no information, so the
    # report shows no whole-word distance and measures the field's drift by homozygosity;
    # the two-sample test looks at node 12's field only.
    from cellsynth.sim import comparison_report
    cm = compile_maze(load_maze("circulatory"))
    result = compare(cm, Params(cells=300, loops=4), "model", (1.0,), 3)
    assert result.neutral == (0,) and result.as_json()["neutral_fields"] == ["2"]
    text = comparison_report(result)
    assert "field 1 to filter (neutral)" in text and "whole-word distances are not shown" in text
    assert "homozygosity" in text and "node 2, code" not in text.split("Two-sample")[1]
    assert all(0 < h <= 1 for h in result.drift[None] + result.drift[1.0])


def test_a_branch_that_only_leads_to_neutral_fields_is_neutral():
    # A binary vascular tree, target C010 (heart -> A0 -> A01 -> C010): the fields of A00,
    # A10 and A11 only choose between capillaries without the target; A1's field chooses
    # which of those neutral fields' success bits can be set, so it is neutral as well.
    from cellsynth.compiler import vascular_tree
    from cellsynth.sim import neutral_fields
    cm = compile_maze(vascular_tree(3, targets=("C010",)))
    nodes = [i.node for i in cm.intersections]
    assert [nodes[k] for k in neutral_fields(cm, Params())] == ["A1", "A00", "A10", "A11"]


def test_three_runs_a_side_are_inconclusive_not_agree():
    # With R = 3 the exact permutation p is at least 2 / C(6, 3) = 0.1: the test cannot
    # reject at 0.05, so no row may say "agree" (it used to, at p 0.103).
    from cellsynth.sim import comparison_report

    c = compare(compile_maze(load_maze("four-path")), Params(cells=200, loops=4),
                "model", (0.1,), seeds=3)
    text = comparison_report(c, "text")
    assert not c.calibration.conclusive and c.tests[0.1].verdict("means") == "inconclusive"
    assert "inconclusive (p " in text and "agree (p" not in text
    assert "every verdict is inconclusive; give --seeds 4 or more" in text
    assert "fails by chance in at most 10% of comparisons" in text
    tests = c.as_json()["two_sample"]
    assert tests["calibration"]["conclusive"] is False
    assert [t["conclusive"] for t in tests["rho"]] == [False]


def test_an_sd_ratio_without_a_value_says_why():
    from cellsynth.sim.analysis._compare import _sd_ratio

    assert _sd_ratio(1.234) == "1.23"
    assert _sd_ratio(float("inf")) == _sd_ratio(float("nan")) == \
        "undefined (filter's runs do not vary there)"


def test_an_undefined_sd_ratio_is_strict_json():
    # Where the filter's runs do not vary, the SD ratio is undefined: null, not Infinity,
    # which strict JSON readers refuse.
    import json

    from cellsynth.sim.analysis._twosample import two_sample

    rng = np.random.default_rng(2)
    varied, constant = rng.random((4, 3, 1, 2)), np.full((4, 3, 1, 2), 0.5)
    result = two_sample(varied, constant, 0)
    assert not np.isfinite(result.spread_ratio)
    text = json.dumps(result.as_json())
    assert json.loads(text, parse_constant=lambda name: pytest.fail(name))["spreads"][
        "sd_ratio"] is None


def test_the_faults_summary_follows_its_table():
    from cellsynth.sim.analysis._faults import DefectRow, _summary

    inf = float("inf")
    rows = [DefectRow(0.0, (0.98, 0.97, 0.99), (6, 5, 7)),
            DefectRow(0.3, (0.623, 0.5, 0.7), (inf, inf, inf)),
            DefectRow(0.7, (0.31, 0.2, 0.4), (inf, inf, inf))]
    assert _summary(rows) == ("From a defective fraction of 0.3 the median run never puts "
                              "90% of its alive cells on the target (it ends at 0.623); from "
                              "0.7 fewer than half of them end on it (0.310).")
    assert _summary(rows[:1]).startswith("At every fraction tried")


def test_the_chain_says_what_to_expect_for_every_rule():
    from cellsynth.compiler import RULES
    from cellsynth.sim.analysis._chain import EXPECTED

    assert set(EXPECTED) == set(RULES)
