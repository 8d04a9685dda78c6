"""Agents and movers: the ``robot`` and ``mover`` statements.

Checks docs/language.md "robot [NAME] at (X, Y) facing N|E|S|W ..." and
"mover NAME at (X, Y) [MODEL];": R's name, start, heading, movement and slip
(docs/semantics.md sections 2 and 10.2, a compass robot never stuck) and each mover's
movement model (section 10.1: exact probabilities in [0, 1], at most one ``stay`` and one
directed rule, their sum at most 1).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from lang import syntax as S
from lang.check_state import (
    DEFAULT_ROBOT_NAME,
    CheckerPart,
    MoverModel,
    fmt_cell,
    fmt_fraction,
    where,
)
from lang.errors import InvalidValueError, PlacementError
from symgame.model import Cell, Heading, MoverRule


class AgentChecks(CheckerPart):
    """The robot and the movers of one checker run (a mixin of `lang.check`)."""

    def _stmt_RobotStmt(self, st: S.RobotStmt) -> None:
        self._once("robot", st.span)
        if st.name is None:
            self._declare(
                DEFAULT_ROBOT_NAME, "the robot", st.span,
                note=" (an unnamed robot is called R; name it with 'robot NAME at ...')",
            )
            name = DEFAULT_ROBOT_NAME
        else:
            self._declare(st.name.text, "the robot", st.name.span)
            name = st.name.text
        self.state.robot_stmt = st
        self.state.robot = (name, self._cell(st.start), st.start.span, Heading.E if st.heading is None else st.heading)
        self.state.robot_movement = st.movement
        if st.slip is not None:
            if not 0 <= st.slip.value < 1:
                raise InvalidValueError(
                    f"slip {st.slip.text} is outside [0, 1); the probability that a move "
                    "leaves the robot in place must be at least 0 and below 1",
                    st.slip.span,
                )
            self.state.robot_slip = st.slip.value

    def _stmt_MoverStmt(self, st: S.MoverStmt) -> None:
        self._declare(st.name.text, "a mover", st.name.span)
        self.state.movers.append((st.name.text, self._cell(st.start), st.start.span, self._mover_model(st)))

    def _probability(self, expr: S.Expr, what: str) -> Fraction:
        """Return the exact probability written as a decimal, an integer or ``a / b`` (section 10.1)."""
        if isinstance(expr, S.DecimalLit):
            value = Fraction(expr.text)
        elif isinstance(expr, S.Neg) and isinstance(expr.operand, S.DecimalLit):
            value = -Fraction(expr.operand.text)
        elif isinstance(expr, S.BinOp) and expr.op == "/":
            hint = " (a probability a/b needs integer a and b)"
            num, den = self.integer(expr.left, hint), self.integer(expr.right, hint)
            if den == 0:
                raise InvalidValueError(f"division by zero in the {what} probability {num}/0", expr.right.span)
            value = Fraction(num, den)
        else:
            value = Fraction(self.integer(expr, " (a probability is a decimal such as 0.25, or a/b)"))
        if not 0 <= value <= 1:
            raise InvalidValueError(
                f"{what} probability {fmt_fraction(value)} is outside [0, 1]; expected a probability "
                "between 0 and 1", expr.span)
        return value

    def _mover_model(self, st: S.MoverStmt) -> MoverModel:
        """Return the movement model of the clauses of ``st`` (docs/semantics.md section 10.1)."""
        stay: Fraction | None = None
        rule: tuple[MoverRule, Fraction, Cell | None, S.Span | None, S.Span] | None = None
        for clause in st.clauses:
            value = self._probability(clause.probability, clause.kind)
            if clause.kind == "stay":
                if stay is not None:
                    raise InvalidValueError(f"mover '{st.name.text}' has two 'stay' clauses; give one", clause.span)
                stay = value
                continue
            if rule is not None:
                raise InvalidValueError(
                    f"mover '{st.name.text}' has a second directed rule '{clause.kind}' after "
                    f"'{rule[0].value}' (at {where(rule[4])}); a mover has at most one of chase, avoid, toward",
                    clause.span)
            target = None if clause.target is None else self._cell(clause.target)
            rule = (MoverRule(clause.kind), value, target,
                    None if clause.target is None else clause.target.span, clause.span)
        stay = Fraction(0) if stay is None else stay
        if rule is None:
            return MoverModel(stay)
        kind, weight, target, target_span, span = rule
        if stay + weight > 1:
            raise InvalidValueError(
                f"mover '{st.name.text}': stay {fmt_fraction(stay)} plus {kind.value} {fmt_fraction(weight)} "
                f"is {fmt_fraction(stay + weight)}, above 1; the probabilities of a mover's model sum to at most 1",
                span)
        return MoverModel(stay, kind, weight, target, target_span)

    def _check_compass(self, component: np.ndarray, start: Cell, span: S.Span) -> None:
        """Reject a compass robot that can reach a cell without a free 4-neighbour (section 10.2).

        Such a robot would have no enabled action there; only the start cell of a walled-in
        robot can be one (every other reachable cell has the neighbour R came from).
        """
        padded = np.pad(component, 1)
        neighbours = padded[:-2, 1:-1] | padded[2:, 1:-1] | padded[1:-1, :-2] | padded[1:-1, 2:]
        stuck = component & ~neighbours
        if stuck.any():
            ys, xs = np.nonzero(stuck)
            cell = (int(xs[0]), int(ys[0]))
            raise PlacementError(
                f"the compass robot can reach {fmt_cell(cell)}, which has no free 4-neighbour: "
                f"it would have no move there (start {fmt_cell(start)}); free a neighbour or "
                "use 'moves heading'",
                span,
            )
