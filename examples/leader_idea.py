"""The paper's leader idea, measured: one leader plans for its group, or every agent plans its own route.

    python examples/leader_idea.py --seeds 20 --sizes 5,10,20 [--record]

"When we calculate the path of a leader agent, other agents would follow the leader. By this
way, it can improve the computational efficiency in the large-scale scene" (Yan 2017). The
paper claims the saving and never measures it. Here the ``aco`` team (the improved-ACO leader
plans once; its followers walk its trail) and the ``independent`` team (every agent plans its
own improved-ACO route) evacuate the station, for groups of each size, on the same seeds.

For each group size the table gives the planning CPU seconds of the whole group (the planning
thread's CPU time around every planning call, JIT warm-up excluded) and the planning calls, then
the quality of the followers' paths: the length each follower walked over the optimal length
from its own start (the visibility optimum, same clearance), and the evacuated share and
episode time.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from antmarch.agents.cli.parser import Parser
from antmarch.agents.evaluation.compare import compare
from antmarch.agents.output.tables import add_record_option, command_of, publish, table_from

ROOT = Path(__file__).resolve().parents[1]

ROWS = (
    ("planning_cpu_s", "planning CPU s", 3),
    ("planning_calls", "planning calls", 1),
    ("follower_walked_vs_optimal", "followers' path / optimal", 3),
    ("evacuated_pct", "evacuated %", 1),
    ("max_time_s", "max time s", 1),
    ("spacing_in_range_pct", "spacing in range %", 1),
)


def _cell(stat: dict, digits: int) -> str:
    if not stat or stat["mean"] is None:
        return "n/a"
    if stat["ci95"] is None:
        return f"{stat['mean']:.{digits}f}"
    return f"{stat['mean']:.{digits}f} ± {stat['ci95']:.{digits}f}"


def run_size(agents: int, seeds: int, executor: str, workers: int | None) -> dict:
    """The aco and independent teams on one group of ``agents``."""
    return compare(
        "evacuation",
        ["aco", "independent"],
        range(seeds),
        {"scene": "station", "n_groups": 1, "n_followers": agents - 1},
        executor=executor,
        max_workers=workers,
    )


def main(argv: Sequence[str] | None = None) -> dict:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--sizes", default="5,10,20", help="group sizes (agents, the leader included)")
    parser.add_argument("--executor", choices=("local", "serial", "ray"), default="local")
    parser.add_argument("--workers", type=int, default=None)
    add_record_option(parser)
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",") if s]
    if not sizes or min(sizes) < 2:
        parser.error("--sizes: every group needs a leader and at least one follower")
    out: dict = {"sizes": {}, "checks": []}
    rows = []
    for agents in sizes:
        result = run_size(agents, args.seeds, args.executor, args.workers)
        out["sizes"][agents] = result
        for team in ("aco", "independent"):
            s = result["teams"][team]["summary"]
            rows.append([agents, team] + [_cell(s.get(k), d) for k, _, d in ROWS])
    columns = ["agents", "team"] + [title for _, title, _ in ROWS]
    caption = f"station, static fire, 1 group, {args.seeds} seeds; mean ± 95% CI"
    publish(table_from("leader-idea", command_of(__file__, argv), columns, rows, caption), ROOT, args.record)
    print()
    for agents, result in out["sizes"].items():
        aco = result["teams"]["aco"]["summary"]
        ind = result["teams"]["independent"]["summary"]
        ratio = ind["planning_cpu_s"]["mean"] / aco["planning_cpu_s"]["mean"]
        print(
            f"{agents} agents: everyone planning costs {ratio:.1f}x the leader's planning CPU "
            f"({ind['planning_cpu_s']['mean']:.3f} s vs {aco['planning_cpu_s']['mean']:.3f} s); followers' "
            f"path / optimal {aco['follower_walked_vs_optimal']['mean']:.3f} behind the leader vs "
            f"{ind['follower_walked_vs_optimal']['mean']:.3f} on their own routes"
        )
        first = {
            t: s["planning_calls"]["mean"] - s["replans"]["mean"] for t, s in (("aco", aco), ("ind", ind))
        }
        out["checks"].append(
            (f"{agents} agents: the leader plans once, everyone plans once each (replans aside)",
             f"{first['aco']:.0f} vs {first['ind']:.0f} first plans; replans {aco['replans']['mean']:.2f} vs "
             f"{ind['replans']['mean']:.2f}",
             first["aco"] == 1 and first["ind"] == agents)
        )  # fmt: skip
        out["checks"].append(
            (f"{agents} agents: the leader idea saves planning CPU", f"{ratio:.1f}x", ratio > 1.0)
        )
    for what, measured, met in out["checks"]:
        print(f"{'met' if met else 'NOT MET'}: {what} ({measured})")
    return out


if __name__ == "__main__":
    main()
