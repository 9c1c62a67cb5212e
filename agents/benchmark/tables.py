"""The tables of ``antmarch bench``'s results: what the CLI prints and what the docs show.

Each builder lays one benchmark result (the dict the bench returns) out as a
:class:`~antmarch.agents.output.tables.ResultTable`. ``antmarch bench`` prints their
:meth:`~antmarch.agents.output.tables.ResultTable.text`, and ``examples/record_speed.py``
records them (``docs/results/``) for docs/speed.md, so a figure reads the same in both. The
env bench gives four tables, each named by the env: ``speed-<env>-consumers`` (the four consuming
loops against MAgent2, runs alternating), ``speed-<env>`` (the rates at each agent count beside
the dict-API floor), ``speed-<env>-peers`` (the peers and our ratio to each) and
``speed-<env>-costs`` (infos, the ScriptedAgents wrapper, frames and memory); ``--consumers-only``
the first alone. ``--vector`` gives ``speed-vector``, and ``--crowd`` ``crowd-bench-<people>``
(RiMEA 9 with each crowd model beside JuPedSim).
"""

from __future__ import annotations

from typing import Any

from antmarch.agents.benchmark.consumers import RATIOS, consumer_goal, pool_line
from antmarch.agents.output.tables import ResultTable, table_from

__all__ = [
    "bench_tables",
    "consumers_table",
    "costs_table",
    "counts_table",
    "crowd_table",
    "peers_table",
    "vector_table",
]


def bench_tables(result: dict, args: Any, command: str) -> list[ResultTable]:
    """The tables of a result of ``antmarch bench`` run with ``args`` (its options), ``command``
    the command that measured it."""
    if getattr(args, "vector", False):
        return [vector_table(result, command)]
    if getattr(args, "crowd", False):
        return [crowd_table(result, command)]
    if "steps" not in result:  # --consumers-only
        return [consumers_table(result, command)]
    tables = [consumers_table(result, command), counts_table(result, command)]
    if result.get("peers"):  # none measured with --no-peers
        tables.append(peers_table(result, command))
    return tables + [costs_table(result, command)]


def _slug(env: str) -> str:
    return env.replace("_", "-")


def _rate(x: float | None) -> str:
    return "-" if x is None else f"{x:,.0f}"


# What the "µs a step" columns of the consumers table hold.
SPLIT = "µs a step: building the action dict + env.step + the loop's reading of the result, medians over runs"


# What the "env.step for the goal" column of the consumers table holds.
BUDGET = (
    "env.step for the goal: the µs env.step may take for the loop to meet its goal, the action dict "
    "and the reading as measured; where it is below the step's µs beside it, the step must come down to it"
)


def _split(parts: dict[str, float] | None) -> str:
    if parts is None:
        return "-"
    return " + ".join(f"{parts[k]:,.0f}" for k in ("actions", "step", "reading"))


def consumers_table(result: dict, command: str) -> ResultTable:
    c = result["consumers"]
    goals = result.get("goals", {})
    rows = []
    for name, row in c["consumers"].items():
        g = consumer_goal(goals, name)
        ratio = row.get("ratio")
        budget = row.get("step_us_for_goal")
        rows.append(
            (
                name,
                _rate(row["agent_steps_per_s"]),
                _rate(row.get("peer_agent_steps_per_s")),
                "-" if ratio is None else f"{ratio:.2f}x",
                "-" if ratio is None else f"{row['run_ratio']:.2f}x",
                "" if g is None else f"{g:.1f}x",
                _split(row.get("us_per_step")),
                "-" if budget is None else f"{budget:,.0f}",
                _split(row.get("peer_us_per_step")),
                c["loops"][name],
            )
        )
    load = ", ".join(f"{x:.2f}" for x in (c["load_avg_before"], c["load_avg_after"]) if x is not None)
    share = c.get("kernel_share")
    return table_from(
        f"speed-{_slug(result['env'])}-consumers",
        command,
        (
            "consumer",
            "agent-steps/s",
            c["peer"] or "peer",
            "ratio",
            "by run",
            "goal",
            "µs a step",
            "env.step for the goal, µs",
            f"{c['peer'] or 'peer'}, µs a step",
            "what it reads",
        ),
        rows,
        caption=(
            f"{result['env']} at {c['agents']} agents "
            + (
                f"against {c['peer']} at {c['peer_agents']}, runs alternating"
                if c["peer"]
                else f"(no peer: {c.get('peer_reason')})"
            )
            + f", medians of {c['runs']} runs of {c['steps_per_run']} steps; load average {load} (before, after)"
        ),
        note=(f"{RATIOS}. " if c["peer"] else "")
        + f"{SPLIT}. "
        + (f"{BUDGET}. " if c["peer"] else "")
        + (
            ""
            if share is None
            else f"env.step at {c['agents']} agents spends {100 * share:.1f}% in its step kernels; the rest is "
            "reading the actions and building the dicts and infos."
        )
        + ("" if "pool" not in c else f" {pool_line(c['pool'])}"),
    )


def counts_table(result: dict, command: str) -> ResultTable:
    w = result["jit_warmup_s"]
    first = ", ".join(f"{view} {s:.2f} s" for view, s in w["first_frame"].items())
    rows = [
        (
            row["agents"],
            _rate(row["agent_steps_per_s"]),
            _rate(row["steps_per_s"]),
            _rate(row.get("step_only_agent_steps_per_s")),
            _rate(f["agent_steps_per_s"]),
            f"{row['share_of_floor']:.0%}",
        )
        for row, f in zip(result["steps"], result["floor"])
    ]
    return table_from(
        f"speed-{_slug(result['env'])}",
        command,
        ("agents", "agent-steps/s consuming", "steps/s", "step only", "API floor", "of floor"),
        rows,
        caption=(
            f"{result['env']} on {result.get('scene') or result.get('terrain')}: JIT warm-up {w['env']:.2f} s, "
            f"first frame {first}; medians of {result['runs']} runs of {result['steps_per_run']} steps"
        ),
        note=f"Consuming: {result['loops']['consuming']}. Step only: {result['loops']['step_only']}.",
    )


def peers_table(result: dict, command: str) -> ResultTable:
    rows = []
    for name, peer in result.get("peers", {}).items():
        if not peer["installed"]:
            rows.append((name, "-", "not installed", peer["reason"], "", ""))
            continue
        for row in peer["steps"]:
            rows.append(
                (
                    name,
                    row["agents"],
                    _rate(row["agent_steps_per_s"]),
                    _rate(row["step_only_agent_steps_per_s"]),
                )
            )
    ratios = {(r["peer"], r["peer_agents"]): r for r in result.get("ratios", [])}
    out = []
    for row in rows:
        r = ratios.get((row[0], row[1]))
        out.append(
            row[:4]
            + (
                (f"{r['env_agents']}", f"{r['ratio']:.2f}x / {r['step_only_ratio']:.2f}x")
                if r is not None
                else ("", "")
            )
        )
    h2h = result.get("head_to_head")
    note = (
        ""
        if h2h is None
        else f"Head to head, runs alternating: {result['env']} at {h2h['agents']} against {h2h['peer']} at "
        f"{h2h['peer_agents']} agents, {h2h['consuming']['ratio']:.2f}x consuming and "
        f"{h2h['step_only']['ratio']:.2f}x step only (medians of the per-run ratios)."
    )
    return table_from(
        f"speed-{_slug(result['env'])}-peers",
        command,
        (
            "peer",
            "agents",
            "agent-steps/s consuming",
            "step only",
            "ours at",
            "ours / peer (consuming / step only)",
        ),
        out,
        caption=f"The peers in the same process as {result['env']}",
        note=note,
    )


def costs_table(result: dict, command: str) -> ResultTable:
    rows = []
    ic = result.get("infos_cost")
    if ic is not None:
        rows.append(
            (
                f"infos at {ic['agents']} agents (CPU time, GC included)",
                f"+{ic['share']:.1%} of a consuming step ({ic['step_ms']:.2f} ms against "
                f"{ic['step_without_infos_ms']:.2f} ms without them; {len(ic['shares'])} alternating pairs)",
                "<= 15%",
            )
        )
    sc = result.get("scripted")
    if sc is not None:
        rows.append(
            (
                f"ScriptedAgents at {sc['agents']} agents (leader exposed)",
                f"{sc['cost_ratio']:.2f}x the raw step's cost ({sc['scripted_env_steps_per_s']:,.0f} against "
                f"{sc['env_steps_per_s']:,.0f} env-steps/s; the followers' policy {sc['policy_share']:.0%})",
                "<= 1.5x",
            )
        )
    render = result["render"]
    for view, r in render.items():
        if view != "agents":
            h, w_px = r["shape"][:2]
            rows.append(
                (
                    f"rgb_array {view} at {render['agents']} agents, {w_px}x{h}",
                    f"{r['frames_per_s']:,.0f} frames/s",
                    "",
                )
            )
    rss = result.get("rss")
    if rss is not None:
        rows.append(
            (
                f"peak RSS of a fresh process, the env alone at {rss['agents']} agents",
                f"{rss['env_mb']:.0f} MB (after imports {rss['imports_mb']:.0f} MB); with rgb_array frames "
                f"{rss['with_render_mb']:.0f} MB",
                "",
            )
        )
    return table_from(
        f"speed-{_slug(result['env'])}-costs",
        command,
        ("what", "figure", "goal"),
        rows,
        caption=f"What else a step of {result['env']} costs",
    )


def vector_table(result: dict, command: str) -> ResultTable:
    goals = result["goals"]
    rows = []
    for c in result["cases"]:
        goal = c.get("goal")
        rows.append(
            (
                f"{c['env']} {c['num_envs']} x {c['num_agents']}",
                _rate(c["agent_steps_per_s"]),
                _rate(c["per_core"]),
                f"{c['threads']}{', fused' if c['fused'] else ''}",
                _rate(c["one_thread_agent_steps_per_s"]),
                f"{100 * c['kernel_share']:.1f}%",
                f"{c['load_1min_before']} -> {c['load_1min_after']}",
                "" if not goal else f"{goal:,}",
            )
        )
    s = result["supersuit"]
    note = (
        f"SuperSuit: skipped ({s['skipped']})."
        if "skipped" in s
        else f"{s['copies']} x {s['agents']} agents, env-steps/s: SuperSuit {s['supersuit_env_steps_per_s']:,.0f}, "
        f"BatchedVecEnv {s['batched_sb3_env_steps_per_s']:,.0f} ({s['ratio']:.2f}x; goal "
        f"{goals['ratio_to_supersuit_10x8']}x), VectorEnv {s['vector_env_steps_per_s']:,.0f} ({s['raw_ratio']:.2f}x)."
    )
    note += f" Peak RSS at 4 x 1000 in a fresh process: {result['rss_mb']:.0f} MB (goal <= {goals['rss_mb_4x1000']} MB)."
    return table_from(
        "speed-vector",
        command,
        (
            "batch",
            "agent-steps/s",
            "per core",
            "threads",
            "one thread",
            "kernel share",
            "load (1 min)",
            "goal",
        ),
        rows,
        caption=f"The batched API (antmarch.envs.vector), {result['cores']} cores",
        note=note,
    )


def crowd_table(result: dict, command: str) -> ResultTable:
    cases = list(result["cases"].items())
    rows = [
        (
            label,
            name,
            r["evacuated"],
            f"{r['time']:.1f}",
            f"{r['flow']:.2f}",
            _rate(r["agent_steps_per_s"]),
            f"{r['sim_s_per_wall_s']:.1f}",
        )
        for label, case in cases
        for name, r in case.items()
    ]
    sims = [name for name in cases[0][1] if name != "JuPedSim"]
    first, second = cases[0][1], cases[1][1]
    note = " ".join(
        [
            f"t({cases[1][0]}) / t({cases[0][0]}): "
            + ", ".join(f"{n} {second[n]['time'] / first[n]['time']:.2f}" for n in first)
            + "."
        ]
        + [
            f"{n} / JuPedSim, simulated seconds per wall second: "
            + ", ".join(
                f"{c[n]['sim_s_per_wall_s'] / c['JuPedSim']['sim_s_per_wall_s']:.1f}x" for _, c in cases
            )
            + "."
            for n in sims
            if "JuPedSim" in first
        ]
    )
    return table_from(
        f"crowd-bench-{result['n']}",
        command,
        (
            "case",
            "sim",
            "evacuated",
            "evacuation time (s)",
            "flow out (P/s)",
            "agent-steps/s",
            "sim s per wall s",
        ),
        rows,
        caption=(
            f"RiMEA 9: {result['n']} people in a 30 m x 20 m room, four 1 m doors, medians of {result['runs']} runs; "
            "each antmarch model and JuPedSim's CollisionFreeSpeedModel on the same start positions, in one process"
        ),
        note=note + " Agent-steps are not the same unit: JuPedSim takes 10 steps per antmarch step.",
    )
