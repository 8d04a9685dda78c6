"""Qualitative reach-avoid analysis of a `SymbolicModel` by BDD fixpoints.

The symbolic twin of `symgame.solving.qualitative` (paper section 2, specification
``P [ !bad U goal ]``; docs/semantics.md section 3: a state that is both goal and bad counts as
goal), written for the collapsed game form of `symgame.symbolic.model`: Player 1 picks an
action ``a`` in state ``x``, Player 2 then picks a choice ``c`` of ``(x, a)``, and the
distribution ``P(x, a, c, .)`` moves the play. A state has value

    V(x) = max_a min_c sum_y P(x, a, c, y) V(y),

so in every graph fixpoint Player 1 quantifies existentially over ``a`` and Player 2
universally over ``c`` (and the other way round for Player 2's attractor). All sets are
dd.cudd BDDs over the model's bit variables; ``T(x, a, c, y) = [P(x, a, c, y) > 0]``.

Invalid encodings are masked once, in `GameView.of`: only ``reachable`` states, and only
``valid`` (state, action, choice) triples, ever take part. The fixpoints are

* `positive_attractor`: ``mu X. goal | (~fail & pre(X))`` with
  ``pre(X) = \\E a: \\A c: valid -> \\E y: T & X(y)`` -- its complement is the value-0 set;
* `almost_sure_attractor`: ``nu Y. mu X. goal | (Y & ~fail & apre(Y, X))`` with
  ``apre(Y, X) = \\E a: \\A c: valid -> ((\\A y: T -> Y(y)) & \\E y: T & X(y))`` -- the
  value-1 set (the argument is the docstring of
  `symgame.solving.qualitative.almost_sure_attractor`, which applies to the collapsed game
  read as a game whose Player-2 states are the pairs ``(x, a)``).

`end_components` decomposes the states of a Player-1 view (an MDP, or a game with Player 2's
reply fixed) into maximal end components, for the deflation of the upper bound in
`symgame.symbolic.interval_iteration` (the symbolic twin of
`symgame.solving.interval.end_components`).

Each least fixpoint returns its BFS layers (``layers[k]`` = the states that entered in
round ``k``; ``layers[0]`` the target) and its witness relation over ``(x, a)``: the
actions with which each state of layer ``k >= 1`` entered, i.e. whose every choice meets
``layers[0] | ... | layers[k-1]``. Strategies break ties with these witnesses
(`symgame.symbolic.strategy_choice`); for them the fixpoints take the layers of the explicit
engine's stored game (`stored_player2`: a pair ``(x, a)`` with several distinct
distributions is a Player-2 state, a layer of its own), so that both engines break ties
alike (docs/symbolic.md, "Ties"). A Python loop runs over layers and outer rounds only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import dd.cudd

from symgame.symbolic.add import add_to_bdd
from symgame.symbolic.dd_adapter import var_names_by_index
from symgame.symbolic.encoding import MOVE
from symgame.symbolic.model import SymbolicModel

__all__ = [
    "GameView",
    "SymbolicAttractor",
    "SymbolicSolvingError",
    "StoredPlayer2",
    "almost_sure_attractor",
    "EndComponent",
    "attractor",
    "end_components",
    "pick_first",
    "player2_attractor",
    "positive_attractor",
    "stored_player2",
    "strongly_connected",
]

Function = Any
"""A dd.cudd BDD node (``dd.cudd.Function``)."""


class SymbolicSolvingError(ValueError):
    """A `SymbolicModel` (or an option) that the symbolic solvers cannot handle."""


@dataclass(frozen=True, eq=False)
class GameView:
    """The BDD view of a `SymbolicModel` that the fixpoints work on; build it with `of`.

    ``x``, ``y``, ``a``, ``c`` are the dd variable names of the model's bit groups;
    ``to_next`` maps ``x[i]`` to the BDD of ``y[i]`` (for ``bdd.let``: a vector compose,
    cheaper per call than renaming by names). Every set is already masked: ``goal`` and
    ``fail`` (bad and not goal) lie within ``reachable``, ``valid(x, a, c)`` holds only at
    reachable states, ``enabled(x, a) = \\E c: valid`` and
    ``edges(x, a, c, y) = valid & [P > 0]``.
    """

    bdd: Any
    x: tuple[str, ...]
    y: tuple[str, ...]
    a: tuple[str, ...]
    c: tuple[str, ...]
    to_next: dict[str, Function]
    reachable: Function
    goal: Function
    fail: Function
    valid: Function
    enabled: Function
    edges: Function

    @classmethod
    def of(cls, model: SymbolicModel) -> GameView:
        """Return the masked BDD view of ``model`` (one ADD -> BDD conversion of P > 0)."""
        bdd = model.bdd
        check_model(model)
        names = var_names_by_index(bdd)
        x = tuple(names[i] for i in model.x_bits)
        y = tuple(names[i] for i in model.y_bits)
        reachable = model.reachable
        goal = model.goal & reachable
        valid = model.valid & reachable
        support = add_to_bdd(model.transitions.nonzero(), bdd)
        return cls(
            bdd=bdd,
            x=x,
            y=y,
            a=tuple(names[i] for i in model.a_bits),
            c=tuple(names[i] for i in model.c_bits),
            to_next={xi: bdd.var(yi) for xi, yi in zip(x, y)},
            reachable=reachable,
            goal=goal,
            fail=model.bad & ~goal & reachable,
            valid=valid,
            # enabled(x, a) = \E c: valid(x, a, c)
            enabled=bdd.exist(_names(model.c_bits, names), valid),
            edges=support & valid,
        )

    def successors_in(self, states: Function) -> Function:
        """Return ``(x, a, c) -> \\E y: T(x, a, c, y) & states(y)``."""
        # \E y: T(x,a,c,y) & X(y)
        return dd.cudd.and_exists(self.edges, self.bdd.let(self.to_next, states), self.y)

    def stays_in(self, states: Function) -> Function:
        """Return ``(x, a, c) -> \\A y: T(x, a, c, y) -> states(y)`` (within ``valid``)."""
        # \A y: T -> Y(y)  ==  ~\E y: T & ~Y(y)
        outside = dd.cudd.and_exists(self.edges, self.bdd.let(self.to_next, ~states), self.y)
        return self.valid & ~outside

    def every_choice(self, good: Function) -> Function:
        """Return ``(x, a) -> enabled(x, a) & \\A c: valid(x, a, c) -> good(x, a, c)``."""
        # \A c: valid -> good
        return self.enabled & self.bdd.forall(self.c, ~self.valid | good)

    def some_choice(self, good: Function) -> Function:
        """Return ``(x, a) -> \\E c: valid(x, a, c) & good(x, a, c)``."""
        # \E c: valid & good
        return dd.cudd.and_exists(self.valid, good, self.c)

    def some_action(self, relation: Function) -> Function:
        """Return ``x -> \\E a: relation(x, a)``."""
        return self.bdd.exist(self.a, relation)

    def every_action(self, good: Function) -> Function:
        """Return ``x -> \\A a: enabled(x, a) -> good(x, a)`` (vacuous without actions)."""
        # \A a: enabled -> good
        return self.bdd.forall(self.a, ~self.enabled | good)


@dataclass(frozen=True, eq=False)
class SymbolicAttractor:
    """The result of a symbolic least fixpoint (inside a greatest one for almost-sure).

    ``states`` is the fixpoint; ``layers[k]`` the states that entered in round ``k``
    (``layers[0]`` the target); ``witness(x, a)`` the actions with which the states of
    layers ``k >= 1`` entered (empty for the target). ``outer_iterations`` counts the
    greatest-fixpoint rounds (1 for a plain attractor).
    """

    states: Function
    layers: tuple[Function, ...]
    witness: Function
    outer_iterations: int = 1

    @property
    def n_layers(self) -> int:
        """Return the number of layers (target included)."""
        return len(self.layers)


def check_model(model: SymbolicModel) -> None:
    """Raise `SymbolicSolvingError` unless ``model`` has a known kind and consistent bits."""
    kinds = ("game", "mdp", "chain")
    if model.kind not in kinds:
        raise SymbolicSolvingError(f"model kind {model.kind!r} is unknown, allowed are {kinds}")
    if len(model.x_bits) != len(model.y_bits):
        raise SymbolicSolvingError(
            f"x_bits {model.x_bits} and y_bits {model.y_bits} must have the same length"
        )
    groups = (model.x_bits, model.y_bits, model.a_bits, model.c_bits)
    flat = [i for group in groups for i in group]
    if len(set(flat)) != len(flat):
        raise SymbolicSolvingError(f"bit groups x, y, a, c must be disjoint, got {groups}")
    names = var_names_by_index(model.bdd)
    missing = [i for i in flat if i not in names]
    if missing:
        raise SymbolicSolvingError(f"bit indices {missing} are not variables of model.bdd")
    if model.kind == "mdp" and model.c_bits:
        raise SymbolicSolvingError(f"an mdp has no choice bits, got c_bits={model.c_bits}")
    if model.kind == "chain" and (model.a_bits or model.c_bits):
        raise SymbolicSolvingError(
            f"a chain has no action or choice bits, got a_bits={model.a_bits}, "
            f"c_bits={model.c_bits}"
        )


@dataclass(frozen=True, eq=False)
class StoredPlayer2:
    """Where the explicit engine's stored game has Player-2 states, as BDDs over ``(x, a)``.

    docs/counting.md, "What is solved": a pair with a single distinct distribution is one
    row of its block (no Player-2 state); a block at a mover's turn (its single action
    "move") with several distributions is itself the Player-2 state (``blocks``); every
    other pair with several distributions has a Player-2 state of its own, reached by a
    Dirac row of the block (``own``). Build it with `stored_player2`.
    """

    own: Function
    blocks: Function


def stored_player2(model: SymbolicModel, view: GameView) -> StoredPlayer2 | None:
    """Return the stored Player-2 states of a game ``model`` (None: not a game, or no encoding).

    The layout of `symgame.symbolic.sparse_convert.game_to_sparse` (the hybrid engine's game,
    whose stored sizes equal the explicit engine's): Player 2's choices are those of
    ``choice_reps`` (one per distinct distribution) when the model has it; a pair has several
    distributions where some valid representative is not its first one.
    """
    enc = model.encoding
    if model.kind != "game" or enc is None or not model.a_vars:
        return None
    bdd = view.bdd
    valid = view.valid if model.choice_reps is None else view.valid & model.choice_reps
    # multi(x,a) = \E c: valid(x,a,c) & c is not the first valid choice of (x,a)
    first = pick_first(bdd, valid, view.c)
    multi = bdd.exist(view.c, valid & ~first)
    # sole(x): x has a single enabled action
    sole = ~bdd.exist(view.a, view.enabled & ~pick_first(bdd, view.enabled, view.a))
    blocks = multi & enc.eq(model.a_vars[0], MOVE) & sole
    return StoredPlayer2(own=multi & ~blocks, blocks=blocks)


def pick_first(bdd: Any, relation: Function, names: tuple[str, ...]) -> Function:
    """Return the sub-relation of ``relation`` with the smallest assignment to ``names``
    (``names[0]`` most significant) for each assignment of the other variables."""
    for name in names:
        bit = bdd.var(name)
        # zero = \E names: relation & ~bit  (earlier bits are already unique)
        zero = bdd.exist(names, relation & ~bit)
        relation &= ~bit | ~zero
    return relation


def attractor(
    view: GameView,
    target: Function,
    *,
    blocked: Function | None = None,
    allowed: Function | None = None,
    stay: Function | None = None,
    player2: StoredPlayer2 | None = None,
) -> SymbolicAttractor:
    """Return Player 1's attractor ``mu X. target | (can_join & pre(X))`` with its layers.

    ``pre(X)(x) = \\E a: allowed(x, a) & \\A c: valid -> (stay & \\E y: T & X(y))``:
    Player 1 needs one allowed action (default: every enabled one) all of whose Player-2
    choices satisfy ``stay(x, a, c)`` (default: true) and meet ``X``. ``blocked`` states
    never join (``can_join = reachable & ~target & ~blocked``), but blocked target states
    keep layer 0. Each round only adds the predecessors of the previous layer to the
    accumulated relation ``hit = \\E y: T & X(y)``.

    Without ``player2`` a layer covers both players (the collapsed game). With it the
    layers are those of the explicit engine's stored game (`symgame.solving.qualitative.
    attractor` on it; docs/symbolic.md, "Ties"): a pair of ``player2.own`` is a Player-2
    state of its own, which enters layer ``k + 1`` when every valid choice satisfies
    ``stay`` and meets layers ``<= k`` (Player-2 rows are never restricted by ``allowed``);
    its block may then enter layer ``k + 2`` through it (the Dirac row, if ``allowed``).
    Any other allowed pair lets its block enter layer ``k + 1`` directly, and a pair of
    ``player2.blocks`` (the block itself is Player 2's) counts as allowed. The fixpoint is
    the same set; only the layers and witnesses differ.
    """
    bdd = view.bdd
    target = target & view.reachable
    can_join = view.reachable & ~target
    if blocked is not None:
        can_join &= ~blocked
    allowed = view.enabled if allowed is None else allowed & view.enabled
    own = bdd.false
    if player2 is not None:
        own = player2.own
        allowed |= player2.blocks & view.enabled
    reached, frontier = target, target
    layers = [target]
    witness = bdd.false
    hit = bdd.false
    own_reached = bdd.false  # Player-2 states (x, a) of `own` in the layers so far
    while True:
        # hit(x,a,c) = \E y: T(x,a,c,y) & X(y), grown by the newest layer only
        if frontier != bdd.false:
            hit |= view.successors_in(frontier)
        good = hit if stay is None else hit & stay
        candidates = can_join & ~reached
        # every(x,a) = \A c: valid(x,a,c) -> good(x,a,c), for candidate x
        every = view.every_choice(good) & candidates
        # wins(x,a) = allowed & (a direct row meeting X, or the row to a Player-2 state in X)
        wins = ((every & ~own) | own_reached) & allowed & candidates
        # new(x) = \E a: wins(x,a)
        new = view.some_action(wins)
        new_own = every & own & ~own_reached
        if new == bdd.false and new_own == bdd.false:
            break
        witness |= wins
        reached |= new
        own_reached |= new_own
        layers.append(new)
        frontier = new
    return SymbolicAttractor(states=reached, layers=tuple(layers), witness=witness)


def player2_attractor(
    view: GameView, target: Function, *, blocked: Function | None = None
) -> Function:
    """Return Player 2's attractor ``mu Z. target | (can_join & cpre(Z))``.

    ``cpre(Z)(x) = \\A a: enabled -> \\E c: valid & \\E y: T & Z(y)``: whatever Player 1
    does, Player 2 has a choice that enters ``Z`` with positive probability (vacuous at
    states without actions). ``can_join = reachable & ~target & ~blocked``.
    """
    bdd = view.bdd
    target = target & view.reachable
    can_join = view.reachable & ~target
    if blocked is not None:
        can_join &= ~blocked
    reached, frontier = target, target
    hit = bdd.false
    while frontier != bdd.false:
        # hit(x,a,c) = \E y: T(x,a,c,y) & Z(y)
        hit |= view.successors_in(frontier)
        # new(x) = \A a: enabled -> \E c: valid & hit
        new = view.every_action(view.some_choice(hit)) & can_join & ~reached
        reached |= new
        frontier = new
    return reached


def positive_attractor(view: GameView) -> SymbolicAttractor:
    """Return the states with positive value: ``mu X. goal | (~fail & pre(X))``.

    Outside the fixpoint Player 2 keeps the play surely away from goal (every action of
    Player 1 has a choice with all successors outside), so the value is 0 there; inside,
    following the witnesses reaches goal with positive probability against every Player 2.
    """
    return attractor(view, view.goal, blocked=view.fail)


def almost_sure_attractor(
    view: GameView, positive: Function | None = None, *, player2: StoredPlayer2 | None = None
) -> SymbolicAttractor:
    """Return the value-1 states: ``nu Y. mu X. goal | (Y & ~fail & apre(Y, X))``.

    ``apre(Y, X)(x) = \\E a: \\A c: valid -> ((\\A y: T -> Y(y)) & \\E y: T & X(y))``.
    ``Y`` starts at the positive set (``positive``, computed if not given) and shrinks;
    the result carries the layers and witnesses of the last (stable) inner fixpoint. As in
    `symgame.solving.qualitative.almost_sure_attractor`, each round also removes Player 2's
    attractor of the states that left ``Y`` (they have value < 1): same fixpoint, fewer
    rounds. ``player2`` (see `attractor`): layers and witnesses of the explicit engine's
    stored game instead of the collapsed one's (same states).
    """
    inside = positive_attractor(view).states if positive is None else positive
    rounds = 0
    while True:
        rounds += 1
        # stay(x,a,c) = \A y: T(x,a,c,y) -> Y(y)
        stay = view.stays_in(inside)
        inner = attractor(view, view.goal, blocked=~inside, stay=stay, player2=player2)
        if inner.states == inside:
            return SymbolicAttractor(
                states=inner.states,
                layers=inner.layers,
                witness=inner.witness,
                outer_iterations=rounds,
            )
        spoiled = player2_attractor(view, view.reachable & ~inner.states, blocked=view.goal)
        inside = inner.states & ~spoiled


@dataclass(frozen=True, eq=False)
class EndComponent:
    """A maximal end component: its ``states`` (over x) and its own choices ``staying(x, a, c)``.

    Every staying choice keeps all its successors in ``states``, and the graph of the staying
    choices is strongly connected on ``states``.
    """

    states: Function
    staying: Function


def end_components(view: GameView, states: Function, *, max_components: int | None = None) -> list[EndComponent]:
    """Return the maximal end components inside ``states`` of a view in which Player 2 has one choice per pair.

    The classic decomposition, on BDDs: the candidate choices ``A(x, a, c)`` are those of
    ``states`` that keep all successors in ``states``; repeat (1) peel: drop the choices
    with a successor that has no candidate choice left, until nothing changes; (2) cut the
    graph ``G(x, y) = \\E a, c: A & T`` into strongly connected components
    (`strongly_connected`); (3) drop the choices that leave their state's component; until
    no choice is dropped. The components left are the MECs (each has a staying choice at
    every state). ``max_components``: stop enumerating beyond this many (None: no limit);
    a truncated list raises `SymbolicSolvingError`.
    """
    bdd = view.bdd
    # A(x,a,c) = valid & states(x) & \\A y: T -> states(y)
    choices = view.stays_in(states) & states
    while True:
        while True:
            # S(x) = \\E a, c: A;   A <- A & \\A y: T -> S(y)
            alive = bdd.exist(view.a + view.c, choices)
            kept = choices & view.stays_in(alive)
            if kept == choices:
                break
            choices = kept
        if choices == bdd.false:
            return []
        # G(x, y) = \\E a, c: A(x,a,c) & T(x,a,c,y)
        graph = dd.cudd.and_exists(choices, view.edges, view.a + view.c)
        parts = strongly_connected(view, graph, alive, max_components=max_components)
        # A_C = A & C(x) & \\A y: T -> C(y), for every component C
        own = [choices & part & view.stays_in(part) for part in parts]
        union = bdd.false
        for chosen in own:
            union |= chosen
        if union == choices:
            return [EndComponent(states=part, staying=chosen) for part, chosen in zip(parts, own)
                    if chosen != bdd.false]
        choices = union


def strongly_connected(view: GameView, graph: Function, states: Function, *,
                       max_components: int | None = None) -> list[Function]:
    """Return the nontrivial strongly connected components of ``graph(x, y)`` on ``states``.

    Forward-backward decomposition (Xie and Beerel): trim the states without a successor or
    without a predecessor inside the current set, pick a state ``v``, its component is the
    set of states of ``F = post*(v)`` that reach ``v`` backwards inside ``F``; continue with
    ``F`` minus the component and the set minus ``F``. A component of one state without a
    self-loop is trivial and left out. One Python iteration per component (and per image
    step), none per state of a component.
    """
    bdd = view.bdd
    to_current = {yi: bdd.var(xi) for xi, yi in zip(view.x, view.y)}

    def post(x_set: Function, within: Function) -> Function:
        # post(X)(x) = (\\E x: G(x, y) & X(x))[y := x]
        return bdd.let(to_current, dd.cudd.and_exists(graph, x_set, view.x)) & within

    def pre(x_set: Function, within: Function) -> Function:
        # pre(X)(x) = \\E y: G(x, y) & X(y)
        return dd.cudd.and_exists(graph, bdd.let(view.to_next, x_set), view.y) & within

    found: list[Function] = []
    work = [states]
    while work:
        current = work.pop()
        while True:  # trim: a state on a cycle inside `current` has a successor and a predecessor there
            trimmed = current & pre(current, current) & post(current, current)
            if trimmed == current:
                break
            current = trimmed
        if current == bdd.false:
            continue
        pivot = bdd.cube(bdd.pick(current, care_vars=view.x))
        forward = reached = pivot
        while reached != bdd.false:
            reached = post(reached, current) & ~forward
            forward |= reached
        component = reached = pivot
        while reached != bdd.false:
            reached = pre(reached, forward) & ~component
            component |= reached
        if component != pivot or pre(pivot, pivot) != bdd.false:
            found.append(component)
            if max_components is not None and len(found) > max_components:
                raise SymbolicSolvingError(f"more than {max_components} strongly connected components")
        work.append(forward & ~component)
        work.append(current & ~forward)
    return found


def _names(indices: tuple[int, ...], names: dict[int, str]) -> tuple[str, ...]:
    """Return the dd variable names of the variable ``indices``."""
    return tuple(names[i] for i in indices)
