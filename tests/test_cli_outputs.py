"""Every path a command will write is checked before any work starts: a bad one costs one
line on standard error, exit status 2 and no computation."""

import pytest

from cellsynth.cli import main


@pytest.fixture
def places(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    folder = tmp_path / "folder"
    folder.mkdir()
    return {"file": str(afile), "under_file": str(afile / "sub"), "folder": str(folder),
            "read_only": "/proc/cellsynth-test"}


CASES = [
    # (command line with {placeholders}, the message's tail)
    ("paper -o {file}", "'{file}' is a file, not a folder"),
    ("paper -o {under_file}", "cannot create '{under_file}': '{file}' is a file, not a folder"),
    ("paper -o {read_only}", "cannot create '{read_only}': the folder '/proc' is not writable"),
    ("chain circulatory -o {file}", "'{file}' is a file, not a folder"),
    ("compile two-path -o {read_only}", "the folder '/proc' is not writable"),
    ("routes -o {file}", "'{file}' is a file, not a folder"),
    ("compare circulatory --plot {folder}", "'{folder}' is a folder, not a file"),
    ("compare circulatory --plot {read_only}/rho.png", "the folder '/proc' is not writable"),
    ("simulate two-path --backend gate --vcd {folder}", "'{folder}' is a folder, not a file"),
    ("simulate two-path --backend gate --vcd {under_file}/a.vcd", "is a file, not a folder"),
    ("sweep examples/rho-sweep.toml --db {folder}", "'{folder}' is a folder, not a file"),
    ("budget two-path --json {folder}", "'{folder}' is a folder, not a file"),
    ("maze vascular 2 -o {read_only}", "the folder '/proc' is not writable"),
]


@pytest.mark.parametrize("line, message", CASES)
def test_bad_output_paths_are_refused_up_front(capsys, places, line, message):
    code = main(line.format(**places).split())
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("cellsynth: error: argument ") and message.format(**places) in err


def test_missing_folders_of_output_files_are_created(capsys, tmp_path):
    json_path = tmp_path / "new" / "deeper" / "budget.json"
    vcd = tmp_path / "waves" / "a.vcd"
    assert main(["budget", "two-path", "--json", str(json_path)]) == 0
    assert main(["simulate", "two-path", "--backend", "gate", "--cells", "8", "--loops", "1",
                 "--vcd", str(vcd)]) == 0
    assert json_path.exists() and vcd.exists()
