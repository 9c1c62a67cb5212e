"""The MAKLINK network graph: free links, the convex cells they cut, and Dijkstra over it.

Nodes are numbered as in the textbook: 0 is the start S, node k (1..m) is the midpoint
v_k of free link k-1, and m+1 is the goal T. Two midpoints are joined when their links
bound the same cell; S and T are joined to the links of the cell that holds them. The
cells come from polygonising the walls and the links (shapely), once, at build time.

With ``clearance > 0`` the links are built on the grown obstacles, so every point of a
link keeps the clearance. Links given by the scene are used as they are; with a
clearance they are cut to their part in the free space, and each leg is checked.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from antmarch.planners.budget import MAX_CORRIDORS, check_budget
from antmarch.planners.geometry import FreeSpace, check_point, free_space, segments_free
from antmarch.planners.ksp import dijkstra_sparse, k_shortest_paths
from antmarch.planners.maklink_build import auto_links
from antmarch.planners.result import PlanError

__all__ = ["MaklinkGraph", "build_maklink"]


@dataclass(frozen=True, eq=False)
class MaklinkGraph:
    """A MAKLINK network graph over a free space."""

    free: FreeSpace  # where paths may go (with the clearance)
    links: np.ndarray  # (m, 2, 2) usable part of each free link, scene units
    given: bool  # True when the links came with the scene
    nodes: np.ndarray  # (m + 2, 2): S, the link midpoints v1..vm, T
    adjacency: np.ndarray  # (m + 2, m + 2) bool, symmetric
    trusted: np.ndarray  # (m + 2, m + 2) bool: the pair shares a convex cell of ``free``
    cells: tuple  # shapely Polygons, the cells cut by the links
    cell_links: tuple[tuple[int, ...], ...]  # 0-based links on each cell's boundary
    start_cells: tuple[int, ...]  # cells that hold S
    goal_cells: tuple[int, ...]  # cells that hold T
    # flat indices (row * (m + 2) + col) of the True entries of ``adjacency``, ascending, when
    # the builder knows them (it saves a scan of the whole matrix); None: scanned on first use
    joined: np.ndarray | None = None

    @property
    def n_links(self) -> int:
        """Number of free links m."""
        return len(self.links)

    @property
    def start(self) -> np.ndarray:
        """S, node 0."""
        return self.nodes[0]

    @property
    def goal(self) -> np.ndarray:
        """T, node m + 1."""
        return self.nodes[-1]

    def edges(self) -> list[tuple[int, int]]:
        """The undirected edges (i < j)."""
        ii, jj = np.nonzero(np.triu(self.adjacency, 1))
        return list(zip(ii.tolist(), jj.tolist()))

    @cached_property
    def csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The edges as (indptr, indices, weights), the weights the Euclidean lengths."""
        if self.joined is None:
            rows, cols = np.nonzero(self.adjacency)
        else:
            rows, cols = np.divmod(self.joined, len(self.nodes))
        indptr = np.zeros(len(self.nodes) + 1, dtype=np.int64)
        np.add.at(indptr, rows + 1, 1)
        wts = np.hypot(*(self.nodes[rows] - self.nodes[cols]).T)
        return np.cumsum(indptr), cols.astype(np.int64), wts

    @cached_property
    def _dijkstra_path(self) -> tuple[int, ...]:
        _, path = dijkstra_sparse(self.csr, 0, len(self.nodes) - 1)
        return tuple(path)

    def dijkstra(self) -> list[int]:
        """Shortest node sequence from S (0) to T (m + 1) over the midpoint graph."""
        if not self._dijkstra_path:
            raise PlanError("goal: not reachable from start through the MAKLINK graph")
        return list(self._dijkstra_path)

    def link_sequences(self, k: int) -> list[tuple[int, ...]]:
        """The ``k`` shortest simple node paths S..T (Yen), as 0-based link sequences, Dijkstra's first."""
        check_budget(k, MAX_CORRIDORS, "n_corridors, corridor_pool:", "link sequences", verb="ask for")
        paths = k_shortest_paths(self.csr, 0, len(self.nodes) - 1, k)
        if not paths:
            raise PlanError("goal: not reachable from start through the MAKLINK graph")
        return [tuple(i - 1 for i in p[1:-1]) for _, p in paths]


def _check_links(links, n_hint: str = "links") -> np.ndarray:
    arr = np.asarray(links, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[1:] != (2, 2):
        raise PlanError(f"{n_hint}: expected an (m, 2, 2) array of segments, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise PlanError(f"{n_hint}: coordinates must be finite")
    return arr


def build_maklink(
    polygons,
    bounds,
    start,
    goal,
    *,
    links=None,
    clearance: float = 0.0,
    free: FreeSpace | None = None,
) -> MaklinkGraph:
    """Build the MAKLINK graph; links are built automatically when ``links`` is None.

    ``free`` may pass a free space already built for the same arguments.
    """
    start = check_point(start, "start")
    goal = check_point(goal, "goal")
    if free is None:
        free = free_space(polygons, bounds, clearance, keep=(start, goal))
    for name, p in (("start", start), ("goal", goal)):
        if not free.contains(p):
            raise PlanError(f"{name}: {p.tolist()} is not in the free space (clearance={free.clearance})")
    if links is None:
        raw, cell_free, given = auto_links(free), free, False
    else:
        raw, given = _check_links(links), True
        cell_free = free if free.clearance == 0 else free_space(polygons, bounds, 0.0)
        ok = segments_free(raw[:, 0], raw[:, 1], cell_free.ring_xy, cell_free.ring_off, cell_free.eps)
        for k in np.flatnonzero(~ok):
            raise PlanError(f"links[{k}]: {raw[k].tolist()} crosses an obstacle")
    usable = raw.copy() if cell_free is free else _clip_links(raw, free)
    cells, convex = _cells(cell_free, raw)
    eps_cell = 100.0 * free.eps  # a cell holds a point this close to it (1e-7 of the scale)
    tree = shapely.STRtree(cells)
    link_i, cell_i = _links_by_cell(tree, raw, len(cells), eps_cell)
    by_cell: list[list[int]] = [[] for _ in cells]
    for k, c in zip(link_i.tolist(), cell_i.tolist()):
        by_cell[c].append(k)
    start_cells = tuple(sorted(tree.query(Point(start), predicate="dwithin", distance=eps_cell).tolist()))
    goal_cells = tuple(sorted(tree.query(Point(goal), predicate="dwithin", distance=eps_cell).tolist()))
    nodes = np.vstack([start[None], 0.5 * (usable[:, 0] + usable[:, 1]), goal[None]])
    usable_ok = np.hypot(*(usable[:, 1] - usable[:, 0]).T) > 0 if len(raw) else np.zeros(0, dtype=bool)
    cell_trusted = np.asarray(convex, dtype=bool) & (cell_free is free)
    adjacency, trusted, joined = _join_cells(
        link_i, cell_i, usable_ok, start_cells, goal_cells, cell_trusted, nodes, free
    )
    return MaklinkGraph(
        free=free,
        links=usable,
        given=given,
        nodes=nodes,
        adjacency=adjacency,
        trusted=trusted,
        cells=tuple(cells),
        cell_links=tuple(tuple(ks) for ks in by_cell),
        start_cells=start_cells,
        goal_cells=goal_cells,
        joined=joined,
    )


def _links_by_cell(tree, raw: np.ndarray, n_cells: int, eps_cell: float) -> tuple[np.ndarray, np.ndarray]:
    """(link, cell) pairs, sorted: the cells each link's midpoint touches (a link bounds two cells)."""
    if not (len(raw) and n_cells):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    mid_pts = shapely.points(0.5 * (raw[:, 0] + raw[:, 1]))
    link_i, cell_i = tree.query(mid_pts, predicate="dwithin", distance=eps_cell)
    order = np.lexsort((cell_i, link_i))
    return link_i[order].astype(np.int64), cell_i[order].astype(np.int64)


def _join_cells(link_i, cell_i, usable_ok, start_cells, goal_cells, cell_trusted, nodes, free):
    """Adjacency, trust and the joined pairs (flat, ascending) of the nodes: every ordered pair of one cell's
    nodes, legs tested unless trusted.

    A pair in a convex cell of the free space needs no test; the others are tested with
    ``segments_free``, and a pair stays joined only when both ways passed.
    """
    n = len(nodes)
    keep = usable_ok[link_i] if len(link_i) else np.zeros(0, dtype=bool)
    cell = np.concatenate(
        [cell_i[keep], np.array(start_cells, dtype=np.int64), np.array(goal_cells, dtype=np.int64)]
    )
    node = np.concatenate(
        [link_i[keep] + 1, np.zeros(len(start_cells), np.int64), np.full(len(goal_cells), n - 1)]
    )
    order = np.argsort(cell, kind="stable")
    cell, node = cell[order], node[order]
    first = np.searchsorted(cell, cell, side="left")  # each member's group start
    size = np.searchsorted(cell, cell, side="right") - first
    a = np.repeat(node, size)
    step = np.arange(len(a)) - np.repeat(np.cumsum(size) - size, size)
    b = node[np.repeat(first, size) + step]
    pair_cell = np.repeat(cell, size)
    ii, jj = a[a != b], b[a != b]
    tt = cell_trusted[pair_cell[a != b]] if len(ii) else np.zeros(0, dtype=bool)
    adjacency = np.zeros((n, n), dtype=bool)
    trusted = np.zeros((n, n), dtype=bool)
    adjacency[ii, jj] = True
    trusted[ii[tt], jj[tt]] = True
    # legs not known to lie in one convex cell of the free space are checked
    check = adjacency[ii, jj] & ~trusted[ii, jj]
    ci, cj = ii[check], jj[check]
    if len(ci):
        ok = segments_free(nodes[ci], nodes[cj], free.ring_xy, free.ring_off, free.eps)
        adjacency[ci[~ok], cj[~ok]] = False
    # symmetric: a pair stays joined only when both ways passed
    both = adjacency[ii, jj] & adjacency[jj, ii]
    adjacency[ii, jj] = both
    trusted[ii, jj] &= both
    return adjacency, trusted, np.unique(ii[both] * n + jj[both])


def _clip_links(raw: np.ndarray, free: FreeSpace) -> np.ndarray:
    """The longest part of each link inside the free space (zero length when none)."""
    out = raw.copy()
    for k, (p, q) in enumerate(raw):
        piece = LineString([p, q]).intersection(free.region)
        parts = [g for g in getattr(piece, "geoms", [piece]) if isinstance(g, LineString) and not g.is_empty]
        if not parts:
            out[k] = [p, p]
            continue
        best = max(parts, key=lambda g: g.length)
        a, b = np.asarray(best.coords)[[0, -1]]
        if np.dot(b - a, q - p) < 0:
            a, b = b, a
        out[k] = [a, b]
    return out


def _cells(free: FreeSpace, links: np.ndarray) -> tuple[list, list[bool]]:
    """Polygonise walls + links into cells; return the cells and whether each is convex."""
    off = free.ring_off
    nxt = np.arange(len(free.ring_xy)) + 1
    nxt[off[1:] - 1] = off[:-1]  # each ring's last vertex joins its first
    walls = shapely.linestrings(np.stack([free.ring_xy, free.ring_xy[nxt]], axis=1))
    lines = np.concatenate([walls, shapely.linestrings(links)]) if len(links) else walls
    noded = shapely.union_all(lines)
    faces = np.array(shapely.get_parts(shapely.polygonize(list(shapely.get_parts(noded)))), dtype=object)
    if len(faces) == 0:
        return [], []
    # the walls are among the lines, so each face lies wholly in the free region or wholly out of it
    region = free.region
    shapely.prepare(region)
    area = shapely.area(faces)
    inside = (area > 0) & shapely.covers(region, shapely.point_on_surface(faces))
    faces = faces[inside]
    hull = shapely.area(shapely.convex_hull(faces))
    cells = list(faces)
    convex = [bool(h <= a * (1 + 1e-9) + 1e-12) for h, a in zip(hull, area[inside])]
    return cells, convex
