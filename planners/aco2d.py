"""Ant colonies over MAKLINK division points: the textbook's basic ACO, Yan's improved ACO, and ours.

All three pick one division point on each link of a corridor (a link sequence from S to
T), with pheromone on the points, and share the seed's two pheromone rules:

* eq. 2, local update: a point an ant takes moves toward ``tau0``:
  tau = (1 - rho) tau + rho tau0;
* eq. 3, global update: after each iteration the points of the best ant get
  tau = (1 - rho) tau + rho / L*.

Each params class (:class:`BasicACOParams`, :class:`ImprovedACOParams`,
:class:`PlusACOParams`) documents its colony and carries its rules: ``colony_start`` returns
the starting pheromone, the heuristic and the choice rule (:class:`ColonyStart`) that the one
kernel (``aco2d_kernels._colony``) runs; :func:`run_colony` does not ask which colony it runs.
Random numbers are drawn outside the kernel from the caller's generator and passed in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from antmarch.planners.aco2d_kernels import _colony, _direction_distances, _guides, _heuristic_table
from antmarch.planners.budget import MAX_DRAWS, check_budget
from antmarch.planners.errors import InputError
from antmarch.planners.geometry import path_length
from antmarch.planners.link_points import LinkPoints
from antmarch.planners.result import PlanError
from antmarch.planners.validation import is_count, is_number

__all__ = [
    "BasicACOParams",
    "ColonyRun",
    "ColonyStart",
    "ImprovedACOParams",
    "PlusACOParams",
    "direction_distances",
    "guide_points",
    "run_colony",
]


class ColonyStart(NamedTuple):
    """A colony's rules as its kernel takes them: the starting pheromone, heuristic and choice rule."""

    tau: np.ndarray  # (K, L, P) starting pheromone on the division points, 1/m
    tau0: float  # eq. 2 target of the local update, 1/m
    tau_corr: np.ndarray  # (K,) starting pheromone on the corridors, 1/m
    corr_eta: np.ndarray  # (K,) corridor heuristic (1 with one corridor)
    eta_static: np.ndarray  # (K, L, P) heuristic of each point that does not depend on the ant's point
    beta: float  # power of the "length still to go" heuristic (0: not used)
    q0: float  # probability of exploiting argmax tau * eta (0: roulette only)
    best_so_far: bool  # eq. 3 on the best ant so far (True) or of the iteration (False)


@dataclass(frozen=True)
class BasicACOParams:
    """The textbook's basic ACO, method ``aco_basic`` (its defaults).

    Chapter 23 of the MATLAB case book the seed used: 10 ants, 500 iterations, points at
    h = j/10 on the Dijkstra corridor, heuristic ((1.1 - |h - 0.5|) / 1.1)^2, the
    pseudo-random proportional rule with q0 = 0.8, eq. 3 on the iteration's best ant.
    """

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
            raise InputError(f"q0: expected a number in [0, 1], got {self.q0!r}")
        if not (is_number(self.tau0) and self.tau0 > 0):
            raise InputError(f"tau0: expected a number > 0, got {self.tau0!r}")
        if not (is_number(self.eta_power) and self.eta_power >= 0):
            raise InputError(f"eta_power: expected a number >= 0, got {self.eta_power!r}")

    def colony_start(self, points: LinkPoints, reference_length: float, corridor_lengths=None) -> ColonyStart:
        """The textbook's rules: flat pheromone tau0 (1/m), heuristic on the position h along the link."""
        n_corr = points.frac.shape[0]
        tau0 = float(self.tau0)
        eta_static = ((1.1 - np.abs(points.frac - 0.5)) / 1.1) ** self.eta_power
        tau = np.full(points.frac.shape, tau0)
        return ColonyStart(
            tau, tau0, np.full(n_corr, tau0), np.ones(n_corr), eta_static, 0.0, float(self.q0), False
        )


@dataclass(frozen=True)
class ImprovedACOParams:
    """Yan's improved ACO as the seed writes it (its "Step 4" and "Step 5"), method ``aco_improved``;
    lengths in scene units (m).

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
      tau0 ("the initial pheromone values decrease": eq. 2 takes back what eq. 3 laid). Eq. 2
      on every point taken then holds a point's pheromone at ~3 tau0, so on corridors of 8 or
      more links the colony seldom converges; a smaller ``tau0_rel`` converges more often
      there, but on the station it ends further from the seed's 172.5 m
      (tests/test_planners2d.py);
    * the best length reported is the best an ant walked (the direction rule's own path,
      before any ant, is not counted).
    """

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
                raise InputError(f"{name}: expected a number > 0, got {value!r}")
        if not (is_number(self.eta_power) and self.eta_power >= 0):
            raise InputError(f"eta_power: expected a number >= 0, got {self.eta_power!r}")

    def colony_start(self, points: LinkPoints, reference_length: float, corridor_lengths=None) -> ColonyStart:
        """Yan's rules: flat pheromone tau0 = tau0_rel / L_D, the direction rule, roulette only."""
        n_corr = points.frac.shape[0]
        tau0 = self.tau0_rel / reference_length
        eta_static = _direction_eta(points, self.zeta, self.eta_power)
        tau = np.full(points.frac.shape, tau0)
        return ColonyStart(
            tau, tau0, np.full(n_corr, tau0), np.ones(n_corr), eta_static, 0.0, 0.0, bool(self.best_so_far)
        )


@dataclass(frozen=True)
class PlusACOParams:
    """Our stronger colony (method ``aco_plus``): the improved one with four additions.

    ``examples/ablation_2d.py`` removes each in turn, on the station and on held-out random scenes:

    * ACS exploitation: with probability ``q0`` an ant takes the point of largest
      pheromone x heuristic instead of drawing one by roulette (eq. 3 then on the best ant so
      far). Without it the roulette alone wanders on random scenes;
    * the heuristic is the length still to go, 1 / (|p - q_j| + |q_j - T|), relative to its
      best and raised to ``beta`` (instead of the direction rule): it steers each choice
      to the shortest continuation, and not only toward line ST;
    * the starting pheromone is shaped around the direction rule's guide point of each link
      (highest there, ``guide_floor`` of it at the far end);
    * corridor search: ``n_corridors`` link sequences at once, Dijkstra's and the best of
      the ``corridor_pool`` shortest (Yen) ranked by an exact DP over each link's end
      points and midpoint; each ant first picks a corridor by the same rule, with pheromone
      on corridors. This is what leaves a Dijkstra corridor with no good path in it.
    """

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
            raise InputError(f"q0: expected a number in [0, 1], got {self.q0!r}")
        for name in ("zeta", "beta", "corridor_beta"):
            value = getattr(self, name)
            if not (is_number(value) and value > 0):
                raise InputError(f"{name}: expected a number > 0, got {value!r}")
        if not (is_number(self.guide_floor) and 0.0 < self.guide_floor <= 1.0):
            raise InputError(f"guide_floor: expected 0 < guide_floor <= 1, got {self.guide_floor!r}")
        if self.heuristic not in ("to_go", "direction"):
            raise InputError(f"heuristic: expected 'to_go' or 'direction', got {self.heuristic!r}")
        for name in ("n_corridors", "corridor_pool"):
            value = getattr(self, name)
            if not is_count(value, 1):
                raise InputError(f"{name}: expected an int >= 1, got {value!r}")

    def colony_start(
        self, points: LinkPoints, reference_length: float, corridor_lengths: np.ndarray | None = None
    ) -> ColonyStart:
        """Our rules: pheromone shaped around the guide points, length-to-go heuristic, ACS, corridors."""
        n_corr = points.frac.shape[0]
        tau_hi = 1.0 / reference_length
        tau0 = self.guide_floor * tau_hi
        tau = _guided_pheromone(points.frac, points.npts, guide_points(points), tau_hi, tau0)
        if self.heuristic == "to_go":
            eta_static, beta = np.ones(points.frac.shape), float(self.beta)
        else:
            eta_static, beta = _direction_eta(points, self.zeta, 1.0), 0.0
        if corridor_lengths is None:
            corr_len = np.array([_corridor_length(points, k) for k in range(n_corr)])
        else:
            corr_len = np.asarray(corridor_lengths, dtype=np.float64)
            if corr_len.shape != (n_corr,) or not np.all(corr_len > 0):
                raise InputError(
                    f"corridor_lengths: expected {n_corr} positive lengths, got {corridor_lengths!r}"
                )
        corr_eta = (corr_len.min() / corr_len) ** self.corridor_beta
        return ColonyStart(
            tau,
            tau0,
            np.full(n_corr, tau_hi),
            corr_eta,
            eta_static,
            beta,
            float(self.q0),
            bool(self.best_so_far),
        )


def _check_common(p) -> None:
    for name in ("n_ants", "n_iterations"):
        value = getattr(p, name)
        if not is_count(value, 1):
            raise InputError(f"{name}: expected an int >= 1, got {value!r}")
    walks = int(p.n_ants) * int(p.n_iterations)
    check_budget(walks, MAX_DRAWS, f"n_ants * n_iterations: {p.n_ants} x {p.n_iterations}", "ant walks")
    for name in ("rho_local", "rho_global"):
        value = getattr(p, name)
        if not (is_number(value) and 0.0 <= value <= 1.0):
            raise InputError(f"{name}: expected a number in [0, 1], got {value!r}")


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
    midpoint lengths). Each params class carries its own rules (``colony_start``).
    """
    s = params.colony_start(points, reference_length, corridor_lengths)
    lmax = points.frac.shape[1]
    to_goal = np.hypot(points.pts[..., 0] - points.goal[0], points.pts[..., 1] - points.goal[1])
    beta_int = int(s.beta) if float(s.beta).is_integer() and s.beta <= 64 else -1
    eta = _heuristic_table(
        points.pts, points.npts, points.nlinks, points.start, points.passable, points.trusted,
        s.eta_static, to_goal, s.beta, beta_int,
    )  # fmt: skip
    check_budget(
        params.n_iterations * params.n_ants * 2 * (lmax + 2),
        MAX_DRAWS,
        f"n_iterations: {params.n_iterations} iterations x {params.n_ants} ants x {2 * (lmax + 2)} draws",
        "random draws",
    )
    rand = rng.random((params.n_iterations, params.n_ants, 2 * (lmax + 2)))
    history, corridor, choice = _colony(
        points.pts, points.npts, points.nlinks, points.start, points.goal, points.passable, points.trusted,
        eta, s.tau, s.tau_corr, s.corr_eta, s.q0, float(params.rho_local), s.tau0, float(params.rho_global),
        s.best_so_far, rand,
    )  # fmt: skip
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
