"""Every team on the station with its static fire: the table of ``antmarch compare``, and its targets.

    python examples/compare_policies.py --seeds 20 --agents 10 --csv station.csv --plot station.png
    python examples/compare_policies.py --record   # also saves docs/results/policies-station.json

One group (a leader and its followers) evacuates the built-in station, the fire at gangway M
blocking that exit, once per seed and team, all teams on the same seeds. The table gives each
metric as mean +/- 95% CI. Then the ``aco`` team (our colony, ``aco_plus``, leads; scripted followers;
``aco_improved`` is Yan's colony as the seed writes it) is held to its targets: at least 95% evacuated and no deaths on every seed, the leader's
planned path within 2% of the exact optimum with the same clearance (every seed), and the
followers within their spacing range on at least 90% of their steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from antmarch.agents.cli.compare import write_csv
from antmarch.agents.evaluation.compare import compare
from antmarch.agents.evaluation.experiments import (
    executor_of,
    experiment_parser,
    publish_result,
    report,
    teams_of,
)

TEAMS = "aco,aco_improved,aco_basic,dijkstra,optimal,independent,greedy,distance_field,random"


def checks(result: dict) -> list[tuple[str, str, bool]]:
    """(what, measured, met) for the aco team's targets."""
    eps = result["teams"]["aco"]["episodes"]
    evac = min(e["evacuated_pct"] for e in eps)
    deaths = sum(e["casualties"] for e in eps)
    gaps = [e.get("leader_plan_gap_pct") for e in eps]
    gap = max(g for g in gaps if g is not None) if any(g is not None for g in gaps) else float("inf")
    spacing = result["teams"]["aco"]["summary"]["spacing_in_range_pct"]["mean"]
    return [
        ("aco evacuated >= 95% on every seed", f"least {evac:.1f}%", evac >= 95.0),
        ("aco deaths == 0 over all seeds", f"{deaths}", deaths == 0),
        ("aco leader plan within 2% of optimal on every seed", f"largest gap {gap:.2f}%", gap <= 2.0),
        ("aco followers in spacing range >= 90% of steps", f"mean {spacing:.1f}%", spacing >= 90.0),
    ]


def main(argv: Sequence[str] | None = None) -> dict:
    parser = experiment_parser(__doc__, "agents in the group, the leader included", TEAMS)
    parser.add_argument("--csv", type=Path, default=None)
    parser.add_argument("--plot", type=Path, default=None, help="bars and the evacuated curve (plot extra)")
    args = parser.parse_args(argv)
    kwargs = {"scene": "station", "n_groups": 1, "n_followers": args.agents - 1}
    result = compare("evacuation", teams_of(parser, args), range(args.seeds), kwargs, **executor_of(args))
    caption = f"station, static fire, 1 group of {args.agents}, {args.seeds} seeds; mean ± 95% CI over seeds"
    publish_result(result, "policies-station", caption, __file__, argv, args.record)
    if args.csv is not None:
        write_csv(result, args.csv)
    if args.plot is not None:
        from antmarch.agents.plots.plot_compare import plot_compare

        plot_compare(result, args.plot)
    return report(result, checks(result))


if __name__ == "__main__":
    main()
