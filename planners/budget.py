"""Budgets: every size a parameter implies is estimated before anything of that size is allocated.

A grid of cells, a set of points, a table of random draws, a frame of pixels: each comes from
one or two parameters (a cell size over a scene, a segment length along a link, a population
times a number of iterations). :func:`check_budget` compares the estimate with the limit of
its kind before the allocation, and past the limit raises a ``ValueError`` that says which
parameter, what it implies and the limit, e.g.::

    sensors.field_cell: 0.001 m over a 200 x 200 m scene implies 4e+10 cells of the exit
    distance field, over the limit of 4000000

The limits (all documented here, one place for the whole package):

=================  ============  ===============================================================
name               limit         what it bounds
=================  ============  ===============================================================
``MAX_CELLS``      4e6           cells (nodes) of one grid: the exit distance field, a walking
                                 terrain, a terrain heightmap
``MAX_POINTS``     1e6           points of one generated set: division points on the MAKLINK
                                 links, candidate spawn points across one lane
``MAX_EDGES``      2e7           edges (planes x positions x moves) of a 3D planning lattice
``MAX_DRAWS``      5e7           random numbers a colony draws up front (400 MB of float64)
``MAX_WORK``       2e9           elementary tests of one set-up loop (cells x wall segments)
``MAX_VERTICES``   1e5           vertices of all the polygons of one scene
``MAX_PLAN_VERTICES`` 5000     obstacle vertices of one 2D planning problem for the MAKLINK
                                 planners (graph, Dijkstra, colonies)
``MAX_VISIBILITY_VERTICES`` 1000  obstacle vertices for the visibility-graph optimum
                                 (``optimal``; its time grows with the cube of the vertices)
``MAX_POLYGONS``   2000          polygons (obstacles, exits, fires, spawn regions) of one scene
``MAX_PIXELS``     1.7e7         pixels of one rendered frame (a side of 4096 px)
``MAX_AGENTS``     1e5           agents of one env (n_groups x (1 + n_followers))
``MAX_CORRIDORS``  1000          MAKLINK link sequences a colony searches or ranks (Yen's k
                                 shortest paths: seconds at the limit)
``MAX_LANES``      1e5           spawn lanes laid across one spawn region
``MAX_GROWTHS``    1000          times a spawn region may grow by ``spawn.grow_step``
``MAX_SUBSTEPS``   1000          fire growth events within one env step
=================  ============  ===============================================================

A step of an env or a colony iteration therefore costs at most seconds, never minutes, and
nothing asks for gigabytes.
"""

from __future__ import annotations

import math

from antmarch.planners.errors import InputError

__all__ = [
    "MAX_AGENTS",
    "MAX_CELLS",
    "MAX_CORRIDORS",
    "MAX_DRAWS",
    "MAX_EDGES",
    "MAX_GROWTHS",
    "MAX_LANES",
    "MAX_PIXELS",
    "MAX_POINTS",
    "MAX_PLAN_VERTICES",
    "MAX_VISIBILITY_VERTICES",
    "MAX_POLYGONS",
    "MAX_SUBSTEPS",
    "MAX_VERTICES",
    "MAX_WORK",
    "BudgetError",
    "check_budget",
    "grid_size",
]

MAX_CELLS = 4_000_000
MAX_POINTS = 1_000_000
MAX_DRAWS = 50_000_000
MAX_EDGES = 20_000_000
MAX_WORK = 2_000_000_000
MAX_VERTICES = 100_000
MAX_POLYGONS = 2_000
MAX_PLAN_VERTICES = 5_000
MAX_VISIBILITY_VERTICES = 1_000
MAX_PIXELS = 4096 * 4096
MAX_SUBSTEPS = 1_000
MAX_LANES = 100_000
MAX_AGENTS = 100_000
MAX_CORRIDORS = 1_000
MAX_GROWTHS = 1_000


class BudgetError(InputError):
    """A parameter implies a size past its budget; the message names the parameter."""


def check_budget(amount: float, limit: float, field: str, implies: str, verb: str = "implies") -> None:
    """Raise :class:`BudgetError` if ``amount`` (an estimate, may be a float or inf) exceeds ``limit``.

    ``field`` names the parameter (and its value), ``implies`` what the amount counts, e.g.
    ``check_budget(n, MAX_CELLS, "sensors.field_cell: 0.001 m over a 200 x 200 m scene",
    "cells of the exit distance field")``.
    """
    if not (amount <= limit):  # NaN and inf fail too
        raise BudgetError(f"{field} {verb} {_fmt(amount)} {implies}, over the limit of {_fmt(limit)}")


def grid_size(extent: float, cell: float) -> float:
    """Cells along a side of ``extent`` at ``cell`` (>= 1), as a float so that no estimate overflows."""
    if not (cell > 0) or not math.isfinite(extent):
        return math.inf
    n = math.ceil(extent / cell) if extent / cell < 1e300 else math.inf
    return max(1.0, float(n))


def _fmt(x: float) -> str:
    if isinstance(x, int) or (math.isfinite(x) and x == int(x) and abs(x) < 1e6):
        return f"{int(x)}"
    return f"{x:.3g}"
