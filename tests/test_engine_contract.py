"""The engine contract (tests/engine_contract.py) run for every engine against the explicit oracle.

One class per engine, as one suite runs per backend. The default run compares three worlds
(a partially observable 3 x 3, a camera, two movers); the ``Everywhere`` classes
(``-m slow``) compare every world of the contract. The pure MTBDD engine iterates slowly
when values do not compress (seconds per 3 x 3 world), so its default run takes one world
and one refinement.
"""

from __future__ import annotations

import functools
import os

import pytest

from engine_contract import EVERY_WORLD, EngineContract, TableContract, solved
from symgame.model import Refinement
from symgame.results import SolveResult
from symgame.solving.kernels import KERNEL_ENV


class TestExplicitEngine(TableContract):
    ENGINE = "explicit"


@functools.lru_cache(maxsize=None)
def solved_with_kernel(kernel: str, engine: str, world: str, refinement: Refinement, **options) -> SolveResult:
    """Return `solved` (uncached) with the sweep kernel ``kernel`` (symgame/solving/kernels.py)."""
    before = os.environ.get(KERNEL_ENV)
    os.environ[KERNEL_ENV] = kernel
    try:
        return solved.__wrapped__(engine, world, refinement, **options)
    finally:
        if before is None:
            del os.environ[KERNEL_ENV]
        else:
            os.environ[KERNEL_ENV] = before


class TestExplicitEngineCompiledKernel(TableContract):
    """The explicit engine with the compiled sweep kernel on every game (the default class runs
    the default kernel, numpy on games this small); the oracle stays the default explicit engine."""

    ENGINE = "explicit"

    def result(self, world: str, refinement: Refinement = Refinement.ONE_STEP, **options) -> SolveResult:
        return solved_with_kernel("numba", self.ENGINE, world, refinement, **options)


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
