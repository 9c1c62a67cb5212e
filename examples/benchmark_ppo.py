"""The benchmark's PPO baseline: SB3 PPO trained per task, three training seeds, evaluated as any team.

    python examples/benchmark_ppo.py --out runs/ppo-bench            # train, evaluate (resumes)
    python examples/benchmark_ppo.py --out runs/ppo-bench --write    # ... and publish the curves

Needs the ``rl`` and ``plot`` extras. For each task of ``--tasks`` and each training seed of
``--seeds`` it:

1. trains one PPO policy shared by the agents the task exposes
   (:func:`antmarch.agents.rl.task_train.train_on_task`), through the batched vector env, on the
   task's training seeds and maps only, for the task's budget of env steps in :data:`BUDGETS`
   (every env copy's step counts once), into ``OUT/TASK/train-seed-S/`` (``model.zip`` and
   ``curve.json``); a run whose model is there is not trained again;
2. evaluates the model on the task's evaluation seeds as ``antmarch benchmark run --teams
   ppo:OUT/TASK/train-seed-S/model.zip --tasks TASK`` does (the followers a task does not
   expose keep their spacing), and writes its cells, as team ``ppo`` with their ``train_seed``,
   ``budget_env_steps`` and ``checkpoint``, into ``OUT/cells/TASK/ppo/train-seed-S/``.

With ``--write`` it publishes the learning curves of every run as
``agents/benchmark/results/ppo_curves_v0.json`` and draws them in
``examples/figures/ppo_curves.png``; the cells are published with the heuristics' by
``python examples/publish_benchmark.py --out agents/benchmark/results/v0.json --no-run
--add OUT/cells --write``, which renders the README's leaderboard and docs/benchmark.md.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import warnings
from pathlib import Path

import numpy as np

from antmarch.agents.benchmark.leaderboard import PUBLISHED
from antmarch.agents.benchmark.run import cell_path, run_suite
from antmarch.agents.benchmark.suite import get_task
from antmarch.agents.output.files import atomic_write
from antmarch.planners.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
FIGURE = ROOT / "examples" / "figures" / "ppo_curves.png"
CURVES = PUBLISHED / "ppo_curves_v0.json"
TEAM = "ppo"

#: Env steps of training per task and run (every env copy's step counts once), with 4 copies.
BUDGETS = {
    "bottleneck-egress-v0": 30_000,
    "exit-closure-v0": 30_000,
    "station-static-v0": 60_000,
}
N_ENVS = 4

#: BenchMARL MAPPO (every agent exposed): its task, frames (env steps) and frames per batch.
MAPPO_TEAM = "mappo"
MAPPO_TASK = "bottleneck-egress-v0"
MAPPO_FRAMES = 3000
MAPPO_BATCH = 1000


def train_and_evaluate(
    task_id: str, seed: int, out: Path, budget: int, n_envs: int, quick: bool = False
) -> list[dict]:
    """Train (unless its model is there) and evaluate one PPO run; returns its cells."""
    from antmarch.agents.rl.task_train import train_on_task

    run_dir = out / task_id / f"train-seed-{seed}"
    model = run_dir / "model.zip"
    if not (model.is_file() and (run_dir / "curve.json").is_file()):
        rec = train_on_task(get_task(task_id), run_dir, env_steps=budget, seed=seed, n_envs=n_envs)
        print(
            f"{task_id} seed {seed}: {rec['env_steps']} env steps, {rec['episodes']} episodes, "
            f"{rec['train_seconds']:.0f} s",
            flush=True,
        )
    return evaluate(task_id, f"ppo:{model}", TEAM, seed, budget, out, quick)


def evaluate(
    task_id: str, spec: str, team: str, seed: int, budget: int, out: Path, quick: bool = False
) -> list[dict]:
    """Team ``spec``'s cells on ``task_id``'s evaluation seeds, as ``antmarch benchmark run`` writes
    them, published as team ``team`` with the run's training seed, budget and checkpoint, into
    ``OUT/cells/TASK/TEAM/train-seed-S/``; ``quick``: the first two evaluation seeds only."""
    task = get_task(task_id)
    seeds = task.eval_seeds[:2] if quick else task.eval_seeds
    folder = out / "cells" / task_id / team / f"train-seed-{seed}"
    done = [folder / f"seed-{s}.json" for s in seeds]
    if all(p.is_file() for p in done):  # evaluated before (each file is whole: written by rename)
        cells = [json.loads(p.read_text()) for p in done]
        if all(c["checkpoint"] == spec.split(":", 1)[1] for c in cells):
            return cells
    with tempfile.TemporaryDirectory(prefix="eval-", dir=out) as tmp:
        res = run_suite(tmp, [spec], tasks=[task_id], quick=quick, executor="serial", progress=False)
        if res["failed"]:
            raise SystemExit(f"{task_id} {spec}: failed cells: {res['failed']}")
        cells = []
        for s in seeds:
            cell = json.loads(cell_path(Path(tmp), task_id, spec, s).read_text())
            checkpoint = spec.split(":", 1)[1]
            cell.update(team=team, train_seed=int(seed), budget_env_steps=int(budget), checkpoint=checkpoint)
            dest = folder / f"seed-{s}.json"
            dest.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(dest, (json.dumps(cell, indent=1, sort_keys=True) + "\n").encode())
            cells.append(cell)
    return cells


def train_and_evaluate_mappo(
    task_id: str, seed: int, out: Path, frames: int, batch: int = 1000, quick: bool = False
) -> list[dict]:
    """Train (unless its file is there) and evaluate one BenchMARL MAPPO run; returns its cells."""
    from antmarch.agents.rl.benchmarl_bench import train_mappo

    path = out / "mappo" / f"{task_id}-train-seed-{seed}.pt"
    curve = path.with_suffix(".json")
    if not (path.is_file() and curve.is_file()):
        path.parent.mkdir(parents=True, exist_ok=True)
        rec = train_mappo(task_id, path, frames=frames, seed=seed, batch=batch)
        atomic_write(curve, (json.dumps(rec, indent=1) + "\n").encode())
        print(
            f"{task_id} MAPPO seed {seed}: {rec['env_steps']} frames, {rec['train_seconds']:.0f} s",
            flush=True,
        )
    return evaluate(task_id, f"benchmarl:{path}", MAPPO_TEAM, seed, frames, out, quick)


def collect_curves(out: Path, tasks: list[str], seeds: list[int]) -> dict:
    """Every run's record and curve, by task and training seed."""
    runs = {}
    for task_id in tasks:
        for seed in seeds:
            path = out / task_id / f"train-seed-{seed}" / "curve.json"
            if not path.is_file():
                raise InputError(f"--write: run {task_id} seed {seed} has no curve at {path}; train it first")
            runs.setdefault(task_id, {})[str(seed)] = json.loads(path.read_text())
    return {"suite": "v0", "team": TEAM, "budgets_env_steps": {t: BUDGETS[t] for t in tasks}, "runs": runs}


def smoothed(steps: np.ndarray, values: np.ndarray, grid: np.ndarray, window: int = 10) -> np.ndarray:
    """The mean of each episode's value and the ``window - 1`` before it, read off at ``grid``'s env
    steps (NaN before the first ``window`` episodes ended)."""
    c = np.cumsum(np.insert(values.astype(np.float64), 0, 0.0))
    n = np.arange(1, len(values) + 1)
    lo = np.maximum(n - window, 0)
    avg = (c[1:] - c[lo]) / (n - lo)
    idx = np.searchsorted(steps, grid, side="right") - 1
    out = np.where(idx >= window - 1, avg[np.clip(idx, 0, None)], np.nan)
    return out


def plot_curves(curves: dict, png: Path) -> Path:
    """Per task: each seed's smoothed episode return and share of the exposed agents out when the
    episode ended (for the trainer, an episode ends when its last exposed agent is out), and their
    mean."""
    from antmarch.agents.plots.figures import check_plot_path, new_figure, save_figure

    check_plot_path(png)
    tasks = list(curves["runs"])
    fig = new_figure(figsize=(4.2 * len(tasks), 6.4))
    for col, task_id in enumerate(tasks):
        runs = curves["runs"][task_id]
        budget = curves["budgets_env_steps"][task_id]
        grid = np.linspace(0, budget, 200)
        for row, (key, label) in enumerate(
            (("return", "episode return (exposed agents' mean)"), ("success_pct", "exposed agents out, %"))
        ):
            ax = fig.add_subplot(2, len(tasks), row * len(tasks) + col + 1)
            ys = []
            for seed, run in sorted(runs.items()):
                rows = run["curve"]
                if not rows:
                    continue
                steps = np.array([r["env_steps"] for r in rows])
                y = smoothed(steps, np.array([r[key] for r in rows]), grid)
                ys.append(y)
                ax.plot(grid, y, lw=0.9, alpha=0.55, label=f"seed {seed}")
            if ys:
                with warnings.catch_warnings():  # grid points before every seed's 10th episode
                    warnings.simplefilter("ignore", RuntimeWarning)
                    mean = np.nanmean(np.array(ys), axis=0)
                ax.plot(grid, mean, color="black", lw=2.0, label="mean of seeds")
            for seed, run in sorted(curves.get("mappo", {}).get(task_id, {}).items()) if row == 0 else ():
                pts = [(r["env_steps"], r["return"]) for r in run["curve"] if r["return"] is not None]
                if pts:
                    x, y = zip(*pts)
                    ax.plot(x, y, "s--", color="tab:purple", ms=4, label=f"BenchMARL MAPPO, seed {seed}")
            ax.set_xlabel("env steps")
            ax.set_ylabel(label)
            if row == 0:
                ax.set_title(f"{task_id}\nPPO, {budget} env steps", fontsize=9)
            else:
                ax.set_ylim(-3, 103)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
    fig.suptitle("PPO on the benchmark's tasks: training episodes (mean of the last 10), 3 seeds")
    fig.tight_layout()
    return save_figure(fig, png)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="folder of the runs (resumed)")
    ap.add_argument(
        "--tasks", default=",".join(BUDGETS), help=f"comma-separated (default: {','.join(BUDGETS)})"
    )
    ap.add_argument("--seeds", default="0,1,2", help="training seeds (default: 0,1,2)")
    ap.add_argument("--env-steps", type=int, default=None, help="override every task's budget (tests)")
    ap.add_argument("--n-envs", type=int, default=N_ENVS, help=f"env copies (default: {N_ENVS})")
    ap.add_argument(
        "--mappo",
        type=int,
        default=0,
        help=f"also train BenchMARL MAPPO on {MAPPO_TASK} for this many frames, training seed 0, and "
        f"evaluate it (the published run: {MAPPO_FRAMES}; default 0: no MAPPO)",
    )
    ap.add_argument("--write", action="store_true", help="publish the curves JSON and the figure")
    ap.add_argument("--quick", action="store_true", help="evaluate on two seeds only (tests)")
    ap.add_argument("--curves", type=Path, default=CURVES, help=argparse.SUPPRESS)
    ap.add_argument("--figure", type=Path, default=FIGURE, help=argparse.SUPPRESS)
    args = ap.parse_args()
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    for t in tasks:
        get_task(t)
        if t not in BUDGETS:
            raise InputError(f"--tasks: {t!r} has no budget in BUDGETS; choose from {', '.join(BUDGETS)}")
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        raise InputError(f"--seeds: expected comma-separated integers, got {args.seeds!r}") from None
    if args.env_steps is not None:
        if args.env_steps < 1:
            raise InputError(f"--env-steps: must be >= 1, got {args.env_steps}")
        for t in tasks:
            BUDGETS[t] = args.env_steps
    if args.mappo < 0:
        raise InputError(f"--mappo: frames must be >= 0, got {args.mappo}")
    args.out.mkdir(parents=True, exist_ok=True)
    for seed in seeds:  # every task at a seed before the next seed: a stopped run covers every task
        for task_id in tasks:
            cells = train_and_evaluate(task_id, seed, args.out, BUDGETS[task_id], args.n_envs, args.quick)
            tts = np.mean([c["metrics"]["time_to_safety_s"] for c in cells])
            print(f"{task_id} seed {seed}: mean time to safety {tts:.2f} s on {len(cells)} seeds", flush=True)
    if args.mappo:
        batch = min(MAPPO_BATCH, args.mappo)
        cells = train_and_evaluate_mappo(MAPPO_TASK, 0, args.out, args.mappo, batch, args.quick)
        tts = np.mean([c["metrics"]["time_to_safety_s"] for c in cells])
        print(f"{MAPPO_TASK} MAPPO: mean time to safety {tts:.2f} s on {len(cells)} seeds", flush=True)
    if args.write:
        curves = collect_curves(args.out, tasks, seeds)
        mappo = args.out / "mappo" / f"{MAPPO_TASK}-train-seed-0.json"
        if mappo.is_file():
            curves["mappo"] = {MAPPO_TASK: {"0": json.loads(mappo.read_text())}}
        args.curves.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(args.curves, (json.dumps(curves, sort_keys=True) + "\n").encode())
        plot_curves(curves, args.figure)
        print(f"wrote {args.curves} and {args.figure}")


if __name__ == "__main__":
    main()
