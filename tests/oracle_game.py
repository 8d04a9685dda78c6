"""A deliberately naive reference of the abstract game, for tiny worlds only.

Paper Definition "Abstract PG" applied literally, state by state in plain Python, with
none of the engine's vectorisation or merging: every POMDP state is enumerated, blocks are
observation classes plus the refinement's memory (SEMANTICS.md section 7), Player 2 has
one choice per concrete state. Values come from a plain max-min value iteration. It shares
nothing with symgame's engines but the scenario model and the scalar visibility test. With a
field of view below 360 degrees visibility is keyed by R's pose (cell, heading) instead of
its cell, and every rule is applied after every action of R (SEMANTICS.md section 10.3).

Mover statuses are tuples: ``("vis", c)``, ``("known", c)``, ``("far",)`` (anywhere
hidden), and for the history refinements ``("far", "ms", l, m)`` (last seen at ``l``,
``m`` moves ago), ``("far", "reg", names)`` (a frozenset of region names) and
``("far", "comp", comps)`` (a frozenset of components, each a frozenset of cells).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from itertools import product

from symgame.model import Heading, Movement, Scenario
from symgame.world.visibility import is_visible

FAR = ("far",)
REST = ("implicit rest region",)


@dataclass
class OracleGame:
    player1_states: int
    player2_states: int
    choices: int
    transitions: int
    value: float


def _free(s: Scenario) -> list[tuple[int, int]]:
    return [(x, y) for y in range(s.height) for x in range(s.width) if s.is_free((x, y))]


def _robot_moves(s: Scenario, pos):
    (x, y), h = pos
    out = {}
    if s.robot.movement is Movement.COMPASS:
        # N, E, S, W; with fov < 360 R then looks the way it moved (SEMANTICS.md 10.2), else
        # its heading is a constant label (a slip: `_slip_pose`)
        for d in Heading:
            dx, dy = d.delta
            if s.is_free((x + dx, y + dy)):
                out[d.name] = ((x + dx, y + dy), int(d) if s.fov != 360 else h)
        return out
    dx, dy = Heading(h).delta
    if s.is_free((x + dx, y + dy)):
        out["fwd"] = ((x + dx, y + dy), h)
    out["left"] = ((x, y), (h - 1) % 4)
    out["right"] = ((x, y), (h + 1) % 4)
    return out


def _slip_pose(s: Scenario, pos, action: str):
    """R's pose when ``action`` slips (SEMANTICS.md 10.2), None for an action that never slips."""
    if s.robot.movement is Movement.COMPASS:
        # it stays on its cell; with fov < 360 it faces the chosen direction anyway
        return (pos[0], int(Heading[action])) if s.fov != 360 else pos
    return pos if action == "fwd" else None


def _neighbours(s: Scenario, c):
    x, y = c
    return [n for n in ((x, y - 1), (x + 1, y), (x, y + 1), (x - 1, y)) if s.is_free(n)]


def _mover_moves(s: Scenario, c):
    nbrs = _neighbours(s, c)
    if not nbrs:
        return {c: 1.0}
    out: dict = defaultdict(float)
    for n in nbrs:
        out[n] += 1.0 / len(nbrs)
    return out


def _bfs(s: Scenario, start) -> dict:
    dist = {start: 0}
    todo = [start]
    for c in todo:
        for n in _neighbours(s, c):
            if n not in dist:
                dist[n] = dist[c] + 1
                todo.append(n)
    return dist


class _Rules:
    """The far memory of one refinement, cell by cell."""

    def __init__(self, s: Scenario, refinement: str, vis, history_cap, loose: bool = False):
        self.s, self.kind, self.vis, self.loose = s, refinement, vis, loose
        self.free = _free(s)
        self.one_step = refinement != "none"
        if refinement == "multi-step":
            self.dist = {c: _bfs(s, c) for c in self.free}
            diameter = max(d for c in self.free for d in self.dist[c].values())
            self.cap = history_cap if history_cap is not None else max(diameter, 1)
        if refinement == "regions":
            self.region = {}
            for r in s.regions:
                for c in r.cells:
                    self.region[c] = r.name
            for c in self.free:
                self.region.setdefault(c, REST)
        self._comps: dict = {}

    def hidden(self, p, c) -> bool:
        return not self.vis[(p, c)]

    def components(self, p) -> list[frozenset]:
        """Return the 4-connected components of the cells hidden from ``p`` (flood fill)."""
        if p not in self._comps:
            left = {c for c in self.free if self.hidden(p, c)}
            comps = []
            while left:
                seed = left.pop()
                comp, todo = {seed}, [seed]
                for c in todo:
                    for n in _neighbours(self.s, c):
                        if n in left:
                            left.discard(n)
                            comp.add(n)
                            todo.append(n)
                comps.append(frozenset(comp))
            self._comps[p] = comps
        return self._comps[p]

    def comp_of(self, p, c) -> frozenset:
        return next(k for k in self.components(p) if c in k)

    def initial(self, p):
        if self.kind == "regions":
            return ("far", "reg", frozenset(self.region[c] for c in self.free if self.hidden(p, c)))
        if self.kind == "components":
            return ("far", "comp", frozenset(self.components(p)))
        return FAR

    def admits(self, st, p, c) -> bool:
        """Whether Player 2 may put the mover of far status ``st`` on hidden cell ``c``."""
        if st == FAR:
            return True
        if st[1] == "ms":
            return self.dist[st[2]].get(c, 10**9) <= st[3]
        if st[1] == "reg":
            return self.region[c] in st[2]
        return any(c in k for k in st[2])

    def after_robot(self, st, p1, p2):
        """Far status after R moved from cell p1 to p2 and the mover stayed hidden."""
        if st == FAR or st[1] == "ms":
            return st
        if st[1] == "reg":
            keep = {self.region[c] for c in self.free
                    if self.region[c] in st[2] and self.hidden(p1, c) and self.hidden(p2, c)}
            return ("far", "reg", frozenset(keep))
        cells = {c for k in st[2] for c in k if self.hidden(p2, c)}
        return ("far", "comp", frozenset(self.comp_of(p2, c) for c in cells))

    def disappear(self, c, p):
        """Far status of a mover seen (or known) at c that moved out of view of R at p."""
        if self.kind == "multi-step":
            return ("far", "ms", c, 1) if self.cap > 1 else FAR
        targets = [n for n in _mover_moves(self.s, c) if self.hidden(p, n)]
        if self.kind == "regions":
            return ("far", "reg", frozenset(self.region[n] for n in targets))
        if self.kind == "components":
            return ("far", "comp", frozenset(self.comp_of(p, n) for n in targets))
        return FAR

    def after_mover(self, st, p):
        """Far status after the hidden mover moved and stayed hidden from R at p."""
        if st == FAR:
            return FAR
        if st[1] == "ms":
            return ("far", "ms", st[2], st[3] + 1) if st[3] + 1 < self.cap else FAR
        if st[1] == "reg":
            # the regions of the hidden cells one move from a hidden cell of a possible region;
            # the loose rule also keeps every region that was possible
            grown = set(st[2]) if self.loose else set()
            for c in self.free:
                if self.hidden(p, c) and self.region[c] in st[2]:
                    grown |= {self.region[n] for n in _mover_moves(self.s, c) if self.hidden(p, n)}
            return ("far", "reg", frozenset(grown))
        if self.loose:
            return st
        # the components (of the same invisible area) of the hidden cells one move from a
        # cell of a possible component
        targets = {n for k in st[2] for c in k for n in _mover_moves(self.s, c) if self.hidden(p, n)}
        return ("far", "comp", frozenset(self.comp_of(p, n) for n in targets))


def build_oracle(s: Scenario, one_step: bool = True, sweeps: int = 20000, refinement: str | None = None,
                 history_cap: int | None = None, loose: bool = False) -> OracleGame:
    """Return sizes and value of the literal abstract game of ``s``.

    ``refinement`` is a `symgame.model.Refinement` value string; by default ``one-step``
    or ``none`` after ``one_step``. ``history_cap`` defaults to the scenario's cap, else the
    diameter of the mover's world graph. ``loose`` replaces the rule for a hidden mover's
    move (regions, components) by symgame's former, looser one: the possible sets stay
    possible and (regions) those one hidden move away are added.
    """
    refinement = refinement or ("one-step" if one_step else "none")
    free = _free(s)
    n = len(s.movers)
    # visibility keyed by R's view: its cell, or with fov < 360 its pose (SEMANTICS.md 10.3)
    if s.fov == 360:
        def view(pos):
            return pos[0]
        vis = {(p, c): is_visible(s, p, c) for p in free for c in free}
    else:
        def view(pos):
            return pos
        vis = {((p, h), c): is_visible(s, p, c, Heading(h)) for p in free for h in range(4) for c in free}
    rules = _Rules(s, refinement, vis, history_cap if history_cap is not None else s.history_cap, loose)

    def concrete(block):
        (pos, t, statuses) = block
        options = []
        for st_ in statuses:
            if st_[0] in ("vis", "known"):
                options.append([st_[1]])
            else:
                options.append([c for c in free if not vis[(view(pos), c)] and rules.admits(st_, view(pos), c)])
        return [tuple(cs) for cs in product(*options)]

    def absorbing(block):
        pos, _, statuses = block
        return pos[0] in s.robot.goals or any(st_[0] == "vis" and st_[1] == pos[0] for st_ in statuses)

    def after_robot(pos1, pos2, cells, statuses):
        out = []
        for c, st_ in zip(cells, statuses):
            if vis[(view(pos2), c)]:
                out.append(("vis", c))
            elif st_[0] == "vis":
                out.append(("known", c) if rules.one_step else FAR)
            elif st_[0] == "known":
                raise AssertionError("a known mover at R's turn")
            else:
                out.append(rules.after_robot(st_, view(pos1), view(pos2)))
        return tuple(out)

    def after_mover(pos, j, old, new, statuses):
        out = list(statuses)
        if vis[(view(pos), new)]:
            out[j] = ("vis", new)
        elif statuses[j][0] in ("vis", "known"):
            out[j] = rules.disappear(old, view(pos))
        else:
            out[j] = rules.after_mover(statuses[j], view(pos))
        return tuple(out)

    def successors(block):
        """Return {action: [distribution over blocks per concrete state]}."""
        pos, t, statuses = block
        res = {}
        if t == 0:
            q = float(s.robot.slip)
            for a, pos2 in _robot_moves(s, pos).items():
                dists = []
                fail = _slip_pose(s, pos, a) if q else None
                for cells in concrete(block):
                    # Player 2 picked the concrete state; both outcomes of a slip follow from it
                    b2 = (pos2, 1 % (n + 1), after_robot(pos, pos2, cells, statuses))
                    if fail is None:
                        dists.append({b2: 1.0})
                    else:
                        b3 = (fail, 1 % (n + 1), after_robot(pos, fail, cells, statuses))
                        dists.append({b2: 1.0 - q, b3: q})
                res[a] = dists
        else:
            j = t - 1
            dists = []
            for cells in concrete(block):
                d: dict = defaultdict(float)
                for c2, pr in _mover_moves(s, cells[j]).items():
                    d[(pos, (t + 1) % (n + 1), after_mover(pos, j, cells[j], c2, statuses))] += pr
                dists.append(dict(d))
            res["move"] = dists
        return res

    pos0 = (s.robot.start, int(s.robot.heading))
    init_statuses = tuple(("vis", m.start) if vis[(view(pos0), m.start)] else rules.initial(view(pos0))
                          for m in s.movers)
    init = (pos0, 0, init_statuses)
    game: dict = {}
    todo = [init]
    seen = {init}
    while todo:
        b = todo.pop()
        if absorbing(b):
            game[b] = None
            continue
        game[b] = successors(b)
        for dists in game[b].values():
            for d in dists:
                for b2 in d:
                    if b2 not in seen:
                        seen.add(b2)
                        todo.append(b2)
    p1 = len(game)
    p2 = sum(len(v) for v in game.values() if v is not None)
    p1_choices = sum(1 if v is None else len(v) for v in game.values())
    p2_choices = sum(len(d) for v in game.values() if v for d in v.values())
    p2_trans = sum(len(x) for v in game.values() if v for d in v.values() for x in d)
    value = {b: (1.0 if (v is None and b[0][0] in s.robot.goals) else 0.0) for b, v in game.items()}
    for _ in range(sweeps):
        delta = 0.0
        for b, v in game.items():
            if v is None:
                continue
            new = max(min(sum(pr * value[b2] for b2, pr in d.items()) for d in dists) for dists in v.values())
            delta = max(delta, abs(new - value[b]))
            value[b] = new
        if delta < 1e-13:
            break
    return OracleGame(player1_states=p1, player2_states=p2, choices=p1_choices + p2_choices,
                      transitions=p1_choices + p2_trans, value=value[init])
