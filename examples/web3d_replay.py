"""A Web3D replay from Python: record an episode driven by a Team, write one HTML page, and
optionally take a screenshot of it in headless Chromium.

    python examples/web3d_replay.py --env mountain-march --out march.html
    python examples/web3d_replay.py --env evacuation --out station.html \\
        --screenshot examples/figures/web3d_station.png

The page plays offline (plotly.js is inside it); open it in any browser. ``ReplayRecorder`` wraps
any of our envs, so the same works with ``ScriptedAgents`` or an RL policy doing the driving:
the recorder reads the env after reset and after every step, whatever calls ``step``.
"""

from __future__ import annotations

import time
from pathlib import Path

from antmarch.agents.cli.parser import Parser
from antmarch.agents.evaluation.compare import make_env, make_team
from antmarch.agents.replay.recorder import ReplayRecorder
from antmarch.envs.mountain_march.spec import PAPER_SNIPERS


def record(env_name: str, groups: int, agents: int, max_cycles: int, seed: int, team_name: str):
    """A ReplayRecorder that has recorded one episode of ``team_name``."""
    kwargs = {"n_groups": groups, "n_followers": agents - 1, "max_cycles": max_cycles}
    if env_name == "mountain-march":
        kwargs["snipers"] = PAPER_SNIPERS  # the paper terrain with two sniper zones on the straight line
    env = ReplayRecorder(make_env(env_name, kwargs))
    team = make_team(team_name)
    observations, _ = env.reset(seed=seed)
    team.reset(env, seed=seed)
    while env.agents:
        observations, *_ = env.step(team.actions(observations, env.agents))
    return env


def screenshot(
    page: Path, png: Path, at: float, follow: int | None, zoom: float = 1.0, size=(1280, 800)
) -> None:
    """A screenshot of ``page`` at the fraction ``at`` of its frames, taken by headless Chromium."""
    from antmarch.agents.replay.browser import chromium, console_errors, open_replay

    with chromium(*size) as driver:
        open_replay(driver, page)
        if zoom != 1.0:  # bring the camera nearer (zoom > 1) along its line of sight
            driver.execute_async_script(
                "var done = arguments[arguments.length - 1], gd = document.getElementById('antmarch-plot');"
                "var c = gd._fullLayout.scene.camera, e = c.eye, m = c.center;"
                f"var k = 1 / {zoom};"
                "Plotly.relayout(gd, {'scene.camera.eye': {x: m.x + k * (e.x - m.x), y: m.y + k * (e.y - m.y),"
                " z: m.z + k * (e.z - m.z)}}).then(function () { done(1); });"
            )
        if follow is not None:
            driver.execute_script(
                f"var s = document.getElementById('follow'); s.value = '{follow}';"
                "s.dispatchEvent(new Event('change'));"
            )
        n = driver.execute_script("return antmarchReplay.nFrames")
        driver.execute_script(f"antmarchReplay.seek({round(at * (n - 1))})")
        time.sleep(1.0)  # let the scene draw
        errors = console_errors(driver)
        if errors:
            raise RuntimeError(f"page: console errors: {errors}")
        png.parent.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(png))


def main(argv=None) -> dict:
    p = Parser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", choices=("mountain-march", "evacuation"), default="mountain-march")
    p.add_argument("--groups", type=int, default=3)
    p.add_argument("--agents", type=int, default=20, help="agents per group (leader included)")
    p.add_argument("--max-cycles", type=int, default=None)
    p.add_argument("--team", default="aco")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True, help="the .html page to write")
    p.add_argument(
        "--screenshot", type=Path, default=None, help="PNG of the page, taken by headless Chromium"
    )
    p.add_argument("--at", type=float, default=0.5, help="where in the episode the screenshot is (0-1)")
    p.add_argument("--follow", type=int, default=None, help="the group the screenshot's camera follows")
    p.add_argument("--zoom", type=float, default=1.0, help="the screenshot's camera this many times nearer")
    args = p.parse_args(argv)
    cycles = args.max_cycles or (700 if args.env == "mountain-march" else 1500)
    started = time.monotonic()
    env = record(args.env, args.groups, args.agents, cycles, args.seed, args.team)
    rollout_s = time.monotonic() - started
    started = time.monotonic()
    path = env.write_html(args.out)
    write_s = time.monotonic() - started
    rep = env.replay
    print(
        f"{args.env}: {len(rep.agents)} agents, {rep.n_captures - 1} steps; rollout {rollout_s:.1f} s, "
        f"page {path} ({path.stat().st_size / 1e6:.1f} MB) written in {write_s:.1f} s"
    )
    if args.screenshot is not None:
        screenshot(path, args.screenshot, args.at, args.follow, args.zoom)
        print(f"screenshot {args.screenshot}")
    return {"path": path, "replay": rep, "rollout_s": rollout_s, "write_s": write_s}


if __name__ == "__main__":
    main()
