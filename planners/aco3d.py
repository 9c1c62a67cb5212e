"""ACO3D: the seed's 3D ant colony, plane by plane along the main axis.

From its point in plane p an ant picks the next point in plane p+1 inside the visual
search area (the lattice's moves, cut to points from which the goal stays reachable, so no
ant dies in a pocket) by a roulette over ``tau^alpha * H``, H the eq. 6 heuristic
(:func:`heuristic`). Each visit decays the pheromone of a point (eq. 4, local update); after
each iteration the best path so far gets ``tau = (1-rho) tau + rho * deposit / f_best``
(eq. 5, global update), ``f_best`` in lattice steps (``cost / cost_unit``) so the deposit is
comparable across objectives. The kernels are linear in planes x positions x moves.

Two options of :class:`ACO3DParams` go beyond the seed's colony, and both are off by default:
``init="coarse"`` (:func:`plan_march_coarse_to_fine`) and ``polish_width`` (the band polish
of :mod:`antmarch.planners.polish3d`); :class:`ACO3D` says what each does.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from antmarch.planners.budget import MAX_DRAWS, check_budget
from antmarch.planners.dp3d import DPResult, solve_dp
from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit
from antmarch.planners.plane_lattice import MarchModel, PlaneLattice, march_lattice
from antmarch.planners.polish3d import band_polish
from antmarch.planners.terrain import Terrain
from antmarch.planners.threats import Threat
from antmarch.planners.validation import is_number

__all__ = [
    "ACO3D",
    "ACO3DParams",
    "Plan3DResult",
    "aco_kernel",
    "heuristic",
    "plan_march_coarse_to_fine",
    "warm_up_kernels",
]


@dataclass(frozen=True)
class ACO3DParams:
    """Colony settings. Defaults: the seed's population and iterations; the textbook's pheromone rules."""

    n_ants: int = 20  # ants per iteration (the seed: 20)
    n_iterations: int = 120  # iterations (the seed: 120)
    alpha: float = 1.0  # exponent of the pheromone in the roulette, at most 20 (tau ** alpha stays finite)
    w_distance: float = 6.0  # w1, eq. 6: weight of D (inverse step cost)
    w_safety: float = 1.0  # w2, eq. 6: weight of S (eq. 8)
    w_goal: float = 4.0  # w3, eq. 6: weight of Q (inverse distance to the goal)
    w_hinder: float = 2.0  # w4, eq. 6: weight of Z, used only when threats exist
    heuristic: str = "eq6"  # "eq6" (above) or "book": the textbook's q = S*M*D
    tau0: float = 1.0  # initial pheromone on every point (textbook: 1)
    local_decay: float = 0.5  # eq. 4: tau <- (1 - local_decay) * tau on each visit (textbook: 0.5)
    global_rate: float = 0.2  # eq. 5: rho of the global update (textbook: 0.2)
    deposit: float = 100.0  # eq. 5: delta tau = deposit / f_best, f_best in lattice steps (textbook: 100)
    tau_min: float = 1e-3  # pheromone floor, so repeated local decay never starves a point
    init: str = "uniform"  # "uniform" (the seed) or "coarse" (coarse-to-fine pheromone start, march only)
    coarse_factor: int = 4  # lattice coarsening of init="coarse"
    coarse_boost: float = 4.0  # pheromone multiple along the coarse route (init="coarse")
    polish_width: int = 0  # ours, not the seed's: band polish of the best route, lateral positions (0: none)

    def __post_init__(self) -> None:
        for name in ("n_ants", "n_iterations", "coarse_factor"):
            v = getattr(self, name)
            if not (is_number(v) and int(v) == v and v >= 1):
                raise InputError(f"{name}: must be an integer >= 1, got {v!r}")
        v = self.polish_width
        if not (is_number(v) and int(v) == v and v >= 0):
            raise InputError(f"polish_width: must be an integer >= 0, got {v!r}")
        for name in ("alpha", "w_distance", "w_safety", "w_goal", "w_hinder", "coarse_boost"):
            v = getattr(self, name)
            if not (is_number(v) and v >= 0.0):
                raise InputError(f"{name}: must be finite and >= 0, got {v!r}")
        for name in ("tau0", "deposit", "tau_min"):
            v = getattr(self, name)
            if not (is_number(v) and v > 0.0):
                raise InputError(f"{name}: must be finite and > 0, got {v!r}")
        for name in ("local_decay", "global_rate"):
            v = getattr(self, name)
            if not (is_number(v) and 0.0 <= v < 1.0):
                raise InputError(f"{name}: must be in [0, 1), got {v!r}")
        if self.alpha > 20.0:
            raise InputError(f"alpha: must be <= 20 (tau ** alpha overflows past it), got {self.alpha!r}")
        ants = int(self.n_ants) * int(self.n_iterations)
        check_budget(
            ants, MAX_DRAWS, f"n_ants * n_iterations: {self.n_ants} x {self.n_iterations}", "ant walks"
        )
        if self.heuristic not in ("eq6", "book"):
            raise InputError(f"heuristic: must be 'eq6' or 'book', got {self.heuristic!r}")
        if self.init not in ("uniform", "coarse"):
            raise InputError(f"init: must be 'uniform' or 'coarse', got {self.init!r}")

    @classmethod
    def textbook(cls, **overrides) -> ACO3DParams:
        """The textbook's chapter-24 colony (q = S*M*D) with the seed's population 20 and 120 iterations."""
        return replace(cls(heuristic="book", tau_min=1e-300), **overrides)


@dataclass(frozen=True)
class Plan3DResult:
    """One ACO3D run: the best path and how the colony got there, with the exact optimum."""

    path: np.ndarray  # (P, 3) points in the model's output coordinates
    cost: float  # cost of ``path``, summed over its edges (equals the cost recomputed from the points)
    best_iteration: int  # 1-based iteration in which ``cost`` was first found (as the seed counts)
    history: np.ndarray  # (n_iterations,) best cost so far after each iteration
    elapsed_s: float  # wall time of the colony (lattice building and JIT excluded), seconds
    states: np.ndarray  # (P,) lattice states of ``path``
    optimal: DPResult | None = None  # the exact DP optimum of the same lattice, when computed
    extra: dict = field(default_factory=dict)  # diagnostics, e.g. the coarse stage's time

    @property
    def optimal_cost(self) -> float | None:
        """The DP optimum's cost, when it was computed."""
        return None if self.optimal is None else self.optimal.cost

    @property
    def gap(self) -> float | None:
        """Relative excess over the optimum, ``cost / optimum - 1`` (0 = optimal)."""
        if self.optimal is None:
            return None
        return self.cost / self.optimal.cost - 1.0

    def to_dict(self) -> dict:
        """DESIGN.md's ``aco`` record, plus ``optimal_cost`` and ``gap``."""
        return {
            "cost": self.cost,
            "path": self.path.tolist(),
            "best_iteration": self.best_iteration,
            "history": self.history.tolist(),
            "elapsed_s": self.elapsed_s,
            "optimal_cost": self.optimal_cost,
            "gap": self.gap,
        }


def heuristic(lattice: PlaneLattice, params: ACO3DParams) -> np.ndarray:
    """(P-1, N, M) heuristic of every edge (0 where infeasible or the goal is out of reach).

    Eq. 6: ``H = D^w1 * S^w2 * Q^w3 * Z^w4``, with

    - D (eq. 7): the inverse of the step's cost, so cheap, near points are preferred. In the
      ``book`` objective that cost is the fitness term ``sqrt(1+dy^2+dh^2) + h_j``, which holds
      the book's preference for low flight (its M = 30/(h+1)); in ``march`` it is the step's
      metres including climbing and exposure.
    - S (eq. 8): the share of feasible moves out of the candidate point.
    - Q (eq. 9): ``1 / (1 + straight distance to the goal)`` in lattice steps.
    - Z: ``1 / (1 + exposure)`` at the candidate; w4 is forced to 0 where there are no threats.
    """
    succ = lattice.succ
    nxt = np.maximum(succ, 0)
    planes = np.arange(lattice.n_planes - 1)[:, None, None] + 1
    usable = (succ >= 0) & lattice.reachable[planes, nxt]
    safety = lattice.safety[planes, nxt]
    with np.errstate(divide="ignore", invalid="ignore"):
        if params.heuristic == "book":
            # The textbook's q = S * M * D: M = 30 / (h + 1), D = 50 / (sqrt(1 + (0.2 dh)^2 + dy^2) + dist to goal).
            h = lattice.points[planes, nxt, 2] / 200.0
            dy = lattice.moves[:, 0][None, None, :]
            dh = lattice.moves[:, 1][None, None, :]
            d = 50.0 / (np.sqrt(1.0 + (0.2 * dh) ** 2 + dy**2) + lattice.goal_distance[planes, nxt])
            eta = (safety > 0) * (30.0 / (h + 1.0)) * d
        else:
            d = lattice.cost_unit / lattice.cost  # eq. 7 in the objective's own metric
            q = 1.0 / (1.0 + lattice.goal_distance[planes, nxt])  # eq. 9
            eta = d**params.w_distance * safety**params.w_safety * q**params.w_goal
            if lattice.has_threats:
                eta = eta * lattice.hinder[planes, nxt] ** params.w_hinder
            eta = np.where(usable, eta, 0.0)
            # Large weights underflow every move of a point to 0 (or overflow to inf), and the
            # roulette then has nothing to choose by. Only the ratios within a point's moves
            # matter, so such points get their heuristic again in logs, scaled by its largest.
            bad = (usable & ~(eta > 0.0)).any(axis=2) | ~np.isfinite(eta).all(axis=2)
            if bad.any():
                eta[bad] = _log_eta(lattice, params, d, safety, q, usable)[bad]
            return eta
    return np.where(usable, eta, 0.0)


def _log_eta(lattice: PlaneLattice, params: ACO3DParams, d, safety, q, usable) -> np.ndarray:
    """Eq. 6 evaluated as exp(log H - max log H) over each point's usable moves."""
    with np.errstate(divide="ignore", invalid="ignore"):
        log_h = params.w_distance * np.log(d) + params.w_goal * np.log(q)
        if params.w_safety > 0:
            log_h = log_h + params.w_safety * np.log(safety)
        if lattice.has_threats and params.w_hinder > 0:
            log_h = log_h + params.w_hinder * np.log(
                lattice.hinder[
                    np.arange(lattice.n_planes - 1)[:, None, None] + 1, np.maximum(lattice.succ, 0)
                ]
            )
    log_h = np.where(usable & np.isfinite(log_h), log_h, -np.inf)
    top = log_h.max(axis=2, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    return np.exp(log_h - top)


@njit(cache=True)
def aco_kernel(
    succ, eta, cost, tau_init, start, rand, alpha, local_decay, global_rate, deposit, cost_unit, tau_min
):
    """The colony. ``rand[it, ant, p]`` are the roulette draws.

    Returns (states, cost, 0-based iteration of the best, history).
    """
    n_iter, n_ants, n_p = rand.shape
    n_m = succ.shape[2]
    tau = tau_init.copy()
    weights = np.empty(n_m)
    path = np.empty(n_p + 1, dtype=np.int64)
    best = np.full(n_p + 1, -1, dtype=np.int64)  # -1 until an ant reaches the goal
    best_cost = np.inf
    best_iter = -1
    history = np.empty(n_iter)
    for it in range(n_iter):
        for ant in range(n_ants):
            s = start
            path[0] = s
            total_cost = 0.0
            for p in range(n_p):
                total = 0.0
                for m in range(n_m):
                    w = 0.0
                    if eta[p, s, m] > 0.0:
                        t = tau[p + 1, succ[p, s, m]]
                        w = eta[p, s, m] * (t if alpha == 1.0 else t**alpha)
                    weights[m] = w
                    total += w
                r = rand[it, ant, p] * total
                pick = -1
                acc = 0.0
                for m in range(n_m):
                    if weights[m] > 0.0:
                        pick = m
                        acc += weights[m]
                        if acc > r:
                            break
                if pick < 0:
                    # Unreachable by construction (the lattice keeps only goal-reachable moves).
                    total_cost = np.inf
                    break
                total_cost += cost[p, s, pick]
                s = succ[p, s, pick]
                path[p + 1] = s
                # eq. 4: local update, a visited point loses pheromone so later ants spread out.
                tau[p + 1, s] = max((1.0 - local_decay) * tau[p + 1, s], tau_min)
            if total_cost < best_cost:
                best_cost = total_cost
                for q in range(n_p + 1):  # not best[:] = path, which compiles shape-error formatting
                    best[q] = path[q]
                best_iter = it
        # eq. 5: global update on the best path so far (none yet: no ant reached the goal).
        if best_iter < 0:
            history[it] = best_cost
            continue
        amount = deposit * cost_unit / best_cost
        for p in range(1, n_p + 1):
            s = best[p]
            tau[p, s] = (1.0 - global_rate) * tau[p, s] + global_rate * amount
        history[it] = best_cost
    return best, best_cost, best_iter, history


class ACO3D:
    """The 3D ant colony over a :class:`PlaneLattice`.

    ``init="coarse"`` (:func:`plan_march_coarse_to_fine`) first solves the march on a lattice
    ``coarse_factor`` times coarser and starts the fine colony with pheromone raised along
    that route. On the generated 21 km maps it has not narrowed the gap to the optimum
    (eq. 4's local decay soon evens the raised pheromone out), so it is not the default.

    ``polish_width`` (ours, not the seed's; 0 by default, so the seed's colony is unchanged)
    hands the best route to the band polish of :mod:`antmarch.planners.polish3d`: the exact best
    route within that many lateral positions of it. It is never worse than the colony's route;
    ``extra["colony_cost"]`` keeps the colony's own cost, and ``history`` and
    ``best_iteration`` stay the colony's.

    >>> from antmarch.planners.plane_lattice import book_lattice
    >>> from antmarch.envs.terrains import load_terrain
    >>> result = ACO3D(book_lattice(load_terrain("paper"))).plan(np.random.default_rng(0))
    >>> result.cost >= result.optimal.cost
    True
    """

    def __init__(self, lattice: PlaneLattice, params: ACO3DParams = ACO3DParams()) -> None:
        self.lattice = lattice
        self.params = params
        self.eta = heuristic(lattice, params)

    def initial_pheromone(self) -> np.ndarray:
        """(P, N) uniform ``tau0``."""
        return np.full((self.lattice.n_planes, self.lattice.n_states), self.params.tau0)

    def plan(
        self,
        rng: np.random.Generator,
        with_optimum: bool = True,
        tau_init: np.ndarray | None = None,
    ) -> Plan3DResult:
        """Run the colony with draws from ``rng``; also solve the exact DP unless ``with_optimum`` is False."""
        lat, prm = self.lattice, self.params
        tau = self.initial_pheromone() if tau_init is None else np.asarray(tau_init, dtype=np.float64)
        t0 = time.perf_counter()
        n_draws = prm.n_iterations * prm.n_ants * (lat.n_planes - 1)
        check_budget(
            n_draws,
            MAX_DRAWS,
            f"n_iterations: {prm.n_iterations} iterations x {prm.n_ants} ants x {lat.n_planes - 1} planes",
            "roulette draws",
        )
        rand = rng.random((prm.n_iterations, prm.n_ants, lat.n_planes - 1))
        states, total, best_it, history = aco_kernel(
            lat.succ, self.eta, lat.cost, tau, lat.start, rand, prm.alpha, prm.local_decay, prm.global_rate,
            prm.deposit, lat.cost_unit, prm.tau_min,
        )  # fmt: skip
        extra = {}
        if best_it >= 0 and prm.polish_width > 0:
            # ours: the exact best route within polish_width positions of the colony's (polish3d)
            extra["colony_cost"] = float(total)
            states, total = band_polish(lat.succ, lat.cost, states, lat.n_levels, int(prm.polish_width))
        elapsed = time.perf_counter() - t0
        if best_it < 0:
            # every roulette had weights of 0 (tau ** alpha underflowing, or no usable move)
            raise InputError(
                f"alpha: no ant reached the goal in {prm.n_iterations} iterations; the roulette weights "
                f"tau ** alpha * eta underflowed (alpha={prm.alpha}, tau_min={prm.tau_min}, "
                f"weights w_distance={prm.w_distance}, w_safety={prm.w_safety}, w_goal={prm.w_goal})"
            )
        optimal = solve_dp(lat) if with_optimum else None
        return Plan3DResult(
            path=lat.path_points(states),
            cost=float(total),
            best_iteration=int(best_it) + 1,
            history=history,
            elapsed_s=elapsed,
            states=states,
            optimal=optimal,
            extra=extra,
        )


def plan_march_coarse_to_fine(
    terrain: Terrain,
    start: Sequence[float],
    goal: Sequence[float],
    threats: Sequence[Threat] = (),
    model: MarchModel | None = None,
    params: ACO3DParams | None = None,
    rng: np.random.Generator | None = None,
    fine: PlaneLattice | None = None,
    with_optimum: bool = True,
) -> Plan3DResult:
    """March planning with a coarse-to-fine pheromone start (``params.init`` is ignored here).

    The coarse colony runs on a lattice ``coarse_factor`` times sparser in both directions;
    its route, interpolated plane by plane, raises the fine pheromone by ``coarse_boost``
    within one coarse lateral step of it.
    """
    if rng is None:
        raise InputError("rng: a seeded numpy Generator is required")
    model = MarchModel() if model is None else model
    params = ACO3DParams(init="coarse") if params is None else params
    f = params.coarse_factor
    fine = fine if fine is not None else march_lattice(terrain, start, goal, threats, model)
    t0 = time.perf_counter()
    base = model.plane_spacing or terrain.cell_size
    lat_base = model.lateral_spacing or terrain.cell_size
    coarse_model = replace(model, plane_spacing=base * f, lateral_spacing=lat_base * f)
    try:
        coarse = march_lattice(terrain, start, goal, threats, coarse_model)
    except ValueError:
        coarse = None  # too coarse to see a way through: fall back to a uniform start
    tau = np.full((fine.n_planes, fine.n_states), params.tau0)
    coarse_elapsed = 0.0
    if coarse is not None:
        coarse_result = ACO3D(coarse, params).plan(rng, with_optimum=False)
        coarse_elapsed = time.perf_counter() - t0
        # Lateral offset of the coarse route along the main axis, in fine lateral positions.
        s = np.linspace(0.0, 1.0, coarse.n_planes)
        coarse_lat = (coarse_result.states - coarse.start) * f
        fine_s = np.linspace(0.0, 1.0, fine.n_planes)
        centre = fine.start + np.interp(fine_s, s, coarse_lat)
        lat_idx = np.arange(fine.n_lateral)
        near = np.abs(lat_idx[None, :] - centre[:, None]) <= f
        tau[near] *= params.coarse_boost
    result = ACO3D(fine, params).plan(rng, with_optimum=with_optimum, tau_init=tau)
    return replace(
        result,
        elapsed_s=result.elapsed_s + coarse_elapsed,
        extra={**result.extra, "coarse_elapsed_s": coarse_elapsed},
    )


def warm_up_kernels() -> float:
    """Compile (or load from the numba cache) every 3D kernel on a tiny problem; returns the seconds it took."""
    from antmarch.planners.plane_lattice import book_lattice

    t0 = time.perf_counter()
    tiny = Terrain(np.zeros((3, 3)), 10.0)
    ACO3D(book_lattice(tiny, (2, 2), (2, 2), n_levels=3), ACO3DParams(n_ants=1, n_iterations=1)).plan(
        np.random.default_rng(0)
    )
    lat = march_lattice(tiny, (0.0, 10.0), (20.0, 10.0), (Threat((0.0, 0.0), 5.0, 1.0),))
    ACO3D(lat, ACO3DParams(n_ants=1, n_iterations=1, polish_width=1)).plan(np.random.default_rng(0))
    return time.perf_counter() - t0
