"""Ant colonies over MAKLINK division points: the textbook's basic ACO, Yan's improved ACO, and ours.

All three pick one division point on each link of a corridor (a link sequence from S to
T), with pheromone on the points, and share the seed's two pheromone rules:

* eq. 2, local update: a point an ant takes moves toward ``tau0``:
  tau = (1 - rho) tau + rho tau0;
* eq. 3, global update: after each iteration the points of the best ant get
  tau = (1 - rho) tau + rho / L*.

**Basic** (``BasicACOParams``, method ``aco_basic``): the textbook (chapter 23 of the
MATLAB case book the seed used): 10 ants, 500 iterations, points at h = j/10 on the
Dijkstra corridor, heuristic ((1.1 - |h - 0.5|) / 1.1)^2, the pseudo-random proportional
rule with q0 = 0.8, eq. 3 on the iteration's best ant.

**Improved** (``ImprovedACOParams``, method ``aco_improved``): Yan's improved colony as
the seed writes it (its "Step 4" and "Step 5"):

* the link sequence is Dijkstra's ("the Dijkstra path point of S, P1, P2, Pd and T");
* eq. 1: each link is divided from its first end point into an even number of segments
  of about ``zeta``;
* the transition: "the ant chooses its path from li to li+1 by Pij, and using the roulette
  method to select a point", Pij from pheromone and a heuristic; in the improved colony
  the heuristic is the direction rule: "we choice the nearest point leaving that point of
  intersection O", O the crossing of line ST with the link, among the points "passable"
  from the ant's point. So p_j ~ tau_j * eta_j with eta_j = (1 / (1 + d(q_j, O) / zeta))
  ^ eta_power, zero where the leg from the ant's point is blocked;
* eq. 2 on every point an ant takes, eq. 3 on the shortest path of each iteration ("when
  all ants have travelled ... choose the shortest path from all the paths").

Where the seed is silent, we chose (each a parameter):

* ``zeta`` = 3 m (the seed gives no segment length); end points are division points
  (eq. 1 divides "from the start point of every line", so both ends are points);
* eta = 1 / (1 + d(q_j, O) / zeta): the seed ranks points by their distance to O but
  gives no formula; the 1 keeps the point on O finite, d is counted in segments so the
  rule does not depend on the scene's unit, and ``eta_power`` = 1;
* where the link runs parallel to ST (no O), d is the distance to line ST;
* rho = 0.1 in both updates, and 20 ants x 100 iterations (the seed gives neither; 0.1 is
  the textbook's);
* tau0 = ``tau0_rel`` / L_D, L_D the length of Dijkstra's path, with ``tau0_rel`` = 0.07:
  the textbook's 0.0003 /m is 0.069 / L_D on the station (L_D = 229.1 m), and a relative
  value keeps the balance of eq. 2 and eq. 3 on scenes of any size; every point starts at
  tau0 ("the initial pheromone values decrease": eq. 2 takes back what eq. 3 laid);
* the best length reported is the best an ant walked (the direction rule's own path,
  before any ant, is not counted).

**Plus** (``PlusACOParams``, method ``aco_plus``): our stronger colony. It is the
improved colony with four additions (``examples/ablation_2d.py`` removes each in turn,
20 seeds, on the station and on held-out random scenes):

* ACS exploitation: with probability ``q0`` = 0.9 an ant takes the point of largest
  pheromone x heuristic instead of drawing one by roulette (eq. 3 then on the best ant so
  far). Removing it costs the most on random scenes: the roulette alone wanders;
* the heuristic is the length still to go, 1 / (|p - q_j| + |q_j - T|), relative to its
  best and raised to ``beta`` = 10 (instead of the direction rule): it steers each choice
  to the shortest continuation, and not only toward line ST;
* the starting pheromone is shaped around the direction rule's guide point of each link
  (highest there, ``guide_floor`` of it at the far end);
* corridor search: ``n_corridors`` = 8 link sequences at once, Dijkstra's and the best of
  the ``corridor_pool`` = 40 shortest (Yen) ranked by an exact DP over each link's end
  points and midpoint; each ant first picks a corridor by the same rule, with pheromone
  on corridors. This is what leaves a Dijkstra corridor with no good path in it.

Random numbers are drawn outside the kernel from the caller's generator and passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from antmarch.planners.budget import MAX_DRAWS, check_budget
from antmarch.planners.geometry import path_length
from antmarch.planners.jit import njit
from antmarch.planners.link_points import LinkPoints
from antmarch.planners.result import PlanError
from antmarch.planners.validation import is_count, is_number

__all__ = [
    "BasicACOParams",
    "ColonyRun",
    "ImprovedACOParams",
    "PlusACOParams",
    "direction_distances",
    "guide_points",
    "run_colony",
]


@dataclass(frozen=True)
class BasicACOParams:
    """The textbook's basic ACO (its defaults)."""

    n_ants: int = 10  # ants per iteration
    n_iterations: int = 500  # iterations
    q0: float = 0.8  # probability of exploiting argmax tau * eta (pseudo-random proportional rule)
    rho_local: float = 0.1  # eq. 2 evaporation of the local update
    tau0: float = 0.0003  # eq. 2 target of the local update, also the initial pheromone (1/m)
    rho_global: float = 0.1  # eq. 3 evaporation of the global update
    eta_power: float = 2.0  # power of the heuristic (1.1 - |h - 0.5|) / 1.1

    def __post_init__(self) -> None:
        _check_common(self)
        if not (is_number(self.q0) and 0.0 <= self.q0 <= 1.0):
            raise ValueError(f"q0: expected a number in [0, 1], got {self.q0!r}")
        if not (is_number(self.tau0) and self.tau0 > 0):
            raise ValueError(f"tau0: expected a number > 0, got {self.tau0!r}")
        if not (is_number(self.eta_power) and self.eta_power >= 0):
            raise ValueError(f"eta_power: expected a number >= 0, got {self.eta_power!r}")


@dataclass(frozen=True)
class ImprovedACOParams:
    """Yan's improved ACO as the seed writes it; lengths in scene units (m). See the module doc."""

    n_ants: int = 20  # ants per iteration (the seed gives none)
    n_iterations: int = 100  # iterations (the seed gives none)
    zeta: float = 3.0  # eq. 1 segment length along a link, m
    rho_local: float = 0.1  # eq. 2 evaporation of the local update
    rho_global: float = 0.1  # eq. 3 evaporation of the global update
    tau0_rel: float = 0.07  # initial pheromone and eq. 2 target, times 1 / (Dijkstra's length)
    eta_power: float = 1.0  # power of the direction heuristic 1 / (1 + d(q, O) / zeta)
    best_so_far: bool = False  # eq. 3 on the shortest path so far (True) or of the iteration (False)

    def __post_init__(self) -> None:
        _check_common(self)
        for name in ("zeta", "tau0_rel"):
            value = getattr(self, name)
            if not (is_number(value) and value > 0):
                raise ValueError(f"{name}: expected a number > 0, got {value!r}")
        if not (is_number(self.eta_power) and self.eta_power >= 0):
            raise ValueError(f"eta_power: expected a number >= 0, got {self.eta_power!r}")


@dataclass(frozen=True)
class PlusACOParams:
    """Our stronger colony (method ``aco_plus``): the improved one with four additions; see the module doc."""

    n_ants: int = 20  # ants per iteration
    n_iterations: int = 100  # iterations
    zeta: float = 3.0  # eq. 1 segment length along a link, m; points every ~zeta m
    q0: float = 0.9  # probability of exploiting argmax tau * eta (0: roulette only, as the seed)
    rho_local: float = 0.1  # eq. 2 evaporation of the local update
    rho_global: float = 0.1  # eq. 3 evaporation of the global update
    beta: float = 10.0  # power of the heuristic 1 / (|p - q_j| + |q_j - T|), relative to its best
    heuristic: str = "to_go"  # "to_go" (above) or "direction": the improved colony's, to the power 1
    guide_floor: float = (
        0.5  # initial pheromone at the far end of a link, relative to the guide point (1: flat)
    )
    n_corridors: int = 8  # link sequences the colony searches (Dijkstra's is the first; 1: Dijkstra's only)
    corridor_pool: int = 40  # shortest MAKLINK link sequences the n_corridors are chosen from
    corridor_beta: float = 10.0  # power of the corridor heuristic (shortest corridor length / its length)
    best_so_far: bool = True  # eq. 3 on the best ant so far (True) or of the iteration (False)

    def __post_init__(self) -> None:
        _check_common(self)
        if not (is_number(self.q0) and 0.0 <= self.q0 <= 1.0):
            raise ValueError(f"q0: expected a number in [0, 1], got {self.q0!r}")
        for name in ("zeta", "beta", "corridor_beta"):
            value = getattr(self, name)
            if not (is_number(value) and value > 0):
                raise ValueError(f"{name}: expected a number > 0, got {value!r}")
        if not (is_number(self.guide_floor) and 0.0 < self.guide_floor <= 1.0):
            raise ValueError(f"guide_floor: expected 0 < guide_floor <= 1, got {self.guide_floor!r}")
        if self.heuristic not in ("to_go", "direction"):
            raise ValueError(f"heuristic: expected 'to_go' or 'direction', got {self.heuristic!r}")
        for name in ("n_corridors", "corridor_pool"):
            value = getattr(self, name)
            if not is_count(value, 1):
                raise ValueError(f"{name}: expected an int >= 1, got {value!r}")


def _check_common(p) -> None:
    for name in ("n_ants", "n_iterations"):
        value = getattr(p, name)
        if not is_count(value, 1):
            raise ValueError(f"{name}: expected an int >= 1, got {value!r}")
    walks = int(p.n_ants) * int(p.n_iterations)
    check_budget(walks, MAX_DRAWS, f"n_ants * n_iterations: {p.n_ants} x {p.n_iterations}", "ant walks")
    for name in ("rho_local", "rho_global"):
        value = getattr(p, name)
        if not (is_number(value) and 0.0 <= value <= 1.0):
            raise ValueError(f"{name}: expected a number in [0, 1], got {value!r}")


@dataclass(frozen=True)
class ColonyRun:
    """What a colony found: corridor, point per link, and the best length per iteration."""

    corridor: int  # index into LinkPoints.sequences
    choice: np.ndarray  # (nlinks,) point index on each link
    history: np.ndarray  # (n_iterations,) best length so far
    best_iteration: int  # 1-based iteration of the final best


def guide_points(points: LinkPoints) -> np.ndarray:
    """Direction rule: per corridor and link, the guide division point ((K, L) int64).

    The points of a link are ranked by their distance to O, the crossing of line ST with
    the link's line (or, when they are parallel, by their distance to line ST); the first
    that is passable from the previous guide point (S on the first link) is the guide.
    """
    return _guides(
        points.pts, points.npts, points.nlinks, points.start, points.goal, points.passable, points.trusted
    )


@njit(cache=True)
def _guides(pts, npts, nlinks, start, goal, passable, trusted):
    n_corr, lmax = npts.shape
    guide = np.zeros((n_corr, lmax), dtype=np.int64)
    dx = goal[0] - start[0]
    dy = goal[1] - start[1]
    for k in range(n_corr):
        prev = 0  # S is row 0 of the first leg
        for i in range(nlinks[k]):
            n = npts[k, i]
            ax = pts[k, i, 0, 0]
            ay = pts[k, i, 0, 1]
            ex = pts[k, i, n - 1, 0] - ax
            ey = pts[k, i, n - 1, 1] - ay
            den = dx * ey - dy * ex
            crossing = abs(den) > 1e-12 * (math.hypot(dx, dy) * math.hypot(ex, ey) + 1e-300)
            ox = 0.0
            oy = 0.0
            if crossing:
                u = ((ax - start[0]) * ey - (ay - start[1]) * ex) / den
                ox = start[0] + u * dx
                oy = start[1] + u * dy
            # the nearest point that is passable (ties: the lower index), else the nearest
            chosen = -1
            best = np.inf
            nearest = 0
            best_any = np.inf
            for j in range(n):
                qx = pts[k, i, j, 0]
                qy = pts[k, i, j, 1]
                if crossing:
                    rank = math.hypot(qx - ox, qy - oy)
                else:
                    rank = abs((qx - start[0]) * dy - (qy - start[1]) * dx)
                if rank < best_any:
                    best_any = rank
                    nearest = j
                if rank < best and (trusted[k, i] or passable[k, i, prev, j]):
                    best = rank
                    chosen = j
            if chosen < 0:
                chosen = nearest
            guide[k, i] = chosen
            prev = chosen
    return guide


def _guided_pheromone(frac, npts, guide, tau_hi, tau_lo) -> np.ndarray:
    """Initial pheromone: tau_hi at the guide point, falling linearly to tau_lo at the far end.

    Yan's "initial pheromone values decrease" away from the point the direction rule picks.
    """
    fg = np.take_along_axis(frac, guide[..., None], axis=2)  # (K, L, 1) guide position on each link
    span = np.maximum(np.maximum(fg, 1.0 - fg), 1e-12)
    tau = tau_hi - (tau_hi - tau_lo) * np.abs(frac - fg) / span
    # padding (links past a corridor's end, points past a link's last) keeps tau_lo
    tau[np.arange(frac.shape[2])[None, None, :] >= npts[..., None]] = tau_lo
    return tau


def direction_distances(points: LinkPoints) -> np.ndarray:
    """Direction rule: each division point's distance to O, the crossing of line ST with its link ((K, L, P)).

    Where a link runs parallel to ST (no crossing), the distance to line ST; padding is inf.
    """
    return _direction_distances(points.pts, points.npts, points.nlinks, points.start, points.goal)


@njit(cache=True)
def _direction_distances(pts, npts, nlinks, start, goal):
    n_corr, lmax, pmax = pts.shape[0], pts.shape[1], pts.shape[2]
    out = np.full((n_corr, lmax, pmax), np.inf)
    dx = goal[0] - start[0]
    dy = goal[1] - start[1]
    norm = math.hypot(dx, dy)
    for k in range(n_corr):
        for i in range(nlinks[k]):
            n = npts[k, i]
            ax = pts[k, i, 0, 0]
            ay = pts[k, i, 0, 1]
            ex = pts[k, i, n - 1, 0] - ax
            ey = pts[k, i, n - 1, 1] - ay
            den = dx * ey - dy * ex
            crossing = abs(den) > 1e-12 * (norm * math.hypot(ex, ey) + 1e-300)
            ox = 0.0
            oy = 0.0
            if crossing:
                u = ((ax - start[0]) * ey - (ay - start[1]) * ex) / den
                ox = start[0] + u * dx
                oy = start[1] + u * dy
            for j in range(n):
                qx = pts[k, i, j, 0]
                qy = pts[k, i, j, 1]
                if crossing:
                    out[k, i, j] = math.hypot(qx - ox, qy - oy)
                elif norm > 0:
                    out[k, i, j] = abs((qx - start[0]) * dy - (qy - start[1]) * dx) / norm
                else:
                    out[k, i, j] = math.hypot(qx - start[0], qy - start[1])
    return out


def _direction_eta(points: LinkPoints, zeta: float, power: float) -> np.ndarray:
    """The improved colony's heuristic (1 / (1 + d(q, O) / zeta)) ** power; 0 on padding."""
    d_o = direction_distances(points)
    out = np.zeros_like(d_o)
    ok = np.isfinite(d_o)
    out[ok] = (1.0 / (1.0 + d_o[ok] / zeta)) ** power
    return out


def run_colony(
    points: LinkPoints,
    params: BasicACOParams | ImprovedACOParams | PlusACOParams,
    rng: np.random.Generator,
    *,
    reference_length: float,
    corridor_lengths: np.ndarray | None = None,
) -> ColonyRun:
    """Run the colony ``params`` describes over ``points``.

    ``reference_length`` (m) sets the pheromone scale of the improved and plus colonies
    (the Dijkstra length); the basic colony uses the textbook's absolute values.
    ``corridor_lengths`` (K,) lead the plus colony's corridor choice (default: the
    midpoint lengths).
    """
    n_corr, lmax, pmax = points.frac.shape
    beta = 0.0
    corr_eta = np.ones(n_corr)
    best_so_far = False
    if isinstance(params, PlusACOParams):
        tau_hi = 1.0 / reference_length
        tau0 = params.guide_floor * tau_hi
        guide = guide_points(points)
        tau = _guided_pheromone(points.frac, points.npts, guide, tau_hi, tau0)
        if params.heuristic == "to_go":
            eta_static = np.ones((n_corr, lmax, pmax))
            beta = float(params.beta)
        else:
            eta_static = _direction_eta(points, params.zeta, 1.0)
        if corridor_lengths is None:
            corr_len = np.array([_corridor_length(points, k) for k in range(n_corr)])
        else:
            corr_len = np.asarray(corridor_lengths, dtype=np.float64)
            if corr_len.shape != (n_corr,) or not np.all(corr_len > 0):
                raise ValueError(
                    f"corridor_lengths: expected {n_corr} positive lengths, got {corridor_lengths!r}"
                )
        corr_eta = (corr_len.min() / corr_len) ** params.corridor_beta
        tau_corr = np.full(n_corr, tau_hi)
        best_so_far = bool(params.best_so_far)
        q0 = float(params.q0)
    elif isinstance(params, ImprovedACOParams):
        tau0 = params.tau0_rel / reference_length
        tau = np.full((n_corr, lmax, pmax), tau0)
        eta_static = _direction_eta(points, params.zeta, params.eta_power)
        tau_corr = np.full(n_corr, tau0)
        best_so_far = bool(params.best_so_far)
        q0 = 0.0  # roulette only
    else:
        tau0 = float(params.tau0)
        tau = np.full((n_corr, lmax, pmax), tau0)
        # textbook heuristic on the position h along the link
        eta_static = ((1.1 - np.abs(points.frac - 0.5)) / 1.1) ** params.eta_power
        tau_corr = np.full(n_corr, tau0)
        q0 = float(params.q0)
    to_goal = np.hypot(points.pts[..., 0] - points.goal[0], points.pts[..., 1] - points.goal[1])
    beta_int = int(beta) if float(beta).is_integer() and beta <= 64 else -1
    eta = _heuristic_table(
        points.pts, points.npts, points.nlinks, points.start, points.passable, points.trusted,
        eta_static, to_goal, beta, beta_int,
    )  # fmt: skip
    check_budget(
        params.n_iterations * params.n_ants * 2 * (lmax + 2),
        MAX_DRAWS,
        f"n_iterations: {params.n_iterations} iterations x {params.n_ants} ants x {2 * (lmax + 2)} draws",
        "random draws",
    )
    rand = rng.random((params.n_iterations, params.n_ants, 2 * (lmax + 2)))
    history, corridor, choice = _colony(
        points.pts,
        points.npts,
        points.nlinks,
        points.start,
        points.goal,
        points.passable,
        points.trusted,
        eta,
        tau,
        tau_corr,
        corr_eta,
        q0,
        float(params.rho_local),
        float(tau0),
        float(params.rho_global),
        best_so_far,
        rand,
    )
    if corridor < 0:
        raise PlanError("goal: no ant found a passable path over the link division points")
    final = history[-1]
    best_iteration = int(np.argmax(history <= final)) + 1
    return ColonyRun(int(corridor), choice[: points.nlinks[corridor]].copy(), history, best_iteration)


def _corridor_length(points: LinkPoints, k: int) -> float:
    """Length of the corridor through the middle of each link (the MAKLINK midpoint path)."""
    nl = int(points.nlinks[k])
    mids = [0.5 * (points.pts[k, i, 0] + points.pts[k, i, points.npts[k, i] - 1]) for i in range(nl)]
    return path_length(np.vstack([points.start[None], *[m[None] for m in mids], points.goal[None]]))


@njit(cache=True)
def _power(x, p, p_int):
    """x**p, by repeated squaring when p is a whole number (the common case, and much faster)."""
    if p_int < 0:
        return x**p
    out = 1.0
    base = x
    e = p_int
    while e > 0:
        if e & 1:
            out *= base
        base *= base
        e >>= 1
    return out


@njit(cache=True)
def _pick(weights, n, q, r, q0):
    """Pseudo-random proportional rule over weights[:n] (zero weight: not allowed)."""
    total = 0.0
    best = -1
    best_w = 0.0
    for j in range(n):
        w = weights[j]
        total += w
        if w > best_w:
            best_w = w
            best = j
    if best < 0:
        return -1
    if q < q0:
        return best
    target = r * total
    acc = 0.0
    for j in range(n):
        acc += weights[j]
        if weights[j] > 0.0 and acc >= target:
            return j
    return best


@njit(cache=True)
def _heuristic_table(pts, npts, nlinks, start, passable, trusted, eta_static, to_goal, beta, beta_int):
    """eta[k, i, a, j]: heuristic of point j on link i after point a of link i - 1 (a = 0: S).

    It does not change during a run, so it is computed once: zero where the leg is not
    passable, else the static term times (best length to go / length to go via j)^beta.
    """
    n_corr, lmax, pmax = eta_static.shape
    eta = np.zeros((n_corr, lmax, pmax, pmax))
    togo = np.empty(pmax)
    for k in range(n_corr):
        for i in range(nlinks[k]):
            n_prev = 1 if i == 0 else npts[k, i - 1]
            n = npts[k, i]
            for a in range(n_prev):
                if i == 0:
                    cx = start[0]
                    cy = start[1]
                else:
                    cx = pts[k, i - 1, a, 0]
                    cy = pts[k, i - 1, a, 1]
                togo_min = np.inf
                for j in range(n):
                    if trusted[k, i] or passable[k, i, a, j]:
                        d = math.sqrt((pts[k, i, j, 0] - cx) ** 2 + (pts[k, i, j, 1] - cy) ** 2)
                        togo[j] = d + to_goal[k, i, j]
                        togo_min = min(togo_min, togo[j])
                    else:
                        togo[j] = np.inf
                for j in range(n):
                    if togo[j] < np.inf:
                        w = eta_static[k, i, j]
                        if beta > 0.0:
                            # length still to go through each point, relative to the best of them
                            w *= _power(togo_min / togo[j], beta, beta_int)
                        eta[k, i, a, j] = w
    return eta


@njit(cache=True)
def _colony(
    pts,
    npts,
    nlinks,
    start,
    goal,
    passable,
    trusted,
    eta,
    tau,
    tau_corr,
    corr_eta,
    q0,
    rho_local,
    tau0,
    rho_global,
    best_so_far,
    rand,
):
    n_iter = rand.shape[0]
    n_ants = rand.shape[1]
    n_corr = pts.shape[0]
    lmax = pts.shape[1]
    pmax = pts.shape[2]
    history = np.empty(n_iter)
    weights = np.empty(max(pmax, n_corr))
    ant_corr = np.empty(n_ants, dtype=np.int64)
    ant_choice = np.empty((n_ants, lmax), dtype=np.int64)
    ant_len = np.empty(n_ants)
    best_len = np.inf
    best_corr = -1
    best_choice = np.full(lmax, -1, dtype=np.int64)
    for it in range(n_iter):
        for a in range(n_ants):
            r = rand[it, a]
            # corridor choice (trivial with one corridor)
            for k in range(n_corr):
                weights[k] = tau_corr[k] * corr_eta[k]
            k = _pick(weights, n_corr, r[0], r[1], q0) if n_corr > 1 else 0
            tau_corr[k] = (1.0 - rho_local) * tau_corr[k] + rho_local * tau0  # eq. 2 on the corridor
            ant_corr[a] = k
            cx = start[0]
            cy = start[1]
            prev = 0
            length = 0.0
            alive = True
            nl = nlinks[k]
            for i in range(nl):
                n = npts[k, i]
                for j in range(n):
                    weights[j] = tau[k, i, j] * eta[k, i, prev, j]
                j = _pick(weights, n, r[2 + 2 * i], r[3 + 2 * i], q0)
                if j < 0:
                    alive = False
                    break
                tau[k, i, j] = (1.0 - rho_local) * tau[k, i, j] + rho_local * tau0  # eq. 2
                ant_choice[a, i] = j
                nx = pts[k, i, j, 0]
                ny = pts[k, i, j, 1]
                length += math.sqrt((nx - cx) ** 2 + (ny - cy) ** 2)
                cx = nx
                cy = ny
                prev = j
            if alive and not (trusted[k, nl] or passable[k, nl, prev, 0]):
                alive = False
            if alive:
                gx = goal[0] - cx
                gy = goal[1] - cy
                length += math.sqrt(gx * gx + gy * gy)
                ant_len[a] = length
            else:
                ant_len[a] = np.inf
        it_best = 0
        for a in range(1, n_ants):
            if ant_len[a] < ant_len[it_best]:
                it_best = a
        if ant_len[it_best] < best_len:
            best_len = ant_len[it_best]
            best_corr = ant_corr[it_best]
            for i in range(nlinks[best_corr]):
                best_choice[i] = ant_choice[it_best, i]
        history[it] = best_len
        # eq. 3: global update on the best ant (of the iteration, or so far)
        if best_so_far and best_corr >= 0:
            k = best_corr
            deposit = 1.0 / best_len
            for i in range(nlinks[k]):
                j = best_choice[i]
                tau[k, i, j] = (1.0 - rho_global) * tau[k, i, j] + rho_global * deposit
            tau_corr[k] = (1.0 - rho_global) * tau_corr[k] + rho_global * deposit
        elif not best_so_far and ant_len[it_best] < np.inf:
            k = ant_corr[it_best]
            deposit = 1.0 / ant_len[it_best]
            for i in range(nlinks[k]):
                j = ant_choice[it_best, i]
                tau[k, i, j] = (1.0 - rho_global) * tau[k, i, j] + rho_global * deposit
            tau_corr[k] = (1.0 - rho_global) * tau_corr[k] + rho_global * deposit
    return history, best_corr, best_choice
