"""The encounter rules a cell can be built with (docs/cell.md, "Encounter rules").

A rule says which partner's field a cell takes when two cells meet, and how many
success bits it keeps for that. It is a property of the compiled cell: it sets
the success register's width, so the bit budget B, and the logic :mod:`cellsynth.hdl`
generates; every simulator reads it from the :class:`~cellsynth.compiler.CompiledMaze`.

``paper`` (the default)
    One success bit per intersection. Field k is taken from a partner whose bit k
    is set when one's own bit k is clear, or when both are set and the fair coin
    makes this cell the listener. B = Σ w_i + I.
``keep``
    As ``paper``, but a cell whose bit k is set never listens on field k: successful
    cells keep their fields and only unsuccessful ones copy. The coin plays no part.
    B = Σ w_i + I.
``whole``
    One success bit for the whole cell, set by a detection anywhere in the loop, and the
    whole policy word copied under the paper's condition. B = Σ w_i + 1; it cannot tell
    targets in series apart. (Named ``authors`` before: it is two of the features of the
    paper's authors' code, not their dynamics, which ``--authors`` is.)
``teach``
    The authors' encounter: as ``whole``, but of two successful cells the listener
    copies only a policy that differs from its own, so that two successful cells that
    agree leave each other alone (which matters to a timer, that a copy reloads).
    B = Σ w_i + 1.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from ._errors import MazeError

#: How a caller spells an option and its value in a message (``--timer 36``, ``timer = 36``).
Spell = Callable[[str, Any], str]

__all__ = ["RULES", "DEFAULT_RULE", "check_rule", "CREDIT_RULES", "WHOLE_RULES", "RENAMED",
           "STUDIED_RULES", "AUTHORS_CELL", "cell_with_authors", "Spell", "RESETS"]

#: The credit rules (:mod:`cellsynth.compiler._credit`, docs/ensemble.md), the default
#: first: named here, beside the encounter rules, so that a command line can offer them
#: without loading the graph reasoning.
CREDIT_RULES = ("scope", "region")

#: Every encounter rule, with one line on what it does.
RULES: dict[str, str] = {
    "paper": "a successful cell tells an unsuccessful one; of two successful ones a fair "
             "coin picks the listener (one success bit per intersection)",
    "keep": "as paper, but successful cells never listen (one success bit per intersection)",
    "whole": "one success bit for the whole cell, the whole policy copied as in paper "
             "(B = sum of w_i + 1)",
    "teach": "as whole, but a successful listener copies only a policy that differs from "
             "its own (the authors' encounter; B = sum of w_i + 1)",
}

#: How the cell's flip-flops come out of reset (docs/cell.md, "Reset"), with one line each:
#: a hardware choice that changes no state the cell reaches, only its logic.
RESETS: dict[str, str] = {
    "sync": "every flip-flop cleared on a clock edge while rst is 1 (logic before each D)",
    "async": "every flip-flop cleared by rst at once, a flip-flop with a clear input (no "
             "logic before the D)",
    "none": "the success flip-flops cleared as sync, the policy flip-flops not at all: the "
            "programming encounter sets them (not for a charged cell)",
}

#: The rules whose cell keeps one success field for the whole cell (so every field reads
#: it, and the whole policy is copied).
WHOLE_RULES = ("whole", "teach")

#: Rules known by an earlier name: the name, and what to say to whoever uses it.
RENAMED: dict[str, str] = {
    "authors": "was renamed 'whole' (one success bit, the whole policy copied); the "
               "authors' dynamics in full is --authors (scenario key 'authors')",
}

#: The rules a study compares by default: those whose dynamics differ in a cell without a
#: timer (there ``teach`` is ``whole``: a copy of an equal policy changes nothing).
STUDIED_RULES = ("paper", "keep", "whole")

#: The cell of the authors' dynamics (docs/transit.md): their encounter, the charge, a timer
#: of 36 steps and fresh codes at the start. Their code's timer counts up from a detection's
#: 1 and from a charge's 24 to 36: a charge leaves 12 steps, so δ = 12 here, where a timer
#: counts the steps left down.
AUTHORS_CELL = {"rule": "teach", "charge": True, "timer": 36, "delta": 12,
                "rerandomize": True}

#: The rule a cell is built with unless told otherwise: the paper's.
DEFAULT_RULE = "paper"


def check_rule(rule: str) -> str:
    """``rule`` itself when it is one of :data:`RULES`; raises :class:`MazeError` otherwise.

    >>> check_rule("keep")
    'keep'
    >>> check_rule("voter")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    cellsynth.compiler._errors.MazeError: Encounter rule 'voter' is not one of paper, ...
    """
    if rule in RENAMED:
        raise MazeError(f"Encounter rule {rule!r} {RENAMED[rule]}")
    if rule not in RULES:
        raise MazeError(f"Encounter rule {rule!r} is not one of {', '.join(RULES)}")
    return rule


def cell_with_authors(given: Mapping[str, Any], authors: bool, spell: Spell) -> dict[str, Any]:
    """The cell options ``given`` (keys of :data:`AUTHORS_CELL`), or with ``authors`` the
    authors' cell, which a given option may repeat but not contradict (raises
    :class:`MazeError`, naming both as ``spell`` writes them).

    >>> flag = lambda name, value: f"--{name}" + ("" if value is True else f" {value}")
    >>> cell_with_authors({"timer": 36}, True, flag)["rule"]
    'teach'
    >>> cell_with_authors({"timer": 10}, True, flag)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    cellsynth.compiler._errors.MazeError: --authors builds ... (--timer 36); --timer 10 ...
    """
    if not authors:
        return dict(given)
    for name, value in given.items():
        if value != AUTHORS_CELL[name]:
            raise MazeError(f"{spell('authors', True)} builds the authors' cell "
                            f"({spell(name, AUTHORS_CELL[name])}); {spell(name, value)} "
                            f"contradicts it")
    return dict(AUTHORS_CELL)
