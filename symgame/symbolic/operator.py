"""The MTBDD Bellman operator of ``P [ !bad U goal ]`` on a `SymbolicModel`, cut into pieces.

docs/symbolic_solving.md, "Value iteration" (the split of the operator), on the collapsed
game form of `symgame.symbolic.model` (paper section 5; paper section 2, Definition
"Probabilistic Game"; docs/semantics.md section 3: goal wins over bad). On the undecided
states ``U``, with ``V = 1`` fixed on the almost-sure states and ``b`` the almost-sure part,

    V'(x) = max_a min_c (sum_y P(x, a, c, y) V(y) + b(x, a, c))

`SymbolicBellman` splits the operator so that each intermediate ADD stays small, without
changing the iterates by a single bit: one sweep is a handful of CUDD calls per piece
(rename, multiply, sum over y, then min over c, max over a). Value iteration
(`symgame.symbolic.value_iteration`) and interval iteration
(`symgame.symbolic.interval_iteration`) sweep it.

Invalid (state, action, choice) triples never win a min or a max: they are masked with
``+inf`` before ``min_c`` and ``-inf`` before ``max_a`` (CUDD constants; no NaN can arise
because masked entries are only ever added to 0 or compared).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from symgame.symbolic.add import ADD, bdd_to_add
from symgame.symbolic.model import SymbolicModel
from symgame.symbolic.qualitative import Function, GameView
from symgame.symbolic.strategy_choice import pick_one_action

__all__ = ["BellmanGroup", "BellmanPiece", "SymbolicBellman", "choice_representatives"]

INF = math.inf


@dataclass(frozen=True, eq=False)
class BellmanPiece:
    """One part of the transition relation, prepared for the product with ``V(y)``.

    Next-state bits fall into three kinds on the part: *constant* (``fixed`` maps their x
    bit to the value at which ``V`` is cofactored), *copied* (equal to their x bit, so
    ``V`` reads the x bit) and *free* (``to_next`` swaps their x and y bits, and
    ``free_cube`` sums them out). ``transitions`` is ``P`` on the part over ``x``, ``a``,
    the group's ``c`` and the free y bits only; the constant and copied bits are summed out
    of it, exactly, because only one of their branches is nonzero. Then on the part

        sum_y P(x, a, c, y) V(y) = sum_free transitions * V|fixed(swapped on free bits).
    """

    transitions: ADD
    fixed: dict[int, bool]
    to_next: dict[int, int]
    free_cube: ADD

    def key(self) -> tuple[Any, ...]:
        """Return what determines the renamed ``V`` (pieces with equal keys share it)."""
        return (tuple(sorted(self.fixed.items())), tuple(sorted(self.to_next.items())))


@dataclass(frozen=True, eq=False)
class BellmanGroup:
    """The pieces of either the single-choice or the multi-choice Player-2 states.

    ``offset`` is added to the summed pieces; ``c_bits`` are minimised over afterwards
    (empty for the single-choice group, whose choice bits are summed out of the pieces).
    """

    pieces: tuple[BellmanPiece, ...]
    offset: ADD
    c_bits: tuple[int, ...]


@dataclass(frozen=True, eq=False)
class SymbolicBellman:
    """The Bellman operator on the undecided states ``U``, as ADDs.

    For ``V`` over the x bits and zero outside ``U``, with ``P`` restricted to valid
    triples and ``x, y in U``, and ``b(x, a, c) = sum_y P(x, a, c, y) [y almost sure]``::

        V'(x) = max_a min_c (sum_y P(x, a, c, y) V(y) + b(x, a, c))

    on ``U`` (0 elsewhere). Invalid choices are ``+inf`` before ``min_c`` and disabled
    actions ``-inf`` before ``max_a``. The ADDs are split so that each intermediate stays
    small, without changing a single floating-point operation on a nonzero term:

    * Player-2 states ``(x, a)`` with one valid choice (visible movers, chains, MDPs, ...)
      form the ``single`` group: the choice bits are summed out of ``P`` (one nonzero
      term), so neither the product nor ``min_c`` sees them. The others form the ``multi``
      group. ``Q = min(Q_single, Q_multi)``, each ``+inf`` on the other's pairs.
    * Player 2 keeps only ``model.choice_reps`` (one choice per distinct distribution,
      identical sums, so ``min_c`` is unchanged), which moves more pairs into ``single``.
    * Each group is split by the model's relation parts (``model.parts``, e.g. R's turn
      and each mover's turn, disjoint on ``(x, a, c)``) into `BellmanPiece` s: next-state
      bits that are constant or copied from ``x`` on a part are dropped from its product.

    Sums over ``y`` run over the same nonzero terms in the same (level) order as one
    ``exist`` over the whole ``P * V(y)``: the dropped bits only ever add 0. ``info``
    counts what the split found: the relation parts used, the multi-choice pairs and the
    valid choices left out as non-representatives.
    """

    groups: tuple[BellmanGroup, ...]
    a_bits: tuple[int, ...]
    info: dict[str, int]

    @classmethod
    def build(
        cls, model: SymbolicModel, view: GameView, undecided: Function, one: ADD
    ) -> SymbolicBellman:
        """Return the operator on ``undecided`` with V = 1 on the 0/1 ADD ``one``."""
        mgr = model.adds
        bdd = view.bdd
        x, y = model.x_bits, model.y_bits
        # P restricted to valid triples (the model promises it; masking is cheap)
        p = model.transitions * bdd_to_add(mgr, view.valid)
        # b(x,a,c) = sum_y P(x,a,c,y) * one(y)
        b = (p * one.swap(x, y)).exist(y)
        valid = view.valid & undecided
        enabled = view.enabled & undecided
        reps = choice_representatives(model, view, valid, enabled)
        valid = valid & reps
        # (x, a) with two or more valid choices: some valid choice is not the first one
        first = pick_one_action(bdd, valid, view.c)
        multi_pairs = bdd.exist(view.c, valid & ~first)
        single = valid & ~multi_pairs
        multi = valid & multi_pairs
        edges = view.edges & valid & bdd.let(view.to_next, undecided)
        parts = _relation_parts(model, view, edges)
        inside = bdd_to_add(mgr, undecided)
        # every group: +inf on the enabled pairs it does not hold (their value comes from the
        # other group; for the multi group also its invalid choices), -inf on disabled
        # actions, 0 outside U
        masks = bdd_to_add(mgr, enabled).ite(INF, inside.ite(-INF, 0.0))
        groups = []
        if single != bdd.false:
            single_pairs = bdd_to_add(mgr, bdd.exist(view.c, single))
            # exactly one term per pair in the sum over c
            b_single = (b * bdd_to_add(mgr, single)).exist(model.c_bits)
            offset = single_pairs.ite(b_single, masks)
            pieces = _pieces(model, view, p, edges & single, parts, sum_choices=True)
            groups.append(BellmanGroup(pieces, offset, ()))
        if multi != bdd.false:
            offset = bdd_to_add(mgr, multi).ite(b, masks)
            pieces = _pieces(model, view, p, edges & multi, parts, sum_choices=False)
            groups.append(BellmanGroup(pieces, offset, model.c_bits))
        info = {
            "relation_parts": len(parts),
            "multi_choice_pairs": int(bdd.count(multi_pairs & enabled, nvars=len(x) + len(view.a)))
            if multi != bdd.false else 0,
            "dropped_choices": int(bdd.count(view.valid & undecided & ~reps,
                                             nvars=len(x) + len(view.a) + len(view.c))),
        }
        return cls(groups=tuple(groups), a_bits=model.a_bits, info=info)

    @property
    def transition_nodes(self) -> int:
        """Return the summed DAG sizes of the pieces' transition ADDs."""
        return sum(piece.transitions.dag_size() for g in self.groups for piece in g.pieces)

    @property
    def offset_nodes(self) -> int:
        """Return the summed DAG sizes of the groups' offsets."""
        return sum(g.offset.dag_size() for g in self.groups)

    def apply(self, v: ADD) -> ADD:
        """Return one Jacobi sweep from ``v`` (an ADD over the x bits, zero outside U)."""
        q = self.q_values(v)
        if q is None:  # no undecided state
            return v.manager.zero
        # V(x) = max_a Q(x,a): -inf (disabled) never wins
        return q.max_abstract(self.a_bits)

    def q_values(self, v: ADD) -> ADD | None:
        """Return ``Q(x, a) = min_c (sum_y P(x, a, c, y) v(y) + b(x, a, c))`` on U (``-inf`` on disabled
        actions, 0 outside U), or None without undecided pairs; `apply` is its max over ``a``."""
        renamed: dict[tuple[Any, ...], ADD] = {}
        best: ADD | None = None
        for group in self.groups:
            q: ADD | None = None
            for piece in group.pieces:
                key = piece.key()
                if key not in renamed:
                    fixed = v.cofactor(piece.fixed) if piece.fixed else v
                    renamed[key] = fixed.permute(piece.to_next)
                # q(x,a,c) = sum_y P(x,a,c,y) V(y), on this piece's part
                term = (piece.transitions * renamed[key]).exist(piece.free_cube)
                q = term if q is None else q + term
            # Q(x,a) = min_c (q + offset): +inf never wins, b adds the almost-sure part
            # (no pieces: every successor of the group lies outside U, q = 0)
            value = group.offset if q is None else q + group.offset
            value = value.min_abstract(group.c_bits)
            best = value if best is None else best.minimum(value)
        return best


def choice_representatives(
    model: SymbolicModel, view: GameView, valid: Function, enabled: Function
) -> Function:
    """Return ``model.choice_reps`` if it keeps a choice of every enabled pair, else true."""
    bdd = view.bdd
    reps = getattr(model, "choice_reps", None)
    if reps is None:
        return bdd.true
    # a representative set that drops every choice of a pair would change the value
    if bdd.exist(view.c, valid & reps) != enabled:
        return bdd.true
    return reps


def _relation_parts(model: SymbolicModel, view: GameView, edges: Function) -> list[Function]:
    """Return the model's relation parts on ``edges``, or ``[edges]``.

    The parts (``model.parts``: BDD, probability) are used only if they cover
    ``edges`` and are disjoint on ``(x, a, c)``, so that every sum over ``y`` stays within
    one part.
    """
    bdd = view.bdd
    raw = model.parts
    if not raw:
        return [edges]
    parts = [rel & edges for rel, _ in raw]
    parts = [part for part in parts if part != bdd.false]
    covered = bdd.false
    seen = bdd.false
    for part in parts:
        domain = bdd.exist(view.y, part)
        if domain & seen != bdd.false:
            return [edges]
        seen |= domain
        covered |= part
    if covered != edges:
        return [edges]
    return parts


def _pieces(
    model: SymbolicModel,
    view: GameView,
    p: ADD,
    edges: Function,
    parts: list[Function],
    sum_choices: bool,
) -> tuple[BellmanPiece, ...]:
    """Return the `BellmanPiece` s of ``P`` on ``edges``, one per nonempty part."""
    mgr = model.adds
    bdd = view.bdd
    pieces = []
    for part in parts:
        rel = part & edges
        if rel == bdd.false:
            continue
        t = p * bdd_to_add(mgr, rel)
        if sum_choices:
            t = t.exist(model.c_bits)  # one valid choice per pair: one nonzero term
        fixed: dict[int, bool] = {}
        dropped: list[int] = []
        free: list[tuple[int, int]] = []
        for xi, yi, xn, yn in zip(model.x_bits, model.y_bits, view.x, view.y):
            cur, nxt = bdd.var(xn), bdd.var(yn)
            if rel & ~nxt == bdd.false or rel & nxt == bdd.false:
                # y_i constant on the part: read V at that value of x_i
                fixed[xi] = (rel & ~nxt) == bdd.false
                dropped.append(yi)
            elif rel & ((cur & ~nxt) | (~cur & nxt)) == bdd.false:
                dropped.append(yi)  # y_i = x_i on the part: V keeps reading x_i
            else:
                free.append((xi, yi))
        if dropped:
            t = t.exist(dropped)  # one nonzero branch per dropped bit: exact
        pieces.append(BellmanPiece(
            transitions=t,
            fixed=fixed,
            # x <-> y on the free bits, as one Cudd_addPermute
            to_next={**dict(free), **{yi: xi for xi, yi in free}},
            free_cube=mgr.cube([yi for _, yi in free]),
        ))
    return tuple(pieces)
