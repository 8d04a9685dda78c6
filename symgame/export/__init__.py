"""PRISM export of symgame's models (world MDP/POMDP, lifted chain, abstract game).

`symgame.export.prism.export` is the entry point (``symgame export``); docs/export.md
describes the formats and how to check the files with PRISM, PRISM-games and Storm.
"""

from __future__ import annotations

from symgame.results import UnsupportedError


class ExportError(UnsupportedError):
    """A model that cannot be exported as asked (format, refinement, number of movers)."""


__all__ = ["ExportError"]
