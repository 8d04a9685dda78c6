"""Symbolic construction of the world MDP, the abstract game and the lifted chains.

Implements, as BDD transition relations and ADDs of probabilities, exactly what the
explicit engine (`symgame.explicit`) builds state by state:

* the world MDP (docs/semantics.md section 5, paper Definition "World MDP"), `build_world_mdp`;
* the abstract game (sections 6-7, Definition "Abstract PG") under every refinement
  (none, one-step, and the multi-step, region and component histories, whose relations
  are in `symgame.symbolic.history`) and any number of movers, `build_game`. Player-1
  states are blocks; Player 2's choice variables are the concrete cells of the movers, so
  Player 2 has one choice per concrete state of the block, as the paper defines it
  (docs/counting.md);
* the chain of a block strategy on the world POMDP (section 8), `build_lifted_chain`, over
  (concrete state, block) pairs, and the naive baseline's chain, `build_naive_chain`.

Every relation is a conjunction of the cell-level relations of
`symgame.symbolic.relations` (built from the world's arrays, never from states); the
reachable part is found by breadth-first image computation (relational product, then
renaming next to current variables), one BDD operation per layer. Goal and collision
states are absorbing with one self-loop (in a block, collision needs a *visible* mover on
R's cell; goal wins over collision). Sizes are counted on the diagrams (`Cudd_CountMinterm`),
never by listing states: `model_counts`.

The game also carries ``choice_reps``: a subset of Player 2's choices with one choice for
every distinct distribution that the explicit engine keeps (a far mover R does not see
before or after its move gives the same outcome on every hidden cell, ...); restricting
Player 2 to it leaves every value unchanged. The hybrid engine solves that smaller game.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from symgame.model import Refinement, Region
from symgame.symbolic.add import ADD
from symgame.symbolic.encoding import FAR, KNOWN, MOVE, STAY, VISIBLE, Encoding, primed
from symgame.symbolic.history import SymbolicHistory, history_tables, history_vars, symbolic_history
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.relations import WorldRelations
from symgame.world import World

class ConstructionError(RuntimeError):
    """A symbolic construction failed an internal check (a strategy without an action, ...)."""


@dataclass(eq=False)
class SymbolicWorld:
    """A world with its encoding, cell-level relations and refinement history, shared by its models."""

    world: World
    enc: Encoding
    rel: WorldRelations
    refinement: Refinement
    history: SymbolicHistory
    """The far-mover history relations of ``refinement`` (docs/semantics.md section 7)."""

    @property
    def n_movers(self) -> int:
        """Return the number of movers."""
        return self.enc.n_movers

    @property
    def view(self) -> tuple[str, ...]:
        """Return R's view variables: its cell, or with ``fov < 360`` its position (docs/semantics.md 10.3)."""
        return R_POS if self.world.heading_view else R_CELL

    @property
    def view_n(self) -> tuple[str, ...]:
        """Return the next copies of `view`."""
        return R_POS_N if self.world.heading_view else R_CELL_N

    def history_for(self, refinement: Refinement | None) -> tuple[Refinement, SymbolicHistory]:
        """Return ``refinement`` (default: the world's) and its history relations.

        A world built for ``none`` or ``one-step`` serves both; a history refinement needs
        a world built for it (its encoding declares the history variables).
        """
        refinement = self.refinement if refinement is None else refinement
        if refinement is not self.refinement and not (refinement.memoryless and self.refinement.memoryless):
            raise ValueError(f"this symbolic world is built for refinement {self.refinement.value!r}, "
                             f"not {refinement.value!r}; build it with symbolic_world(..., refinement=...)")
        return refinement, self.history


def symbolic_world(world: World, order: str = "axis", refinement: Refinement = Refinement.ONE_STEP,
                   history_cap: int | None = None, regions: tuple[Region, ...] | None = None) -> SymbolicWorld:
    """Return the encoding, relations and history relations of ``world`` under ``refinement``.

    ``history_cap`` (multi-step) and ``regions`` (regions) default to the scenario's, as in
    the explicit engine.
    """
    s = world.scenario
    tables = history_tables(world, refinement, history_cap, regions)
    enc = Encoding(s.width, s.height, len(s.movers), order, history_vars(tables))
    rel = WorldRelations(world, enc)
    return SymbolicWorld(world, enc, rel, refinement, symbolic_history(world, enc, rel, tables))


# -- variable names ---------------------------------------------------------------

R_POS = ("rx", "ry", "rh")
R_POS_N = ("rx'", "ry'", "rh'")
R_CELL = ("rx", "ry")
R_CELL_N = ("rx'", "ry'")


def _cell(j: int) -> tuple[str, str]:
    return (f"mx{j}", f"my{j}")


def _cell_n(j: int) -> tuple[str, str]:
    return (f"mx{j}'", f"my{j}'")


def _choice(j: int) -> tuple[str, str]:
    return (f"cx{j}", f"cy{j}")


def _kind(j: int) -> str:
    return f"k{j}"


def _kind_n(j: int) -> str:
    return f"k{j}'"


# -- reachability ------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Image:
    """One part of a transition relation for image computation.

    The image of a set ``S`` is ``exists x, extra . (S & pre) & rel``, renamed from next to
    current variables. ``pre`` (over current variables and ``extra``, e.g. a strategy over
    (state, action)) is kept apart from ``rel`` so that it is applied to the small frontier
    instead of being multiplied into the relation.
    """

    rel: Any
    pre: Any = None
    extra: tuple[str, ...] = ()


def reachable_states(enc: Encoding, initial: Any, images: list[Image], x_vars: tuple[str, ...],
                     q_vars: tuple[str, ...], chained: bool = False) -> tuple[Any, int]:
    """Return the states reachable from ``initial`` and the number of frontier layers.

    Breadth-first with frontier sets, one relational product (``and_exists``) per part and
    layer; next-state variables are then renamed to current ones. Without ``chained``,
    ``layers`` is the breadth-first depth, as `symgame.explicit.explore` counts it. With
    ``chained``, the parts are applied one after the other within a layer, each also to the
    states the previous parts just found (the same fixpoint, in fewer layers: one per round
    of turns when the parts follow the turn order).
    """
    reached = initial
    frontier = initial
    layers = 0
    while frontier != enc.false:
        layers += 1
        found = enc.false
        source = frontier
        for image in images:
            src = source if image.pre is None else source & image.pre
            img = enc.next_to_current(enc.and_exist(src, image.rel, q_vars + image.extra), x_vars, check=False)
            if chained:
                new = img & ~reached
                reached = reached | new
                found = found | new
                source = source | new
            else:
                found = found | img
        frontier = found if chained else found & ~reached
        reached = reached | frontier
    return reached, layers


def _to_add_parts(enc: Encoding, parts: list[tuple[Any, ADD | None]], reach: Any) -> ADD:
    """Return the ADD ``sum_parts [part & reach] * prob`` (``None``: probability 1)."""
    total = enc.adds.zero
    for part, prob in parts:
        u = enc.to_add(part & reach)
        total = total + (u if prob is None else u * prob)
    return total


def _finish(sw: SymbolicWorld, kind: str, x_vars: tuple[str, ...], a_vars: tuple[str, ...],
            c_vars: tuple[str, ...], initial: Any, goal: Any, bad: Any, absorbing: Any,
            parts: list[tuple[Any, ADD | None]], reached: tuple[Any, int] | None = None) -> SymbolicModel:
    """Return the reachable model of relation ``parts`` (BDD, probability ADD or None).

    ``reached`` is ``(reachable states, layers)`` when the caller computed them already.
    """
    enc = sw.enc
    y_vars = primed(x_vars)
    relations = [p for p, _ in parts]
    if reached is None:
        reached = reachable_states(enc, initial, [Image(p) for p in relations], x_vars, x_vars + a_vars + c_vars)
    reach, layers = reached
    support = enc.false
    for p in relations:
        support = support | p
    support = support & reach
    valid = enc.exist(y_vars, support)
    transitions = _to_add_parts(enc, parts, reach)
    model = SymbolicModel(
        bdd=enc.bdd, adds=enc.adds,
        x_bits=enc.bits(*x_vars), y_bits=enc.bits(*y_vars),
        a_bits=enc.bits(*a_vars), c_bits=enc.bits(*c_vars),
        reachable=reach, initial=initial, goal=goal & reach, bad=bad & ~goal & reach,
        valid=valid, transitions=transitions, absorbing=absorbing & reach, kind=kind, encoding=enc,
        x_vars=tuple(x_vars), a_vars=tuple(a_vars), c_vars=tuple(c_vars), relation=support,
        parts=tuple(parts), layers=layers,
    )
    return model


# -- the world MDP and its fixed-policy chains ----------------------------------------


def _mdp_parts(sw: SymbolicWorld, policy: Any | None) -> tuple[list[tuple[Any, ADD | None]], Any, Any, Any, Any]:
    """Return (parts, initial, goal, bad, absorbing) of the world MDP (or a chain under ``policy``)."""
    enc, rel, n = sw.enc, sw.rel, sw.n_movers
    world = sw.world
    cells = [_cell(j) for j in range(n)]
    x_vars = enc.state_vars(kinds=False)
    goal = rel.goal(R_CELL)
    collision = enc.false
    for j in range(n):
        collision = collision | rel.same_cell(cells[j], R_CELL)
    absorbing = goal | collision
    step = rel.robot_step(R_POS, "a", R_POS_N)
    if policy is not None:
        step = enc.exist(["a"], step & policy)
    movers_same = enc.same([v for c in cells for v in c])
    r_part = enc.eq("t", 0) & enc.eq("t'", 1) & ~absorbing & step & movers_same
    parts: list[tuple[Any, ADD | None]] = [(r_part, rel.robot_step_probability(R_POS, R_POS_N))]
    for i in range(n):
        others = enc.same([v for j in range(n) if j != i for v in cells[j]])
        move = rel.mover_support(i, R_CELL, cells[i], _cell_n(i))
        part = (enc.eq("t", i + 1) & enc.eq("t'", (i + 2) % (n + 1)) & ~absorbing
                & enc.same(R_POS) & others & move)
        if policy is None:
            part = part & enc.eq("a", MOVE)
        parts.append((part, rel.mover_probability(i, R_CELL, cells[i], _cell_n(i))))
    stay = absorbing & enc.same(x_vars)
    if policy is None:
        stay = stay & enc.eq("a", STAY)
    parts.append((stay, None))
    robot = world.robot
    start = world.grid.free_cells[robot.cell[robot.initial]]
    initial = rel.cell_is(R_CELL, start) & enc.eq("rh", max(int(robot.heading[robot.initial]), 0)) & enc.eq("t", 0)
    for j, c in enumerate(world.mover.initial):
        initial = initial & rel.cell_is(cells[j], world.grid.free_cells[c])
    return parts, initial, goal, collision, absorbing


def world_slips(sw: SymbolicWorld) -> bool:
    """Return whether R's moving actions may slip (docs/semantics.md section 10.2)."""
    return sw.world.robot.slip_exact != 0


def build_world_mdp(sw: SymbolicWorld) -> SymbolicModel:
    """Return the reachable world MDP (kind ``"mdp"``): states (R, movers' cells, turn)."""
    parts, initial, goal, bad, absorbing = _mdp_parts(sw, None)
    return _finish(sw, "mdp", sw.enc.state_vars(kinds=False), ("a",), (), initial, goal, bad, absorbing, parts)


def build_naive_chain(sw: SymbolicWorld, actions: np.ndarray) -> SymbolicModel:
    """Return the chain where R plays ``actions[position]`` whatever it sees (kind ``"chain"``)."""
    policy = sw.rel.robot_policy(R_POS, "a", actions)
    parts, initial, goal, bad, absorbing = _mdp_parts(sw, policy)
    return _finish(sw, "chain", sw.enc.state_vars(kinds=False), (), (), initial, goal, bad, absorbing, parts)


# -- the abstract game -------------------------------------------------------------------


def _game_initial(sw: SymbolicWorld, history: SymbolicHistory) -> Any:
    """Return the initial block: far with the least informative history for every mover out of R's view."""
    enc, rel, world = sw.enc, sw.rel, sw.world
    robot = world.robot
    rcell = int(robot.cell[robot.initial])
    view = int(world.view_of[robot.initial])  # R's view row
    u = rel.cell_is(R_CELL, world.grid.free_cells[rcell]) & enc.eq("rh", max(int(robot.heading[robot.initial]), 0)) & enc.eq("t", 0)
    for j, c in enumerate(world.mover.initial):
        if world.visible[view, c]:
            u = u & enc.eq(_kind(j), VISIBLE) & rel.cell_is(_cell(j), world.grid.free_cells[c]) & history.zero(j)
        else:
            u = u & enc.eq(_kind(j), FAR) & rel.cell_is(_cell(j), (0, 0)) & history.initial(j, view)
    return u


def _mover_state(enc: Encoding, history: SymbolicHistory, j: int) -> tuple[str, ...]:
    """Return mover ``j``'s state variables: kind, cell and history."""
    return (_kind(j),) + _cell(j) + history.vars(j)


def build_game(sw: SymbolicWorld, refinement: Refinement | None = None) -> SymbolicModel:
    """Return the reachable abstract game (kind ``"game"``) under ``refinement`` (default: the world's).

    Blocks are ``(R position, turn, (kind, cell, history) per mover)``; Player 2's choice for
    mover ``j`` is its concrete cell ``(cx<j>, cy<j>)``: the mover's cell when visible or
    known, any free cell hidden from R's cell that the history allows when far (a far
    mover's cell is the canonical (0, 0); its history is 0 unless far). ``choice_reps``
    marks the representative choices (one per distinct distribution, see the module
    docstring).
    """
    refinement, history = sw.history_for(refinement)
    one_step = refinement is not Refinement.NONE
    enc, rel, n = sw.enc, sw.rel, sw.n_movers
    V, V_N = sw.view, sw.view_n  # R's view: its cell, or with fov < 360 its position
    world = sw.world
    x_vars = enc.state_vars(kinds=True)
    c_vars = enc.choice_vars()
    origin = {j: rel.cell_is(_cell_n(j), (0, 0)) for j in range(n)}

    goal = rel.goal(R_CELL)
    collision = enc.false
    for j in range(n):
        collision = collision | (enc.eq(_kind(j), VISIBLE) & rel.same_cell(_cell(j), R_CELL))
    absorbing = goal | collision

    # Player 2's choices: the concrete cell of each mover in the block
    choice, hidden_ok = [], []
    for j in range(n):
        far = enc.eq(_kind(j), FAR)
        # a far mover may be on any hidden cell its history allows
        ok = rel.hidden(V, _choice(j)) & history.allowed(j, V, _choice(j))
        hidden_ok.append(ok)
        choice.append((~far & rel.same_cell(_choice(j), _cell(j))) | (far & ok))
    all_choices = enc.true
    for ch in choice:
        all_choices = all_choices & ch

    # R's turn: R moves; each mover stays on its concrete cell, its status follows what R sees
    r_part = enc.eq("t", 0) & enc.eq("t'", 1) & ~absorbing & rel.robot_step(R_POS, "a", R_POS_N) & all_choices
    r_reps = enc.eq("t", 0)
    step_cells = rel.cell_step(V, V_N)
    # a compass robot that slips turns (section 10.2): a branch then also says what the slip
    # outcome reveals, so Player 2's representatives are read off both outcomes
    slip_turns = world.slip_turns
    slip_step = rel.robot_slip_step(R_POS, "a", R_POS_N) if slip_turns else None
    for j in range(n):
        far = enc.eq(_kind(j), FAR)
        seen = rel.visible(V_N, _choice(j))
        keep = enc.eq(_kind(j), VISIBLE) if one_step else enc.false
        zero_n = history.zero(j, nxt=True)
        # H' of a mover that is far after R's move: updated along R's step, or fresh
        far_history = (far & history.after_robot(j, V, V_N)) | (~far & zero_n)
        succ = ((seen & enc.eq(_kind_n(j), VISIBLE) & rel.same_cell(_cell_n(j), _choice(j)) & zero_n)
                | (~seen & keep & enc.eq(_kind_n(j), KNOWN) & rel.same_cell(_cell_n(j), _choice(j)) & zero_n)
                | (~seen & ~keep & enc.eq(_kind_n(j), FAR) & origin[j] & far_history))
        r_part = r_part & succ
        if slip_turns:
            # seen from the pose R is in after the slip of action ``a`` (over R_POS, a, choice)
            seen_slip = enc.exist(R_POS_N, slip_step & seen)
            newly_seen = hidden_ok[j] & (seen | seen_slip)
            stays_hidden = enc.lex_min(hidden_ok[j] & ~seen & ~seen_slip & step_cells, _choice(j))
        else:
            newly_seen = hidden_ok[j] & seen
            stays_hidden = enc.lex_min(hidden_ok[j] & ~seen & step_cells, _choice(j))
        r_reps = r_reps & (~far | newly_seen | stays_hidden)
    if world_slips(sw):
        # representatives are read off the successful outcome (the slip outcome is the same for all)
        r_reps = r_reps & rel.robot_step(R_POS, "a", R_POS_N, slips=False)
    parts: list[tuple[Any, ADD | None]] = [(r_part, rel.robot_step_probability(R_POS, R_POS_N))]
    reps = [r_reps]

    # mover i's turn: it moves from its concrete cell; the others keep their status
    lone = [enc.lex_min(hidden_ok[j], _choice(j)) for j in range(n)]
    for i in range(n):
        tmp = _cell_n(i)  # summed out inside the cell relations below
        far = enc.eq(_kind(i), FAR)
        others = enc.same([v for j in range(n) if j != i for v in _mover_state(enc, history, j)])
        # a mover's moves may depend on R's cell (chase/avoid, section 10.1); what R sees of
        # them depends on its view V (its cell, or with fov < 360 its pose, section 10.3)
        appear = (enc.eq(_kind_n(i), VISIBLE) & rel.mover_support(i, R_CELL, _choice(i), _cell_n(i))
                  & rel.visible(V, _cell_n(i))
                  & history.zero(i, nxt=True))
        # H' of a mover hidden after its move: a far one updates its history, a seen one starts one
        hidden_history = ((far & history.after_mover(i, V))
                          | (~far & history.disappear(i, _choice(i), V, tmp)))
        vanish = (enc.eq(_kind_n(i), FAR) & origin[i] & rel.mover_can_hide(i, R_CELL, _choice(i), tmp, view=V)
                  & hidden_history)
        part = (enc.eq("t", i + 1) & enc.eq("t'", (i + 2) % (n + 1)) & ~absorbing & enc.eq("a", MOVE)
                & enc.same(R_POS) & others & all_choices & (appear | vanish))
        vis_kind = enc.to_add(enc.eq(_kind_n(i), VISIBLE))
        if world.move_table(i).uniform is not None:
            inv_deg = rel.inverse_degree(_choice(i))
            seen_targets = rel.visible_count(V, _choice(i), tmp)
            prob = vis_kind.ite(inv_deg, 1.0 - seen_targets * inv_deg)
        else:  # a mover model (section 10.1): appear with P(c -> c2), vanish with the hidden mass
            prob = vis_kind.ite(rel.mover_probability(i, R_CELL, _choice(i), _cell_n(i)),
                                1.0 - rel.visible_mass(i, R_CELL, _choice(i), tmp, view=V))
        parts.append((part, prob))
        border = hidden_ok[i] & rel.can_appear(V, _choice(i), tmp)
        inner = enc.lex_min(hidden_ok[i] & ~border, _choice(i))
        rep = enc.eq("t", i + 1) & (~far | border | inner)
        for j in range(n):
            if j != i:
                rep = rep & (~enc.eq(_kind(j), FAR) | lone[j])
        reps.append(rep)

    # absorbing blocks: one self-loop, choice fixed to the cell (0, 0) of every mover
    zero_choice = enc.true
    for j in range(n):
        zero_choice = zero_choice & rel.cell_is(_choice(j), (0, 0))
    stay = absorbing & enc.eq("a", STAY) & zero_choice & enc.same(x_vars)
    parts.append((stay, None))
    reps.append(absorbing)
    rep_all = enc.false
    for r in reps:
        rep_all = rep_all | r
    model = _finish(sw, "game", x_vars, ("a",), c_vars, _game_initial(sw, history), goal, collision, absorbing,
                    parts)
    # representatives may mention R's next cell: keep (x, a, c) of the valid choices they allow
    support = model.relation
    model.choice_reps = enc.exist(primed(x_vars), support & rep_all)
    return model


# -- the lifted chain ----------------------------------------------------------------


def lift_strategy(sw: SymbolicWorld, strategy: Any) -> Any:
    """Return the strategy over lifted states: ``sigma(block(x), a)`` over concrete ``x``.

    ``strategy`` is a BDD over (block variables, ``a``). The block of a lifted state puts
    the canonical cell (0, 0) in place of each far mover's concrete cell; kinds and
    histories are the block's own.
    """
    enc = sw.enc
    u = strategy
    for j in range(sw.n_movers):
        far = enc.eq(_kind(j), FAR)
        u = (far & enc.cofactor(u, {f"mx{j}": 0, f"my{j}": 0})) | (~far & u)
    return u


def build_lifted_chain(sw: SymbolicWorld, strategy: Any, refinement: Refinement | None = None) -> SymbolicModel:
    """Return the chain of block strategy ``strategy`` on the world POMDP (kind ``"chain"``).

    States are (concrete state, block): R's position, the turn, and per mover its concrete
    cell, status kind and history. ``strategy`` is a BDD over the game's block variables and
    ``a`` (one action per block at R's turn). Raises `ConstructionError` when a reachable
    state at R's turn has no enabled action or several (a concrete state outside its
    block's allowed set would show up here).
    """
    refinement, history = sw.history_for(refinement)
    one_step = refinement is not Refinement.NONE
    enc, rel, n = sw.enc, sw.rel, sw.n_movers
    V, V_N = sw.view, sw.view_n  # R's view: its cell, or with fov < 360 its position
    world = sw.world
    x_vars = enc.state_vars(kinds=True)
    goal = rel.goal(R_CELL)
    collision = enc.false
    for j in range(n):
        collision = collision | rel.same_cell(_cell(j), R_CELL)
    absorbing = goal | collision
    sigma = lift_strategy(sw, strategy)
    step = rel.robot_step(R_POS, "a", R_POS_N)
    chosen = sigma & step
    # R's move for every action; the strategy picks one (applied to frontiers, see Image)
    r_any = enc.eq("t", 0) & enc.eq("t'", 1) & ~absorbing & step
    for j in range(n):
        far = enc.eq(_kind(j), FAR)
        seen = rel.visible(V_N, _cell(j))
        keep = enc.eq(_kind(j), VISIBLE) if one_step else enc.false
        zero_n = history.zero(j, nxt=True)
        far_history = (far & history.after_robot(j, V, V_N)) | (~far & zero_n)
        kind = ((seen & enc.eq(_kind_n(j), VISIBLE) & zero_n) | (~seen & keep & enc.eq(_kind_n(j), KNOWN) & zero_n)
                | (~seen & ~keep & enc.eq(_kind_n(j), FAR) & far_history))
        r_any = r_any & enc.same(_cell(j)) & kind
    images = [Image(r_any, pre=sigma, extra=("a",))]
    parts: list[tuple[Any, ADD | None]] = []
    for i in range(n):
        far = enc.eq(_kind(i), FAR)
        others = enc.same([v for j in range(n) if j != i for v in _mover_state(enc, history, j)])
        seen = rel.visible(V, _cell_n(i))
        hidden_history = ((far & history.after_mover(i, V))
                          | (~far & history.disappear(i, _cell(i), V, _choice(i))))
        kind = ((seen & enc.eq(_kind_n(i), VISIBLE) & history.zero(i, nxt=True))
                | (~seen & enc.eq(_kind_n(i), FAR) & hidden_history))
        part = (enc.eq("t", i + 1) & enc.eq("t'", (i + 2) % (n + 1)) & ~absorbing & enc.same(R_POS)
                & others & rel.mover_support(i, R_CELL, _cell(i), _cell_n(i)) & kind)
        parts.append((part, rel.mover_probability(i, R_CELL, _cell(i), _cell_n(i))))
        images.append(Image(part))

    robot = world.robot
    rcell = int(robot.cell[robot.initial])
    view = int(world.view_of[robot.initial])  # R's view row
    initial = rel.cell_is(R_CELL, world.grid.free_cells[rcell]) & enc.eq("rh", max(int(robot.heading[robot.initial]), 0)) & enc.eq("t", 0)
    for j, c in enumerate(world.mover.initial):
        initial = initial & rel.cell_is(_cell(j), world.grid.free_cells[c])
        if world.visible[view, c]:
            initial = initial & enc.eq(_kind(j), VISIBLE) & history.zero(j)
        else:
            initial = initial & enc.eq(_kind(j), FAR) & history.initial(j, view)
    reach, layers = reachable_states(enc, initial, images, x_vars, x_vars, chained=True)
    # the relation of the chain, restricted to the reachable states before the strategy is applied
    r_part = enc.exist(["a"], (reach & sigma) & r_any)
    parts.insert(0, (r_part, rel.robot_step_probability(R_POS, R_POS_N)))
    parts.append((absorbing & enc.same(x_vars), None))
    model = _finish(sw, "chain", x_vars, (), (), initial, goal, collision, absorbing, parts,
                    reached=(reach, layers))

    deciding = model.reachable & enc.eq("t", 0) & ~absorbing
    decided = enc.exist(R_POS_N, chosen) & deciding  # over (x, a)
    has_action = enc.exist(["a"], decided)
    if has_action != deciding:
        missing = enc.count(deciding & ~has_action, x_vars)
        raise ConstructionError(f"the strategy gives no enabled action in {missing} reachable lifted states")
    if enc.count(decided, x_vars + ("a",)) != enc.count(deciding, x_vars):
        raise ConstructionError("the strategy gives several actions in some reachable lifted state")
    return model


# -- counting --------------------------------------------------------------------------


@dataclass(frozen=True)
class SymbolicCounts:
    """Sizes of a symbolic model, defined as in docs/counting.md."""

    states: int
    choices: int | None
    transitions: int
    player1_states: int | None = None
    player2_states: int | None = None
    merged_choices: int | None = None
    """Games: Player-2 choices left in ``choice_reps`` (one per distinct distribution)."""
    merged_transitions: int | None = None
    """Games: transitions of those choices (what a sparse conversion stores, plus relay rows)."""


def model_counts(model: SymbolicModel) -> SymbolicCounts:
    """Return the sizes of ``model`` by minterm counting on its BDDs (no enumeration)."""
    enc: Encoding = model.encoding
    x, a, c = model.x_vars, model.a_vars, model.c_vars
    y = primed(x)
    support = model.relation
    n_states = enc.count(model.reachable, x)
    if model.kind == "chain":
        return SymbolicCounts(n_states, None, enc.count(support, x + y))
    if model.kind == "mdp":
        return SymbolicCounts(n_states, enc.count(model.valid, x + a), enc.count(support, x + a + y))
    p1_rows = enc.exist(c, model.valid)
    p1_choices = enc.count(p1_rows, x + a)
    active = ~model.absorbing
    p2_states = enc.count(p1_rows & active, x + a)
    p2_choices = enc.count(model.valid & active, x + a + c)
    p2_transitions = enc.count(support & active, x + a + c + y)
    merged = merged_trans = None
    if model.choice_reps is not None:
        merged = enc.count(model.choice_reps & active, x + a + c)
        merged_trans = enc.count(support & model.choice_reps & active, x + a + c + y)
    return SymbolicCounts(
        states=n_states + p2_states, choices=p1_choices + p2_choices,
        transitions=p1_choices + p2_transitions, player1_states=n_states, player2_states=p2_states,
        merged_choices=merged, merged_transitions=merged_trans)
