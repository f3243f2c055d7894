"""Text for people: the one table formatter every report uses, and the report formats.

Every reporting command of cellsynth prints ``text`` (aligned columns),
``markdown`` (GitHub tables) or ``json``; :func:`check_format` refuses any
other name with one line, so a typo never falls back silently to text.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence

from ._errors import CellsynthError

__all__ = ["FORMATS", "SCHEMA_VERSION", "check_format", "format_table", "did_you_mean", "si"]

#: The version of every JSON report's layout (``docs/formats.md``); it changes when a key
#: is removed or changes meaning, never when one is added.
SCHEMA_VERSION = 1

#: The report formats every reporting command takes.
FORMATS = ("text", "markdown", "json")


def did_you_mean(name: object, known: Iterable[str]) -> str:
    """A message's suggestion for a mistyped ``name``: `` (did you mean 'x'?)`` with the
    closest of ``known``, or nothing when none is close.

    >>> did_you_mean("circulatori", ["circulatory", "two-path"])
    " (did you mean 'circulatory'?)"
    >>> did_you_mean("xyz", ["circulatory"])
    ''
    """
    close = difflib.get_close_matches(str(name), list(known), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def si(value: float | None, unit: str) -> str:
    """A physical figure with an SI prefix, to three significant digits ("none" for None).

    >>> si(1.05e-4, "W"), si(6.42e-12, "J"), si(0.0, "W"), si(None, "J")
    ('105 µW', '6.42 pJ', '0 W', 'none')
    """
    if value is None:
        return "none"
    if value == 0:
        return f"0 {unit}"
    for factor, prefix in ((1, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n"), (1e-12, "p"),
                           (1e-15, "f")):
        if abs(value) >= factor:
            return f"{value / factor:.3g} {prefix}{unit}"
    return f"{value / 1e-18:.3g} a{unit}"


def check_format(format: str) -> str:
    """``format`` itself when it is one of :data:`FORMATS`; raises otherwise.

    >>> check_format("markdown")
    'markdown'
    >>> check_format("html")
    Traceback (most recent call last):
    ...
    cellsynth.compiler._errors.CellsynthError: Unknown format 'html'; expected one of ...
    """
    if format not in FORMATS:
        raise CellsynthError(f"Unknown format {format!r}{did_you_mean(format, FORMATS)}; "
                             f"expected one of {', '.join(FORMATS)}")
    return format


def format_table(headers: Sequence[str], rows: Sequence[Sequence[str]], markdown: bool,
                 align: str | None = None) -> str:
    """A table of strings, aligned text or Markdown, shared by every report.

    ``align`` has one letter per column, ``l`` or ``r`` (default: all right).

    >>> print(format_table(["a", "bb"], [["1", "22"], ["333", "4"]], False, "lr"))
    a    bb
    1    22
    333   4
    >>> print(format_table(["x"], [["|z|"]], True))
    | x |
    | --: |
    | \\|z\\| |
    """
    lines = [list(headers)] + [list(r) for r in rows]
    align = align or "r" * len(headers)
    if markdown:
        # A pipe inside a cell would end it: escaped, as Markdown renders it back.
        lines = [[cell.replace("|", "\\|") for cell in line] for line in lines]
        rule = ["---" if a == "l" else "--:" for a in align]
        return "\n".join("| " + " | ".join(line) + " |" for line in lines[:1] + [rule] + lines[1:])
    widths = [max(len(line[c]) for line in lines) for c in range(len(headers))]

    def fmt(row: list[str]) -> str:
        cells = [cell.ljust(w) if a == "l" else cell.rjust(w)
                 for cell, w, a in zip(row, widths, align)]
        return "  ".join(cells).rstrip()
    return "\n".join(fmt(line) for line in lines)
