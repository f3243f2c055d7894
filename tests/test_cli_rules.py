"""``--rule`` on budget, compile and simulate, and ``cellsynth rules``: output and errors."""

import json

import pytest

from cellsynth.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_budget_and_simulate_take_the_rule(capsys):
    code, out, _ = run(capsys, "budget", "circulatory", "--rule", "whole", "--format", "json")
    assert code == 0 and json.loads(out)["B"] == 6
    code, out, _ = run(capsys, "simulate", "circulatory", "--rule", "whole", "--cells", "50",
                       "--loops", "2", "--format", "json")
    data = json.loads(out)
    assert code == 0 and all(len(k) == 6 for k in data["history"][-1]["states"])


def test_compile_writes_the_rules_cell(capsys, tmp_path):
    code, out, _ = run(capsys, "compile", "circulatory", "--rule", "keep", "-o", str(tmp_path),
                       "--encodings", "fields", "--format", "json")
    report = json.loads((tmp_path / "report.json").read_text())
    assert code == 0 and report["rule"] == "keep" and report["equivalence"] == "proved"
    assert json.loads(out)["rule"] == "keep"


def test_rule_errors_are_one_line(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", "two-path", "--rule", "voter")
    assert code == 2 and err.count("\n") == 1 and "invalid choice: 'voter'" in err
    code, _, err = run(capsys, "rules", "-o", str(tmp_path), "--runs", "2")
    assert (code, err) == (2, "cellsynth: error: --runs must be at least 3 for the "
                              "two-sample test, not 2\n")
    code, _, err = run(capsys, "rules", "-o", str(tmp_path), "--rules", "paper,voter")
    assert (code, err) == (2, "cellsynth: error: --rules must be some of paper, keep, "
                              "whole, teach, not 'paper,voter'\n")


@pytest.mark.slow
def test_rules_writes_table_figure_and_json(capsys, tmp_path):
    code, out, err = run(capsys, "rules", "-o", str(tmp_path), "--mazes", "two-path",
                         "--rhos", "1,10", "--runs", "4", "--loops", "3", "--cells", "100",
                         "--credits", "scope", "--rules", "paper,keep")
    assert code == 0 and all(line.startswith("cellsynth: rules: ") for line in err.splitlines())
    assert {p.name for p in tmp_path.iterdir()} == {"rules.md", "rules.json", "rules.png"}
    data = json.loads((tmp_path / "rules.json").read_text())
    [study] = data["studies"]
    assert [(p["rule"], p["rho"]) for p in study["points"]] == [
        ("paper", 1.0), ("paper", 10.0), ("keep", 1.0), ("keep", 10.0)]
    assert study["hardware"]["keep"]["transistors"] < study["hardware"]["paper"]["transistors"]
    assert "| two-path | scope | keep | matching | 2 |" in (tmp_path / "rules.md").read_text()
    assert "filter (calibration)" in out


@pytest.mark.slow
def test_rules_with_one_cell_or_rho_zero_draws_its_figure(capsys, tmp_path):
    # One cell: SD ratios undefined; rho 0: no log axis for rho. Both used to crash the plot.
    code, _, err = run(capsys, "rules", "-o", str(tmp_path), "--mazes", "two-path", "--rhos",
                       "0,1", "--runs", "3", "--loops", "2", "--cells", "1", "--credits",
                       "scope", "--rules", "paper")
    assert code == 0 and (tmp_path / "rules.png").stat().st_size > 10_000
    assert all(line.startswith("cellsynth: rules: ") for line in err.splitlines())
