"""``antmarch benchmark``: the task suite (``list``), its runs (``run``) and their report (``report``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from antmarch.agents.benchmark import leaderboard
from antmarch.agents.benchmark.suite import SUITES, suite_tasks
from antmarch.planners.errors import InputError

DEFAULT_TEAMS = "aco,aco_improved,aco_basic,dijkstra,optimal,independent,greedy,distance_field,random"


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "benchmark",
        help="the task suite: list its tasks, run teams on them, report the scores",
        description="The benchmark: frozen, versioned tasks; one JSON file per (task, team, seed); "
        "normalised scores with IQM and 95% stratified-bootstrap CIs.",
    )
    sub = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    ls = sub.add_parser("list", help="the tasks of a suite, one line each")
    ls.add_argument("--suite", default="v0", help="suite (default: v0)")
    run = sub.add_parser("run", help="run teams on the tasks; resumes where a killed run stopped")
    run.add_argument("--suite", default="v0", help="suite (default: v0)")
    run.add_argument(
        "--tasks", default=None, help="comma-separated task ids (default: every task of the suite)"
    )
    run.add_argument(
        "--teams",
        default=None,
        help="comma-separated teams: the heuristics, ppo:PATH, benchmarl:PATH, module:Class or file.py:Class "
        f"(default: {DEFAULT_TEAMS}, each on the tasks it can run)",
    )
    run.add_argument("--quick", action="store_true", help="the quick tasks, two seeds each")
    run.add_argument(
        "--out", type=Path, required=True, help="results folder (created; existing cells are kept)"
    )
    run.add_argument("--executor", choices=("local", "serial", "ray"), default="local", help="default: local")
    run.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    run.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    rep = sub.add_parser("report", help="the leaderboard and per-task tables of results folders")
    rep.add_argument("dirs", nargs="+", type=Path, help="results folders or files")
    rep.add_argument("--suite", default="v0", help="suite (default: v0)")
    rep.add_argument("--md", action="store_true", help="print Markdown tables (the default without --json)")
    rep.add_argument(
        "--plot", type=Path, default=None, help="write the performance profiles (.png, .svg, .pdf)"
    )
    rep.add_argument("--marl-eval", type=Path, default=None, help="write the cells as marl-eval JSON here")
    for q in (ls, run, rep):
        q.add_argument("--json", action="store_true", help="print one JSON object on stdout, logs on stderr")
    return p


def run(args) -> dict:
    if args.suite not in SUITES:
        raise InputError(f"--suite: unknown suite {args.suite!r}; choose from {', '.join(SUITES)}")
    if args.action == "list":
        return {"suite": args.suite, "tasks": [t.describe() for t in suite_tasks(args.suite)]}
    if args.action == "run":
        from antmarch.agents.benchmark.run import run_suite

        if args.workers is not None and args.workers < 1:
            raise InputError(f"--workers: must be >= 1, got {args.workers}")
        teams = [t.strip() for t in (args.teams or DEFAULT_TEAMS).split(",") if t.strip()]
        tasks = [t.strip() for t in args.tasks.split(",") if t.strip()] if args.tasks else None
        return run_suite(
            args.out,
            teams,
            suite=args.suite,
            tasks=tasks,
            quick=args.quick,
            executor=args.executor,
            max_workers=args.workers,
            progress=not args.no_progress,
            drop_unfit=args.teams is None,
        )
    rep = leaderboard.report(args.dirs, suite=args.suite)
    if args.plot is not None:
        rep["plot"] = str(leaderboard.plot_profiles(args.dirs, args.plot, suite=args.suite))
    if args.marl_eval is not None:
        leaderboard.write_json(leaderboard.marl_eval_json(args.dirs), args.marl_eval)
        rep["marl_eval"] = str(args.marl_eval)
    return rep


def print_text(result: dict, args) -> None:
    if args.action == "list":
        for t in result["tasks"]:
            held = ", held-out maps" if t["held_out"] else ""
            print(f"{t['id']:<26} {t['env']:<15} {t['level']:<7} {t['summary']}{held}")
        return
    if args.action == "run":
        print(
            f"benchmark: {result['cells']} cells in {result['out']}: ran {result['ran']}, "
            f"kept {result['skipped']} already there, {len(result['failed'])} failed"
        )
        for f in result["failed"]:
            print(f"  failed: {f}")
        return
    sys.stdout.write(leaderboard.markdown(result))
