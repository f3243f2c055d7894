"""Synthesis of a cell to gates, and the proof that the gates equal the RTL.

:func:`synthesize` takes the cell's RTLIL (from :mod:`cellsynth.hdl`) and runs
one Yosys script: elaborate processes, write the RTL as Verilog, synthesize
flat, turn every flip-flop with enable or synchronous reset into a plain D flip-flop
plus logic, and one with an asynchronous clear into the library's flip-flop with a clear
(``dfflegalize``), and map the logic onto the gate library with ABC, once
per script of :data:`ABC_SCRIPTS` (Yosys' default, ``resyn2``-style rewriting,
choice-based mapping, a deeper rewrite-and-remap), counting each candidate's
transistors with ``stat -tech cmos``. Each result is written as Yosys JSON and
read back into a checked :class:`Netlist`; the smallest (transistors, then gates)
that is proved equivalent is kept, and a second Yosys run (:data:`PROVE_SCRIPT`)
writes it as gate-level Verilog and BLIF and proves it.

:func:`prove_equivalent` reads the RTLIL and the *written* JSON netlist in a
fresh Yosys and proves them equivalent with ``equiv_make``, ``equiv_simple``
and ``equiv_induct``: registers are matched by name and every output and
next-state function is proved equal for all inputs and all reachable states (after
``async2sync``, so that asynchronous clears meet in one model).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, NamedTuple

from ._absorb import absorb_inverters
from ._emit import TOP
from ._errors import EquivalenceError, SynthesisError
from ._netlist import FLOP_PINS, GATE_INPUTS, TRANSISTORS, Netlist, parse_netlist
from ._yosys import run_yosys, yosys_version

__all__ = ["Synthesis", "synthesize", "prove_equivalent", "yosys_transistors", "SYNTH_SCRIPT",
           "EQUIV_SCRIPT", "PROVE_SCRIPT", "ABC_SCRIPTS", "CMOS_SETS"]

_ABC_GATES = ",".join(k for k in GATE_INPUTS if k != "NOT")  # ABC adds NOT by itself

#: The ABC scripts synthesis tries, by name (Yosys' own for gate mapping first); the
#: smallest proved netlist is kept. All are deterministic: no time-limited search.
ABC_SCRIPTS: dict[str, str] = {
    "default": "",
    "resyn2": "+strash;balance;rewrite;refactor;balance;rewrite;rewrite,-z;balance;"
              "refactor,-z;rewrite,-z;balance;map,-a",
    "choices": "+strash;dch,-f;map,-a",
    "deep": "+strash;dc2;dc2;dch,-f;map,-a;strash;dch,-f;map,-a",
}


def _candidate(name: str, script: str) -> str:
    option = f" -script {script}" if script else ""
    return (f"design -load mapped\nabc -g {_ABC_GATES}{option}\nopt_clean\ncheck -assert\n"
            f"tee -q -o {name}.stat stat -tech cmos\nwrite_json {name}.json\n")


#: Yosys' CMOS gate sets for designers with no cell library: NAND/NOR/NOT (cmos2), with
#: AOI3/OAI3 (cmos3), with AOI4/OAI4 too (cmos4); each mapped by the ABC scripts of
#: :data:`CMOS_SCRIPTS`, and the fewest transistors is reported.
CMOS_SETS = ("cmos2", "cmos3", "cmos4")
#: The ABC scripts each CMOS set is mapped with (of :data:`ABC_SCRIPTS`): Yosys' own
#: mapping ranks gates by its delay-oriented defaults; an area map over choices often
#: needs fewer transistors.
CMOS_SCRIPTS = ("default", "choices", "deep")


def _cmos_candidates() -> tuple[tuple[str, str, str], ...]:
    """(candidate name, CMOS set, ABC script name) of every CMOS mapping tried."""
    return tuple((gates if script == "default" else f"{gates}-{script}", gates, script)
                 for gates in CMOS_SETS for script in CMOS_SCRIPTS)


def _cmos(name: str, gates: str, script: str) -> str:
    option = f" -script {ABC_SCRIPTS[script]}" if ABC_SCRIPTS[script] else ""
    return (f"design -load mapped\nabc -g {gates}{option}\nopt_clean\n"
            f"tee -q -o {name}.stat stat -tech cmos\nwrite_json {name}.json\n")


def _synth_script(cmos: bool) -> str:
    """The synthesis script: every ABC candidate, and with ``cmos`` every CMOS gate set."""
    return f"""\
read_rtlil cell.il
hierarchy -check -top {TOP}
proc
opt_clean
design -save rtl
attrmap -remove init
write_verilog -noattr cell.v
design -load rtl
synth -flatten -top {TOP} -noabc
dfflegalize -cell $_DFF_P_ 01 -cell $_DFF_PP0_ 01
design -save mapped
""" + "".join(_candidate(name, script) for name, script in ABC_SCRIPTS.items()) + "".join(
        _cmos(*candidate) for candidate in (_cmos_candidates() if cmos else ()))


SYNTH_SCRIPT = _synth_script(cmos=True)

# The chosen netlist written as gate-level Verilog and BLIF, then proved equal to the RTL.
_WRITE = """\
read_json netlist.json
attrmap -remove init
write_verilog -noattr cell_gates.v
write_blif cell.blif
design -reset
"""

def _equiv(netlist: str) -> str:
    """Prove the gate netlist in ``netlist`` (Yosys JSON) equal to the RTL in cell.il."""
    return (f"read_rtlil cell.il\nproc\nrename {TOP} gold\nread_json {netlist}\n"
            f"rename {TOP} gate\nasync2sync\nequiv_make gold gate equiv\nhierarchy -top equiv\n"
            f"equiv_simple -seq 2\nequiv_induct -seq 2\nequiv_status -assert\n")


EQUIV_SCRIPT = _equiv("netlist.json")

_CMOS_WRITE = """\
design -reset
read_json cmos.json
attrmap -remove init
write_verilog -noattr cell_cmos.v
"""

_CMOS_EQUIV = "design -reset\n" + _equiv("cmos.json")

#: What runs on the chosen candidates: the gate netlist's Verilog and BLIF written and
#: proved, then the CMOS mapping's Verilog written and proved.
PROVE_SCRIPT = _WRITE + EQUIV_SCRIPT + _CMOS_WRITE + _CMOS_EQUIV


@dataclass(frozen=True)
class Synthesis:
    """The outcome of synthesizing one cell."""

    rtlil: str
    verilog: str
    netlist_json: str
    netlist: Netlist
    equivalence: str
    yosys: str
    log: str = ""
    gates_verilog: str = ""
    blif: str = ""
    #: Every ABC script tried: {script, gate_count, transistors, chosen}.
    candidates: tuple[dict[str, Any], ...] = ()
    #: The CMOS complex-gate mapping: {gates, gate_count, transistors, sets, equivalence}.
    cmos: dict[str, Any] | None = None
    cmos_verilog: str = ""
    #: The CMOS mapping as Yosys JSON (what ``equiv.ys`` proves beside the gate netlist).
    cmos_json: str = ""

    def report(self) -> dict[str, Any]:
        """Gate statistics, equivalence, the Yosys version, the ABC candidates and the CMOS
        mapping."""
        return {**self.netlist.statistics(), "equivalence": self.equivalence,
                "yosys": self.yosys, "abc_candidates": list(self.candidates),
                "cmos": self.cmos}


class _Candidate(NamedTuple):
    """One ABC script's netlist, inverters absorbed, ordered as the search ranks them:
    transistors, then gates, then the script's place in :data:`ABC_SCRIPTS` (distinct, so
    the later fields never compare)."""

    transistors: int
    gates: int
    rank: int
    name: str
    netlist: Netlist
    text: str
    absorbed: int              # inverters absorbed into their readers


def synthesize(rtlil: str, *, prove: bool = True, cmos: bool = True) -> Synthesis:
    """Synthesize a cell's RTLIL (top module :data:`TOP`) to the gate library.

    Every script of :data:`ABC_SCRIPTS` maps the logic in one Yosys run, each netlist's
    inverters then absorbed into their readers where they can take them
    (:func:`~._absorb.absorb_inverters`); the candidates are ranked by transistors, then
    gates (then the order of the table), and with
    ``prove`` (the default) the smallest that is proved equivalent to the RTL is kept
    (none proved raises :class:`EquivalenceError`). With ``cmos`` the logic is also mapped
    onto Yosys' CMOS gate sets (:data:`CMOS_SETS`) and the fewest-transistor one proved.
    """
    names = tuple(ABC_SCRIPTS)
    sets = tuple(name for name, _, _ in _cmos_candidates()) if cmos else ()
    outputs, log = run_yosys(_synth_script(cmos), {"cell.il": rtlil},
                             ("cell.v",) + tuple(f"{n}.{x}" for n in names + sets
                                                  for x in ("json", "stat")))
    chosen_set = min(sets, key=lambda n: (yosys_transistors(outputs[f"{n}.stat"]),
                                          sets.index(n))) if cmos else None
    found = []
    for rank, name in enumerate(names):
        mapped = parse_netlist(outputs[f"{name}.json"], TOP)
        counted = yosys_transistors(outputs[f"{name}.stat"])
        if counted != mapped.transistors():
            raise SynthesisError(f"Yosys counts {counted} transistors in the {name} netlist, "
                                 f"the gate library's table {mapped.transistors()}")
        # ABC's netlist with its inverters absorbed where their readers can take them.
        text = absorb_inverters(outputs[f"{name}.json"], TOP) or outputs[f"{name}.json"]
        netlist = parse_netlist(text, TOP)
        found.append(_Candidate(netlist.transistors(), len(netlist.gates), rank, name,
                                netlist, text, len(mapped.gates) - len(netlist.gates)))
    error: EquivalenceError | None = None
    for candidate in sorted(found):
        name, netlist, text = candidate.name, candidate.netlist, candidate.text
        try:
            files = {"cell.il": rtlil, "netlist.json": text}
            steps = _WRITE + (EQUIV_SCRIPT if prove else "")
            if chosen_set is not None:
                files["cmos.json"] = outputs[f"{chosen_set}.json"]
                steps += _CMOS_WRITE + (_CMOS_EQUIV if prove else "")
            written, more = run_yosys(steps, files, ("cell_gates.v", "cell.blif") + (
                ("cell_cmos.v",) if chosen_set else ()), error=EquivalenceError)
        except EquivalenceError as failed:
            error = failed
            continue
        candidates = tuple({"script": c.name, "gate_count": c.gates,
                            "transistors": c.transistors, "inverters_absorbed": c.absorbed,
                            "chosen": c.name == name} for c in found)
        major, minor = yosys_version()
        return Synthesis(rtlil, outputs["cell.v"], text, netlist,
                         "proved" if prove else "not checked", f"{major}.{minor}", log + more,
                         written["cell_gates.v"], written["cell.blif"], candidates,
                         _cmos_report(chosen_set, outputs, prove) if chosen_set else None,
                         written.get("cell_cmos.v", ""),
                         outputs[f"{chosen_set}.json"] if chosen_set else "")
    assert error is not None
    raise error


def _cmos_report(chosen: str, outputs: dict[str, str], prove: bool) -> dict[str, Any]:
    """The kept CMOS mapping's gates by kind (flip-flops apart) and transistors, and every
    gate set's transistors."""
    gates = {kind: int(n) for n, kind in re.findall(r"^\s+(\d+)\s+\$_(\w+)_\s*$",
                                                     outputs[f"{chosen}.stat"], re.MULTILINE)
             if kind not in FLOP_PINS}
    kept = {name: (gates_set, script) for name, gates_set, script in _cmos_candidates()}
    counted = {name: yosys_transistors(outputs[f"{name}.stat"]) for name in kept}
    return {"set": kept[chosen][0], "script": kept[chosen][1],
            "gates": dict(sorted(gates.items())), "gate_count": sum(gates.values()),
            "transistors": counted[chosen],
            "sets": {n: min(t for name, t in counted.items() if kept[name][0] == n)
                     for n in CMOS_SETS},
            "candidates": counted,
            "equivalence": "proved" if prove else "not checked"}


def yosys_transistors(stat: str) -> int:
    """The transistor count in the output of Yosys' ``stat -tech cmos``, with the gate
    library's figure for each flip-flop with a clear (``DFFR``), which Yosys does not count
    (it marks its sum with a ``+``)."""
    match = re.search(r"Estimated number of transistors:\s+(\d+)(\+?)", stat)
    if match is None:
        raise SynthesisError("Yosys' stat -tech cmos gave no transistor count")
    if not match.group(2):
        return int(match.group(1))
    cleared = re.search(r"^\s*(\d+)\s+\$_DFF_PP0_\s*$", stat, re.MULTILINE)
    if cleared is None:
        raise SynthesisError("Yosys' stat -tech cmos left cells out of its transistor count "
                             "that are not flip-flops with a clear")
    return int(match.group(1)) + TRANSISTORS["DFFR"] * int(cleared.group(1))


def prove_equivalent(rtlil: str, netlist_json: str) -> str:
    """Prove the gate netlist (Yosys JSON) equivalent to the RTL and return Yosys' log, or
    raise :class:`EquivalenceError` with Yosys' count of unproven points."""
    _, log = run_yosys(EQUIV_SCRIPT, {"cell.il": rtlil, "netlist.json": netlist_json},
                       error=EquivalenceError)
    return log
