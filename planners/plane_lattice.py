"""The plane-by-plane move model shared by ACO3D and the exact DP: two objectives.

Both planners walk a *lattice* of planes perpendicular to a main axis. Plane ``p`` holds
``n_lateral * n_levels`` states; state ``s = lateral * n_levels + level``. From a state an
agent moves to the next plane only, inside the seed's visual search area: a move ``m`` is
a pair ``(d_lateral, d_level)`` from :attr:`PlaneLattice.moves`. Every edge
``(p, s, m)`` has a feasibility flag and an additive cost, so the planes form a DAG.

Two objectives build one: :func:`book_lattice` (the textbook's chapter-24 experiment) and
:func:`march_lattice` (walking on the ground); each says its planes, moves and step cost.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from antmarch.planners.budget import MAX_EDGES, check_budget
from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit
from antmarch.planners.terrain import DEFAULT_CLIFF_SLOPE_DEG, Terrain, TerrainError, segment_hits_mask
from antmarch.planners.threats import (
    DEFAULT_TARGET_HEIGHT_M,
    Threat,
    exposure,
    exposure_kernel,
    threats_array,
)
from antmarch.planners.validation import is_number

__all__ = [
    "BOOK_LEVEL_HEIGHT_M",
    "MarchModel",
    "PlaneLattice",
    "book_lattice",
    "book_path_cost",
    "march_lattice",
    "march_path_cost",
    "path_cost",
]

BOOK_LEVEL_HEIGHT_M = 200.0  # altitude per level in the book's model


@dataclass(frozen=True)
class MarchModel:
    """Move and cost parameters of the ``march`` objective."""

    max_lateral: int = 2  # lateral positions an agent may move per plane (visual area, sideways)
    max_grade_deg: float = 30.0  # steepest step, degrees (visual area, vertically)
    cliff_slope_deg: float = DEFAULT_CLIFF_SLOPE_DEG  # cells steeper than this are cliffs, degrees
    climb_weight: float = 2.0  # metres of walking that one metre of ascent costs extra
    plane_spacing: float | None = None  # metres between planes; None = the terrain's cell size
    lateral_spacing: float | None = None  # metres between lateral positions; None = the cell size
    target_height: float = DEFAULT_TARGET_HEIGHT_M  # height of a marcher a sniper must see, metres

    def __post_init__(self) -> None:
        v = self.max_lateral
        if not (is_number(v) and int(v) == v and v >= 0):
            raise InputError(f"max_lateral: must be an integer >= 0, got {v!r}")
        if not (is_number(self.max_grade_deg) and 0.0 < self.max_grade_deg < 90.0):
            raise InputError(f"max_grade_deg: must be in (0, 90), got {self.max_grade_deg!r}")
        if not (is_number(self.cliff_slope_deg) and 0.0 < self.cliff_slope_deg <= 90.0):
            raise InputError(f"cliff_slope_deg: must be in (0, 90], got {self.cliff_slope_deg!r}")
        for name in ("climb_weight", "target_height"):
            v = getattr(self, name)
            if not (is_number(v) and v >= 0.0):
                raise InputError(f"{name}: must be finite and >= 0, got {v!r}")
        for name in ("plane_spacing", "lateral_spacing"):
            v = getattr(self, name)
            if v is not None and not (is_number(v) and v > 0.0):
                raise InputError(f"{name}: must be a positive number of metres or None, got {v!r}")


@dataclass(frozen=True, eq=False)
class PlaneLattice:
    """The DAG of planes: states, moves, edge feasibility and costs, plus the eq. 6 factors."""

    model: str  # "book" or "march"
    moves: np.ndarray  # (M, 2) int64: (d_lateral, d_level)
    n_lateral: int
    n_levels: int
    points: np.ndarray  # (P, N, 3) float64: output coordinates of every state
    succ: np.ndarray  # (P-1, N, M) int64: next state, or -1 where the edge is infeasible
    cost: np.ndarray  # (P-1, N, M) float64: edge cost (inf where infeasible)
    safety: np.ndarray  # (P, N) float64: eq. 8, share of feasible moves out of a state
    goal_distance: np.ndarray  # (P, N) float64: eq. 9 straight distance to the goal, lattice units
    hinder: np.ndarray  # (P, N) float64: Z of eq. 6, 1 / (1 + exposure)
    exposure: np.ndarray  # (P, N) float64: threat exposure per state (0 for book)
    reachable: np.ndarray  # (P, N) bool: the goal can still be reached from this state
    start: int  # state index in plane 0
    goal: int  # state index in plane P-1
    cost_unit: float  # one lattice step in cost units (1 for book, the plane spacing for march)
    has_threats: bool

    @property
    def n_planes(self) -> int:
        """P, the planes along the main axis (start plane and goal plane included)."""
        return self.points.shape[0]

    @property
    def n_states(self) -> int:
        """N, the states per plane (lateral positions x levels)."""
        return self.points.shape[1]

    def path_points(self, states: np.ndarray) -> np.ndarray:
        """(P, 3) coordinates of a state sequence, one state per plane."""
        return self.points[np.arange(self.n_planes), np.asarray(states)]

    def edge_cost_sum(self, states: np.ndarray) -> float:
        """The cost of a state sequence summed from the edge table (inf if an edge is missing)."""
        total = 0.0
        for p in range(self.n_planes - 1):
            hits = np.nonzero(self.succ[p, states[p]] == states[p + 1])[0]
            if hits.size == 0:
                return math.inf
            total += float(self.cost[p, states[p], hits[0]])
        return total


def _moves(max_lateral: int, max_level: int) -> np.ndarray:
    dl, dv = np.meshgrid(
        np.arange(-max_lateral, max_lateral + 1), np.arange(-max_level, max_level + 1), indexing="ij"
    )
    return np.stack([dl.ravel(), dv.ravel()], axis=1).astype(np.int64)


def _successors(n_planes: int, n_lateral: int, n_levels: int, moves: np.ndarray) -> np.ndarray:
    """(P-1, N, M) next-state indices ignoring feasibility, -1 off the lattice."""
    lat = np.arange(n_lateral)[:, None, None]
    lev = np.arange(n_levels)[None, :, None]
    nl = lat + moves[:, 0][None, None, :]
    nv = lev + moves[:, 1][None, None, :]
    ok = (nl >= 0) & (nl < n_lateral) & (nv >= 0) & (nv < n_levels)
    nxt = np.where(ok, nl * n_levels + nv, -1).reshape(n_lateral * n_levels, moves.shape[0])
    return np.broadcast_to(nxt, (n_planes - 1, *nxt.shape)).copy()


def _finish(
    model, moves, n_lateral, n_levels, points, node_ok, succ_raw, cost, goal_distance, expo, start, goal,
    cost_unit, has_threats,
) -> PlaneLattice:  # fmt: skip
    """Mask edges by node feasibility, then derive eq. 8 safety and goal reachability."""
    n_planes = points.shape[0]
    in_lattice = succ_raw >= 0
    nxt_ok = np.zeros_like(in_lattice)
    for p in range(n_planes - 1):
        nxt_ok[p] = np.where(in_lattice[p], node_ok[p + 1][np.maximum(succ_raw[p], 0)], False)
    feasible = in_lattice & node_ok[:-1, :, None] & nxt_ok & np.isfinite(cost)
    succ = np.where(feasible, succ_raw, -1)
    cost = np.where(feasible, cost, np.inf)
    # eq. 8: S = (Num - Unum) / Num over the moves that stay on the lattice.
    num = in_lattice.sum(axis=2)
    safety = np.ones(points.shape[:2])
    safety[:-1] = np.where(num > 0, feasible.sum(axis=2) / np.maximum(num, 1), 0.0)
    safety[:-1][~node_ok[:-1]] = 0.0
    reachable = np.zeros(points.shape[:2], dtype=bool)
    reachable[-1, goal] = True
    for p in range(n_planes - 2, -1, -1):
        nxt = succ[p]
        reachable[p] = ((nxt >= 0) & reachable[p + 1][np.maximum(nxt, 0)]).any(axis=1)
    if not reachable[0, start]:
        raise TerrainError("start, goal: no feasible path joins them under this move model")
    return PlaneLattice(
        model=model, moves=moves, n_lateral=n_lateral, n_levels=n_levels, points=points, succ=succ, cost=cost,
        safety=safety, goal_distance=goal_distance, hinder=1.0 / (1.0 + expo),
        exposure=expo, reachable=reachable, start=start, goal=goal, cost_unit=cost_unit, has_threats=has_threats,
    )  # fmt: skip


# ---------------------------------------------------------------------- book
def book_lattice(
    terrain: Terrain,
    start: tuple[int, int] = (10, 4),
    goal: tuple[int, int] = (8, 5),
    n_levels: int = 21,
    max_lateral: int = 2,
    max_level_step: int = 2,
) -> PlaneLattice:
    """The book's lattice: start (y, h) in column x = 1, goal (y, h) in column x = W (1-based).

    Planes are the terrain columns x = 1..W, lateral positions the rows y = 1..H, levels
    h = 1..n_levels at altitude 200*h m (1-based, as in the book; the arrays are 0-based,
    ``state = (y-1) * n_levels + (h-1)``). A point is feasible where the ground is lower,
    ``heights[y-1, x-1] < 200*h``. |dy| <= 2 and |dh| <= 2. Step cost
    ``sqrt(1 + dy^2 + dh^2) + h_j`` with h_j the level reached. The start and goal are
    fixed by the experiment and exempt from the feasibility test: the book's goal
    (y, h) = (8, 5) at x = 21 sits exactly on the ground (1000 m). Path points are
    (x, y, altitude m), x and y the 1-based grid indices.
    """
    nr, nc = terrain.shape
    for name, (y, h) in (("start", start), ("goal", goal)):
        if not (1 <= int(y) <= nr and 1 <= int(h) <= n_levels):
            raise TerrainError(f"{name}: (y, h) = ({y}, {h}) is off the lattice 1..{nr} x 1..{n_levels}")
    moves = _moves(max_lateral, max_level_step)
    n_states = nr * n_levels
    n_moves = (2 * int(max_lateral) + 1) * (2 * int(max_level_step) + 1)
    check_budget(
        float(nc) * n_states * n_moves,
        MAX_EDGES,
        f"n_levels: {n_levels} levels x {nr} rows x {nc} planes x {n_moves} moves",
        "lattice edges",
    )
    ys = np.repeat(np.arange(1, nr + 1), n_levels)
    hs = np.tile(np.arange(1, n_levels + 1), nr)
    points = np.empty((nc, n_states, 3))
    points[:, :, 0] = np.arange(1, nc + 1)[:, None]
    points[:, :, 1] = ys[None, :]
    points[:, :, 2] = BOOK_LEVEL_HEIGHT_M * hs[None, :]
    node_ok = terrain.heights.T[:, ys - 1] < BOOK_LEVEL_HEIGHT_M * hs[None, :]
    s0 = (int(start[0]) - 1) * n_levels + int(start[1]) - 1
    sg = (int(goal[0]) - 1) * n_levels + int(goal[1]) - 1
    node_ok[0] = False
    node_ok[0, s0] = True
    node_ok[-1] = False
    node_ok[-1, sg] = True
    succ_raw = _successors(nc, nr, n_levels, moves)
    step = np.sqrt(1.0 + moves[:, 0] ** 2 + moves[:, 1] ** 2).astype(np.float64)
    h_next = np.where(succ_raw >= 0, hs[np.maximum(succ_raw, 0)], 0)
    cost = step[None, None, :] + h_next
    gy, gh = int(goal[0]), int(goal[1])
    goal_distance = np.sqrt(
        (nc - points[:, :, 0]) ** 2
        + (gy - points[:, :, 1]) ** 2
        + (gh - points[:, :, 2] / BOOK_LEVEL_HEIGHT_M) ** 2
    )
    expo = np.zeros(points.shape[:2])
    return _finish(
        "book",
        moves,
        nr,
        n_levels,
        points,
        node_ok,
        succ_raw,
        cost,
        goal_distance,
        expo,
        s0,
        sg,
        1.0,
        False,
    )


def book_path_cost(path: np.ndarray) -> float:
    """The book's fitness recomputed from (x, y, altitude m) points: sum of sqrt(1+dy^2+dh^2) + h_j."""
    path = np.asarray(path, dtype=np.float64)
    dy = np.diff(path[:, 1])
    h = path[:, 2] / BOOK_LEVEL_HEIGHT_M
    total = 0.0
    for j in range(1, path.shape[0]):
        total += math.sqrt(1.0 + dy[j - 1] ** 2 + (h[j] - h[j - 1]) ** 2) + h[j]
    return total


# ---------------------------------------------------------------------- march
def march_lattice(
    terrain: Terrain,
    start: Sequence[float],
    goal: Sequence[float],
    threats: Sequence[Threat] = (),
    model: MarchModel = MarchModel(),
) -> PlaneLattice:
    """The march lattice between world points ``start`` and ``goal`` (metres).

    The main axis runs from the start to the goal (any two points on the map). Planes are
    spaced at most ``plane_spacing`` apart so that the goal is the last plane's centre
    point; lateral positions are ``lateral_spacing`` apart and cover the whole map.
    Heights are the bilinear ground. A step is feasible when both ends are on the map and
    off cliff cells, its straight ground track enters no cliff cell (exact supercover
    walk), its lateral move is at most ``max_lateral`` positions and its grade
    ``|dz| / horizontal`` is at most ``tan(max_grade_deg)``. Step cost, in metres::

        length_3d * (1 + (E_a + E_b) / 2) + climb_weight * max(dz, 0)

    with E the threat exposure at the two ends (:mod:`antmarch.planners.threats`). Path
    points are world (x, y, z) in metres.
    """
    sx, sy = (float(v) for v in start)
    gx, gy = (float(v) for v in goal)
    for name, (px, py) in (("start", (sx, sy)), ("goal", (gx, gy))):
        if not bool(terrain.contains(px, py)):
            raise TerrainError(f"{name}: ({px}, {py}) lies outside the terrain extent {terrain.extent}")
        if bool(terrain.cliff_at(px, py, model.cliff_slope_deg)):
            raise TerrainError(f"{name}: ({px}, {py}) lies on a cliff (slope > {model.cliff_slope_deg} deg)")
    length = math.hypot(gx - sx, gy - sy)
    if length <= 0.0:
        raise TerrainError(f"start, goal: must differ, both are ({sx}, {sy})")
    ds_max = model.plane_spacing or terrain.cell_size
    dl = model.lateral_spacing or terrain.cell_size
    n_planes = max(2, math.ceil(length / ds_max - 1e-9) + 1)
    ds = length / (n_planes - 1)
    ux, uy = (gx - sx) / length, (gy - sy) / length
    vx, vy = -uy, ux
    xmin, ymin, xmax, ymax = terrain.extent
    corners = np.array([[xmin, ymin], [xmin, ymax], [xmax, ymin], [xmax, ymax]])
    off = (corners[:, 0] - sx) * vx + (corners[:, 1] - sy) * vy
    lmin = math.floor(off.min() / dl + 1e-9)
    lmax = math.ceil(off.max() / dl - 1e-9)
    n_moves = 2 * int(model.max_lateral) + 1
    check_budget(
        float(n_planes) * float(lmax - lmin + 1) * n_moves,
        MAX_EDGES,
        f"plane_spacing, lateral_spacing: {ds_max:.4g} m x {dl:.4g} m over {length:.4g} m from start to goal "
        f"({n_planes} planes x {lmax - lmin + 1} positions x {n_moves} moves)",
        "lattice edges",
    )
    lats = np.arange(lmin, lmax + 1) * dl
    along = np.arange(n_planes) * ds
    px = sx + along[:, None] * ux + lats[None, :] * vx
    py = sy + along[:, None] * uy + lats[None, :] * vy
    n_lat = lats.size
    on_map = terrain.contains(px, py)
    points = np.zeros((n_planes, n_lat, 3))
    points[:, :, 0] = px
    points[:, :, 1] = py
    flat_x, flat_y = px[on_map], py[on_map]
    points[:, :, 2][on_map] = terrain.height_at(flat_x, flat_y)
    cliff = terrain.cliff_mask(model.cliff_slope_deg)
    node_ok = on_map.copy()
    node_ok[on_map] &= ~terrain.cliff_at(flat_x, flat_y, model.cliff_slope_deg)
    s0 = -lmin
    node_ok[0] = False
    node_ok[0, s0] = True
    node_ok[-1] = False
    node_ok[-1, s0] = True
    expo = np.zeros((n_planes, n_lat))
    if threats:
        arr = threats_array(terrain, threats)
        expo[on_map] = exposure_kernel(
            terrain.heights, terrain.cell_size, *terrain.origin, arr, flat_x, flat_y, model.target_height,
            0.5 * terrain.cell_size,
        )  # fmt: skip
    moves = _moves(int(model.max_lateral), 0)
    succ_raw = _successors(n_planes, n_lat, 1, moves)
    cost = _march_edges(
        points, node_ok, expo, succ_raw, cliff, terrain.cell_size, terrain.origin[0], terrain.origin[1],
        math.tan(math.radians(model.max_grade_deg)), float(model.climb_weight),
    )  # fmt: skip
    goal_distance = np.hypot(gx - px, gy - py) / ds
    return _finish(
        "march", moves, n_lat, 1, points, node_ok, succ_raw, cost, goal_distance, expo, s0, s0, ds,
        bool(threats),
    )  # fmt: skip


@njit(cache=True)
def _march_edges(points, node_ok, expo, succ, cliff, cell, x0, y0, tan_grade, climb_weight):
    """Edge costs (m) of the march; inf where the grade or a cliff forbids the step."""
    n_p, n_s, n_m = succ.shape
    cost = np.full((n_p, n_s, n_m), np.inf)
    for p in range(n_p):
        for s in range(n_s):
            if not node_ok[p, s]:
                continue
            ax = points[p, s, 0]
            ay = points[p, s, 1]
            az = points[p, s, 2]
            for m in range(n_m):
                n = succ[p, s, m]
                if n < 0 or not node_ok[p + 1, n]:
                    continue
                bx = points[p + 1, n, 0]
                by = points[p + 1, n, 1]
                dz = points[p + 1, n, 2] - az
                horiz = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2)
                if abs(dz) > tan_grade * horiz:
                    continue
                if segment_hits_mask(cliff, cell, x0, y0, ax, ay, bx, by):
                    continue
                length = math.sqrt(horiz * horiz + dz * dz)
                cost[p, s, m] = length * (1.0 + 0.5 * (expo[p, s] + expo[p + 1, n])) + climb_weight * max(
                    dz, 0.0
                )
    return cost


def march_path_cost(
    terrain: Terrain, path: np.ndarray, threats: Sequence[Threat] = (), model: MarchModel = MarchModel()
) -> float:
    """The march cost recomputed from world (x, y, z) points, with exposure by fresh line-of-sight tests."""
    path = np.asarray(path, dtype=np.float64)
    e = exposure(terrain, threats, path[:, 0], path[:, 1], model.target_height)
    total = 0.0
    for j in range(1, path.shape[0]):
        d = path[j] - path[j - 1]
        length = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
        total += length * (1.0 + 0.5 * (e[j - 1] + e[j])) + model.climb_weight * max(d[2], 0.0)
    return total


def path_cost(
    lattice: PlaneLattice,
    path: np.ndarray,
    terrain: Terrain | None = None,
    threats: Sequence[Threat] = (),
    model: MarchModel = MarchModel(),
) -> float:
    """The objective of ``lattice.model`` recomputed from path points alone."""
    if lattice.model == "book":
        return book_path_cost(path)
    if terrain is None:
        raise InputError("terrain: required to recompute a march cost")
    return march_path_cost(terrain, path, threats, model)
