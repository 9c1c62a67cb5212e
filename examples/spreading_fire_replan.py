"""A spreading fire cuts the first route: the ACO leader replans and its group gets out; greedy does not.

    python examples/spreading_fire_replan.py --seeds 20 --agents 10

The scene is ``station-spreading``: the station with a second fire in the corridor between
obstacles A and C, which the shortest route to exit N takes. It starts small, so the leader's
first plan goes through that corridor, then spreads at 0.25 m/s and closes it within about a
minute. The leader checks its remaining route against the fire every second and replans from
where it stands when the fire reaches it; its followers walk its trail. ``greedy`` heads
straight for the nearest open exit; ``distance_field`` descends the env's distance field
(refreshed as the fire grows, but blind to where it will spread).

Targets: the aco leader replans because of the fire on every seed, its group evacuates at
least 90%, and the greedy group does measurably worse (its 95% interval lies below aco's).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from antmarch.agents.evaluation.compare import compare
from antmarch.agents.evaluation.experiments import (
    executor_of,
    experiment_parser,
    publish_result,
    report,
    teams_of,
)
from antmarch.envs.evacuation.spec import scene_for

TEAMS = "aco,greedy,distance_field"


def _interval(stat: dict) -> tuple[float, float]:
    half = stat["ci95"] or 0.0
    return stat["mean"] - half, stat["mean"] + half


def checks(result: dict) -> list[tuple[str, str, bool]]:
    aco = result["teams"]["aco"]
    fire_replans = [sum(p["reason"] == "fire on route" for p in e["plans"]) for e in aco["episodes"]]
    evac = aco["summary"]["evacuated_pct"]
    out = [
        ("the aco leader replans for the fire on every seed", f"least {min(fire_replans)} fire replans",
         min(fire_replans) >= 1),
        ("the aco group evacuates >= 90%", f"mean {evac['mean']:.1f}%", evac["mean"] >= 90.0),
    ]  # fmt: skip
    if "greedy" in result["teams"]:
        greedy = result["teams"]["greedy"]["summary"]["evacuated_pct"]
        lo_aco, _ = _interval(evac)
        _, hi_greedy = _interval(greedy)
        out.append(
            ("greedy does measurably worse (95% CIs apart)",
             f"greedy {greedy['mean']:.1f}% (up to {hi_greedy:.1f}) vs aco {evac['mean']:.1f}% (from {lo_aco:.1f})",
             hi_greedy < lo_aco)
        )  # fmt: skip
    return out


def main(argv: Sequence[str] | None = None) -> dict:
    parser = experiment_parser(__doc__, "agents in the group, the leader included", TEAMS)
    parser.add_argument("--plot", type=Path, default=None, help="bars and the evacuated curve (plot extra)")
    args = parser.parse_args(argv)
    kwargs = {"scene": scene_for("station-spreading"), "n_groups": 1, "n_followers": args.agents - 1}
    result = compare("evacuation", teams_of(parser, args), range(args.seeds), kwargs, **executor_of(args))
    caption = f"station-spreading, 1 group of {args.agents}, {args.seeds} seeds; mean ± 95% CI over seeds"
    publish_result(result, "spreading-fire", caption, __file__, argv, args.record)
    first = result["teams"]["aco"]["episodes"][0]["plans"]
    for plan in first:
        print(f"seed {result['seeds'][0]}: leader plan at t={plan['time_s']:.1f} s ({plan['reason']}), "
              f"{plan['length']:.1f} m to exit {plan.get('exit')}")  # fmt: skip
    if args.plot is not None:
        from antmarch.agents.plots.plot_compare import plot_compare

        plot_compare(result, args.plot)
    return report(result, checks(result))


if __name__ == "__main__":
    main()
