"""symgame's former, looser rule for a hidden mover's move, kept only as a test oracle.

Before issue 17 a hidden mover's move kept every possible region and added the regions one
hidden move away (``info | OR_a reach[p, a]``), and kept the possible components as they
were. Both are sound but looser than the package's rule (docs/semantics.md section 7), so
their game values must never exceed the package's. The classes plug into
`symgame.explicit.game.build_abstract_game` through its ``history`` argument.
"""

from __future__ import annotations

import numpy as np

from symgame.world.history import ComponentHistory, RegionHistory


class LooseRegionHistory(RegionHistory):
    """Regions, with the old rule: the possible regions plus those one hidden move away."""

    def after_mover(self, info, rcell):
        info = np.asarray(info, dtype=np.int64)
        return info | super().after_mover(info, rcell)


class LooseComponentHistory(ComponentHistory):
    """Components, with the old rule: a hidden move keeps the possible components."""

    def after_mover(self, info, rcell):
        return np.asarray(info, dtype=np.int64).copy()
