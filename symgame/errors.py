"""The errors every layer of symgame raises (the CLI maps them to exit statuses).

They live at the bottom of the package so that the world layer, the engines and the
solver interface (`symgame.results`, which re-exports them) share one hierarchy.
"""

from __future__ import annotations


class SymgameError(Exception):
    """Base class of symgame's engine errors."""


class InternalError(SymgameError):
    """An invariant of the method was violated: a bug, reported loudly."""


class UnsupportedError(SymgameError):
    """The scenario asks for something this engine cannot do (named in the message)."""


class ModelTooLarge(SymgameError):
    """A model would exceed the state limit the caller set (``max_states``)."""
