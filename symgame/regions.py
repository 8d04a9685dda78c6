"""Generated regions for the region-based refinement (docs/semantics.md section 7).

``--regions KxK`` partitions the free cells into blocks of K x K grid cells (the last row
and column of blocks take what is left), named ``b<col>_<row>``. Blocks without a free
cell are left out.
"""

from __future__ import annotations

import dataclasses
import re

from symgame.model import Region, Scenario


def parse_block_size(text: str) -> int:
    """Return K of ``KxK`` (``ValueError`` with the allowed form otherwise)."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or m.group(1) != m.group(2) or int(m.group(1)) < 1:
        raise ValueError(f"--regions {text!r}: expected KxK with K >= 1, e.g. --regions 4x4")
    return int(m.group(1))


def block_regions(scenario: Scenario, k: int) -> Scenario:
    """Return ``scenario`` with its regions replaced by K x K blocks of free cells."""
    regions = []
    for by in range(0, scenario.height, k):
        for bx in range(0, scenario.width, k):
            cells = frozenset((x, y) for y in range(by, min(by + k, scenario.height))
                              for x in range(bx, min(bx + k, scenario.width)) if scenario.is_free((x, y)))
            if cells:
                regions.append(Region(f"b{bx // k}_{by // k}", cells))
    return dataclasses.replace(scenario, regions=tuple(regions))
