"""Compact PRISM expressions for sets of grid cells (the lookups of the exported models).

Every exported model needs predicates such as "R's cell is a goal", "the cell ahead of R is
free" (docs/semantics.md section 2) or "mover j's cell is visible from R's cell" (section 4).
Written one cell at a time these grow with the grid; here a cell set becomes a disjunction
of rectangles: each row's cells become maximal ``x`` ranges, and consecutive rows with the
same ranges share one ``y`` range. Cells whose membership does not matter (*don't care*:
obstacles, where no agent ever stands) may be covered or not, whichever is shorter, and
bounds at the grid's border are left out. Both orientations (rows, columns) are tried and
the shorter text is kept.

The expressions are exact: a cell that matters is covered iff it is in the set.
"""

from __future__ import annotations

import numpy as np


def _range(var: str, lo: int, hi: int, size: int, origin: int) -> str:
    """Return ``lo <= var <= hi`` (shifted by ``origin``), leaving out bounds at the border."""
    lo, hi = lo + origin, hi + origin
    if lo == hi:
        return f"{var}={lo}"
    parts = []
    if lo > 0:
        parts.append(f"{var}>={lo}")
    if hi < size - 1:
        parts.append(f"{var}<={hi}")
    return "&".join(parts)


def _rows_expr(want: np.ndarray, care: np.ndarray, xv: str, yv: str,
               x0: int, y0: int, width: int, height: int) -> str:
    """Return the disjunction of rectangles grouped by rows (see the module docstring)."""
    allowed = ~(care & ~want)
    n_rows = want.shape[0]
    # maximal runs of allowed cells, all rows at once (row-major, so starts and ends pair up)
    pad = np.zeros((n_rows, 1), dtype=np.int8)
    steps = np.diff(np.concatenate([pad, allowed.astype(np.int8), pad], axis=1), axis=1)
    run_row, run_start = np.nonzero(steps == 1)
    run_end = np.nonzero(steps == -1)[1] - 1
    wanted = np.concatenate([np.zeros((n_rows, 1), dtype=np.int64), np.cumsum(want, axis=1)], axis=1)
    keep = wanted[run_row, run_end + 1] - wanted[run_row, run_start] > 0
    runs: list[list[tuple[int, int]] | None] = [[] if c else None for c in care.any(axis=1)]
    for r, a, b in zip(run_row[keep].tolist(), run_start[keep].tolist(), run_end[keep].tolist()):
        runs[r].append((a, b))  # a row where nothing matters (None) has no wanted cell either
    patterns: list[tuple | None] = [tuple(rr) if rr is not None else None for rr in runs]
    # rows where nothing matters take the pattern of the row above (the first one below, at the top)
    last = next((p for p in patterns if p is not None), None)
    if last is None:
        return "false"
    for r, p in enumerate(patterns):
        if p is None:
            patterns[r] = last
        else:
            last = p
    terms: list[str] = []
    r = 0
    while r < len(patterns):
        s = r
        while r + 1 < len(patterns) and patterns[r + 1] == patterns[s]:
            r += 1
        # bounds at the grid's border vanish in `_range`; a box edge inside the grid stays
        xcond = _disjoin([_range(xv, a, b, width, x0) for a, b in patterns[s]])
        if patterns[s]:
            terms.append(_conjoin([_range(yv, s, r, height, y0), xcond]))
        r += 1
    return _disjoin(terms)


def _conjoin(parts: list[str]) -> str:
    """Return the conjunction of non-empty ``parts`` ("true" if none)."""
    parts = [p for p in parts if p and p != "true"]
    if any(p == "false" for p in parts):
        return "false"
    if not parts:
        return "true"
    if len(parts) == 1:
        return parts[0]
    return "&".join(f"({p})" if _top_level_or(p) else p for p in parts)


def _disjoin(parts: list[str]) -> str:
    """Return the disjunction of ``parts`` ("false" if none); ``&`` binds tighter than ``|``."""
    parts = [p for p in parts if p != "false"]
    if any(p in ("", "true") for p in parts):
        return "true"
    if not parts:
        return "false"
    return "|".join(parts)


def _top_level_or(p: str) -> bool:
    """Return whether ``p`` has a ``|`` outside parentheses (it needs them inside ``&``)."""
    depth = 0
    for ch in p:
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif ch == "|" and depth == 0:
            return True
    return False


def _parenthesised(p: str) -> bool:
    """Return whether ``p`` is one parenthesised group ``( ... )``."""
    if not (p.startswith("(") and p.endswith(")")):
        return False
    depth = 0
    for i, ch in enumerate(p):
        depth += ch == "("
        depth -= ch == ")"
        if depth == 0 and i < len(p) - 1:
            return False
    return True


def conjoin(*parts: str) -> str:
    """Return the conjunction of PRISM expressions, parenthesising disjunctions."""
    return _conjoin(list(parts))


def disjoin(*parts: str) -> str:
    """Return the disjunction of PRISM expressions."""
    return _disjoin(list(parts))


def negate(p: str) -> str:
    """Return the negation of a PRISM expression."""
    if p == "true":
        return "false"
    if p == "false":
        return "true"
    return f"!{p}" if _parenthesised(p) or p.isidentifier() else f"!({p})"


def cells_expr(want: np.ndarray, care: np.ndarray, xv: str, yv: str, *,
               origin: tuple[int, int] = (0, 0), grid: tuple[int, int] | None = None) -> str:
    """Return a PRISM expression over ``xv``, ``yv`` true exactly on the wanted cells.

    ``want`` and ``care`` are bool arrays indexed ``[y, x]`` over a box of the grid whose
    top-left cell is ``origin`` (the whole grid by default; ``grid = (width, height)``).
    Cells outside the box count as not wanted. Where ``care`` is false the value is free.
    """
    want = np.asarray(want, dtype=bool)
    care = np.asarray(care, dtype=bool) | want
    x0, y0 = origin
    width, height = grid if grid is not None else (want.shape[1], want.shape[0])
    if not want.any():
        return "false"
    by_rows = _rows_expr(want, care, xv, yv, x0, y0, width, height)
    by_cols = _rows_expr(want.T, care.T, yv, xv, y0, x0, height, width)
    return by_rows if len(by_rows) <= len(by_cols) else by_cols


def free_cells_expr(grid, cells: np.ndarray, care: np.ndarray) -> str:
    """Return an expression over ``x``, ``y`` true on the free cells ``cells`` (indices into
    ``grid.free_cells``); ``care`` is the ``[y, x]`` mask of the cells that matter, and only
    the box around ``cells`` is examined (cells outside it are not wanted)."""
    if cells.size == 0:
        return "false"
    xy = grid.free_cells[cells]
    (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
    want = np.zeros((y1 - y0 + 1, x1 - x0 + 1), dtype=bool)
    want[xy[:, 1] - y0, xy[:, 0] - x0] = True
    return cells_expr(want, care[y0:y1 + 1, x0:x1 + 1], "x", "y", origin=(int(x0), int(y0)),
                      grid=(grid.width, grid.height))


def lookup_tree(table: dict[tuple[int, ...], str], names: tuple[str, ...]) -> str:
    """Return a nested ``c ? a : b`` over the variables ``names`` that yields ``table[key]``.

    ``table`` maps value tuples of ``names`` to PRISM expressions; tuples that are absent
    are don't-care. Each level tests one variable with ``v<=b`` thresholds in increasing
    order and merges neighbouring values with equal sub-trees, so an evaluator that takes
    one branch of a conditional does work proportional to the depth, not to the table.
    """
    if not table:
        raise ValueError("lookup_tree needs at least one entry")

    def build(level: int, sub: dict[tuple[int, ...], str]) -> str:
        if level == len(names):
            return sub[()]
        groups: dict[int, dict[tuple[int, ...], str]] = {}
        for key, leaf in sub.items():
            groups.setdefault(key[0], {})[key[1:]] = leaf
        segments: list[tuple[int, str]] = []  # (largest value of the segment, sub-tree)
        for v in sorted(groups):
            tree = build(level + 1, groups[v])
            if segments and segments[-1][1] == tree:
                segments[-1] = (v, tree)  # absent values in between are don't-care
            else:
                segments.append((v, tree))
        out = parenthesise(segments[-1][1])
        for v, tree in reversed(segments[:-1]):
            out = f"({names[level]}<={v} ? {parenthesise(tree)} : {out})"
        return out

    return build(0, table)


def parenthesise(p: str) -> str:
    """Return ``p`` in parentheses unless it is a name, a number or one group already."""
    if p.isidentifier() or p.lstrip("-").isdigit() or _parenthesised(p):
        return p
    return f"({p})"
