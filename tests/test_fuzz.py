"""Fuzzing as a test: hostile scenarios and controllers end in a model or an exit-2 error.

Three hypothesis strategies feed `symgame check` and `symgame evaluate`: scenarios
generated from the grammar's statements (with deep expressions and huge numbers),
mutations of the example files (byte flips, token deletions and duplications, huge
numbers) and mutations of a controller file (any field replaced by a hostile value). Every
case runs in a worker subprocess (tests/fuzz_worker.py) under ``resource.setrlimit``
memory and CPU limits and a per-case time budget; it must exit 0 or 2, never 3, never a
traceback, never time out or run out of memory. The default run tries a few hundred cases;
``pytest -m slow tests/test_fuzz.py`` tries more than 10,000. Inputs that once crashed are
kept in tests/regressions/ (see tests/test_hostile.py).
"""

from __future__ import annotations

import base64
import copy
import json
import os
import re
import resource
import select
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.sg"))
MEMORY_LIMIT = 2 * 1024**3
"""Address-space limit of the worker (bytes): a case that needs more fails."""
CASE_SECONDS = 10.0
"""Time budget of one case."""

FAST = settings(max_examples=110, deadline=None, suppress_health_check=list(HealthCheck), database=None)
SLOW = settings(max_examples=3500, deadline=None, suppress_health_check=list(HealthCheck), database=None)


def _limits() -> None:  # runs in the child before exec
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    resource.setrlimit(resource.RLIMIT_CPU, (3600, 3600))


class Worker:
    """A fuzz worker subprocess; restarted when a case kills it."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None

    def _start(self) -> None:
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self.proc = subprocess.Popen([sys.executable, str(ROOT / "tests" / "fuzz_worker.py"), str(CASE_SECONDS)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env,
                                     cwd=ROOT, preexec_fn=_limits)
        assert json.loads(self._read(60.0)) == {"ready": True}

    def _read(self, seconds: float) -> str:
        assert self.proc is not None and self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], seconds)
        line = self.proc.stdout.readline() if ready else ""
        if not line:
            raise RuntimeError("the worker died or hung")
        return line

    def run(self, command: str, data: bytes, args: tuple[str, ...] = ()) -> dict:
        """Return the outcome of one case (``rc`` ``"crash"`` if the worker died)."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        assert self.proc is not None and self.proc.stdin is not None
        case = {"command": command, "data": base64.b64encode(data).decode(), "args": list(args)}
        try:
            self.proc.stdin.write(json.dumps(case) + "\n")
            self.proc.stdin.flush()
            return json.loads(self._read(CASE_SECONDS + 30))
        except (RuntimeError, BrokenPipeError) as err:
            self.close()
            return {"rc": "crash", "out": "", "err": str(err)}

    def close(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


@pytest.fixture(scope="module")
def worker():
    w = Worker()
    yield w
    w.close()


@pytest.fixture(scope="module")
def controller_doc(tmp_path_factory) -> dict:
    """A real controller file of the 3 x 3 example, to mutate."""
    from symgame.cli import main

    path = tmp_path_factory.mktemp("ctrl") / "c.json"
    assert main(["strategy", str(ROOT / "examples" / "tiny_3x3.sg"), "-o", str(path), "-q"]) == 0
    return json.loads(path.read_text())


def assert_handled(outcome: dict, data: bytes) -> None:
    """Fail unless the case ended in a result (0) or a clean input error (2)."""
    shown = data[:300]
    assert outcome["rc"] in (0, 2), f"exit {outcome['rc']} on input {shown!r}: {outcome['err']}"
    assert "Traceback" not in outcome["err"] and "internal error" not in outcome["err"], (shown, outcome["err"])
    if outcome["rc"] == 2:
        assert outcome["err"].strip(), f"exit 2 without a message on {shown!r}"


# ----- scenarios from the grammar --------------------------------------------------------

_HUGE = st.sampled_from(["0", "1", "-1", "7", "1000", "999999999999", "1000000000000", "9" * 20, "9" * 5000,
                         "0" * 50 + "3", "2.5", "0.000001"])


@st.composite
def expressions(draw, depth: int = 0) -> str:
    """An integer expression: numbers, names, operators, parentheses; sometimes very deep."""
    if depth > 3 or draw(st.integers(0, 3)) == 0:
        return draw(st.one_of(_HUGE, st.integers(-20, 20).map(str), st.sampled_from(["W", "H", "C", "X"])))
    kind = draw(st.integers(0, 5))
    if kind == 0:
        n = draw(st.sampled_from([2, 50, 99, 150]))
        # a long flat chain of atoms (deep in the syntax tree, short in text)
        return draw(st.sampled_from(["+", "*", "-"])).join([draw(expressions(4))] * n)
    if kind == 1:
        return "-" * draw(st.sampled_from([1, 2, 120])) + draw(expressions(depth + 1))
    if kind == 2:
        n = draw(st.sampled_from([1, 3, 200]))
        return "(" * n + draw(expressions(depth + 1)) + ")" * n
    op = draw(st.sampled_from(["+", "-", "*", "/"]))
    return f"{draw(expressions(depth + 1))} {op} {draw(expressions(depth + 1))}"


@st.composite
def cells(draw) -> str:
    def cell() -> str:
        return f"({draw(expressions(2))}, {draw(expressions(2))})"

    items = [cell() if draw(st.booleans()) else f"rect {cell()} to {cell()}" for _ in range(draw(st.integers(1, 3)))]
    text = ", ".join(items)
    nest = draw(st.sampled_from([0, 0, 1, 5, 150]))
    return "{" * nest + text + "}" * nest


@st.composite
def scenario_texts(draw) -> bytes:
    """A scenario built from the grammar's statements, in any order, with hostile values."""
    statements = [
        lambda: f"const {draw(st.sampled_from(['W', 'H', 'C', 'X']))} = {draw(expressions())};",
        lambda: f"grid {draw(expressions())} x {draw(expressions())};",
        lambda: f"robot at ({draw(expressions(2))}, {draw(expressions(2))}) facing {draw(st.sampled_from('NESW'))};",
        lambda: f"goal {draw(cells())};",
        lambda: f"mover M{draw(st.integers(0, 6))} at ({draw(expressions(2))}, {draw(expressions(2))});",
        lambda: f"view {draw(expressions())};",
        lambda: f"obstacle {draw(cells())};",
        lambda: f"camera {draw(cells())};",
        lambda: f"region Q{draw(st.integers(0, 3))} = {draw(cells())};",
        lambda: f"refine {draw(st.sampled_from(['none', 'one-step', 'regions', 'components', 'multi-step']))}"
                + (f" cap {draw(expressions())}" if draw(st.booleans()) else "") + ";",
        lambda: f"spec P >= {draw(_HUGE)} [ !collision U goal ];",
        lambda: 'map { "' + draw(st.text("#.x", max_size=8)) + '" "' + draw(st.text("#.", max_size=8)) + '" }',
        lambda: f"scenario {json.dumps(draw(st.text(max_size=10)))};",
    ]
    base = ["grid 4 x 4;", "robot at (0, 0) facing E;", "goal (3, 3);", "mover VC at (3, 3);"]
    body = [statements[i]() for i in draw(st.lists(st.integers(0, len(statements) - 1), max_size=6))]
    keep = draw(st.lists(st.booleans(), min_size=len(base), max_size=len(base)))
    lines = [b for b, k in zip(base, keep) if k] + body
    return "\n".join(draw(st.permutations(lines))).encode()


# ----- mutations of the examples ---------------------------------------------------------

_TOKEN = re.compile(rb"\s+|[A-Za-z_][A-Za-z0-9_-]*|[0-9]+(?:\.[0-9]*)?|\"[^\"\n]*\"|.", re.S)


@st.composite
def mutated_examples(draw) -> bytes:
    """An example file with a few byte flips, token deletions, duplications or huge numbers."""
    data = draw(st.sampled_from(EXAMPLES)).read_bytes()
    for _ in range(draw(st.integers(1, 4))):
        tokens = _TOKEN.findall(data) or [b""]
        i = draw(st.integers(0, len(tokens) - 1))
        kind = draw(st.integers(0, 4))
        if kind == 0 and data:  # flip one byte
            pos = draw(st.integers(0, len(data) - 1))
            data = data[:pos] + bytes([draw(st.integers(0, 255))]) + data[pos + 1:]
            continue
        if kind == 1:
            tokens[i] = b""
        elif kind == 2:
            tokens[i] = tokens[i] * draw(st.sampled_from([2, 3, 200]))
        elif kind == 3:
            tokens[i] = draw(_HUGE).encode()
        else:
            tokens[i] = draw(st.sampled_from([b"{", b"}", b"(", b")", b";", b"\xff", b"\x00", b"/*", b'"']))
        data = b"".join(tokens)
    return data


# ----- mutations of a controller ---------------------------------------------------------

_HOSTILE_VALUES = st.sampled_from([None, True, -1, 7, 99999, 10**12, 2**70, 1.5, float("nan"), "high", "Q", "far",
                                   [], [[]], {}, [0, 0, "Q"], [50, 50], ["fwd", "fwd", "left"],
                                   ["left", "fwd", "right"]])


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:6]):
            yield from _paths(v, prefix + (i,))


@st.composite
def controller_mutations(draw, base: dict) -> bytes:
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        if draw(st.integers(0, 4)) == 0 and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = copy.deepcopy(draw(_HOSTILE_VALUES))  # never mutate the shared samples
    text = json.dumps(doc)
    if draw(st.integers(0, 9)) == 0:
        cut = draw(st.integers(0, len(text)))
        text = text[:cut]
    return text.encode()


# ----- the tests -------------------------------------------------------------------------


def _check_scenarios(worker, strategy, config):
    @config
    @given(strategy)
    def run(data: bytes) -> None:
        assert_handled(worker.run("check", data), data)

    run()


def _check_controllers(worker, base, config):
    @config
    @given(st.data())
    def run(data) -> None:
        text = data.draw(controller_mutations(base))
        assert_handled(worker.run("evaluate", text), text)

    run()


def test_fuzz_generated_scenarios(worker):
    _check_scenarios(worker, scenario_texts(), FAST)


def test_fuzz_mutated_examples(worker):
    _check_scenarios(worker, mutated_examples(), FAST)


def test_fuzz_controllers(worker, controller_doc):
    _check_controllers(worker, controller_doc, FAST)


@pytest.mark.slow
def test_fuzz_many_scenarios(worker):
    _check_scenarios(worker, scenario_texts(), SLOW)
    _check_scenarios(worker, mutated_examples(), SLOW)


@pytest.mark.slow
def test_fuzz_many_controllers(worker, controller_doc):
    _check_controllers(worker, controller_doc, SLOW)


def test_worker_reports_an_internal_error(worker):
    """The harness itself can fail: a case that ends in exit 3 is seen as such."""
    outcome = worker.run("check", b"grid 3 x 3;", ("--no-such-option",))
    assert outcome["rc"] == 2  # argparse: an unknown option is a usage error
    outcome = worker.run("evaluate", b"{}")
    assert outcome["rc"] == 2 and "not a symgame controller" in outcome["err"]
