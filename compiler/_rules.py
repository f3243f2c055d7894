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
``authors``
    The rule of the paper's authors' public code: one success bit for the whole cell,
    set by a detection anywhere in the loop, and the whole policy word copied under
    the paper's condition. B = Σ w_i + 1; it cannot tell targets in series apart.
"""

from __future__ import annotations

from ._errors import MazeError

__all__ = ["RULES", "DEFAULT_RULE", "check_rule", "CREDIT_RULES"]

#: The credit rules (:mod:`cellsynth.compiler._credit`, docs/ensemble.md), the default
#: first: named here, beside the encounter rules, so that a command line can offer them
#: without loading the graph reasoning.
CREDIT_RULES = ("scope", "region")

#: Every encounter rule, with one line on what it does.
RULES: dict[str, str] = {
    "paper": "a successful cell tells an unsuccessful one; of two successful ones a fair "
             "coin picks the listener (one success bit per intersection)",
    "keep": "as paper, but successful cells never listen (one success bit per intersection)",
    "authors": "one success bit for the whole cell, the whole policy copied as in paper "
               "(the authors' code; B = sum of w_i + 1)",
}

#: The rule a cell is built with unless told otherwise: the paper's.
DEFAULT_RULE = "paper"


def check_rule(rule: str) -> str:
    """``rule`` itself when it is one of :data:`RULES`; raises :class:`MazeError` otherwise.

    >>> check_rule("keep")
    'keep'
    >>> check_rule("voter")
    Traceback (most recent call last):
    ...
    cellsynth.compiler._errors.MazeError: Encounter rule 'voter' is not one of paper, keep, authors
    """
    if rule not in RULES:
        raise MazeError(f"Encounter rule {rule!r} is not one of {', '.join(RULES)}")
    return rule
