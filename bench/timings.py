"""Time limits that once were test asserts: each case prints its time against its limit.

The tests (tests/) check results only; how long a step takes depends on the machine and its
load, so those limits live here and are run by hand, on a quiet machine:

    python bench/timings.py                 # every case
    python bench/timings.py --only hostile  # the cases whose name contains "hostile"
    python bench/timings.py --list

A case over its limit prints ``SLOW`` and the script exits with status 1. The ``symbolic``
case has no limit: it reports MTBDD build and solve times for docs/symbolic_solving.md.
Cases and where they came from:

* ``export-10x10`` (tests/test_export_prism.py): every PRISM format of a 10 x 10 world with
  obstacles and a camera in under 1 s of CPU, the lifted DTMC too;
* ``visibility-200x200`` (tests/test_visibility.py): the visibility relation of a 200 x 200
  map in under 5 s;
* ``bellman-sweep`` (tests/test_solving_games.py): one Bellman sweep of a random game with
  10^6 states and 2 * 10^6 choices in under 1 s;
* ``hostile-*`` (tests/test_hostile.py): hostile inputs refused (exit 2) in under 10 s, huge
  grids refused and unwritable outputs refused in under 5 s, before anything is built;
* ``symbolic`` (tests/test_symbolic_solve.py, the former ``test_timings_report``).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))  # the tests' helpers (random games, scenarios)

import numpy as np  # noqa: E402

REG = ROOT / "tests" / "regressions"
SC1 = str(ROOT / "examples" / "sc1_grid.sg")

Case = Callable[[], Iterator[tuple[str, float, float | None]]]
"""A case yields ``(label, seconds, limit or None)`` per measurement."""

CASES: dict[str, Case] = {}


def case(name: str) -> Callable[[Case], Case]:
    def register(fn: Case) -> Case:
        CASES[name] = fn
        return fn
    return register


def _cli(*argv: str) -> tuple[int, float]:
    """Run ``symgame argv`` in this process, output discarded; return exit status and wall seconds."""
    from symgame.cli import main

    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = main(list(argv))
    return code, time.perf_counter() - start


@case("export-10x10")
def export_10x10() -> Iterator[tuple[str, float, float | None]]:
    from test_export_prism import make

    from symgame.export.prism import export, lifted_dtmc, synthesise
    from symgame.results import SolveOptions

    rng = np.random.default_rng(7)
    cells = [(x, y) for y in range(10) for x in range(10)]
    picks = rng.choice(len(cells), size=12, replace=False)
    obstacles = {cells[i] for i in picks} - {(0, 0), (9, 9), (0, 1), (1, 0), (8, 9), (9, 8)}
    scenario = make(10, 10, obstacles=obstacles, cameras={(5, 0)} - obstacles or set())
    for fmt in ("prism-mdp", "prism-pomdp", "prism-smg"):
        start = time.process_time()
        export(scenario, fmt, SolveOptions())
        yield f"{fmt} (CPU)", time.process_time() - start, 1.0
    strategy, _ = synthesise(scenario, SolveOptions())
    start = time.process_time()
    lifted_dtmc(scenario, strategy)
    yield "prism-dtmc of the strategy (CPU)", time.process_time() - start, 1.0


@case("visibility-200x200")
def visibility_200() -> Iterator[tuple[str, float, float | None]]:
    from test_visibility import random_scenario

    from symgame.world import grid_index, visibility

    s = random_scenario(200, 0.05, 3, seed=2)
    g = grid_index(s)
    start = time.perf_counter()
    visibility(s, g)
    yield f"{g.n_free} free cells, r = 3", time.perf_counter() - start, 5.0


@case("bellman-sweep")
def bellman_sweep() -> Iterator[tuple[str, float, float | None]]:
    import scipy.sparse as sp

    from symgame.solving import PLAYER1, PLAYER2, SparseGame
    from symgame.solving.numeric import BellmanSystem
    from symgame.solving.qualitative import ChoiceGraph

    rng = np.random.default_rng(3)
    n, per_state, succ = 1_000_000, 2, 5
    rows = n * per_state
    cols = rng.integers(0, n, size=(rows, succ))
    data = np.full((rows, succ), 1.0 / succ)
    matrix = sp.csr_array((data.ravel(), cols.ravel(), np.arange(0, rows * succ + 1, succ)), shape=(rows, n))
    game = SparseGame(rng.choice([PLAYER1, PLAYER2], size=n).astype(np.int8), np.arange(0, rows + 1, per_state),
                      matrix, rng.random(n) < 0.01, rng.random(n) < 0.01, 0)
    system = BellmanSystem.build(game, np.arange(n), np.asarray(game.goal), ChoiceGraph.of(game))
    x = np.zeros(n)
    start = time.perf_counter()
    for _ in range(5):
        x = system.apply(x)
    yield "one sweep, 10^6 states (mean of 5)", (time.perf_counter() - start) / 5, 1.0


@case("hostile-inputs")
def hostile_inputs() -> Iterator[tuple[str, float, float | None]]:
    for name in ("non_utf8.sg", "binary.sg", "sum_500_terms.sg", "minus_500.sg", "braces_10000.sg",
                 "product_2000.sg", "literal_5000_digits.sg", "huge_product.sg", "squaring_40.sg",
                 "fuzz_many_tokens.sg"):
        code, seconds = _cli("check", str(REG / name))
        assert code == 2, name
        yield f"check {name}", seconds, 10.0
    for name in ("view_1000.sg", "view_1000000.sg"):
        code, seconds = _cli("check", str(REG / name), "--json")
        assert code == 0, name
        yield f"check {name}", seconds, 5.0


@case("hostile-huge-grids")
def hostile_huge_grids() -> Iterator[tuple[str, float, float | None]]:
    for consts in (("W=5000", "H=5000"), ("W=1000000000",), ("W=1000", "H=1000")):
        code, seconds = _cli("check", SC1, *[a for c in consts for a in ("-c", c)])
        assert code == 2, consts
        yield f"check sc1 {' '.join(consts)}", seconds, 5.0


@case("hostile-outputs")
def hostile_outputs() -> Iterator[tuple[str, float, float | None]]:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        code, _ = _cli("strategy", SC1, "-c", "W=60", "-c", "H=60", "-o", str(Path(tmp) / "no" / "c.json"))
        assert code == 2
        readonly = Path(tmp) / "ro.json"
        readonly.write_text("old\n")
        readonly.chmod(0o444)
        code, _ = _cli("export", SC1, "--format", "prism-mdp", "-o", str(readonly))
        assert code == 2
        yield "unwritable outputs of a 60 x 60 strategy and an export", time.perf_counter() - start, 5.0


@case("symbolic")
def symbolic() -> Iterator[tuple[str, float, float | None]]:
    import test_symbolic_solve as t

    from symgame.symbolic.value_iteration import solve_symbolic

    def report(label: str, game, **options) -> Iterator[tuple[str, float, float | None]]:
        start = time.perf_counter()
        model = t.symbolic_from_sparse(game)
        build = time.perf_counter() - start
        sol = solve_symbolic(model, **options)
        stats = sol.statistics
        print(f"  {label}: {sol.iterations} sweeps, {1e3 * stats.get('seconds_per_iteration', 0.0):.3f} ms/sweep, "
              f"P nodes {stats['transition_nodes']}, peak V nodes {stats.get('peak_value_nodes')}, "
              f"layers {stats['positive_layers']}/{stats['almost_sure_layers']}")
        yield f"{label}: build", build, None
        for phase, seconds in sol.timings.items():
            yield f"{label}: {phase}", seconds, None

    rng = np.random.default_rng(99)
    yield from report("random 40-state game", t.random_collapsible_game(rng, 40, p2_share=0.4), tolerance=t.TOL)
    yield from report("random 2000-state game", t.random_collapsible_game(rng, 2000, p2_share=0.4), tolerance=t.TOL)
    n = 100_000
    yield from report("chain 1e5, uniform 0.5/0.3", t.chain_game(n, np.full(n - 2, 0.5), np.full(n - 2, 0.3)))
    forward = rng.uniform(0.4, 0.6, n - 2)
    yield from report("chain 1e5, random probabilities", t.chain_game(n, forward, (1 - forward) / 2))
    yield from report("chain 1e5, 0.9 forward, 200 sweeps", t.chain_game(n, np.full(n - 2, 0.9), np.zeros(n - 2)),
                      max_iterations=200)


def main(argv: list[str] | None = None) -> int:
    """Run the chosen cases; return 1 if one of them exceeds its limit."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", default="", help="run only the cases whose name contains this text")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    args = p.parse_args(argv)
    if args.list:
        print("\n".join(CASES))
        return 0
    slow = 0
    for name, fn in CASES.items():
        if args.only not in name:
            continue
        print(f"{name}:")
        for label, seconds, limit in fn():
            verdict = "" if limit is None else ("ok" if seconds < limit else "SLOW")
            slow += verdict == "SLOW"
            bound = "" if limit is None else f" (limit {limit:g} s) {verdict}"
            print(f"  {label}: {seconds:.3f} s{bound}")
    return 1 if slow else 0


if __name__ == "__main__":
    sys.exit(main())
