"""Graph worlds: the ``graph`` block and the placement of a graph scenario.

Checks docs/language.md "graph { ... }: a general world graph" and establishes
docs/semantics.md section 10.4: nodes, mover edges, R's labelled edges (no edge from a
node to itself, a label at most once per node), ``sees`` lists, R's reachability of the
goals along its edges, and no grid, obstacles, heading, ``moves`` or ``fov`` beside a graph.
"""

from __future__ import annotations

from lang import syntax as S
from lang.check_state import CheckerPart, GraphBlock, where
from lang.errors import DuplicateNameError, InvalidValueError, PlacementError, StructureError
from symgame.model import Movement, Mover, Robot, Scenario, WorldGraph


class GraphChecks(CheckerPart):
    """The graph block and the second pass of a graph scenario (a mixin of `lang.check`)."""

    def _stmt_GraphStmt(self, st: S.GraphStmt) -> None:
        self._once("graph", st.span)
        graph = GraphBlock(st.span)
        label_of: dict[str, int] = {}
        for item in st.items:
            if isinstance(item, S.GraphNode):
                self._declare(item.name.text, "a node", item.name.span)
                graph.coords[self._node(item.name.text, item.name.span)] = (self.integer(item.x), self.integer(item.y))
            elif isinstance(item, S.GraphEdge):
                ids = [self._node(n.text, n.span) for n in item.nodes]
                for k, (a, b) in enumerate(zip(ids, ids[1:])):
                    if a == b:
                        raise InvalidValueError(f"edge from node '{item.nodes[k].text}' to itself; a mover edge "
                                                "joins two different nodes (a mover never stays by an edge)",
                                                item.nodes[k + 1].span)
                    graph.links.add((min(a, b), max(a, b)))
            elif isinstance(item, S.GraphAction):
                label = item.label.text
                if label not in label_of:
                    label_of[label] = len(graph.labels)
                    graph.labels.append(label)
                k = label_of[label]
                for src, dst in item.arrows:
                    a, b = self._node(src.text, src.span), self._node(dst.text, dst.span)
                    if a == b:
                        raise InvalidValueError(
                            f"the robot's edge '{label}' goes from node '{src.text}' to itself; every action of "
                            "the robot moves it to another node (a slip is what leaves it in place)", dst.span)
                    first = graph.steps.get((a, k))
                    if first is not None:
                        raise DuplicateNameError(
                            f"label '{label}' appears twice at node '{src.text}' (first at {where(first[1])}); "
                            "a label names at most one of R's edges out of a node", src.span)
                    graph.steps[(a, k)] = (b, src.span)
            else:
                a = self._node(item.node.text, item.node.span)
                if a in graph.sees:
                    raise StructureError(f"a second 'sees' list for node '{item.node.text}' (the first is at "
                                         f"{where(graph.sees[a][1])}); give one list per node", item.span)
                graph.sees[a] = ({self._node(n.text, n.span) for n in item.seen}, item.span)
        self.state.graph = graph

    def _place_graph(self) -> Scenario:
        """Return the scenario of a graph world (docs/semantics.md section 10.4)."""
        st = self.state
        graph = st.graph
        assert graph is not None and self.nodes is not None
        if st.grid is not None:
            raise StructureError(f"a scenario has a 'grid' or a 'graph', not both (the grid is at "
                                 f"{where(st.once['grid'])})", graph.span)
        if st.obstacles or st.maps:
            span = (st.obstacles[0].span if st.obstacles else st.maps[0].span)
            raise StructureError("a graph world has no obstacles or maps: leave the blocked places out of the graph",
                                 span)
        if not self.nodes:
            raise StructureError("the graph has no node: declare them with 'node NAME at (x, y);'", graph.span)
        if st.robot is None:
            raise self._missing("missing 'robot' statement, e.g. 'robot at hall;'")
        if not st.goals:
            raise self._missing("no goal: add a 'goal' statement, e.g. 'goal exit;'")
        if not st.movers:
            raise self._missing("missing 'mover' statement, e.g. 'mover VC at hall;'")
        rs = st.robot_stmt
        assert rs is not None
        if rs.heading is not None:
            raise PlacementError("on a graph R has no heading: its actions are its edge labels; drop 'facing'", rs.span)
        if rs.movement_given:
            raise PlacementError("on a graph R moves along its labelled edges; drop 'moves'", rs.span)
        if st.fov != 360:
            raise InvalidValueError("a graph world has no field of view (R has no heading); drop 'fov'", st.fov_span)
        if graph.sees and st.view_span is not None:
            raise StructureError("this graph gives explicit 'sees' lists, so a 'view' range would not be used; "
                                 "drop the 'view' statement or the 'sees' lists", st.view_span)
        n = len(self.nodes)
        names = tuple(self.nodes)
        robot_name, start, start_span, heading = st.robot
        succ: dict[int, list[int]] = {}
        for (a, _), (b, _) in graph.steps.items():
            succ.setdefault(a, []).append(b)
        goal_parts = [(item, cells) for placed in st.goals for item, cells in ((i, i.cells()) for i in placed.items)]
        goal_nodes = {c[0] for _, cells in goal_parts for c in cells}
        reach, todo = {start[0]}, [start[0]]
        while todo:
            a = todo.pop()
            if a in goal_nodes:
                continue  # the goal is absorbing: R needs no action there and never leaves it
            if a not in succ:
                raise PlacementError(f"the robot can reach node '{names[a]}', which has no edge of the robot "
                                     f"out of it: it would have no action there (add an 'action' edge out of it)",
                                     start_span)
            for b in succ[a]:
                if b not in reach:
                    reach.add(b)
                    todo.append(b)
        for item, cells in goal_parts:
            for c in cells:
                if c[0] not in reach:
                    raise PlacementError(f"goal node '{names[c[0]]}' cannot be reached by the robot from its start "
                                         f"'{names[start[0]]}' along its edges", item.span)
        goals = frozenset().union(*(cells for _, cells in goal_parts))
        movers = []
        for name, cell, span, model in st.movers:
            if cell == start:
                raise PlacementError(f"mover '{name}' starts at node '{names[cell[0]]}', the robot's start: "
                                     "the scenario would begin with a collision", span)
            movers.append(Mover(name, cell, stay=model.stay, rule=model.rule, weight=model.weight,
                                target=model.target))
        cameras = frozenset(c for placed in st.cameras for item in placed.items for c in item.cells())
        st.grid = (n, 1)  # node i is cell (i, 0): the region checks work on this strip
        regions = self._regions(frozenset())
        self._check_refinement(regions, frozenset())
        sees = None
        if graph.sees:
            sees = tuple(frozenset(graph.sees.get(i, (set(), None))[0] | {i}) for i in range(n))
        world_graph = WorldGraph(
            names=names, coords=tuple(graph.coords[i] for i in range(n)), links=tuple(sorted(graph.links)),
            labels=tuple(graph.labels),
            steps=tuple((a, k, b) for (a, k), (b, _) in sorted(graph.steps.items())), sees=sees)
        return Scenario(
            width=n, height=1, obstacles=frozenset(),
            robot=Robot(start=start, heading=heading, goals=goals, name=robot_name,
                        movement=Movement.GRAPH, slip=st.robot_slip),
            movers=tuple(movers), view_range=st.view, view_shape=st.view_shape, fov=360,
            cameras=cameras, regions=regions, refinement=st.refinement, history_cap=st.cap, spec=st.spec,
            name=st.name, constants=tuple(st.constants.items()), graph=world_graph)
