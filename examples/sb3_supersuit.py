"""SB3 PPO through SuperSuit on evacuation_v0: every agent, the leaders only or the followers only.

    python examples/sb3_supersuit.py --exposure leaders --timesteps 20000
    python examples/sb3_supersuit.py --exposure leaders --groups 1 --followers 9 --envs 4 \
        --timesteps 4096 --compare-native 3 [--record]

With ``--compare-native RUNS`` it times SB3 PPO through SuperSuit's vector env, through the native
one (``ArrayVecEnv``) and through the batched one (``BatchedVecEnv``, every copy stepped in one
call), runs alternating, and prints where each path's time goes as a table; ``--record`` saves it
as ``docs/results/sb3-paths-<exposure>.json`` for ``docs/training.md``.

Needs the ``rl`` extra (``pip install torch==2.13.0 -e ".[rl]"``). PettingZoo's SB3 recipe as its
tutorial writes it: ``black_death_v3`` (agents leave early), ``pettingzoo_env_to_vec_env_v1``,
``concat_vec_envs_v1``, then ``PPO(..., seed=...)``. ``make_vec_env`` is those three lines plus the
``seed()`` SuperSuit's vector env lacks for SB3. ``ScriptedAgents`` drives the agents that are not
trained (ScriptedFollower for followers, ACOLeader for leaders).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from pathlib import Path

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.tables import add_record_option, command_of, publish, table_from
from antmarch.agents.policies import ACOLeader, ScriptedFollower
from antmarch.agents.rl.sb3 import make_vec_env
from antmarch.agents.rl.vec_env import BatchedVecEnv
from antmarch.agents.team import ScriptedAgents
from antmarch.envs import evacuation_v0

EXPOSURES = ("everyone", "leaders", "followers")
ROOT = Path(__file__).resolve().parents[1]


def scripted(exposure: str) -> dict | None:
    """The policies of the agents that are not trained, by name pattern (None: every agent trains)."""
    if exposure == "leaders":
        return {"follower_*": ScriptedFollower()}
    if exposure == "followers":
        return {"leader_*": ACOLeader()}
    return None


def make_env(exposure: str, groups: int, followers: int, max_cycles: int):
    env = evacuation_v0.parallel_env(n_groups=groups, n_followers=followers, max_cycles=max_cycles)
    policies = scripted(exposure)
    return env if policies is None else ScriptedAgents(env, policies)


def make_batched(exposure: str, groups: int, followers: int, max_cycles: int, envs: int) -> BatchedVecEnv:
    """The same slots as ``make_env``'s copies give, on the batched API."""
    policies = None if exposure == "everyone" else functools.partial(scripted, exposure)
    return BatchedVecEnv(
        "evacuation_v0",
        envs,
        scripted=policies,
        n_groups=groups,
        n_followers=followers,
        max_cycles=max_cycles,
    )


def main(argv: Sequence[str] | None = None) -> dict:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--exposure", choices=EXPOSURES, default="leaders")
    parser.add_argument("--timesteps", type=int, default=20000, help="agent-steps of training")
    parser.add_argument("--groups", type=int, default=1)
    parser.add_argument("--followers", type=int, default=4)
    parser.add_argument("--max-cycles", type=int, default=300)
    parser.add_argument("--envs", type=int, default=4, help="env copies side by side")
    parser.add_argument("--n-steps", type=int, default=128, help="PPO rollout steps per slot")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--compare-native",
        type=int,
        default=0,
        metavar="RUNS",
        help="also time the native and the batched vector envs: RUNS runs of each path, alternating, where the time goes",
    )
    add_record_option(parser)
    args = parser.parse_args(argv)
    if args.record and not args.compare_native:
        parser.error("--record records the --compare-native table: give --compare-native RUNS")
    from stable_baselines3 import PPO

    env_fn = functools.partial(make_env, args.exposure, args.groups, args.followers, args.max_cycles)
    if args.compare_native:
        return compare_native(env_fn, args, argv)
    vec = make_vec_env(env_fn, n_envs=args.envs)
    model = PPO(
        "MlpPolicy", vec, seed=args.seed, n_steps=args.n_steps, batch_size=args.n_steps * vec.num_envs // 4,
        device="cpu", verbose=0,
    )  # fmt: skip
    start = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    elapsed = time.perf_counter() - start
    vec.close()
    rate = model.num_timesteps / elapsed
    env_rate = rate * args.envs / vec.num_envs  # each env step fills one slot per exposed agent
    print(
        f"{args.exposure}: {vec.num_envs} slots, {model.num_timesteps} agent-steps in {elapsed:.1f} s "
        f"({rate:.0f} agent-steps/s, {env_rate:.0f} env-steps/s)"
    )
    return {"model": model, "agent_steps_per_s": rate}


def compare_native(env_fn, args, argv: Sequence[str] | None = None) -> dict:
    """SuperSuit's path and the native one, timed in one run (antmarch.agents.rl.bench_paths)."""
    from antmarch.agents.rl.bench_paths import time_paths

    slots = len(env_fn().possible_agents) * args.envs
    ppo = {"n_steps": args.n_steps, "batch_size": args.n_steps * slots // 4}
    batched = functools.partial(
        make_batched, args.exposure, args.groups, args.followers, args.max_cycles, args.envs
    )
    out = time_paths(
        env_fn, args.envs, args.timesteps, seed=args.seed, runs=args.compare_native, batched=batched, **ppo
    )
    rows = []
    for name in ("supersuit", "native", "batched"):
        m = out[f"{name}_median"]
        wall = m["wall_s"]
        rows.append(
            (
                name,
                f"{m['env_steps_per_s']:.0f}",
                f"{m['env_s'] / wall:.0%}",
                f"{m['env_only_env_steps_per_s']:.0f}",
                f"{m['collect_other_s'] / wall:.0%}",
                f"{m['update_s'] / wall:.0%}",
            )
        )
    table = table_from(
        f"sb3-paths-{args.exposure}",
        command_of(__file__, argv),
        (
            "path",
            "env-steps/s training",
            "stepping the vector env",
            "vector env alone, env-steps/s",
            "PPO collecting",
            "PPO's update",
        ),
        rows,
        caption=(
            f"SB3 PPO, exposure {args.exposure}: {slots} slots ({args.envs} copies), PPO minibatches of "
            f"{ppo['batch_size']}, medians of {args.compare_native} runs of each path, alternating"
        ),
        note=(
            f"native / supersuit: {out['ratio_env_steps_per_s']:.2f}x training, {out['ratio_env_only']:.2f}x "
            f"stepping the vector env alone; batched / supersuit: {out['batched_ratio_env_steps_per_s']:.2f}x "
            f"training, {out['batched_ratio_env_only']:.2f}x stepping alone; a free env would make the native "
            f"path at most {out['native_bound_if_env_free']:.2f}x (PPO's own time bounds it)."
        ),
    )
    publish(table, ROOT, args.record)
    return out


if __name__ == "__main__":
    main()
