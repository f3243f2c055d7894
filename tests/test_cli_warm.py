"""The first run on a machine (cli/_warm.py): the line that says what is being prepared,
and ``cellsynth warm``, which prepares it ahead."""

from __future__ import annotations

import argparse
import io
from types import SimpleNamespace

import pytest

import cellsynth._warm as warm
from cellsynth.cli import main
from cellsynth.sim import kernels_compiled
from cellsynth.sim.engine._jit import compiled_before


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def cold(monkeypatch):
    """Neither the kernels nor Yosys prepared; a terminal for standard error (set in the
    test itself: pytest puts back its own capture between a fixture and the test)."""
    monkeypatch.setattr(warm.sim, "kernels_compiled", lambda: False)
    monkeypatch.setattr(warm.hdl, "yosys_prepared", lambda: False)
    return Terminal()


@pytest.mark.parametrize("command, backend, line", [
    ("simulate", "model", "compiling the simulation kernels (about a minute)"),
    ("simulate", "gate", "compiling the simulation kernels (about a minute) and compiling "
                         "Yosys for this machine (under a minute)"),
    ("compile", None, "compiling Yosys for this machine (under a minute)"),
])
def test_a_first_run_says_what_it_prepares(cold, monkeypatch, command, backend, line):
    monkeypatch.setattr("sys.stderr", cold)
    warm.notice_first_run(argparse.Namespace(command=command, backend=backend))
    assert cold.getvalue() == (f"cellsynth: first run here: {line}, once; `cellsynth warm` "
                               f"prepares everything ahead\n")


def test_nothing_is_said_where_nothing_is_prepared_or_nobody_reads(cold, monkeypatch):
    monkeypatch.setattr("sys.stderr", cold)
    warm.notice_first_run(argparse.Namespace(command="budget"))
    assert cold.getvalue() == ""
    monkeypatch.setattr("sys.stderr", io.StringIO())       # not a terminal: a log, a pipe
    warm.notice_first_run(argparse.Namespace(command="simulate", backend="gate"))
    monkeypatch.setattr("sys.stderr", cold)
    monkeypatch.setattr(warm.sim, "kernels_compiled", lambda: True)
    warm.notice_first_run(argparse.Namespace(command="simulate", backend="model"))
    assert cold.getvalue() == ""


def test_a_kernel_is_compiled_before_when_its_cache_index_exists(tmp_path):
    index = tmp_path / "k.nbi"
    kernel = SimpleNamespace(_cache=SimpleNamespace(_cache_file=SimpleNamespace(
        _index_path=str(index))))
    assert not compiled_before(kernel)
    index.write_bytes(b"")
    assert compiled_before(kernel)
    assert compiled_before(object())         # no cache numba tells of: nothing to announce
    # A gate run takes both kernels kernels_compiled asks of (the initial draws, the gate
    # evaluation), so they are cached after it whatever ran before.
    main(["simulate", "two-path", "--cells", "10", "--loops", "1", "--backend", "gate"])
    assert kernels_compiled()


@pytest.mark.slow
def test_warm_prepares_every_stage(capsys):
    assert main(["warm"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("Prepared in ") and err.count("\n") == 11
    assert err.splitlines()[0].startswith("cellsynth warm: Yosys (the circulatory cell")
