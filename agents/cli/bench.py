"""``antmarch bench --env NAME``: throughput, frames/s and memory of an env, with its peers.

The envs and what each figure means are in :mod:`antmarch.agents.benchmark.envs`.
"""

from __future__ import annotations

import argparse
import importlib
from typing import Any

from antmarch.agents.benchmark.envs import get_benchmark
from antmarch.agents.benchmark.report import print_table
from antmarch.agents.evaluation.scenarios import ENV_HELP
from antmarch.planners.errors import InputError

__all__ = ["add_parser", "print_text", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "bench",
        help="benchmark an env: agent-steps/s at 10/100/1000 agents, API floor, peers, frames/s, RSS",
        description=__doc__,
    )
    p.add_argument("--env", default="evacuation", help=f"env to benchmark: {ENV_HELP}")
    p.add_argument(
        "--runs",
        type=int,
        default=None,
        help="runs per figure; medians are reported (>= 3; default 5, --crowd 3)",
    )
    p.add_argument("--steps", type=int, default=200, help="env steps per run")
    p.add_argument("--seed", type=int, default=0, help="seed of the envs' resets (default: 0)")
    p.add_argument(
        "--counts",
        type=int,
        nargs="+",
        default=None,
        help="agent counts (the last also renders; default 10 100 1000); --crowd: people (default 200)",
    )
    p.add_argument(
        "--peers",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also measure the peer envs where installed (default: yes)",
    )
    p.add_argument(
        "--consumers-only",
        action="store_true",
        help="measure only the four consuming loops against MAgent2 (the headline table)",
    )
    p.add_argument("--crowd", action="store_true", help="RiMEA 9 beside JuPedSim (extra: crowd)")
    p.add_argument(
        "--vector",
        action="store_true",
        help="the batched API (antmarch.envs.vector): 4 x 1000 and 64 x 10 agents, SuperSuit, RSS",
    )
    return p


def run(args: argparse.Namespace) -> dict:
    if args.runs is None and not getattr(args, "crowd", False):
        args.runs = 5  # the crowd bench has its own default
    if getattr(args, "vector", False):
        if getattr(args, "crowd", False):
            raise InputError("--vector and --crowd are two benchmarks; give one")
        from antmarch.agents.benchmark import vector as bench_vector

        return bench_vector.run(args)
    if getattr(args, "crowd", False):
        from antmarch.envs.registry import get as get_spec
        from antmarch.envs.registry import registered

        if "crowd_bench" not in get_spec(args.env).features:
            having = ", ".join(s.name for s in registered() if "crowd_bench" in s.features)
            raise InputError(
                f"--crowd: the crowd bench (RiMEA 9) runs on {having}, not {args.env}; drop --env {args.env} or --crowd"
            )
        return importlib.import_module(get_spec(args.env).bench.crowd_bench).run(args)
    bench, _ = get_benchmark(args.env)
    if args.counts is None:
        args.counts = [10, 100, 1000]
    if args.runs < 3:
        raise InputError(f"--runs: medians need at least 3 runs, got {args.runs}")
    if args.steps < 1:
        raise InputError(f"--steps: must be >= 1, got {args.steps}")
    if any(c < 1 for c in args.counts):
        raise InputError(f"--counts: agent counts must be >= 1, got {args.counts}")
    return bench(
        runs=args.runs,
        steps_per_run=args.steps,
        seed=args.seed,
        counts=tuple(args.counts),
        peers=args.peers,
        consumers_only=getattr(args, "consumers_only", False),
    )


def print_text(result: dict, args: argparse.Namespace) -> None:
    """The result as its tables (:mod:`antmarch.agents.benchmark.tables`), as docs/speed.md shows them."""
    if getattr(args, "crowd", False):
        from antmarch.envs.registry import get as get_spec

        return importlib.import_module(get_spec(args.env).bench.crowd_bench).print_bench(result)
    print_table(result, args)
