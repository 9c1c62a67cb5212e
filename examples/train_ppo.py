"""Train a shared PPO policy on evacuation_v0, save it, load it and play one episode.

    python examples/train_ppo.py --timesteps 20000 --followers 4 --out ppo_evacuation.zip

Needs the ``rl`` extra (``pip install torch==2.13.0 -e ".[rl]"``). Every agent of the env, the
leader and its followers, shares the one policy. A few thousand steps teach it little: this shows
the pipeline, not a good evacuation policy.
"""

from __future__ import annotations

import argparse
import functools
import time
from pathlib import Path

import numpy as np

from antmarch.agents.rl.sb3 import PPOPolicy, read_metadata, train_ppo
from antmarch.envs import evacuation_v0


def make_env(groups: int, followers: int, max_cycles: int, continuous: bool):
    return evacuation_v0.parallel_env(
        n_groups=groups, n_followers=followers, max_cycles=max_cycles, continuous_actions=continuous
    )


def play(policy: PPOPolicy, env, seed: int) -> dict:
    """One episode with every agent on ``policy``; the metrics of each agent's last info."""
    observations, infos = env.reset(seed=seed)
    policy.reset(env, seed=seed)
    last_info = dict(infos)
    steps = 0
    while env.agents:
        names = list(env.agents)
        actions = policy.act_batch(names, np.stack([observations[a] for a in names]))
        observations, _, _, _, infos = env.step(dict(zip(names, actions)))
        last_info.update(infos)
        steps += 1
    summary: dict = {"agents": len(last_info), "steps": steps}
    for key in ("evacuated", "dead"):
        summary[key] = int(sum(bool(info.get(key, False)) for info in last_info.values()))
    for key in ("time", "path_length", "fire_exposure"):
        values = [float(info[key]) for info in last_info.values() if key in info]
        if values:
            summary[f"mean_{key}"] = round(float(np.mean(values)), 3)
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=4000, help="agent-steps of training")
    parser.add_argument("--groups", type=int, default=1)
    parser.add_argument("--followers", type=int, default=4, help="followers per group")
    parser.add_argument("--max-cycles", type=int, default=300, help="episode length in env steps")
    parser.add_argument("--discrete", action="store_true", help="Discrete(9) actions instead of Box")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("ppo_evacuation.zip"))
    args = parser.parse_args()

    env_fn = functools.partial(make_env, args.groups, args.followers, args.max_cycles, not args.discrete)
    start = time.perf_counter()
    path = train_ppo(env_fn, total_timesteps=args.timesteps, seed=args.seed, save_path=args.out)
    meta = read_metadata(path)
    print(
        f"trained {meta['num_timesteps']} agent-steps in {meta['train_seconds']:.2f} s "
        f"({meta['agent_steps_per_s']:.0f} agent-steps/s; {time.perf_counter() - start:.2f} s with set-up) "
        f"-> {path}"
    )
    policy = PPOPolicy(path)
    summary = play(policy, env_fn(), seed=args.seed + 1000)
    print(" ".join(f"{key}={value}" for key, value in summary.items()))


if __name__ == "__main__":
    main()
