"""``antmarch rollout``: one episode with a chosen team; prints its metrics, writes a GIF or MP4
and, with ``--html``, the Web3D replay page (:mod:`antmarch.agents.replay.page`)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from antmarch.agents.cli.checks import check_at_least, check_teams
from antmarch.agents.cli.main import log
from antmarch.agents.evaluation.compare import TEAMS, columns_of, run_episode
from antmarch.agents.evaluation.scenarios import ENV_HELP, add_env_options, env_kwargs_from_args
from antmarch.agents.output.files import check_output
from antmarch.agents.output.interrupts import raise_if_interrupted
from antmarch.agents.output.media import SUFFIXES as ANIMATION_SUFFIXES
from antmarch.agents.output.media import write_animation
from antmarch.planners.errors import InputError


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "rollout",
        help="run one episode with a team and write it as a GIF or MP4",
        description="Run one episode with a team of policies; print its metrics and write an animation.",
    )
    p.add_argument("--env", default="evacuation", help=ENV_HELP)
    p.add_argument("--team", default="aco", help=f"{', '.join(TEAMS)} or ppo:PATH (default aco)")
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the episode: the layout and every random draw (default: 0)",
    )
    p.add_argument(
        "--gif", type=Path, default=None, help="output animation (.gif, or .mp4 with imageio-ffmpeg)"
    )
    p.add_argument(
        "--html",
        type=Path,
        default=None,
        help="output Web3D replay: one self-contained .html page that plays offline (extra web: plotly)",
    )
    p.add_argument("--frame-every", type=int, default=10, help="keep every Nth step as a frame (default 10)")
    p.add_argument("--fps", type=float, default=15.0, help="frames per second of the animation (default: 15)")
    p.add_argument("--size", type=int, default=480, help="frame size in px (longer side)")
    add_env_options(p)
    return p


def run(args) -> dict:
    if args.frame_every < 1:
        raise InputError(f"--frame-every: must be >= 1, got {args.frame_every}")
    check_at_least("--seed", args.seed, 0)
    check_teams("--team", [args.team])
    kwargs = env_kwargs_from_args(args)
    if args.gif is not None:
        check_output(args.gif, "--gif", ANIMATION_SUFFIXES)
        kwargs["render_size"] = args.size
    recorders = []
    wrap = None
    if args.html is not None:
        from antmarch.agents.replay.page import HTML_SUFFIXES, check_plotly
        from antmarch.agents.replay.recorder import ReplayRecorder

        check_output(args.html, "--html", HTML_SUFFIXES)
        check_plotly("--html")

        def wrap(env):
            recorders.append(ReplayRecorder(env))
            return recorders[-1]

    result = run_episode(
        args.env,
        kwargs,
        args.team,
        args.seed,
        frames_every=args.frame_every if args.gif is not None else 0,
        render_mode="rgb_array" if args.gif is not None else None,
        progress=_Progress(),
        wrap_env=wrap,
    )
    frames = result.pop("frames", None)
    if args.gif is not None:
        write_animation(frames, args.gif, args.fps)
        result["gif"] = str(args.gif)
        result["frames"] = len(frames)
    if args.html is not None:
        recorders[0].write_html(args.html)
        result["html"] = str(args.html)
    result["env"] = args.env
    return result


class _Progress:
    """A line on stderr every few seconds of a long episode, so that a big run is never silent.

    The first steps of a cold run include compiling the kernels, so a pace measured over them
    would be read as the pace of the episode: the first line says so and quotes none, and each
    later line quotes the pace since the line before it.
    """

    EVERY_S = 5.0

    def __init__(self) -> None:
        self.started = time.monotonic()
        self.next = self.started + self.EVERY_S
        self.last: tuple[int, float] | None = None  # (steps, time) of the previous line

    def __call__(self, steps: int, env) -> None:
        raise_if_interrupted()  # a stop that a finalizer swallowed ends the run here
        now = time.monotonic()
        if now >= self.next:
            self.next = now + self.EVERY_S
            log(
                progress_line(
                    steps, env.max_cycles, len(env.agents), len(env.possible_agents), self.last, now
                )
            )
            self.last = (steps, now)


def progress_line(
    steps: int, max_cycles: int, walking: int, total: int, last: tuple[int, float] | None, now: float
) -> str:
    """One progress line; ``last`` is the (steps, time) of the previous line, None for the first."""
    head = f"rollout: step {steps} of at most {max_cycles}, {walking} of {total} agents still walking"
    if last is None:
        return f"{head} (the first steps include compiling; the pace follows)"
    done = steps - last[0]
    if done <= 0:
        return head
    pace = (now - last[1]) / done
    shown = f"{1e3 * pace:.3g} ms" if pace < 1 else f"{pace:.3g} s"
    return f"{head}, {shown} a step over the last {done} steps"


def print_text(result: dict, args) -> None:
    print(
        f"{result['env']}, team {result['team']}, seed {result['seed']}: {result['agents']} agents, {result['steps']} steps"
    )
    for key, title in columns_of(result["outcome"]):
        if key in result:
            print(
                f"  {title}: {result[key]:.3f}"
                if isinstance(result[key], float)
                else f"  {title}: {result[key]}"
            )
    for plan in result.get("plans", []):
        extra = f" to exit {plan['exit']}" if "exit" in plan else ""
        print(
            f"  plan of {plan['agent']} at t={plan['time_s']:.1f} s ({plan['reason']}): length {plan['length']:.2f}{extra}"
        )
    if "gif" in result:
        print(f"wrote {result['gif']} ({result['frames']} frames)")
    if "html" in result:
        print(f"wrote {result['html']} (Web3D replay)")
