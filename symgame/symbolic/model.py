"""Symbolic turn-based games, MDPs and Markov chains over BDD and ADD variables.

The data holder between symbolic construction (`symgame.symbolic.construct`) and the
solvers (the MTBDD iterations of `symgame.symbolic.interval_iteration` and the sparse
conversion of the hybrid engine). Paper section 2 (Definition "Probabilistic Game") in the collapsed form
used by symbolic model checkers: Player-1 states are the model's states; a Player-2 state
is a pair ``(s, a)`` of a state and one of its actions; Player 2's choice ``c`` then picks
a distribution. The value is the least fixpoint of::

    V(s) = 1                                         if goal(s)
    V(s) = 0                                         if bad(s) and not goal(s)
    V(s) = max_a min_c sum_s' P(s, a, c, s') V(s')   otherwise

An MDP has no choice bits (``c_bits == ()``); a Markov chain has neither action nor
choice bits. Variables are identified by their index, the same in the dd BDD manager and
in the ADD manager (``bdd`` has reordering off so that index order is level order).
Only `symgame.symbolic.encoding` knows what a bit means; this holder just groups them.
The models of `symgame.symbolic.construct` also carry their variable names, their
transition relation (whole and in parts) and their breadth-first depth as typed fields.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(eq=False)
class SymbolicModel:
    """A symbolic reach-avoid game (or MDP, or chain) with its reachable state set.

    BDDs (``dd.cudd.Function``) are over current-state bits ``x_bits`` unless noted;
    ``valid`` is over ``x_bits + a_bits + c_bits``; ``transitions`` (an ADD of
    `symgame.symbolic.add`) over ``x_bits + a_bits + c_bits + y_bits`` and is zero outside
    ``reachable & valid``. ``y_bits[i]`` is the next-state copy of ``x_bits[i]``.
    """

    bdd: Any
    adds: Any
    x_bits: tuple[int, ...]
    y_bits: tuple[int, ...]
    a_bits: tuple[int, ...]
    c_bits: tuple[int, ...]
    reachable: Any
    initial: Any
    goal: Any
    bad: Any
    valid: Any
    """(state, action, choice) triples that exist: actions enabled in the state and Player 2's choices."""
    transitions: Any
    """ADD: ``P(s, a, c, s')``."""
    absorbing: Any
    """States with a single self-loop (goal or collision): they have no Player-2 state."""
    kind: str = "game"
    """``"game"``, ``"mdp"`` or ``"chain"``."""
    encoding: Any = None
    """The `symgame.symbolic.encoding.Encoding` the bits belong to (decoding, counting)."""
    choice_reps: Any = None
    """Games only (optional): BDD over ``x_bits + a_bits + c_bits``, a subset of ``valid`` with
    at least one choice per distinct distribution of each Player-2 state ``(s, a)``, so that
    Player 2 restricted to it has the same value (the explicit engine's merged choices)."""
    x_vars: tuple[str, ...] = ()
    """The encoding's names of the state variables (``x_bits`` are their bits); empty without an encoding."""
    a_vars: tuple[str, ...] = ()
    """The names of the action variables (``a_bits``)."""
    c_vars: tuple[str, ...] = ()
    """The names of Player 2's choice variables (``c_bits``)."""
    relation: Any = None
    """BDD over ``x + a + c + y``: the transition relation restricted to ``reachable`` (``None``: not kept)."""
    parts: tuple[tuple[Any, Any], ...] = ()
    """The relation as the construction built it: ``(BDD, probability ADD or None)`` per part (R's
    turn, each mover's turn, the self-loops), not restricted to ``reachable``; the MTBDD solver
    splits its Bellman sums by them where they are disjoint on ``(x, a, c)``. Empty: no parts known."""
    layers: int | None = None
    """Breadth-first layers of the reachability search (``None``: not searched)."""
