"""Every example, engine and refinement reports the numbers of the baseline dump, bit for bit.

The baseline ``tests/baselines/solve.json`` was written by ``python tests/solve_dump.py``
before the restructuring of issue 10; a refactoring that changes a count or a value fails
here. Slow (about 6 minutes: the pure MTBDD engine), so excluded from the default run.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from solve_dump import CASES, ENGINES, dump_case

BASELINE = json.loads((Path(__file__).parent / "baselines" / "solve.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("example,refinement", CASES)
def test_same_numbers_as_baseline(example, refinement, engine):
    assert dump_case(example, refinement, engine) == BASELINE[f"{example}/{refinement}/{engine}"]
