"""One entry point for the 2D planners: ``plan_2d``, and ``Problem2D`` to share the set-up.

A :class:`Problem2D` holds what the methods share (the free space, the MAKLINK graph,
the continuous optimum, the corridors), each built once on first use; ``solve`` runs one
method and returns a :class:`~antmarch.planners.result.PlanResult` whose ``elapsed_s`` is
the time of that method on the prepared problem.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from antmarch.planners.aco2d import BasicACOParams, ImprovedACOParams, PlusACOParams, run_colony
from antmarch.planners.budget import MAX_PLAN_VERTICES, MAX_VISIBILITY_VERTICES, check_budget
from antmarch.planners.geometry import (
    DEFAULT_CLEARANCE_JOIN,
    FreeSpace,
    build_free_space,
    check_bounds,
    check_point,
    check_polygons,
    path_length,
)
from antmarch.planners.link_points import LinkPoints, book_fractions, even_fractions, link_points
from antmarch.planners.maklink import MaklinkGraph, build_maklink
from antmarch.planners.optimal2d import _dp_over_links, point_set_optimum, visibility_optimum
from antmarch.planners.result import METHODS_2D, PlanError, PlanResult, relative_gap
from antmarch.planners.validation import is_count

__all__ = ["Problem2D", "plan_2d", "prepare_2d"]


@dataclass(eq=False)
class Problem2D:
    """A 2D planning problem; build it with :func:`prepare_2d`."""

    polygons: list[np.ndarray]
    bounds: tuple[float, float, float, float]
    start: np.ndarray
    goal: np.ndarray
    links: np.ndarray | None
    clearance: float
    free: FreeSpace
    _corridors: dict[tuple[int, int], tuple[list[tuple[int, ...]], np.ndarray]] = field(
        default_factory=dict, repr=False
    )

    @classmethod
    def from_scene(cls, scene: Any, *, clearance: float | None = None) -> Problem2D:
        """From an object with ``polygons``, ``bounds``, ``start``, ``goal``, ``links``, ``clearance``."""
        c = scene.clearance if clearance is None else clearance
        return prepare_2d(
            scene.polygons, scene.bounds, scene.start, scene.goal, links=scene.links, clearance=c
        )

    @cached_property
    def graph(self) -> MaklinkGraph:
        """The MAKLINK graph (links built automatically when none were given)."""
        return build_maklink(
            self.polygons,
            self.bounds,
            self.start,
            self.goal,
            links=self.links,
            clearance=self.clearance,
            free=self.free,
        )

    @cached_property
    def optimal(self) -> PlanResult:
        """The continuous optimum (visibility graph)."""
        return self.solve("optimal")

    def corridors(self, keep: int, pool: int) -> tuple[list[tuple[int, ...]], np.ndarray]:
        """Dijkstra's link sequence, then the best ``keep - 1`` others of the ``pool`` shortest.

        The pool is ranked by its coarse length, the best path through only the end points
        and the midpoint of each link; returns the sequences and their coarse lengths (cached).
        """
        key = (keep, pool)
        if key not in self._corridors:
            seqs = self.graph.link_sequences(max(pool, keep))
            coarse = link_points(self.graph, seqs, _coarse_fractions)
            lengths, _ = _dp_over_links(
                coarse.pts,
                coarse.npts,
                coarse.nlinks,
                coarse.start,
                coarse.goal,
                coarse.passable,
                coarse.trusted,
            )
            order = [0] + [
                int(i) for i in np.argsort(lengths[1:], kind="stable") + 1 if np.isfinite(lengths[i])
            ]
            self._corridors[key] = ([seqs[i] for i in order[:keep]], lengths[order[:keep]])
        return self._corridors[key]

    def solve(
        self,
        method: str,
        *,
        rng: np.random.Generator | None = None,
        seed: int | None = None,
        params: BasicACOParams | ImprovedACOParams | PlusACOParams | None = None,
        with_optimum: bool = True,
    ) -> PlanResult:
        """Run ``method`` (one of ``METHODS_2D``); ACO methods need ``rng`` or ``seed``.

        With ``with_optimum`` the result carries its gap to the continuous optimum.
        """
        solver = _SOLVERS.get(method) if method in METHODS_2D else None
        if solver is None:
            raise PlanError(f"method: unknown method {method!r}; choose from {', '.join(METHODS_2D)}")
        result = solver(self, method, rng, seed, params)
        return self._with_gap(result) if with_optimum and method != "optimal" else result

    def _solve_optimal(self, method, rng, seed, params) -> PlanResult:
        n_vertices = sum(len(p) for p in self.polygons)
        check_budget(
            n_vertices,
            MAX_VISIBILITY_VERTICES,
            f"polygons: {len(self.polygons)} obstacles with {n_vertices} vertices",
            "vertices for the visibility-graph optimum (it grows with the cube of it; "
            "the MAKLINK planners take more, with with_optimum=False)",
        )
        t0 = time.perf_counter()
        path = visibility_optimum(self.free, self.start, self.goal)
        elapsed = time.perf_counter() - t0
        length = path_length(path)
        return PlanResult("optimal", path, length, elapsed, optimal_length=length, gap_to_optimal=0.0)

    def _solve_dijkstra(self, method, rng, seed, params) -> PlanResult:
        graph = self.graph
        if params is not None:
            raise PlanError("params: dijkstra takes no parameters")
        t0 = time.perf_counter()
        seq = graph.dijkstra()
        elapsed = time.perf_counter() - t0
        path = graph.nodes[seq].copy()
        legs = np.hypot(*np.diff(path, axis=0).T)
        extras = {
            "leg_lengths": legs.tolist(),
            # what the textbook's code prints: it leaves the last two legs out (181 m on the station)
            "book_length": float(np.sum(legs[:-2])) if len(legs) > 2 else 0.0,
        }
        seq_links = tuple(i - 1 for i in seq[1:-1])
        return PlanResult(
            "dijkstra", path, path_length(path), elapsed, link_sequence=seq_links, extras=extras
        )

    def _solve_colony(self, method, rng, seed, params) -> PlanResult:
        graph = self.graph
        rng = _generator(rng, seed)
        kind = _COLONIES[method][0]
        params = kind() if params is None else params
        if type(params) is not kind:
            raise PlanError(f"params: {method} takes {kind.__name__}, got {type(params).__name__}")
        if np.array_equal(self.start, self.goal):
            # already there: the colony has nothing to choose, and eq. 3's 1/L* is undefined
            return PlanResult(
                method, np.vstack([self.start, self.goal]), 0.0, 0.0, best_iteration=1,
                history=np.zeros(params.n_iterations), point_set_optimum=0.0, gap_to_point_set=0.0,
                link_sequence=(),
            )  # fmt: skip
        t0 = time.perf_counter()
        dijkstra_seq = graph.dijkstra()
        points, corridor_lengths = self._points(method, params)
        ref = path_length(graph.nodes[dijkstra_seq])
        run = run_colony(points, params, rng, reference_length=ref, corridor_lengths=corridor_lengths)
        elapsed = time.perf_counter() - t0
        path = _drop_repeats(points.path(run.corridor, run.choice))
        length = path_length(path)
        dp_len, _, _ = point_set_optimum(points)
        return PlanResult(
            method, path, length, elapsed, best_iteration=run.best_iteration, history=run.history,
            point_set_optimum=dp_len, gap_to_point_set=relative_gap(length, dp_len),
            link_sequence=points.sequences[run.corridor],
        )  # fmt: skip

    def link_points(
        self, method: str, params: BasicACOParams | ImprovedACOParams | PlusACOParams | None = None
    ) -> LinkPoints:
        """The division points colony ``method`` searches (its corridors, its points on their links)."""
        if method not in _COLONIES:
            raise PlanError(f"method: {method!r} is not a colony; choose from {', '.join(_COLONIES)}")
        return self._points(method, _COLONIES[method][0]() if params is None else params)[0]

    def _points(self, method: str, params) -> tuple[LinkPoints, np.ndarray | None]:
        return _COLONIES[method][1](self, params)

    def _dijkstra_points(self, fractions) -> tuple[LinkPoints, None]:
        graph = self.graph
        dijkstra_seq = tuple(i - 1 for i in graph.dijkstra()[1:-1])
        return link_points(graph, [dijkstra_seq], fractions), None

    def _book_points(self, params: BasicACOParams) -> tuple[LinkPoints, None]:
        return self._dijkstra_points(book_fractions)

    def _even_points(self, params: ImprovedACOParams) -> tuple[LinkPoints, None]:
        return self._dijkstra_points(lambda n: even_fractions(n, params.zeta))

    def _corridor_points(self, params: PlusACOParams) -> tuple[LinkPoints, np.ndarray]:
        seqs, corridor_lengths = self.corridors(params.n_corridors, params.corridor_pool)
        return link_points(self.graph, seqs, lambda n: even_fractions(n, params.zeta)), corridor_lengths

    def _with_gap(self, result: PlanResult) -> PlanResult:
        opt = self.optimal.length
        return replace(result, optimal_length=opt, gap_to_optimal=relative_gap(result.length, opt))


# each colony: its parameters, and the division points it searches (the seed's corridor or ours)
_COLONIES = {
    "aco_basic": (BasicACOParams, Problem2D._book_points),
    "aco_improved": (ImprovedACOParams, Problem2D._even_points),
    "aco_plus": (PlusACOParams, Problem2D._corridor_points),
}
_SOLVERS = {
    "optimal": Problem2D._solve_optimal,
    "dijkstra": Problem2D._solve_dijkstra,
    **dict.fromkeys(_COLONIES, Problem2D._solve_colony),
}


def _generator(rng: np.random.Generator | None, seed: int | None) -> np.random.Generator:
    """The caller's generator, or a new one seeded with ``seed`` (not both)."""
    if seed is not None and not is_count(seed, 0):
        raise PlanError(f"seed: expected an integer >= 0 or None, got {seed!r}")
    if rng is not None and not isinstance(rng, np.random.Generator):
        raise PlanError(f"rng: expected a numpy Generator or None, got {type(rng).__name__}")
    if rng is None:
        return np.random.default_rng(seed)
    if seed is not None:
        raise PlanError("seed: give either rng or seed, not both")
    return rng


def _coarse_fractions(length: float) -> np.ndarray:
    return np.array([0.0, 0.5, 1.0])


def _drop_repeats(path: np.ndarray) -> np.ndarray:
    """The path without consecutive repeated points (two links meeting at the corner it turns on)."""
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.any(path[1:] != path[:-1], axis=1)
    return path[keep].copy()


def prepare_2d(
    polygons: Sequence[ArrayLike],
    bounds: Sequence[float],
    start: ArrayLike,
    goal: ArrayLike,
    *,
    links: ArrayLike | None = None,
    clearance: float = 0.0,
    clearance_join: str = DEFAULT_CLEARANCE_JOIN,
) -> Problem2D:
    """Validate the inputs and build the free space of a 2D problem.

    ``clearance_join`` shapes the grown corners (:func:`~antmarch.planners.geometry.free_space`'s
    ``join``): "mitre" (the default) plans large scenes with a clearance faster than "round",
    whose several vertices per corner each add MAKLINK links.
    """
    start = check_point(start, "start")
    goal = check_point(goal, "goal")
    polys = check_polygons(polygons)
    n_vertices = sum(len(p) for p in polys)
    check_budget(
        n_vertices,
        MAX_PLAN_VERTICES,
        f"polygons: {len(polys)} obstacles with {n_vertices} vertices",
        "vertices for the MAKLINK planners",
    )
    free = build_free_space(polys, check_bounds(bounds), clearance, (start, goal), clearance_join)
    for name, p in (("start", start), ("goal", goal)):
        if not free.contains(p):
            raise PlanError(f"{name}: {p.tolist()} is not in the free space (clearance={free.clearance})")
    arr_links = None if links is None else np.asarray(links, dtype=np.float64)
    return Problem2D(polys, free.bounds, start, goal, arr_links, float(clearance), free)


def plan_2d(
    polygons: Sequence[ArrayLike],
    bounds: Sequence[float],
    start: ArrayLike,
    goal: ArrayLike,
    method: str = "aco_improved",
    *,
    links: ArrayLike | None = None,
    clearance: float = 0.0,
    clearance_join: str = DEFAULT_CLEARANCE_JOIN,
    rng: np.random.Generator | None = None,
    seed: int | None = None,
    params: BasicACOParams | ImprovedACOParams | PlusACOParams | None = None,
) -> PlanResult:
    """Plan a 2D path from ``start`` to ``goal`` around ``polygons`` ((k, 2) arrays) in ``bounds``.

    ``method`` is ``dijkstra``, ``aco_basic``, ``aco_improved`` (Yan's colony as the seed
    writes it), ``aco_plus`` (ours, stronger) or ``optimal``. ``links``
    are the MAKLINK free links ((m, 2, 2)); they are built when None. ``clearance`` is
    the distance kept from obstacles and border, ``clearance_join`` the shape of the grown
    corners ("mitre", the default, or "round"; see :func:`prepare_2d`). Randomness comes from ``rng`` (or a new
    generator seeded with ``seed``).
    """
    problem = prepare_2d(
        polygons, bounds, start, goal, links=links, clearance=clearance, clearance_join=clearance_join
    )
    return problem.solve(method, rng=rng, seed=seed, params=params)
