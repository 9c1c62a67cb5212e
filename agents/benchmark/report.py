"""How ``antmarch bench`` prints an env benchmark's result (the dict :func:`bench_env` returns).

The first lines are the headline, the four consuming loops against MAgent2, and what each
consumes; then what the other loop consumes, the rates at each agent count beside the
dict-API floor, the peers and our ratio to each, what the infos and the ScriptedAgents wrapper
cost a step, the frame rates, and the memory of a fresh process.
"""

from __future__ import annotations

from typing import Any

from antmarch.agents.benchmark.consumers import RATIOS, pool_line

__all__ = ["print_consumers", "print_table"]


def print_table(result: dict, args: Any = None) -> None:
    """A benchmark result as a table."""
    if "steps" not in result:  # the consumers alone
        print(f"{result['env']} on {result.get('scene') or result.get('terrain')}")
        print_consumers(result)
        return
    w = result["jit_warmup_s"]
    where = result.get("scene") or result.get("terrain")
    first = ", ".join(f"{view} {s:.2f} s" for view, s in w["first_frame"].items())
    print(
        f"{result['env']} on {where}: JIT warm-up {w['env']:.2f} s, first frame {first} "
        f"(medians of {result['runs']} runs of {result['steps_per_run']} steps)"
    )
    print_consumers(result)
    loops = result["loops"]
    print(f"consuming loop: {loops['consuming']}")
    print(f"step only: {loops['step_only']}")
    print(
        f"{'agents':>7} {'agent-steps/s':>14} {'steps/s':>10} {'step only':>14} {'API floor':>14} {'of floor':>9}"
    )
    for row, f in zip(result["steps"], result["floor"]):
        print(
            f"{row['agents']:>7} {row['agent_steps_per_s']:>14,.0f} {row['steps_per_s']:>10,.0f} "
            f"{row.get('step_only_agent_steps_per_s', float('nan')):>14,.0f} "
            f"{f['agent_steps_per_s']:>14,.0f} {row['share_of_floor']:>8.0%}"
        )
    _print_peers(result)
    _print_costs(result)
    render = result["render"]
    for view, r in render.items():
        if view == "agents":
            continue
        h, w_px = r["shape"][:2]
        print(f"rgb_array {view} at {render['agents']} agents, {w_px}x{h}: {r['frames_per_s']:,.0f} frames/s")
    rss = result.get("rss")
    if rss is not None:
        parts = f"after imports {rss['imports_mb']:.0f} MB"
        if rss.get("private_mb") is not None:
            parts += f"; at the end private {rss['private_mb']:.0f} MB, shared libraries {rss['shared_libs_mb']:.0f} MB"
        print(
            f"peak RSS of a fresh process running only the env at {rss['agents']} agents: {rss['env_mb']:.0f} MB "
            f"({parts}); after rgb_array frames too: {rss['with_render_mb']:.0f} MB"
        )


def _print_peers(result: dict) -> None:
    """The peers' rates and our ratio to each, as :func:`print_table` prints them."""
    for name, peer in result.get("peers", {}).items():
        if not peer["installed"]:
            print(f"{name}: not installed ({peer['reason']})")
            continue
        for row in peer["steps"]:
            print(
                f"{name:>22} {row['agents']:>5} agents {row['agent_steps_per_s']:>14,.0f} agent-steps/s consuming, "
                f"{row['step_only_agent_steps_per_s']:>12,.0f} step only"
            )
    for r in result.get("ratios", []):
        print(
            f"{result['env']} at {r['env_agents']} / {r['peer']} at {r['peer_agents']} agents: "
            f"{r['ratio']:.2f}x consuming, {r['step_only_ratio']:.2f}x step only"
        )
    h2h = result.get("head_to_head")
    if h2h is not None:
        print(
            f"head to head, runs alternating: {result['env']} at {h2h['agents']} / {h2h['peer']} at "
            f"{h2h['peer_agents']} agents: {h2h['consuming']['ratio']:.2f}x consuming, "
            f"{h2h['step_only']['ratio']:.2f}x step only (medians of the per-run ratios)"
        )


def _print_costs(result: dict) -> None:
    """What the infos and the ScriptedAgents wrapper cost a step, as :func:`print_table` prints them."""
    ic = result.get("infos_cost")
    if ic is not None:
        print(
            f"infos at {ic['agents']} agents: +{ic['share']:.1%} of a consuming step in CPU time, GC included "
            f"({ic['step_ms']:.2f} ms against {ic['step_without_infos_ms']:.2f} ms without them, medians of "
            f"{len(ic['shares'])} alternating run pairs; goal <= 15%)"
        )
    sc = result.get("scripted")
    if sc is not None:
        print(
            f"ScriptedAgents at {sc['agents']} agents (leader exposed, ScriptedFollower inside): "
            f"{sc['scripted_env_steps_per_s']:,.0f} env-steps/s vs the raw env's {sc['env_steps_per_s']:,.0f} "
            f"({sc['cost_ratio']:.2f}x the raw step's cost, the median of {len(sc['cost_ratios'])} alternating run "
            f"pairs; goal <= 1.5x; the followers' policy is {sc['policy_share']:.0%} of the wrapper's time)"
        )


def print_consumers(result: dict) -> None:
    """The four consuming loops, the env beside MAgent2, as :func:`print_table` prints them first."""
    c = result.get("consumers")
    if c is None:
        return
    goals = result.get("goals", {})
    peer = c["peer"]
    load = ", ".join(f"{x:.2f}" for x in (c["load_avg_before"], c["load_avg_after"]) if x is not None)
    print(
        f"consumers at {c['agents']} agents"
        + (f" against {peer} at {c['peer_agents']}" if peer else f" (no peer: {c.get('peer_reason')})")
        + f", runs alternating, medians of {c['runs']} runs of {c['steps_per_run']} steps"
        + (f", load average {load} (before, after)" if load else "")
    )
    goal = goals.get("consumers_ratio_to_magent2")
    step_goal = goals.get("step_only_ratio_to_magent2", goal)
    print(
        f"{'consumer':>9} {'agent-steps/s':>14} {'peer':>12} {'ratio':>7} {'by run':>7} {'goal':>6}  what it reads"
    )
    for name, row in c["consumers"].items():
        g = step_goal if name == "step" else goal
        ratio = row.get("ratio")
        print(
            f"{name:>9} {row['agent_steps_per_s']:>14,.0f} "
            + (
                f"{row['peer_agent_steps_per_s']:>12,.0f} {ratio:>6.2f}x {row['run_ratio']:>6.2f}x "
                if ratio is not None
                else f"{'-':>12} {'-':>7} {'-':>7} "
            )
            + (f"{g:>5.1f}x" if g is not None else f"{'':>6}")
            + f"  {c['loops'][name]}"
        )
    if peer:
        print(RATIOS)
    share = c.get("kernel_share")
    if share is not None:
        print(
            f"env.step at {c['agents']} agents: {100 * share:.1f}% in its step kernels (the rest: reading the actions, building the dicts and infos)"
        )
    if "pool" in c:
        print(pool_line(c["pool"]))
