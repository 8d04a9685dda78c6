"""The variable layout of symgame's symbolic models: which integers exist, and their bits' order.

Declares the state, action and choice variables of docs/semantics.md sections 2, 5, 6 and 8
(paper Definitions "World MDP" and "Abstract PG") as bounded integers, and lays their
bits out in BDD levels; `symgame.symbolic.encoding` builds the diagram managers on top.

* R's position: ``rx`` (column), ``ry`` (row), ``rh`` (heading, `symgame.model.Heading`);
* the turn ``t`` (0 = R, ``i`` = mover ``i - 1``);
* per mover ``j``: ``mx<j>``, ``my<j>`` (a cell) and ``k<j>`` (status kind, `VISIBLE`,
  `KNOWN` or `FAR`; in a block the cell of a far mover is the canonical ``(0, 0)``, so a
  block has exactly one encoding; in a lifted state it is the concrete cell);
* per mover ``j``, the history of the refinement (section 7; `HistoryVars`, all 0 unless
  the mover is far): the bits ``h<j>_<b>`` of a region or component bitmask, or the
  multi-step history's move counter ``hm<j>`` and last known cell ``lx<j>``, ``ly<j>``;
* the action ``a`` (``0, 1, 2`` = R's movements, `MOVE`, `STAY`, as in the explicit engine);
* Player 2's choice ``cx<j>``, ``cy<j>``: the concrete cell picked for mover ``j``;
* next-state copies of the state variables, written with a prime: ``rx'``, ``k0'``, ...

Every integer is plain binary, most significant bit first. Values beyond a variable's
range (``rx`` on a 5-column grid has 3 bits and 3 unused values) are excluded by
`symgame.symbolic.encoding.Encoding.in_range` and never occur in a relation built there.

Variable order (BDD level = dd index = ADD index; reordering is off). Current and next
bits are always adjacent (``rx_2 rx'_2``). The order, ``"axis"`` (`axis_groups`), puts
the action, the turn, the heading and the mover kinds on top, then interleaves bit by
bit, most significant first, every x-coordinate (R, then per mover its choice, cell and
next cell), then likewise every y-coordinate. History bits and counters sit below the
kinds, a last known cell's coordinates next to the mover's own (``lx<j>`` after
``mx<j>``). Visibility (``|dx| <= r`` and ``|dy| <= r`` plus line of sight) and every
movement relate coordinates of the same axis, which this order keeps close;
docs/symbolic.md gives the measurements against other orders (an order is any function
from the number of movers to groups, see `GroupOrder`; the tests build several).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from symgame.world.history import FAR, KNOWN, VISIBLE

__all__ = [
    "FAR",
    "KNOWN",
    "MAX_KEY_BITS",
    "MOVE",
    "N_ACTIONS",
    "STAY",
    "VISIBLE",
    "BitLayout",
    "EncodingError",
    "GroupOrder",
    "HistoryVars",
    "IntVar",
    "axis_groups",
    "bit_layout",
    "choice_vars",
    "declare",
    "mover_vars",
    "primed",
    "robot_vars",
    "split_ref",
]

# VISIBLE, KNOWN, FAR: the values of the status-kind variables ``k<j>`` (the observation kinds)

MOVE = 4
"""Action value of a mover's move (the paper's bottom action); above R's at most 4 actions."""
STAY = 5
"""Action value of the self-loop of an absorbing state."""
N_ACTIONS = 6

MAX_KEY_BITS = 62
"""Largest group of bits `Encoding.enumerate` and `Encoding.pack` put into one int64 key."""


class EncodingError(ValueError):
    """A value, variable or key outside what the encoding declares."""


@dataclass(frozen=True)
class IntVar:
    """A bounded integer ``0 .. size - 1`` stored in ``width`` binary bits."""

    name: str
    size: int
    has_next: bool

    @property
    def width(self) -> int:
        """Return the number of bits (at least 1)."""
        return max(1, int(self.size - 1).bit_length())


def split_ref(ref: str) -> tuple[str, bool]:
    """Return ``(base name, is next copy)`` of a variable reference like ``rx'``."""
    return (ref[:-1], True) if ref.endswith("'") else (ref, False)


def robot_vars() -> tuple[str, ...]:
    """Return the names of R's position variables."""
    return ("rx", "ry", "rh")


def mover_vars(j: int, kinds: bool = True) -> tuple[str, ...]:
    """Return the state variables of mover ``j`` (kind first, if ``kinds``)."""
    cell = (f"mx{j}", f"my{j}")
    return ((f"k{j}",) + cell) if kinds else cell


def choice_vars(j: int) -> tuple[str, str]:
    """Return Player 2's choice variables for mover ``j`` (the concrete cell)."""
    return (f"cx{j}", f"cy{j}")


def primed(refs: Iterable[str]) -> tuple[str, ...]:
    """Return the next-state copies of current-state variable references."""
    return tuple(f"{r}'" for r in refs)


@dataclass(frozen=True)
class HistoryVars:
    """The per-mover history variables a refinement needs (docs/semantics.md section 7).

    ``none`` and ``one-step`` need none; the region and component refinements a bitmask
    of ``flags`` boolean variables; multi-step a move counter of ``counter`` values and a
    last known cell.
    """

    flags: int = 0
    """Boolean variables ``h<j>_<b>``, ``b < flags`` (one per region or component)."""
    counter: int = 0
    """Values of the move counter ``hm<j>`` (0: no counter)."""
    last_cell: bool = False
    """Whether each mover has a last known cell ``lx<j>``, ``ly<j>``."""

    def names(self, j: int) -> tuple[str, ...]:
        """Return the history variables of mover ``j``."""
        out = tuple(f"h{j}_{b}" for b in range(self.flags))
        if self.counter:
            out += (f"hm{j}",)
        if self.last_cell:
            out += (f"lx{j}", f"ly{j}")
        return out


def declare(width: int, height: int, n_movers: int, history: HistoryVars = HistoryVars()) -> dict[str, IntVar]:
    """Return every variable of a ``width`` x ``height`` scenario with ``n_movers`` movers, by name."""
    if width < 1 or height < 1 or n_movers < 1:
        raise EncodingError(
            f"grid {width}x{height} with {n_movers} movers; need width, height, movers >= 1")
    decl = [IntVar("rx", width, True), IntVar("ry", height, True), IntVar("rh", 4, True),
            IntVar("t", n_movers + 1, True), IntVar("a", N_ACTIONS, False)]
    for j in range(n_movers):
        decl += [IntVar(f"k{j}", 3, True), IntVar(f"mx{j}", width, True),
                 IntVar(f"my{j}", height, True), IntVar(f"cx{j}", width, False),
                 IntVar(f"cy{j}", height, False)]
        decl += [IntVar(f"h{j}_{b}", 2, True) for b in range(history.flags)]
        if history.counter:
            decl.append(IntVar(f"hm{j}", history.counter, True))
        if history.last_cell:
            decl += [IntVar(f"lx{j}", width, True), IntVar(f"ly{j}", height, True)]
    return {v.name: v for v in decl}


GroupOrder = Callable[[int], list[list[str]]]
"""A variable order without history variables: the number of movers -> groups of variable
names, top first; the bits of a group are interleaved, most significant first."""


def axis_groups(n_movers: int) -> list[list[str]]:
    """Return the groups of the ``"axis"`` order (the module docstring): small variables on top, then one group per axis."""
    kinds = [f"k{j}" for j in range(n_movers)]
    xs = ["rx"] + [v for j in range(n_movers) for v in (f"cx{j}", f"mx{j}")]
    ys = ["ry"] + [v for j in range(n_movers) for v in (f"cy{j}", f"my{j}")]
    return [["a"], ["t"], ["rh"], *[[k] for k in kinds], xs, ys]


def _with_history(groups: list[list[str]], history: HistoryVars) -> list[list[str]]:
    """Return ``groups`` with the history variables placed: bits and counter below each kind, last cells beside the cell."""
    if history == HistoryVars():
        return groups
    out: list[list[str]] = []
    for group in groups:
        if history.last_cell:  # a last known cell next to the mover's cell (same axis)
            group = [w for v in group for w in ((v, "l" + v[1:]) if v[:2] in ("mx", "my") else (v,))]
        out.append(group)
        if len(group) == 1 and group[0].startswith("k"):
            j = int(group[0][1:])
            out += [[f"h{j}_{b}"] for b in range(history.flags)]
            if history.counter:
                out.append([f"hm{j}"])
    return out


@dataclass(frozen=True)
class BitLayout:
    """The BDD variables of a layout: ``names[i]`` is variable ``i``'s name (``rx'_2``), in level order."""

    names: tuple[str, ...]
    bits: dict[str, tuple[int, ...]]
    """Variable reference (``rx``, ``rx'``) -> its variable indices, most significant bit first."""


def bit_layout(variables: dict[str, IntVar], order: str | GroupOrder, n_movers: int,
               history: HistoryVars = HistoryVars()) -> BitLayout:
    """Return the bit layout of ``variables`` in ``order`` (``"axis"`` or a `GroupOrder`)."""
    if order == "axis":
        groups = axis_groups(n_movers)
    elif callable(order):
        groups = order(n_movers)
    else:
        raise EncodingError(f"unknown variable order {order!r}; the known order is 'axis' (or pass a function)")
    names: list[str] = []
    per_ref: dict[str, list[int]] = {}
    for group in _with_history(groups, history):
        depth = max(variables[v].width for v in group)
        for level in range(depth - 1, -1, -1):  # bit significance, MSB first
            for v in group:
                var = variables[v]
                if level >= var.width:
                    continue
                refs = (v, v + "'") if var.has_next else (v,)
                for ref in refs:
                    per_ref.setdefault(ref, []).append(len(names))
                    names.append(f"{ref}_{level}")
    return BitLayout(tuple(names), {ref: tuple(ix) for ref, ix in per_ref.items()})
