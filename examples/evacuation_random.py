"""The station evacuation with random actions, written as a GIF.

    python examples/evacuation_random.py --out evacuation.gif --steps 300

Every agent walks at random (the env's action spaces, seeded), so nobody gets far: the GIF
shows the scene (obstacles A-D, gangways M and N, the fire at M), the groups in their columns
with each leader ringed red, and, for leader_0, a planned path handed to the renderer (here
the straight line from S to N, to show how a planner's route is drawn).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.media import write_animation
from antmarch.envs import evacuation_v0


def run(out: Path, steps: int, size: int, seed: int, n_groups: int, n_followers: int, every: int) -> int:
    """Play ``steps`` random steps, write every ``every``-th frame to ``out``; returns the frame count."""
    env = evacuation_v0.parallel_env(
        n_groups=n_groups,
        n_followers=n_followers,
        render_mode="rgb_array",
        render_size=size,
        max_cycles=steps,
    )
    env.reset(seed=seed)
    u = env.unwrapped
    u.set_planned_path("leader_0", np.array([u.scene.start, u.scene.goal]))
    for agent in env.possible_agents:
        env.action_space(agent).seed(seed + u.agent_index(agent))
    frames = [env.render()]
    t = 0
    while env.agents:
        env.step({a: env.action_space(a).sample() for a in env.agents})
        t += 1
        if t % every == 0 or not env.agents:
            frames.append(env.render())
    env.close()
    write_animation(frames, out, fps=10.0)
    return len(frames)


def main() -> None:
    p = Parser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True, help="the GIF (or .mp4) to write")
    p.add_argument("--steps", type=int, default=300, help="env steps of 0.1 s")
    p.add_argument("--size", type=int, default=500, help="px, the side of a frame")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--groups", type=int, default=3)
    p.add_argument("--followers", type=int, default=9)
    p.add_argument("--every", type=int, default=5, help="keep one frame in this many steps")
    a = p.parse_args()
    n = run(a.out, a.steps, a.size, a.seed, a.groups, a.followers, a.every)
    print(f"wrote {n} frames to {a.out}")


if __name__ == "__main__":
    main()
