"""``antmarch bench --crowd``: RiMEA 9 in antmarch and in JuPedSim, side by side.

It runs RiMEA 9 (``--counts`` people, 200 by default, drawn once, the same start positions for
all) with all doors open and with L1 and L2 closed, in antmarch (each operational model) and in
JuPedSim's CollisionFreeSpeedModel (each person walking to its nearest open door, dt 0.01 s
against antmarch's 0.1 s), in this process, the simulators taking turns run by run, and prints
the evacuation times, the flow out of the room (P/s: (n - 1) over the span of the exit times),
agent-steps/s (medians over the runs) and the ratio of simulated seconds per wall second.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from antmarch.envs.evacuation.validation.rimea import (
    RIMEA9_DOORS,
    flow_of,
    rimea9_people,
    rimea9_scene,
    run_rimea9,
)
from antmarch.planners.errors import InputError

__all__ = ["jupedsim_rimea9", "print_bench", "run", "run_bench"]


# -- JuPedSim ------------------------------------------------------------------------------------
# JuPedSim's people: the speed model's body (0.2 m) and JuPedSim's own default time gap (1 s,
# fitted to single-file walking). With the speed model's 0.55 s JuPedSim's crowd of 1000 locks
# in the doors as ours did under the same rule for who is ahead (docs/crowd.md), so it keeps its own.
JUPEDSIM_PERSON = {"radius": 0.2, "time_gap": 1.0}


def jupedsim_rimea9(
    people: np.ndarray,
    closed: tuple[str, ...] = (),
    radius: float = JUPEDSIM_PERSON["radius"],
    time_gap: float = JUPEDSIM_PERSON["time_gap"],
) -> dict:
    """RiMEA 9 in JuPedSim's CollisionFreeSpeedModel (dt 0.01 s, the step its documentation
    asks to keep), the same room and people, each walking to its nearest open door's exit at
    1.34 m/s with the body ``radius`` (m) and ``time_gap`` (s)."""
    import jupedsim as jps
    import shapely
    from shapely.geometry import Polygon, box

    scene = rimea9_scene()
    walk = box(*scene["bounds"]).difference(
        shapely.union_all([Polygon(o["polygon"]) for o in scene["obstacles"]])
    )
    sim = jps.Simulation(model=jps.CollisionFreeSpeedModel(), geometry=walk, dt=0.01)
    targets = {}
    for e in scene["exits"]:
        if e["name"] in closed:
            continue
        sid = sim.add_exit_stage(e["polygon"])
        targets[e["name"]] = (sid, sim.add_journey(jps.JourneyDescription([sid])))
    names = list(targets)
    centres = np.array([[0.25 if RIMEA9_DOORS[k][0] == 0 else 31.75, RIMEA9_DOORS[k][1]] for k in names])
    for p in people:
        k = names[int(np.hypot(*(centres - p).T).argmin())]
        sid, jid = targets[k]
        sim.add_agent(
            jps.CollisionFreeSpeedModelAgentParameters(
                journey_id=jid,
                stage_id=sid,
                position=(float(p[0]), float(p[1])),
                radius=radius,
                desired_speed=1.34,
                time_gap=time_gap,
            )
        )
    exit_times: list[float] = []
    agent_steps = 0
    t0 = time.perf_counter()
    while sim.agent_count() > 0 and sim.elapsed_time() < 2000:
        agent_steps += sim.agent_count()
        sim.iterate()
        gone = len(sim.removed_agents())
        if gone:
            exit_times += [sim.elapsed_time()] * gone
    wall = time.perf_counter() - t0
    return {
        "time": float(sim.elapsed_time()),
        "evacuated": len(exit_times),
        "flow": flow_of(exit_times),
        "wall": wall,
        "agent_steps": agent_steps,
        "sim_seconds": float(sim.elapsed_time()),
    }


SIMS = {
    "antmarch social force": {"model": "social_force"},
    "antmarch speed": {"model": "speed"},
}


def run_bench(n: int = 1000, runs: int = 3, seed: int = 0) -> dict:
    """RiMEA 9 in antmarch (each operational model) and JuPedSim, open and with L1 and L2
    closed: medians over ``runs``, the sims taking turns run by run."""
    try:
        import jupedsim  # noqa: F401
    except ImportError:
        raise InputError("--crowd: JuPedSim is not installed; pip install 'antmarch[crowd]'") from None
    people = rimea9_people(n, seed)
    out: dict = {"n": n, "runs": runs, "cases": {}}
    sims = [(name, lambda p, c, d=dyn: run_rimea9(p, c, **d)) for name, dyn in SIMS.items()]
    sims.append(("JuPedSim", jupedsim_rimea9))
    for label, closed in (("4 doors", ()), ("L1, L2 closed", ("L1", "L2"))):
        case = {}
        runs_of: dict[str, list[dict]] = {name: [] for name, _ in sims}
        # the sims take turns, run by run, so a change in the machine's load falls on each alike
        for k in range(runs):
            for name, fn in sims:
                r = fn(people, closed)
                runs_of[name].append(r)
                # progress on stderr: a long bench shows each run as it ends
                print(
                    f"{label}, {name}, run {k + 1}/{runs}: evacuated {r['evacuated']} in {r['time']:.1f} s "
                    f"(wall {r['wall']:.1f} s)",
                    file=sys.stderr,
                    flush=True,
                )
        for name, rs in runs_of.items():
            case[name] = {
                "time": statistics.median(r["time"] for r in rs),
                "flow": statistics.median(r["flow"] for r in rs),
                "evacuated": rs[0]["evacuated"],
                "agent_steps_per_s": statistics.median(r["agent_steps"] / r["wall"] for r in rs),
                "sim_s_per_wall_s": statistics.median(r["sim_seconds"] / r["wall"] for r in rs),
            }
            if name in SIMS:
                case[name]["doors"] = rs[0]["doors"]
        out["cases"][label] = case
    return out


def print_bench(result: dict) -> None:
    import jupedsim

    print(
        f"RiMEA 9: {result['n']} people in a 30 m x 20 m room, four 1 m doors; medians of {result['runs']} runs. "
        "antmarch evacuation_v0 (dt 0.1 s; social force: r 0.25 m; speed model: r 0.2 m, 2 substeps) vs "
        f"JuPedSim {jupedsim.__version__} CollisionFreeSpeedModel (dt 0.01 s, r {JUPEDSIM_PERSON['radius']} m, "
        f"time gap {JUPEDSIM_PERSON['time_gap']} s, JuPedSim's default), same start positions, "
        "same process."
    )
    print(
        "| case | sim | evacuated | evacuation time (s) | flow out (P/s) | agent-steps/s | sim s per wall s |"
    )
    print("|---|---|---|---|---|---|---|")
    for label, case in result["cases"].items():
        for name, r in case.items():
            print(
                f"| {label} | {name} | {r['evacuated']} | {r['time']:.1f} | {r['flow']:.2f} | "
                f"{r['agent_steps_per_s']:,.0f} | {r['sim_s_per_wall_s']:.1f} |"
            )
    cases = list(result["cases"].values())
    for name in cases[0]:
        print(
            f"{name}: t(L1, L2 closed) / t(4 doors) = {cases[1][name]['time'] / cases[0][name]['time']:.2f}"
        )
    for name in SIMS:
        ratios = [c[name]["sim_s_per_wall_s"] / c["JuPedSim"]["sim_s_per_wall_s"] for c in cases]
        print(
            f"{name} / JuPedSim, simulated seconds per wall second: "
            + ", ".join(f"{r:.1f}x" for r in ratios)
            + " (agent-steps are not the same unit: JuPedSim takes 10 steps per antmarch step)"
        )
    for name in SIMS:
        print(
            f"{name} people per door (4 doors): "
            + ", ".join(f"{k} {v}" for k, v in cases[0][name]["doors"].items())
        )


# The crowd bench's defaults, kept within a few minutes: JuPedSim's cost grows with the square of
# the people (more of them, and a longer evacuation); --counts 1000 is the full RiMEA 9.
DEFAULT_PEOPLE = 200
DEFAULT_RUNS = 3


def run(args: argparse.Namespace) -> dict:
    """``antmarch bench --crowd``: people from the last of ``--counts`` (default
    ``DEFAULT_PEOPLE``), ``--runs`` runs (default ``DEFAULT_RUNS``)."""
    runs = getattr(args, "runs", None)
    runs = DEFAULT_RUNS if runs is None else runs
    if runs < 3:
        raise InputError(f"--runs: medians need at least 3 runs, got {runs}")
    counts = getattr(args, "counts", None) or [DEFAULT_PEOPLE]
    if counts[-1] < 2:
        raise InputError(f"--counts: the crowd bench needs at least 2 people, got {counts[-1]}")
    return run_bench(n=int(counts[-1]), runs=runs, seed=getattr(args, "seed", 0))
