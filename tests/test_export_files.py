"""The prism-smg files stay byte for byte what they were (docs/export.md).

A new encoding for one combination (a compass robot whose slip turns it,
`symgame.export.game_slip`) must not change the file of any other: the SHA-256 of the
``prism-smg`` export (refinements none and one-step) of every example and of the fixed
small worlds of tests/test_export_smg_steps.py is compared with
tests/baselines/export_smg.json. The baseline was written by the code before that
encoding existed (which refused the combination), with

    PYTHONPATH=<checkout> python tests/test_export_files.py --write

An intended change of a file regenerates it the same way and says why in its commit.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BASELINE = ROOT / "tests" / "baselines" / "export_smg.json"
SMALL_LIMIT = 60
"""Examples with at most this many free cells run by default, the others only with ``-m slow``."""


def _digest(scenario, refinement) -> str:
    """Return the SHA-256 of ``scenario``'s prism-smg export with ``refinement``."""
    from symgame.export.prism import export
    from symgame.results import SolveOptions

    return hashlib.sha256(export(scenario, "prism-smg", SolveOptions(refinement=refinement)).encode()).hexdigest()


def _scenarios() -> dict[str, object]:
    """Return the scenarios of the baseline by key: ``examples/NAME`` and ``small/NAME``."""
    import lang
    from test_export_smg_steps import SMALL

    out = {f"examples/{p.name}": lang.load_file(p) for p in sorted((ROOT / "examples").glob("*.sg"))}
    out.update({f"small/{name}": lang.load_string(text) for name, text in SMALL.items()})
    return out


def _baseline() -> dict[str, dict[str, str]]:
    """Return the baseline: key -> refinement -> SHA-256 (empty while it is being written)."""
    return json.loads(BASELINE.read_text()) if BASELINE.exists() else {}


def _params() -> list:
    params = []
    for key in sorted(_baseline()):
        slow = key.startswith("examples/") and key not in {"examples/tiny_3x3.sg", "examples/office_graph.sg",
                                                           "examples/warehouse_compass.sg", "examples/sc5_corridor.sg",
                                                           "examples/sc5_corridor_components.sg"}
        params.append(pytest.param(key, id=key, marks=[pytest.mark.slow] if slow else []))
    return params


@pytest.mark.parametrize("key", _params())
def test_smg_file_is_unchanged(key: str) -> None:
    """The export of every other combination is byte for byte the baseline's."""
    from symgame.model import Refinement

    scenario = _scenarios()[key]
    want = _baseline()[key]
    for refinement in (Refinement.NONE, Refinement.ONE_STEP):
        assert _digest(scenario, refinement) == want[refinement.value], (key, refinement.value)


def test_the_baseline_covers_every_example_but_the_new_combination() -> None:
    """Every example and small world is in the baseline except those whose slip turns R,
    which the baseline's code refused."""
    from symgame.world import build_world

    keys = set(_baseline())
    for key, scenario in _scenarios().items():
        assert (key in keys) != build_world(scenario).slip_turns, key


def _write() -> None:
    """Write the baseline with the importable symgame (the scenarios it exports)."""
    from symgame.export import ExportError
    from symgame.model import Refinement

    out = {}
    for key, scenario in _scenarios().items():
        try:
            out[key] = {r.value: _digest(scenario, r) for r in (Refinement.NONE, Refinement.ONE_STEP)}
        except ExportError:
            continue  # refused by that code: not part of the baseline
    BASELINE.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: PYTHONPATH=<checkout> python tests/test_export_files.py --write")
    sys.path.insert(1, str(ROOT / "tests"))
    _write()
