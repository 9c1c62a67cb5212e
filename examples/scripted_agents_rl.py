"""Train PPO on the leaders only, the followers scripted inside the env, then compare it with ``ppo:PATH``.

    python examples/scripted_agents_rl.py --timesteps 50000 --seeds 20 --out ppo_leader.zip

Needs the ``rl`` extra (``pip install torch==2.13.0 -e ".[rl]"``). ``ScriptedAgents`` wraps
evacuation_v0 so that ScriptedFollower drives every ``follower_*`` inside ``step`` and only the
leaders are exposed: PPO (through SuperSuit's vector env) learns to lead a column that follows
its trail. The saved model records that it was trained on the leaders, so in ``compare`` the
team ``ppo:PATH`` is that model leading scripted followers, beside the ACO leader and greedy on
the same seeds. A short training teaches little; this shows the pipeline, not a good policy.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path

from antmarch.agents.cli.compare import markdown_table
from antmarch.agents.cli.parser import Parser
from antmarch.agents.evaluation.compare import compare
from antmarch.agents.policies import ScriptedFollower
from antmarch.agents.rl.sb3 import read_metadata, train_ppo
from antmarch.agents.team import ScriptedAgents
from antmarch.envs import evacuation_v0


def leaders_only(followers: int, max_cycles: int) -> ScriptedAgents:
    """evacuation_v0 with the followers scripted and only the leader exposed."""
    env = evacuation_v0.parallel_env(n_groups=1, n_followers=followers, max_cycles=max_cycles)
    return ScriptedAgents(env, {"follower_*": ScriptedFollower()})


def main(argv: Sequence[str] | None = None) -> dict:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=20000, help="leader-steps of training")
    parser.add_argument("--agents", type=int, default=5, help="agents in the group, the leader included")
    parser.add_argument("--max-cycles", type=int, default=1500, help="episode length in env steps")
    parser.add_argument("--seeds", type=int, default=5, help="compare seeds")
    parser.add_argument("--seed", type=int, default=0, help="training seed")
    parser.add_argument("--executor", choices=("local", "serial", "ray"), default="local")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--n-steps", type=int, default=None, help="PPO rollout steps per slot (SB3 n_steps)")
    parser.add_argument("--out", type=Path, required=True, help="where the trained model is saved (.zip)")
    args = parser.parse_args(argv)
    env_fn = functools.partial(leaders_only, args.agents - 1, args.max_cycles)
    exposed = env_fn().possible_agents
    ppo_kwargs = None if args.n_steps is None else {"n_steps": args.n_steps}
    path = train_ppo(
        env_fn, total_timesteps=args.timesteps, seed=args.seed, save_path=args.out, ppo_kwargs=ppo_kwargs
    )
    meta = read_metadata(path)
    print(
        f"trained PPO on {', '.join(meta['agents'])} ({len(exposed)} exposed of {args.agents} agents): "
        f"{meta['num_timesteps']} steps in {meta['train_seconds']:.1f} s -> {path}"
    )
    ppo = f"ppo:{path}"
    result = compare(
        "evacuation",
        [ppo, "aco", "greedy"],
        range(args.seeds),
        {"scene": "station", "n_groups": 1, "n_followers": args.agents - 1, "max_cycles": args.max_cycles},
        executor=args.executor,
        max_workers=args.workers,
    )
    print(f"station, 1 group of {args.agents}, {args.seeds} seeds, max {args.max_cycles} steps")
    print(markdown_table(result))
    result["model"] = str(path)
    result["trained_agents"] = meta["agents"]
    return result


if __name__ == "__main__":
    main()
