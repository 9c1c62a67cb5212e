"""antmarch.planners: pure path planners on numpy arrays (numba in the hot loops).

2D: MAKLINK graph, Dijkstra, the textbook's basic ACO, Yan's improved ACO, our stronger
colony (``aco_plus``), and the exact
references (visibility-graph optimum, dynamic programming over link points). Start with
:func:`plan_2d`, or :func:`prepare_2d` to run several methods on one problem.

3D: the plane-by-plane lattice over a terrain (:func:`book_lattice` for the book's model,
:func:`march_lattice` for a march on the ground with cliffs and snipers), the 3D ACO
(:class:`ACO3D`; ``polish_width`` adds our band polish, :mod:`antmarch.planners.polish3d`)
and the exact optimum by dynamic programming (:func:`solve_dp`).

The names below, and the submodules, are imported on first use, so an env that needs one planner
loads that planner alone.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from typing import TYPE_CHECKING, Any

# name -> the submodule that defines it
_EXPORTS = {
    "InputError": "antmarch.planners.errors",
    "ACO3D": "antmarch.planners.aco3d",
    "ACO3DParams": "antmarch.planners.aco3d",
    "DPResult": "antmarch.planners.dp3d",
    "MarchModel": "antmarch.planners.plane_lattice",
    "Plan3DResult": "antmarch.planners.aco3d",
    "PlaneLattice": "antmarch.planners.plane_lattice",
    "Terrain": "antmarch.planners.terrain",
    "TerrainError": "antmarch.planners.terrain",
    "Threat": "antmarch.planners.threats",
    "book_lattice": "antmarch.planners.plane_lattice",
    "march_lattice": "antmarch.planners.plane_lattice",
    "plan_march_coarse_to_fine": "antmarch.planners.aco3d",
    "solve_dp": "antmarch.planners.dp3d",
    "METHODS_2D": "antmarch.planners.result",
    "BasicACOParams": "antmarch.planners.aco2d",
    "ColonyRun": "antmarch.planners.aco2d",
    "FreeSpace": "antmarch.planners.geometry",
    "ImprovedACOParams": "antmarch.planners.aco2d",
    "PlusACOParams": "antmarch.planners.aco2d",
    "LinkPoints": "antmarch.planners.link_points",
    "MaklinkGraph": "antmarch.planners.maklink",
    "PlanError": "antmarch.planners.result",
    "PlanResult": "antmarch.planners.result",
    "Problem2D": "antmarch.planners.plan2d",
    "auto_links": "antmarch.planners.maklink_build",
    "book_fractions": "antmarch.planners.link_points",
    "build_maklink": "antmarch.planners.maklink",
    "dijkstra_dense": "antmarch.planners.ksp",
    "dijkstra_sparse": "antmarch.planners.ksp",
    "even_fractions": "antmarch.planners.link_points",
    "free_space": "antmarch.planners.geometry",
    "guide_points": "antmarch.planners.aco2d",
    "k_shortest_paths": "antmarch.planners.ksp",
    "link_points": "antmarch.planners.link_points",
    "path_length": "antmarch.planners.geometry",
    "plan_2d": "antmarch.planners.plan2d",
    "point_set_optimum": "antmarch.planners.optimal2d",
    "prepare_2d": "antmarch.planners.plan2d",
    "run_colony": "antmarch.planners.aco2d",
    "visibility_optimum": "antmarch.planners.optimal2d",
}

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

if TYPE_CHECKING:  # the static view of the names that __getattr__ gives at run time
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


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module), name)
    elif not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The package, keeping an exported name that is also a submodule's name (``link_points``) bound
    to the export: Python binds a submodule to its package's attribute when it first loads it, which
    would otherwise turn ``antmarch.planners.link_points`` from the function into the module."""

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and value.__name__ == _EXPORTS.get(name):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
