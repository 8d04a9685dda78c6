"""Give a parsed scenario its meaning: the second pass, producing `symgame.model.Scenario`.

The checker evaluates constants (with command-line overrides) and expressions, checks
names, and establishes every invariant that `symgame.model.Scenario` promises to the
engines (docs/semantics.md sections 1-4 and 7): cells on the grid; starts, goals, movers,
cameras and region cells free; every goal cell reachable by R (R turns in place and steps
forward, so it reaches exactly the free cells 4-connected to its start); unique names;
disjoint regions; at least one mover and one goal; ``view_range >= 0``; a field of view
in 90, 180, 270, 360 (docs/semantics.md section 10.3).

It works in two steps. The first walks the statements in source order, evaluating each
expression with the constants declared before it and checking what a statement can check
on its own (repeats, names, ranges). The second, once the grid is known, places the
cells. The first error found is raised; see docs/language.md for the full list.

This module is the checker's entry point and runs the two passes; each kind of statement
is checked by one module (docs/language.md "Implementation"): `lang.names` (constants,
expressions, the namespace, cells and nodes), `lang.world_check` (grid, obstacles, maps,
goals, the grid scenario's placement), `lang.graph_check` (graph worlds), `lang.agents`
(robot and movers), `lang.sensors` (view and cameras) and `lang.spec` (specification,
refinement, regions), over the shared state of `lang.check_state`.
"""

from __future__ import annotations

from lang import syntax as S
from lang.agents import AgentChecks
from lang.check_state import DEFAULT_ROBOT_NAME, DEFAULT_VIEW_RANGE, CheckState, Overrides
from lang.graph_check import GraphChecks
from lang.names import NameChecks
from lang.sensors import SensorChecks
from lang.spec import SpecChecks
from lang.world_check import WorldChecks
from symgame.model import Scenario

__all__ = ["DEFAULT_ROBOT_NAME", "DEFAULT_VIEW_RANGE", "Overrides", "check"]


def check(file: S.ScenarioFile, overrides: Overrides | None = None) -> Scenario:
    """Return the `Scenario` that ``file`` describes, with ``overrides`` for constants.

    ``overrides`` maps constant names to integers or to the strings given on the command
    line (``-c W=50`` gives ``{"W": "50"}``). Raise a `lang.errors.LanguageError`
    subclass for the first error found.
    """
    return _Checker(file, dict(overrides or {})).run()


class _Checker(NameChecks, WorldChecks, GraphChecks, AgentChecks, SensorChecks, SpecChecks):
    """One run of the checker over one file: each statement goes to its ``_stmt_`` method."""

    def __init__(self, file: S.ScenarioFile, overrides: dict[str, int | str]):
        self.file = file
        self.state = CheckState()
        self.declared_constants = {
            st.name.text: st for st in file.statements if isinstance(st, S.ConstStmt)
        }
        self.overrides = self._parse_overrides(overrides)
        # node names are known from the start, so that a cell may name a node declared later
        self.nodes: dict[str, int] | None = None
        for st in file.statements:
            if isinstance(st, S.GraphStmt) and self.nodes is None:
                self.nodes = {}
                for item in st.items:
                    if isinstance(item, S.GraphNode) and item.name.text not in self.nodes:
                        self.nodes[item.name.text] = len(self.nodes)

    def run(self) -> Scenario:
        """Check the whole file and return the scenario."""
        for statement in self.file.statements:
            handler = getattr(self, "_stmt_" + type(statement).__name__)
            handler(statement)
        return self._place()
