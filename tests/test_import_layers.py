"""Imports point one way (docs/architecture.md): no two symgame modules import each other.

`LAYER_RULES` says, for the modules split by job, which project modules each may import:
the checker's modules of `lang` (each job on the shared state only, `lang.check` over
them), the ADD layer of `symgame.symbolic` (errors, then operations and tables, then
`add`), the one CUDD node walk (`dd_adapter`, on the C bindings alone) and the picture
layers (the values and arrows of any engine, no explicit construction).

Every ``import`` statement counts, at module level or inside a function (a lazy import
still ties the two modules together). A package's ``__init__`` importing its own
submodules is the package's interface, not a cycle between modules, so edges into a
package's own ``__init__`` from inside the package are left out.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _modules() -> dict[str, Path]:
    out = {}
    for package in ("symgame", "lang"):
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """Return, per module, the symgame/lang modules it imports (anywhere in its text)."""
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text())):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for t in targets:
                inside_own_package = name.startswith(t + ".")  # a submodule and its package's __init__
                if t in mods and t != name and not inside_own_package:
                    graph[name].add(t)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Return the strongly connected components with more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


_CHECKS = {"lang.syntax", "lang.check_state", "lang.errors", "lang.limits", "lang.parse", "symgame.model"}
"""What one job of the scenario checker may import: the syntax tree, the shared state, errors, limits,
the keywords and the typed model, and no other job (they meet only in `lang.check`)."""

_ADD_LAYER = "symgame.symbolic."
_SOLVER_BASE = ("add", "model", "qualitative")
"""What every MTBDD solver module reads: ADDs, the model and the BDD fixpoints (`GameView`)."""

LAYER_RULES: dict[str, set[str]] = {
    "lang.check_state": {"lang.syntax", "symgame.model"},
    "lang.names": _CHECKS,
    "lang.world_check": _CHECKS,
    "lang.graph_check": _CHECKS,
    "lang.agents": _CHECKS,
    "lang.sensors": _CHECKS,
    "lang.spec": _CHECKS,
    "lang.check": _CHECKS | {"lang.names", "lang.world_check", "lang.graph_check", "lang.agents", "lang.sensors",
                             "lang.spec"},
    _ADD_LAYER + "dd_adapter": {_ADD_LAYER + "_cudd"},
    _ADD_LAYER + "add_errors": {_ADD_LAYER + "_cudd"},
    _ADD_LAYER + "add_ops": {_ADD_LAYER + "_cudd", _ADD_LAYER + "add_errors"},
    _ADD_LAYER + "add_tables": {_ADD_LAYER + "add_errors", _ADD_LAYER + "dd_adapter"},
    _ADD_LAYER + "add": {_ADD_LAYER + m for m in ("_cudd", "add_errors", "add_ops", "add_tables", "dd_adapter")},
    _ADD_LAYER + "minterms": {_ADD_LAYER + m for m in ("add", "dd_adapter", "variables")},
    _ADD_LAYER + "far_blocks": {"symgame.results"} | {_ADD_LAYER + m for m in ("add", "construct", "encoding", "model")},
    # the MTBDD solvers, one job each: strategies, the operator, value iteration, interval
    # iteration, the certified game (each only on the jobs before it)
    _ADD_LAYER + "strategy_choice": {"symgame.solving.strategy"} | {_ADD_LAYER + m for m in _SOLVER_BASE},
    _ADD_LAYER + "operator": {_ADD_LAYER + m for m in _SOLVER_BASE + ("strategy_choice",)},
    _ADD_LAYER + "value_iteration": {"symgame.solving.numeric"}
    | {_ADD_LAYER + m for m in _SOLVER_BASE + ("operator", "strategy_choice")},
    _ADD_LAYER + "interval_iteration": {"symgame.progress", "symgame.solving.interval"}
    | {_ADD_LAYER + m for m in _SOLVER_BASE + ("operator", "strategy_choice", "value_iteration")},
    _ADD_LAYER + "solve": {"symgame.solving.certify", "symgame.solving.interval"}
    | {_ADD_LAYER + m for m in _SOLVER_BASE + ("interval_iteration", "strategy_choice", "value_iteration")},
    "symgame.viz.layers": {"symgame.strategy", "symgame.viz.frame", "symgame.world", "symgame.world.graphs"},
}
"""Per module, every project module it may import (anywhere in its text)."""


def layer_violations(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """Return, per module of `LAYER_RULES`, the imports its rule does not allow."""
    return {m: graph[m] - allowed for m, allowed in LAYER_RULES.items() if graph[m] - allowed}


def test_the_split_modules_keep_their_layers():
    graph = import_graph()
    assert set(LAYER_RULES) <= set(graph)  # every rule names a module that exists
    assert layer_violations(graph) == {}


def test_a_planted_layer_violation_is_found():
    graph = import_graph()
    graph["lang.agents"].add("lang.names")  # one job of the checker importing another
    graph["symgame.viz.layers"].add("symgame.explicit.game")  # a picture building the explicit game
    assert layer_violations(graph) == {"lang.agents": {"lang.names"}, "symgame.viz.layers": {"symgame.explicit.game"}}


def test_the_graph_sees_lazy_imports():
    graph = import_graph()
    assert "symgame.explicit.shield" in graph["symgame.shield"]  # inside Shield.from_scenario
    assert "symgame.viz.animate" in graph["symgame.simulate"]  # inside the --gif branch


def test_no_two_modules_import_each_other():
    assert cycles(import_graph()) == []


def test_a_planted_cycle_is_found():
    graph = import_graph()
    graph["symgame.model"].add("symgame.cli")
    assert any("symgame.model" in c and "symgame.cli" in c for c in cycles(graph))


def _third_party_after_import(module: str) -> set[str]:
    """Return which of lark and dd a fresh interpreter has loaded after ``import module``."""
    import subprocess
    import sys

    code = (f"import sys, {module}\n"
            "print(' '.join(sorted(m for m in ('lark', 'dd') if m in sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    return set(out.stdout.split())


def test_the_model_imports_neither_lark_nor_dd():
    # its own import statements, lazy ones too ...
    names = set()
    for node in ast.walk(ast.parse((ROOT / "symgame" / "model.py").read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    assert not names & {"lark", "dd"}, names
    # ... and everything it loads at import time
    assert _third_party_after_import("symgame.model") == set()
    assert "lark" in _third_party_after_import("lang")  # the check sees an import of lark
