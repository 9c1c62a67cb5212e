"""A column marches over the paper's mountain terrain past two snipers, led by the ACO leader.

    python examples/march_leader.py --seeds 20 --agents 10 --gif march_aco.gif

The terrain is the seed's 21 km map (``paper``, walked on 100 m cells) with the
``paper-snipers`` zones: two snipers (3 km range, 0.05 health per minute in view) on and beside
the straight line from the start to the goal. The ``aco`` leader plans with ACO3D's march
model, weighing each sniper by the health it takes, and steers so that no step cuts into a
cliff; its followers walk its trail. ``greedy`` walks straight at the goal. Every team runs on
the same seeds.

Targets: the aco column arrives (at least 95%), it loses fewer soldiers than greedy over all
seeds, and no agent of any team ever stands on a cliff cell.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from antmarch.agents.evaluation.compare import compare, run_episode
from antmarch.agents.evaluation.experiments import (
    executor_of,
    experiment_parser,
    publish_result,
    report,
    teams_of,
)
from antmarch.agents.output.media import write_animation
from antmarch.envs.mountain_march.spec import PAPER_SNIPERS

TEAMS = "aco,optimal,independent,greedy"


def checks(result: dict) -> list[tuple[str, str, bool]]:
    teams = result["teams"]
    arrived = teams["aco"]["summary"]["arrived_pct"]["mean"]
    out = [("the aco column arrives >= 95%", f"mean {arrived:.1f}%", arrived >= 95.0)]
    if "greedy" in teams:
        lost = {t: sum(e["casualties"] for e in teams[t]["episodes"]) for t in ("aco", "greedy")}
        out.append(
            ("aco casualties lower than greedy's over all seeds", f"{lost['aco']} vs {lost['greedy']}",
             lost["aco"] < lost["greedy"])
        )  # fmt: skip
    on_cliff = {t: sum(e["cliff_agent_steps"] for e in d["episodes"]) for t, d in teams.items()}
    out.append(
        ("no agent of any team on a cliff", ", ".join(f"{t} {n}" for t, n in on_cliff.items()),
         not any(on_cliff.values()))
    )  # fmt: skip
    return out


def main(argv: Sequence[str] | None = None) -> dict:
    parser = experiment_parser(__doc__, "agents in the column, the leader included", TEAMS)
    parser.add_argument("--gif", type=Path, default=None, help="also write seed 0 of the aco team as a GIF")
    args = parser.parse_args(argv)
    kwargs = {"terrain": "paper", "snipers": PAPER_SNIPERS, "n_groups": 1, "n_followers": args.agents - 1}
    result = compare("mountain-march", teams_of(parser, args), range(args.seeds), kwargs, **executor_of(args))
    caption = (
        f"paper terrain with snipers, 1 column of {args.agents}, {args.seeds} seeds; mean ± 95% CI over seeds"
    )
    publish_result(result, "march-snipers", caption, __file__, argv, args.record)
    if args.gif is not None:
        ep = run_episode(
            "mountain-march",
            {**kwargs, "render_size": 360},
            "aco",
            0,
            frames_every=40,
            render_mode="rgb_array",
        )
        write_animation(ep["frames"], args.gif, fps=12.0)
        print(f"wrote {args.gif} ({len(ep['frames'])} frames)")
    return report(result, checks(result))


if __name__ == "__main__":
    main()
