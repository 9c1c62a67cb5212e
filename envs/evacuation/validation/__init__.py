"""The crowd's validation: the RiMEA scenes and runs, the fundamental diagram, the RiMEA table and
``antmarch bench --crowd`` (JuPedSim beside antmarch).

The crowd scenes of the RiMEA suite (tests/test_rimea.py, examples/rimea.py) are built here, so
the tests, the example and the bench share one definition:

- :mod:`.rimea`: each RiMEA scene as scene JSON and each test's run of it (RiMEA 1, 6, 7, 9, 10,
  11, 12, 15 and Seyfried's bottleneck);
- :mod:`.diagram`: speed against density in a held periodic corridor (RiMEA 4), single file
  (RiMEA 16's ring), and the curves they are read against;
- :mod:`.table`: every check of tests/test_rimea.py measured for one model, as the table
  docs/crowd.md shows;
- :mod:`.bench`: ``antmarch bench --crowd``, RiMEA 9 in antmarch and in JuPedSim in one process.

Every public name of the four is importable from here.
"""

from __future__ import annotations

from antmarch.envs.evacuation.validation.bench import jupedsim_rimea9, print_bench, run, run_bench
from antmarch.envs.evacuation.validation.diagram import (
    FD_PERIOD,
    corridor_lattice,
    fd_corridor_scene,
    run_fundamental_diagram,
    run_periodic,
    run_single_file,
    seyfried_single_file_speed,
    sfpe_speed,
    weidmann_speed,
    worst_overlap,
)
from antmarch.envs.evacuation.validation.rimea import (
    bottleneck_scene,
    corner_scene,
    corridor_scene,
    crowd_env,
    flow_of,
    rect,
    rimea9_people,
    rimea9_scene,
    rimea10_people,
    rimea10_scene,
    rimea11_people,
    rimea11_scene,
    rimea12_scene,
    run_bottleneck,
    run_corner,
    run_rimea1,
    run_rimea7,
    run_rimea9,
    run_rimea10,
    run_rimea11,
    run_rimea12,
)
from antmarch.envs.evacuation.validation.table import RIMEA_MODELS, rimea_cells, rimea_checks

__all__ = [
    "FD_PERIOD",
    "RIMEA_MODELS",
    "bottleneck_scene",
    "corner_scene",
    "corridor_lattice",
    "corridor_scene",
    "crowd_env",
    "fd_corridor_scene",
    "flow_of",
    "jupedsim_rimea9",
    "print_bench",
    "rect",
    "rimea10_people",
    "rimea10_scene",
    "rimea11_people",
    "rimea11_scene",
    "rimea12_scene",
    "rimea9_people",
    "rimea9_scene",
    "rimea_cells",
    "rimea_checks",
    "run",
    "run_bench",
    "run_bottleneck",
    "run_corner",
    "run_fundamental_diagram",
    "run_periodic",
    "run_rimea1",
    "run_rimea10",
    "run_rimea11",
    "run_rimea12",
    "run_rimea7",
    "run_rimea9",
    "run_single_file",
    "seyfried_single_file_speed",
    "sfpe_speed",
    "weidmann_speed",
    "worst_overlap",
]
