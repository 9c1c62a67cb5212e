"""antmarch.planners: pure path planners on numpy arrays (numba in the hot loops).

2D: MAKLINK graph, Dijkstra, the textbook's basic ACO, Yan's improved ACO, our stronger
colony (``aco_plus``), and the exact
references (visibility-graph optimum, dynamic programming over link points). Start with
:func:`plan_2d`, or :func:`prepare_2d` to run several methods on one problem.

3D: the plane-by-plane lattice over a terrain (:func:`book_lattice` for the book's model,
:func:`march_lattice` for a march on the ground with cliffs and snipers), the 3D ACO
(:class:`ACO3D`; ``polish_width`` adds our band polish, :mod:`antmarch.planners.polish3d`)
and the exact optimum by dynamic programming (:func:`solve_dp`).
"""

from antmarch.planners.aco2d import (
    BasicACOParams,
    ColonyRun,
    ImprovedACOParams,
    PlusACOParams,
    guide_points,
    run_colony,
)
from antmarch.planners.aco3d import ACO3D, ACO3DParams, Plan3DResult, plan_march_coarse_to_fine
from antmarch.planners.dp3d import DPResult, solve_dp
from antmarch.planners.errors import InputError
from antmarch.planners.geometry import FreeSpace, free_space, path_length
from antmarch.planners.ksp import dijkstra_dense, dijkstra_sparse, k_shortest_paths
from antmarch.planners.link_points import LinkPoints, book_fractions, even_fractions, link_points
from antmarch.planners.maklink import MaklinkGraph, build_maklink
from antmarch.planners.maklink_build import auto_links
from antmarch.planners.optimal2d import point_set_optimum, visibility_optimum
from antmarch.planners.plan2d import Problem2D, plan_2d, prepare_2d
from antmarch.planners.plane_lattice import MarchModel, PlaneLattice, book_lattice, march_lattice
from antmarch.planners.result import METHODS_2D, PlanError, PlanResult
from antmarch.planners.terrain import Terrain, TerrainError
from antmarch.planners.threats import Threat

__all__ = [
    "InputError",
    "ACO3D",
    "ACO3DParams",
    "DPResult",
    "MarchModel",
    "Plan3DResult",
    "PlaneLattice",
    "Terrain",
    "TerrainError",
    "Threat",
    "book_lattice",
    "march_lattice",
    "plan_march_coarse_to_fine",
    "solve_dp",
    "METHODS_2D",
    "BasicACOParams",
    "ColonyRun",
    "FreeSpace",
    "ImprovedACOParams",
    "PlusACOParams",
    "LinkPoints",
    "MaklinkGraph",
    "PlanError",
    "PlanResult",
    "Problem2D",
    "auto_links",
    "book_fractions",
    "build_maklink",
    "dijkstra_dense",
    "dijkstra_sparse",
    "even_fractions",
    "free_space",
    "guide_points",
    "k_shortest_paths",
    "link_points",
    "path_length",
    "plan_2d",
    "point_set_optimum",
    "prepare_2d",
    "run_colony",
    "visibility_optimum",
]
