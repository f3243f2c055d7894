"""Transistors from a library's SPICE subcircuits (hdl/_spice.py), and ``compile`` finding
the SPICE file beside the Liberty file."""

import json

import pytest
from test_hdl_liberty import FUNCTIONS, liberty

from cellsynth.cli import main
from cellsynth.hdl import library_transistors, subckt_transistors

# Transistors of each cell of the tests' library, as a SPICE file would give them.
SIZES = {"BUF": 4, "INV": 2, "NAND2": 4, "NOR2": 4, "AOI21": 6, "DFF": 22}


def spice() -> str:
    cells = []
    for name, n in SIZES.items():
        body = "\n".join(f"M{i} y a vdd vdd pfet w=1u l=0.2u\n+ ad=0p" for i in range(n))
        cells.append(f".subckt {name} a y vdd gnd\n{body}\n.ends {name}\n")
    return "* the tests' library\n" + "\n".join(cells)


def test_every_subcircuits_transistors_are_counted():
    assert subckt_transistors(spice()) == SIZES
    assert library_transistors({"INV": 3, "DFF": 2}, spice()) == 3 * 2 + 2 * 22
    assert library_transistors({"INV": 1, "XOR2": 1}, spice()) is None   # a cell it lacks


@pytest.mark.parametrize("beside", [True, False])
def test_compile_counts_the_mapped_cells_from_the_spice_beside_the_library(
        capsys, tmp_path, beside):
    assert set(SIZES) == {*FUNCTIONS, "DFF"}
    (tmp_path / "tiny.lib").write_text(liberty())
    if beside:
        (tmp_path / "tiny.sp").write_text(spice())
    assert main(["compile", "two-path", "-o", str(tmp_path / "c"), "--encodings", "fields",
                 "--liberty", str(tmp_path / "tiny.lib"), "--format", "json"]) == 0
    lib = json.loads(capsys.readouterr().out)["liberty"]
    if not beside:
        assert lib["transistors"] is None and lib["transistors_from"] is None
        return
    assert lib["transistors"] == sum(SIZES[c] * n for c, n in lib["cells"].items())
    assert lib["transistors_from"] == "tiny.sp"
    assert f"| transistors (tiny.sp) | {lib['transistors']} |" in (
        tmp_path / "c" / "report.md").read_text()
