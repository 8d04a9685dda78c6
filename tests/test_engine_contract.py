"""The engine contract (tests/engine_contract.py) run for every engine against the explicit oracle.

One class per engine, as one suite runs per backend. The default run compares three worlds
(a partially observable 3 x 3, a camera, two movers); the ``Everywhere`` classes
(``-m slow``) compare every world of the contract. The pure MTBDD engine iterates slowly
when values do not compress (seconds per 3 x 3 world), so its default run takes one world
and one refinement.
"""

from __future__ import annotations

import pytest

from engine_contract import EVERY_WORLD, EngineContract, TableContract
from symgame.model import Refinement


class TestExplicitEngine(TableContract):
    ENGINE = "explicit"


class TestHybridEngine(TableContract):
    ENGINE = "hybrid"


class TestSymbolicEngine(EngineContract):
    ENGINE = "symbolic"
    WORLD_NAMES = ("sc1-3x3-r1",)
    REFINEMENTS = (Refinement.ONE_STEP,)
    KNOWN_WORLDS = ()


@pytest.mark.slow
class TestExplicitEngineEverywhere(TestExplicitEngine):
    WORLD_NAMES = EVERY_WORLD


@pytest.mark.slow
class TestHybridEngineEverywhere(TestHybridEngine):
    WORLD_NAMES = EVERY_WORLD


@pytest.mark.slow
class TestSymbolicEngineEverywhere(TestSymbolicEngine):
    WORLD_NAMES = EVERY_WORLD
    REFINEMENTS = EngineContract.REFINEMENTS
    KNOWN_WORLDS = ("sc1-3x3",)
