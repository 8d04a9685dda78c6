"""Sensors and cameras: the ``view`` and ``camera`` statements.

Checks docs/language.md "view EXPR [square | diamond | disc] [fov EXPR];" and
"camera CELLS;": a non-negative view range, its shape and a field of view in 90, 180,
270, 360 (docs/semantics.md sections 4 and 10.3); camera cells are placed with the other
cell sets by the second pass.
"""

from __future__ import annotations

from lang import syntax as S
from lang.check_state import CheckerPart, Placed
from lang.errors import InvalidValueError
from symgame.model import FIELDS_OF_VIEW


class SensorChecks(CheckerPart):
    """R's view and the cameras of one checker run (a mixin of `lang.check`)."""

    def _stmt_ViewStmt(self, st: S.ViewStmt) -> None:
        self._once("view", st.span)
        value = self.integer(st.range)
        if value < 0:
            raise InvalidValueError(
                f"view range must be a non-negative integer, got {value}", st.range.span
            )
        self.state.view = value
        self.state.view_span = st.span
        if st.shape is not None:
            self.state.view_shape = st.shape
        if st.fov is not None:
            angle = self.integer(st.fov)
            if angle not in FIELDS_OF_VIEW:
                allowed = ", ".join(str(a) for a in FIELDS_OF_VIEW)
                raise InvalidValueError(
                    f"field of view must be one of {allowed} degrees, got {angle}", st.fov.span
                )
            self.state.fov = angle
            self.state.fov_span = st.fov.span

    def _stmt_CameraStmt(self, st: S.CameraStmt) -> None:
        self.state.cameras.append(Placed(self._items(st.cells), st.span))
