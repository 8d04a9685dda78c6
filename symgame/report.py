"""Human-readable reports: the scenario summary of `symgame check` and the table of `solve`.

Pure formatting of `symgame.results.SolveResult` and of a world summary; no computation.
Every model value is printed with its certified interval (docs/certified.md).
"""

from __future__ import annotations

import math
from typing import Any

from symgame.model import Mover, Scenario
from symgame.results import ModelResult, SolveResult


def scenario_summary(scenario: Scenario, visible_pairs: int) -> dict[str, Any]:
    """Return the facts `symgame check` prints about a checked scenario.

    A graph world (docs/semantics.md section 10.4) adds ``graph`` (its node, edge and label
    counts and how visibility is given) and names its nodes in ``robot`` and ``movers``.
    """
    out = {
        "name": scenario.name,
        "grid": {"width": scenario.width, "height": scenario.height},
        "free_cells": scenario.free_cell_count,
        "obstacle_cells": len(scenario.obstacles),
        "robot": {"start": list(scenario.robot.start), "heading": scenario.robot.heading.name,
                  "movement": scenario.robot.movement.value, "slip": str(scenario.robot.slip)},
        "movers": [{"name": m.name, "start": list(m.start), "model": mover_model(m)} for m in scenario.movers],
        "goal_cells": len(scenario.robot.goals),
        "view_range": scenario.view_range,
        "view_shape": scenario.view_shape.value,
        "fov": scenario.fov,
        "cameras": len(scenario.cameras),
        "regions": [{"name": r.name, "cells": len(r.cells)} for r in scenario.regions],
        "refinement": scenario.refinement.value if scenario.refinement else None,
        "specification": _spec_text(scenario),
        "visible_pairs": visible_pairs,
        "constants": dict(scenario.constants),
    }
    g = scenario.graph
    if g is not None:
        out["graph"] = {"nodes": g.n_nodes, "mover_edges": len(g.links), "robot_edges": len(g.steps),
                        "labels": list(g.labels), "visibility": "range" if g.sees is None else "explicit"}
        out["robot"]["node"] = g.name_of(scenario.robot.start)
        for m, row in zip(scenario.movers, out["movers"]):
            row["node"] = g.name_of(m.start)
    return out


def mover_model(mover: Mover) -> dict[str, Any]:
    """Return a mover's movement model (docs/semantics.md section 10.1) for the summary.

    ``stay`` and ``weight`` are exact fractions as text, ``rule`` is ``chase``, ``avoid``,
    ``toward`` or null, ``target`` the toward cell or null, and ``text`` the model as the
    language writes it (``uniform`` for the default).
    """
    parts = [f"stay {mover.stay}"] if mover.stay != 0 else []
    if mover.rule is not None:
        target = f" ({mover.target[0]}, {mover.target[1]})" if mover.target is not None else ""
        parts.append(f"{mover.rule.value}{target} {mover.weight}")
    return {"stay": str(mover.stay), "rule": mover.rule.value if mover.rule else None, "weight": str(mover.weight),
            "target": list(mover.target) if mover.target is not None else None,
            "text": " ".join(parts) if parts else "uniform"}


def _mover_text(m: dict[str, Any]) -> str:
    model = m.get("model", {}).get("text", "uniform")
    return f"{m['name']} at ({m['start'][0]}, {m['start'][1]})" + ("" if model == "uniform" else f" {model}")


def _spec_text(scenario: Scenario) -> str:
    s = scenario.spec
    bound = "Pmax=?" if s.threshold is None else f"P {s.comparison.value} {s.threshold:g}"
    return f"{bound} [ !collision U goal ]"


def format_summary(summary: dict[str, Any]) -> str:
    """Return the summary of `scenario_summary` as aligned text lines."""
    g = summary["grid"]
    movers = ", ".join(_mover_text(m) for m in summary["movers"])
    regions = ", ".join(f"{r['name']} ({r['cells']} cells)" for r in summary["regions"]) or "none"
    consts = ", ".join(f"{k}={v}" for k, v in summary["constants"].items()) or "none"
    r = summary["robot"]
    rows = [
        ("scenario", summary["name"] or "(unnamed)"),
        ("constants", consts),
        ("grid", f"{g['width']} x {g['height']} ({summary['free_cells']} free cells, {summary['obstacle_cells']} obstacle cells)"),
        ("robot", f"R at ({r['start'][0]}, {r['start'][1]}) facing {r['heading']}"
                  + ("" if r.get("movement", "heading") == "heading" else f", moves {r['movement']}")
                  + ("" if r.get("slip", "0") == "0" else f", slip {r['slip']}")),
        ("movers", movers),
        ("goal cells", str(summary["goal_cells"])),
        ("view range", str(summary["view_range"])
         + ("" if summary.get("view_shape", "square") == "square" else f" {summary['view_shape']}")
         + ("" if summary.get("fov", 360) == 360 else f", field of view {summary['fov']} degrees")),
        ("cameras", str(summary["cameras"])),
        ("regions", regions),
        ("refinement", summary["refinement"] or "(default)"),
        ("specification", summary["specification"]),
        ("visible pairs", f"{summary['visible_pairs']} "
         + ("(robot cell, mover cell)" if summary.get("fov", 360) == 360 else "(robot pose, mover cell)")),
    ]
    graph = summary.get("graph")
    if graph is not None:  # a graph world names its nodes (docs/semantics.md section 10.4)
        labels = ", ".join(graph["labels"])
        view = ("explicit 'sees' lists" if graph["visibility"] == "explicit"
                else f"range {summary['view_range']} {summary.get('view_shape', 'square')} on coordinates, no occlusion")
        rows[2] = ("graph", f"{graph['nodes']} nodes, {graph['mover_edges']} mover edges, "
                            f"{graph['robot_edges']} robot edges (labels {labels})")
        rows[3] = ("robot", f"R at {r['node']}" + ("" if r.get("slip", "0") == "0" else f", slip {r['slip']}"))
        rows[4] = ("movers", ", ".join(f"{m['name']} at {m['node']}" for m in summary["movers"]))
        rows[6] = ("visibility", view)
        rows[-1] = ("visible pairs", f"{summary['visible_pairs']} (robot node, mover node)")
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)


def _num(x: int | None) -> str:
    return "-" if x is None else f"{x:,}"


def interval_text(m: ModelResult) -> str:
    """Return ``value [lower, upper]`` (``upper`` ``?`` where the engine has no upper bound).

    The bounds are rounded outwards at 7 decimals, so the printed interval still contains
    the true value; ``value`` is the guaranteed side (`ModelResult`).
    """
    lower = m.value if m.lower is None else m.lower
    down = math.floor(lower * 1e7) / 1e7
    up = "?" if m.upper is None else f"{math.ceil(m.upper * 1e7) / 1e7:.7f}"
    return f"{m.value:.6f} [{down:.7f}, {up}]"


def format_result(result: SolveResult, spec_holds: bool | None = None, threshold_text: str = "") -> str:
    """Return the table of `symgame solve`: one row per model, then checks and timings."""
    header = ("model", "states", "choices", "transitions", "value [lower, upper]", "build s", "solve s")
    rows: list[tuple[str, ...]] = []

    def add(name: str, m: ModelResult | None) -> None:
        if m is None:
            rows.append((name, "-", "-", "-", "not computed", "-", "-"))
            return
        rows.append((name, _num(m.states), _num(m.choices), _num(m.transitions), interval_text(m),
                     f"{m.build_seconds:.2f}", f"{m.solve_seconds:.2f}"))

    add("game", result.game)
    add("lifted", result.lifted)
    add("mdp", result.mdp)
    add("naive", result.naive)
    widths = [max(len(r[i]) for r in rows + [header]) for i in range(len(header))]

    def line(r: tuple[str, ...]) -> str:
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))

    out = [f"engine: {result.engine}" + (f" ({result.engine_reason})" if result.engine_reason else ""),
           f"refinement: {result.refinement.value}", "", line(header), line(tuple("-" * w for w in widths))]
    out += [line(r) for r in rows]
    if result.game is not None:
        d = result.game.details
        out.append("")
        line_ = (f"game: {d.get('player1_states', 0):,} Player-1 states, {d.get('player2_states', 0):,} Player-2 "
                 f"states (counted as in the paper's definition")
        if "stored_choices" in d:
            line_ += (f"; solved after merging equal Player-2 choices: {d['stored_choices']:,} choices, "
                      f"{d['stored_transitions']:,} transitions")
        if "bdd_nodes" in d:
            line_ += f"; BDD nodes {d['bdd_nodes']:,}, ADD nodes {d.get('add_nodes', 0):,}"
        out.append(line_ + ")")
    if result.stopping_rule:
        out.append(f"stopping rule: {result.stopping_rule}")
    for c in result.checks:
        out.append(f"check: {c}")
    if spec_holds is not None and result.game is not None:
        verdict = "guaranteed" if spec_holds else "not guaranteed by the game"
        out.append(f"specification {threshold_text}: {verdict} (game value {result.game.value:.6f})")
    total = sum(result.times.values())
    out.append("times: " + ", ".join(f"{k} {v:.2f}s" for k, v in result.times.items()) + f"; total {total:.2f}s")
    return "\n".join(out)
