"""Pictures of scenarios, strategies and runs (`symgame render`, `symgame simulate --gif`).

`symgame.viz.frame` draws a frame as an ``H x W x 3`` uint8 array with numpy alone (the
``rgb_array`` convention of Gymnasium renderers); `symgame.viz.render` wraps a frame in a
matplotlib figure with a title, a legend and a colour bar. matplotlib and pillow come with
the ``viz`` extra; `require` turns their absence into a one-line error naming it.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from symgame.errors import UnsupportedError

EXTRA_HINT = "pip install 'symgame[viz]'"


def require(module: str) -> ModuleType:
    """Return the imported ``module`` (matplotlib, PIL), or raise `UnsupportedError` naming the extra."""
    try:
        return importlib.import_module(module)
    except ImportError:
        top = module.split(".")[0]
        package = "pillow" if top == "PIL" else top
        raise UnsupportedError(f"drawing needs {package}, which is not installed: {EXTRA_HINT}") from None
