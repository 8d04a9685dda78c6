"""The engine contract (tests/engine_contract.py) run for every engine against the explicit oracle.

One class per engine, as one suite runs per backend. The pure MTBDD engine iterates slowly
when values do not compress (seconds per 3 x 3 world), so its default run takes one world
and one refinement; `TestSymbolicEngineEverywhere` (``-m slow``) runs it on all of them.
"""

from __future__ import annotations

import pytest

from engine_contract import EngineContract, TableContract
from symgame.model import Refinement


class TestExplicitEngine(TableContract):
    ENGINE = "explicit"


class TestHybridEngine(TableContract):
    ENGINE = "hybrid"


class TestSymbolicEngine(EngineContract):
    ENGINE = "symbolic"
    UNCERTIFIED = frozenset({"game", "mdp"})  # MTBDD game and MDP iteration: lower bounds only (docs/certified.md)
    WORLD_NAMES = ("sc1-3x3-r1",)
    REFINEMENTS = (Refinement.ONE_STEP,)
    KNOWN_WORLDS = ()


@pytest.mark.slow
class TestSymbolicEngineEverywhere(TestSymbolicEngine):
    WORLD_NAMES = EngineContract.WORLD_NAMES
    REFINEMENTS = EngineContract.REFINEMENTS
    KNOWN_WORLDS = ("sc1-3x3",)
