"""Transistors of a standard-cell library's cells, from its own transistor-level netlists.

A library that ships SPICE subcircuits of its cells (OSU's ``osu018_stdcells.sp`` beside
its Liberty file) says exactly how many transistors each cell has; Yosys' ``stat -tech
cmos`` table counts only its own gates, and a flip-flop there as 16 where OSU018's
``DFFPOSX1`` has 22.
"""

from __future__ import annotations

__all__ = ["subckt_transistors", "library_transistors"]


def subckt_transistors(spice: str) -> dict[str, int]:
    """The MOSFETs of every ``.subckt NAME ... .ends`` of a SPICE text (lines ``M…``), a
    subcircuit instance (``X…``) counted as the subcircuit it names, by cell name.

    >>> subckt_transistors('.subckt INVX1 A Y vdd gnd\\nM0 Y A vdd vdd pfet w=1u\\n'
    ...                    '+ ad=0p\\nM1 Y A gnd gnd nfet w=1u\\n.ends INVX1\\n'
    ...                    '.SUBCKT BUF A Y vdd gnd\\nX1 A n vdd gnd INVX1\\n'
    ...                    'X2 n Y vdd gnd INVX1\\n.ENDS\\n')
    {'INVX1': 2, 'BUF': 4}
    """
    own: dict[str, int] = {}
    uses: dict[str, list[str]] = {}
    current = None
    for line in spice.splitlines():
        words = line.split()
        if not words or words[0].startswith(("*", "+")):
            continue
        head = words[0].lower()
        if head == ".subckt" and len(words) > 1:
            current = words[1]
            own[current], uses[current] = 0, []
        elif head == ".ends":
            current = None
        elif current is not None and head.startswith("m"):
            own[current] += 1
        elif current is not None and head.startswith("x"):
            # Xname nodes... SUBCKT [param=value ...]: the last word that is no parameter.
            uses[current].append([w for w in words[1:] if "=" not in w][-1])

    def total(name: str, seen: frozenset[str] = frozenset()) -> int:
        if name in seen or name not in own:
            return 0
        return own[name] + sum(total(u, seen | {name}) for u in uses[name])

    return {name: total(name) for name in own}


def library_transistors(cells: dict[str, int], spice: str) -> int | None:
    """The transistors of a netlist of library ``cells`` (count by cell name) from the
    library's SPICE text; None where a cell has no subcircuit there."""
    counts = subckt_transistors(spice)
    if any(name not in counts for name in cells):
        return None
    return sum(counts[name] * n for name, n in cells.items())
