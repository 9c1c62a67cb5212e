"""Benchmark the 3D planners; medians over repeated runs after a warm-up.

- ACO3D, 20 ants x 120 iterations, paper terrain, book model (target <= 20 ms);
- the exact DP on the same lattice (target <= 5 ms), beside scipy's Dijkstra on the same DAG;
- a march over a 21 km x 21 km generated map at 100 m with two sniper zones: lattice
  building, DP and the coarse-to-fine colony (target: well under a second in total);
- the JIT warm-up: loading the cached kernels in a new process, and compiling them cold.

    python examples/bench_plan3d.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from antmarch.envs.terrains import load_terrain_spec
from antmarch.planners.aco3d import ACO3D, ACO3DParams, plan_march_coarse_to_fine, warm_up_kernels
from antmarch.planners.dp3d import solve_dp
from antmarch.planners.plane_lattice import book_lattice, march_lattice
from antmarch.planners.threats import Threat


def median_ms(fn, repeats: int) -> tuple[float, object]:
    out = fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times), out


def warmup_in_new_process(cold: bool) -> float:
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        if cold:
            env["NUMBA_CACHE_DIR"] = cache  # an empty cache: every kernel compiles
        code = "from antmarch.planners.aco3d import warm_up_kernels; print(warm_up_kernels())"
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
        )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    n = max(5, args.repeats)
    warm_up_kernels()

    paper = load_terrain_spec("paper").terrain
    lat = book_lattice(paper)
    colony = ACO3D(lat, ACO3DParams())
    aco_ms, res = median_ms(lambda: colony.plan(np.random.default_rng(0), with_optimum=False), n)
    dp_ms, opt = median_ms(lambda: solve_dp(lat), n)
    print(
        f"paper/book  ACO3D 20 ants x 120 iterations: median {aco_ms:.2f} ms (target <= 20 ms), cost {res.cost:.4f}"
    )
    print(
        f"paper/book  exact DP:                       median {dp_ms:.3f} ms (target <= 5 ms), cost {opt.cost:.4f}"
    )
    try:
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import dijkstra

        n_s = lat.n_states
        p, s, m = np.nonzero(lat.succ >= 0)
        rows = p * n_s + s
        cols = (p + 1) * n_s + lat.succ[p, s, m]
        graph = csr_matrix((lat.cost[p, s, m], (rows, cols)), shape=(lat.n_planes * n_s,) * 2)
        goal = (lat.n_planes - 1) * n_s + lat.goal
        sp_ms, dist = median_ms(lambda: dijkstra(graph, indices=lat.start), n)
        print(
            f"paper/book  scipy dijkstra on the same DAG: median {sp_ms:.3f} ms, cost {dist[goal]:.4f}; "
            f"DP is {sp_ms / dp_ms:.1f}x faster"
        )
    except ImportError:
        print("scipy not installed: no peer figure for the DP")

    spec = load_terrain_spec("generated:1")
    t = spec.terrain
    # Snipers on the unthreatened optimum, a third and two thirds of the way, so they matter.
    free = solve_dp(march_lattice(t, spec.start, spec.goal)).path
    k = len(free)
    threats = (Threat(tuple(free[k // 3, :2]), 3000.0, 2.0), Threat(tuple(free[2 * k // 3, :2]), 3000.0, 2.0))
    lat_ms, big = median_ms(lambda: march_lattice(t, spec.start, spec.goal, threats), n)
    big_dp_ms, big_opt = median_ms(lambda: solve_dp(big), n)
    c2f_ms, big_res = median_ms(
        lambda: plan_march_coarse_to_fine(t, spec.start, spec.goal, threats, rng=np.random.default_rng(0), fine=big,
                                          with_optimum=False), n)  # fmt: skip
    uni_ms, uni_res = median_ms(lambda: ACO3D(big).plan(np.random.default_rng(0), with_optimum=False), n)
    total = lat_ms + big_dp_ms + uni_ms
    print(
        f"21 km x 21 km at 100 m ({t.shape[0]}x{t.shape[1]} nodes, lattice {big.n_planes} planes x {big.n_states} "
        f"positions), 2 snipers:"
    )
    print(
        f"  free-route optimum {solve_dp(march_lattice(t, spec.start, spec.goal)).cost:.1f}; with the snipers:"
    )
    print(f"  lattice (heights, cliffs, line of sight, edges): median {lat_ms:.1f} ms")
    print(
        f"  exact DP:                                       median {big_dp_ms:.2f} ms, cost {big_opt.cost:.1f}"
    )
    print(
        f"  ACO3D coarse-to-fine 20 x 120:                  median {c2f_ms:.1f} ms, cost {big_res.cost:.1f}, "
        f"gap {100 * (big_res.cost / big_opt.cost - 1):.2f}%"
    )
    print(
        f"  ACO3D uniform start 20 x 120:                   median {uni_ms:.1f} ms, cost {uni_res.cost:.1f}, "
        f"gap {100 * (uni_res.cost / big_opt.cost - 1):.2f}%"
    )
    print(f"  march plan total (lattice + DP + uniform-start ACO, the CLI default): {total:.1f} ms")
    print(f"JIT warm-up in a new process: {warmup_in_new_process(cold=False):.2f} s from the cache, "
          f"{warmup_in_new_process(cold=True):.2f} s compiling cold")  # fmt: skip


if __name__ == "__main__":
    main()
