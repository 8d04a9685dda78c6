"""Shared test set-up: test the checkout, not an installed copy.

pytest's ``pythonpath = ["."]`` (pyproject.toml) puts the checkout first on ``sys.path`` for the
tests themselves; the same root is put first on ``PYTHONPATH`` for the ``python -m symgame.cli``
subprocesses that some tests start, so they run the edited code too.
"""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

sys.path.insert(0, str(Path(__file__).parent))  # the test helpers in this folder
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])


_SLOW_LIST = Path(__file__).parent / "slow_tests.txt"


def _measured_slow() -> set[str]:
    """Return the node ids listed in tests/slow_tests.txt (measured over 5 s each)."""
    ids = set()
    for line in _SLOW_LIST.read_text().splitlines():
        node = line.split("#", 1)[0].strip()
        if node:
            ids.add(node)
    return ids


def pytest_collection_modifyitems(config, items):
    """Mark the tests of tests/slow_tests.txt ``slow``, so the default run stays short."""
    import pytest

    slow = _measured_slow()
    found = set()
    for item in items:
        if item.nodeid in slow:
            item.add_marker(pytest.mark.slow)
            found.add(item.nodeid)
    stale = slow - found
    # a listed test that no longer exists (renamed, or its parameters changed) must not pass unnoticed,
    # but only when the whole suite is collected (a run of one file sees only its own tests)
    if stale and not config.args_source == pytest.Config.ArgsSource.ARGS:
        raise pytest.UsageError("tests/slow_tests.txt lists tests that do not exist: " + ", ".join(sorted(stale)))
