"""A mountain march with random actions, written as a GIF of the top-down and perspective views.

    python examples/march_random.py --out march.gif --steps 120

Each frame puts the top-down view (hillshade, contours, sniper zones, the column with its
leaders ringed, and an inset on the head of the column) beside the perspective view of the
terrain mesh, drawn as tall as the top-down view so that the two panels fill the frame. The
leader's planned path drawn here is the straight line to the goal.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.media import write_animation
from antmarch.envs import mountain_march_v0
from antmarch.envs.mountain_march.rendering_perspective import PerspectiveViewer


def side_by_side(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Two frames of the same height in one."""
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"frames: expected the same height, got {a.shape[0]} and {b.shape[0]}")
    return np.concatenate([a, b], axis=1)


def perspective_viewer(env, height: int) -> PerspectiveViewer:
    """A perspective view of ``env`` exactly ``height`` px tall (its width is 4/3 of that)."""
    size = int(np.ceil(height / 0.75))
    while int(round(0.75 * size)) > height:
        size -= 1
    while int(round(0.75 * size)) < height:
        size += 1
    return PerspectiveViewer(env, "rgb_array", size)


def run(
    out: Path, steps: int, size: int, terrain: str, seed: int, n_groups: int, n_followers: int, every: int
) -> int:
    """Play ``steps`` random steps and write every ``every``-th frame to ``out``; returns the frame count.

    A sniper watches the middle of the straight route (range 2.5 km, 0.05 health/min).
    """
    probe = mountain_march_v0.parallel_env(terrain=terrain, n_followers=0)
    middle = 0.5 * (probe.start + probe.goal)
    env = mountain_march_v0.parallel_env(
        terrain=terrain,
        snipers=[{"position": middle.tolist(), "range": 2500.0, "damage": 0.05, "name": "sniper"}],
        n_groups=n_groups,
        n_followers=n_followers,
        render_mode="rgb_array",
        render_size=size,
        max_cycles=steps,
        dynamics={"dt": 30.0},
    )
    env.reset(seed=seed)
    u = env.unwrapped
    u.set_planned_path("leader_0", np.array([u.start, u.goal]))
    for agent in env.possible_agents:
        env.action_space(agent).seed(seed + u.agent_index(agent))
    top = env.render()
    view = perspective_viewer(u, top.shape[0])
    frames = [side_by_side(top, view.frame())]
    t = 0
    while env.agents:
        env.step({a: env.action_space(a).sample() for a in env.agents})
        t += 1
        if t % every == 0 or not env.agents:
            frames.append(side_by_side(u.frame("topdown"), view.frame()))
    env.close()
    write_animation(frames, out, fps=10.0)
    return len(frames)


def main() -> None:
    p = Parser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True, help="the GIF (or .mp4) to write")
    p.add_argument("--steps", type=int, default=120, help="env steps of 30 s")
    p.add_argument("--size", type=int, default=400, help="px, the side of the top-down view")
    p.add_argument("--terrain", default="paper")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--groups", type=int, default=2)
    p.add_argument("--followers", type=int, default=9)
    p.add_argument("--every", type=int, default=2, help="keep every n-th frame")
    a = p.parse_args()
    n = run(a.out, a.steps, a.size, a.terrain, a.seed, a.groups, a.followers, a.every)
    print(f"wrote {a.out} ({n} frames)")


if __name__ == "__main__":
    main()
