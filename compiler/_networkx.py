"""networkx, as the compiler's modules use it (``from ._networkx import nx``): imported
when first used, through lazy_loader, so that a command that fails on its input starts
without networkx's import, most of a command's start. Type checkers see the plain import.
"""

from typing import TYPE_CHECKING

import lazy_loader  # type: ignore[import-untyped]

if TYPE_CHECKING:
    import networkx as nx
else:
    nx = lazy_loader.load("networkx")

__all__ = ["nx"]
