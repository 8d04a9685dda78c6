"""Test helper: variable orders of the symbolic encoding other than the engine's ``"axis"``.

Each is a `symgame.symbolic.variables.GroupOrder` (the number of movers -> groups of
variable names, top first, each group bit-interleaved). The engine uses only ``"axis"``;
these were measured against it (docs/symbolic.md, "Variable order") and the tests build
the same models with every one of them.
"""

from __future__ import annotations


def coords(n_movers: int) -> list[list[str]]:
    """Return ``axis`` with the x and y bits of the same significance side by side."""
    kinds = [f"k{j}" for j in range(n_movers)]
    xs = ["rx"] + [v for j in range(n_movers) for v in (f"cx{j}", f"mx{j}")]
    ys = ["ry"] + [v for j in range(n_movers) for v in (f"cy{j}", f"my{j}")]
    inter = [v for pair in zip(xs, ys) for v in pair]
    return [["a"], ["t"], ["rh"], *[[k] for k in kinds], inter]


def robot_first(n_movers: int) -> list[list[str]]:
    """Return R's bits, then each mover's."""
    groups: list[list[str]] = [["a"], ["t"], ["rh"], ["rx", "ry"]]
    for j in range(n_movers):
        groups += [[f"k{j}"], [f"cx{j}", f"mx{j}", f"cy{j}", f"my{j}"]]
    return groups


def choice_top(n_movers: int) -> list[list[str]]:
    """Return the choice bits above the state."""
    kinds = [f"k{j}" for j in range(n_movers)]
    choices = [[f"cx{j}", f"cy{j}"] for j in range(n_movers)]
    xs_state = ["rx"] + [f"mx{j}" for j in range(n_movers)]
    ys_state = ["ry"] + [f"my{j}" for j in range(n_movers)]
    return [["a"], *choices, ["t"], ["rh"], *[[k] for k in kinds], xs_state, ys_state]


ORDERS = ("axis", coords, robot_first, choice_top)
"""Every order an `Encoding` is tested with: the engine's by name, the others as functions."""
