"""The encounter rules in simulation: every backend agrees, and the study's statistics."""

import numpy as np
import pytest

from cellsynth.compiler import compile_maze, load_maze
from cellsynth.sim import (
    Params,
    gate_backend,
    rho_axis,
    rtl_backend,
    rule_hardware,
    rules_report,
    simulate,
)
from cellsynth.sim.engine import StateLayout
from cellsynth.sim.engine._internal import transition_tables

RULES = ("paper", "keep", "whole")


@pytest.fixture(scope="module")
def circulatory():
    return compile_maze(load_maze("circulatory"))


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("credit, scheduler", [("scope", "matching"),
                                               ("region", "sequential")])
def test_model_gate_and_rtl_agree_for_every_rule(circulatory, rule, credit, scheduler):
    cm = circulatory.with_rule(rule)
    params = Params(cells=24, loops=5, rho=3.0, p_decay=0.5, p_flip=0.02, credit=credit,
                    scheduler=scheduler, seed=7)
    model = simulate(cm, params)
    assert model.same(simulate(cm, params, gate_backend()))
    assert model.same(simulate(cm, params, rtl_backend()))


def test_the_rules_give_different_ensembles(circulatory):
    params = Params(cells=400, loops=6, rho=5.0)
    words = {rule: simulate(circulatory.with_rule(rule), params).policies[-1]
             for rule in RULES}
    assert not np.array_equal(words["paper"].counts, words["keep"].counts)
    assert len(words["whole"].keys[0]) == 1           # a 5-bit policy word


def test_whole_fields_share_the_one_success_bit(circulatory):
    history = simulate(circulatory.with_rule("whole"), Params(cells=300, loops=3))
    with_success = history.fields[..., 1].sum(axis=2)    # (loops + 1, I): cells per field
    assert (with_success[:, 0] == with_success[:, 1]).all()
    assert (history.fields.sum(axis=(2, 3)) == history.alive[:, None]).all()


def test_count_tables_follow_the_rule(circulatory):
    # Two cells successful on every field: under keep neither takes anything, listen or not.
    cm = circulatory.with_rule("keep")
    layout = StateLayout(cm)
    tables = transition_tables(cm)
    a, b = (int(w) for w in layout.words(layout.from_words(np.array([0b0000011, 0b1010011]))))
    assert tables.encounter[a, b].tolist() == [a, a]
    paper = transition_tables(circulatory)
    assert paper.encounter[a, b].tolist() == [a, b]      # listening, it takes b's fields
    whole = transition_tables(circulatory.with_rule("whole"))
    assert whole.detect.shape == (1 << 6, 2)


@pytest.mark.slow
def test_rule_hardware_reports_every_rule(circulatory):
    hw = rule_hardware(circulatory)
    assert list(hw) == list(RULES)
    assert [hw[r]["B"] for r in RULES] == [7, 7, 6]
    assert all(hw[r]["flip_flops"] == hw[r]["B"] and hw[r]["equivalence"] == "proved"
               for r in RULES)


@pytest.mark.slow
def test_keep_matches_the_filter_in_spread_where_the_paper_rule_does_not():
    # Four-path, rho = 100, 30 runs a side, M = 1000: the paper's rule lets successful cells
    # copy each other pair by pair (voter drift), so its run-to-run spread after loop 1 is
    # about 5x the filter's (the issue measured 5.2). Under keep only unsuccessful cells
    # copy, so each draws from the successful pool as a particle does. Both verdicts are the
    # 5 %-level max-statistic test's: paper's spread p is 0.001 (no permutation reached the
    # observed statistic), keep's a draw from a calibrated null (p 0.4 at this seed).
    study = rho_axis(compile_maze(load_maze("four-path")), Params(cells=1000, loops=8),
                     [100.0], 30, rules=("paper", "keep"), hardware=False)
    paper, keep = study.points
    assert study.calibration.means_agree and study.calibration.spreads_agree
    assert not paper.test.spreads_agree and paper.sd_ratio > 3
    assert keep.test.means_agree and keep.test.spreads_agree
    assert 0.7 < keep.sd_ratio < 1.4      # ~ +-25 % is the SE of an SD ratio at R = 30
    text = rules_report([study], "markdown")
    assert "| four-path | scope | keep | matching |" in text and "spreads ≠" in text


@pytest.mark.slow
def test_at_rho_1000_the_paper_rule_locks_in_and_keep_does_not():
    # Two-path, M = 100, rho = 1000: in loop 1 the paper's rule runs the voter model among
    # the successful cells to fixation, and about 10 % of them are on the wrong path
    # (0.5 p_fp against 0.5 (1 - p_fn)), so about 1 run in 10 fixes the wrong path for good
    # (2 of 20 at this seed; P(none of 20) would be 0.12 for a fresh seed). Under keep the
    # successful cells keep their paths, so 95 % on the wrong one cannot happen; the filter
    # never locks in (its wrong share shrinks by p_fp / (1 - p_fn) = 1/9 a loop).
    study = rho_axis(compile_maze(load_maze("two-path")), Params(cells=100, loops=6),
                     [1000.0], 20, rules=("paper", "keep"), hardware=False)
    paper, keep = study.points
    assert study.filter_lock_in == 0.0 and keep.lock_in == 0.0
    assert paper.lock_in == 0.1
    assert study.as_json()["points"][0]["lock_in"] == 0.1


def test_the_report_shows_identical_credit_studies_once():
    # On two-path both credit rules credit the same decision: identical runs, one row set.
    cm = compile_maze(load_maze("two-path"))
    studies = [rho_axis(cm, Params(cells=100, loops=3, credit=credit), [1.0], 3,
                        rules=("paper",), hardware=False) for credit in ("scope", "region")]
    text = rules_report(studies, "markdown")
    assert "| two-path | scope = region | paper | matching |" in text
    assert "| two-path | region |" not in text


@pytest.mark.slow
def test_the_report_says_what_each_rule_buys(circulatory):
    study = rho_axis(circulatory, Params(cells=100, loops=3), [1.0, 10.0], 3)
    text = rules_report([study], "markdown")
    lines = text.split("What a designer buys")[1].splitlines()
    assert lines[2].startswith("- `paper` (the default): at ρ = 10 means agree in")
    assert lines[3].startswith("- `keep`: transistors against paper: circulatory -12 "
                               "(+0 flip-flops); at ρ = 10")
    assert "circulatory -48 (-1 flip-flops)" in lines[4]        # (the default reset, none)
