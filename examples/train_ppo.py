"""Train the leaders of the station's evacuation with PPO (the followers scripted), and show it learned.

    python examples/train_ppo.py --out runs/leaders --minutes 10

Needs the ``rl`` and ``plot`` extras (``pip install torch==2.13.0 -e ".[rl,plot]"``). Three stages,
each of which can run alone:

1. **train** (:func:`antmarch.agents.rl.train.train_leaders`): one PPO policy shared by the
   leaders of ``--groups`` groups of ``--agents`` people, every follower driven by
   ScriptedFollower inside the env, stepped through the batched SB3 vector env; it stops at
   ``--minutes`` of training (or ``--env-steps``) and checkpoints every minute. ``--resume``
   continues a stopped run from its checkpoint, within the same budget. The reward is the env's
   own terms at their default weights (no shaping).
2. **curve**: ``curve.png``, the leaders' evacuated share and mean return of each finished
   training episode against env steps, with a moving average.
3. **compare**: the trained leader (``ppo:OUT/model.zip``; the followers scripted) against the
   ``greedy`` and ``random`` teams on ``--seeds`` held-out seeds (from 1000; training draws its
   episodes from seeds below), one group of ``--agents`` people, as
   ``antmarch compare --env evacuation --policies ppo:OUT/model.zip,greedy,random --seeds 20
   --seed-offset 1000 --groups 1 --agents 5`` prints it; written to ``compare.md``.
"""

from __future__ import annotations

import json
import os
import signal
import tempfile
from pathlib import Path

import numpy as np

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.files import atomic_write
from antmarch.agents.rl.train import read_curve, train_leaders

HELD_OUT = 1000  # first evaluation seed


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """The mean of each value and the up to ``window - 1`` before it."""
    c = np.cumsum(np.insert(values.astype(np.float64), 0, 0.0))
    lo = np.maximum(np.arange(1, len(values) + 1) - window, 0)
    return (c[1:] - c[lo]) / (np.arange(1, len(values) + 1) - lo)


def plot_curve(curve_csv: Path, png: Path, window: int = 10) -> None:
    """The learning curve of ``curve_csv`` as a PNG (written to a temp file, then renamed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_curve(curve_csv)
    if not rows:
        raise ValueError(f"{curve_csv}: no finished training episode to plot")
    steps = np.array([r["env_steps"] for r in rows])
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    for key, label, colour in (
        ("leaders_evacuated_pct", "leaders evacuated %", "tab:blue"),
        ("evacuated_pct", "everyone out as the last leader leaves", "tab:green"),
    ):
        y = np.array([r[key] for r in rows])
        left.plot(steps, y, ".", color=colour, alpha=0.25, markersize=4)
        left.plot(steps, moving_average(y, window), color=colour, label=f"{label} (mean of {window})")
    left.set(xlabel="env steps", ylabel="% of the training copy", ylim=(-3, 103), title="evacuated")
    left.legend(loc="lower right", fontsize=8)
    ret = np.array([r["leader_return"] for r in rows])
    right.plot(steps, ret, ".", color="tab:red", alpha=0.25, markersize=4)
    right.plot(steps, moving_average(ret, window), color="tab:red", label=f"mean of {window}")
    right.set(xlabel="env steps", ylabel="leader return", title="return of a leader's episode")
    right.legend(loc="lower right", fontsize=8)
    minutes = rows[-1]["train_s"] / 60.0
    fig.suptitle(f"PPO leaders on the station, followers scripted: {len(rows)} episodes, {minutes:.1f} min")
    fig.tight_layout()
    fd, tmp = tempfile.mkstemp(prefix=f".{png.name}.", suffix=".png", dir=png.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.chmod(tmp, 0o644)  # mkstemp makes it owner-only
        os.replace(tmp, png)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)


def compare_trained(model: Path, seeds: int, agents: int, workers: int | None) -> str:
    """The markdown table of the trained leader, greedy and random on the held-out seeds."""
    from antmarch.agents.cli.compare import markdown_table
    from antmarch.agents.evaluation.compare import compare

    result = compare(
        "evacuation",
        [f"ppo:{model}", "greedy", "random"],
        range(HELD_OUT, HELD_OUT + seeds),
        {"n_groups": 1, "n_followers": agents - 1},
        max_workers=workers,
        progress=False,
    )
    command = (
        f"antmarch compare --env evacuation --policies ppo:{model},greedy,random --seeds {seeds} "
        f"--seed-offset {HELD_OUT} --groups 1 --agents {agents}"
    )
    return f"`{command}`\n\n{markdown_table(result)}\n"


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main() -> None:
    signal.signal(signal.SIGTERM, _interrupt)  # a killed run checkpoints as Ctrl-C does
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder of the run (e.g. runs/leaders)")
    parser.add_argument("--minutes", type=float, default=10.0, help="training wall-clock budget")
    parser.add_argument("--env-steps", type=int, default=10**9, help="stop after this many env steps")
    parser.add_argument("--groups", type=int, default=8, help="groups (leaders) per training env")
    parser.add_argument("--agents", type=int, default=5, help="people per group, leader included")
    parser.add_argument("--n-envs", type=int, default=2, help="env copies side by side")
    parser.add_argument("--max-cycles", type=int, default=3000, help="training episodes' length limit")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--resume", action="store_true", help="continue from the folder's checkpoint")
    parser.add_argument("--seeds", type=int, default=20, help="held-out seeds of the comparison")
    parser.add_argument("--workers", type=int, default=None, help="compare's worker processes")
    parser.add_argument("--skip-train", action="store_true", help="plot and compare an existing run")
    parser.add_argument("--skip-compare", action="store_true")
    args = parser.parse_args()
    if args.agents < 2:
        raise ValueError(f"--agents: a group needs a leader and a follower at least, got {args.agents}")

    if not args.skip_train:
        record = train_leaders(
            args.out,
            minutes=args.minutes,
            max_env_steps=args.env_steps,
            seed=args.seed,
            groups=args.groups,
            followers=args.agents - 1,
            n_envs=args.n_envs,
            max_cycles=args.max_cycles,
            resume=args.resume,
        )
        print(
            f"trained {record['env_steps']} env steps ({record['num_timesteps']} leader steps, "
            f"{record['episodes']} episodes) in {record['train_seconds']:.0f} s "
            f"({record['env_steps'] / record['train_seconds']:.0f} env-steps/s) -> {args.out / 'model.zip'}"
        )
        print(json.dumps(record["ppo_kwargs"]))
    plot_curve(args.out / "curve.csv", args.out / "curve.png")
    print(f"learning curve -> {args.out / 'curve.png'}")
    if not args.skip_compare:
        table = compare_trained(args.out / "model.zip", args.seeds, args.agents, args.workers)
        atomic_write(args.out / "compare.md", table.encode())
        print(table)


if __name__ == "__main__":
    main()
