"""Size and speed of the Web3D replay: page size, write time against rollout time, and the
frame rate in headless Chromium with software WebGL (SwiftShader).

    python examples/bench_web3d.py                       # 100 and 1000 agents, 1000 steps, both envs
    python examples/bench_web3d.py --agents 100 --steps 200

Each row is one real rollout of the aco team (leaders plan, followers follow), recorded by
ReplayRecorder and written as a page. The frame rate is measured in the page by
``antmarchReplay.measureFps``: for a few seconds every requestAnimationFrame callback draws the
next frame, and the rate is the callbacks counted over the span of their timestamps. It is
not a timed test; it depends on the machine (software WebGL shares the CPU with everything else).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from antmarch.agents.cli.web3d_recorder import ReplayRecorder
from antmarch.agents.evaluation.compare import make_env, make_team
from antmarch.agents.evaluation.scenarios import PAPER_SNIPERS


def rollout(env_name: str, n_agents: int, steps: int, seed: int):
    groups = 10 if n_agents >= 100 else 1
    kwargs = {"n_groups": groups, "n_followers": n_agents // groups - 1, "max_cycles": steps}
    if env_name == "mountain-march":
        kwargs["snipers"] = PAPER_SNIPERS
    env = ReplayRecorder(make_env(env_name, kwargs))
    team = make_team("aco")
    started = time.monotonic()
    obs, _ = env.reset(seed=seed)
    team.reset(env, seed=seed)
    while env.agents:
        obs, *_ = env.step(team.actions(obs, env.agents))
    return env, time.monotonic() - started


_BARE = """<canvas id=c style="position:fixed;inset:0;width:100%;height:100%"></canvas><script>
var c = document.getElementById("c"); c.width = innerWidth; c.height = innerHeight;
var gl = c.getContext("webgl", {antialias: false}), v = [], n = 128;
function sh(t, s) { var x = gl.createShader(t); gl.shaderSource(x, s); gl.compileShader(x); return x; }
var pr = gl.createProgram();
gl.attachShader(pr, sh(gl.VERTEX_SHADER, "attribute vec2 p; uniform float t; void main() { gl_Position = vec4(p.x + 0.01 * sin(t), p.y, 0.5, 1.0); }"));
gl.attachShader(pr, sh(gl.FRAGMENT_SHADER, "precision mediump float; void main() { gl_FragColor = vec4(0.5, 0.6, 0.3, 1.0); }"));
gl.linkProgram(pr); gl.useProgram(pr);
for (var i = 0; i < n - 1; i++) for (var j = 0; j < n - 1; j++) {
  var x = i / n * 2 - 1, y = j / n * 2 - 1, d = 2 / n; v.push(x, y, x + d, y, x + d, y + d, x, y, x + d, y + d, x, y + d); }
gl.bindBuffer(gl.ARRAY_BUFFER, gl.createBuffer()); gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(v), gl.STATIC_DRAW);
var l = gl.getAttribLocation(pr, "p"); gl.enableVertexAttribArray(l); gl.vertexAttribPointer(l, 2, gl.FLOAT, false, 0, 0);
var u = gl.getUniformLocation(pr, "t");
window.bare = function (ms, done) { var s = [];
  function f(ts) { s.push(ts); gl.clear(gl.COLOR_BUFFER_BIT); gl.uniform1f(u, ts); gl.drawArrays(gl.TRIANGLES, 0, v.length / 2);
    if (ts - s[0] < ms) requestAnimationFrame(f); else done((s.length - 1) * 1000 / (s[s.length - 1] - s[0])); }
  requestAnimationFrame(f); };
</script>"""


def bare_webgl_fps(driver, seconds: float) -> float:
    """Frames/s of a bare WebGL page in the same browser: the ceiling software WebGL sets here."""
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".html", delete=False) as fh:
        fh.write(_BARE)
    try:
        driver.get(Path(fh.name).as_uri())
        return float(
            driver.execute_async_script(
                f"var done = arguments[arguments.length - 1]; bare({int(seconds * 1000)}, done);"
            )
        )
    finally:
        os.unlink(fh.name)


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--agents", default="100,1000", help="comma-separated agent counts")
    p.add_argument("--steps", type=int, default=1000, help="max_cycles of each rollout")
    p.add_argument("--envs", default="mountain-march,evacuation")
    p.add_argument("--seconds", type=float, default=4.0, help="how long the frame rate is measured")
    p.add_argument("--size", default="1280x720", help="browser window, px")
    p.add_argument("--out", type=Path, default=Path("bench_web3d"), help="folder for the pages")
    args = p.parse_args(argv)
    from antmarch.agents.cli.web3d_browser import chromium, console_errors, open_replay

    width, height = (int(v) for v in args.size.split("x"))
    rows = []
    for env_name in args.envs.split(","):
        for n in (int(v) for v in args.agents.split(",")):
            env, rollout_s = rollout(env_name, n, args.steps, 0)
            started = time.monotonic()
            page = env.write_html(args.out / f"{env_name}-{n}.html")
            write_s = time.monotonic() - started
            rep = env.replay
            with chromium(width, height, timeout_s=600) as driver:
                started = time.monotonic()
                open_replay(driver, page, timeout_s=300)
                load_s = time.monotonic() - started
                driver.execute_script("antmarchReplay.seek(Math.floor(antmarchReplay.nFrames / 3))")
                fps = driver.execute_async_script(
                    "var done = arguments[arguments.length - 1];"
                    f"antmarchReplay.measureFps({int(args.seconds * 1000)}).then(done);"
                )
                software = driver.execute_script("return antmarchReplay.software")
                errors = console_errors(driver)
            frames = fps["frames"]
            row = {
                "env": env_name,
                "agents": len(rep.agents),
                "steps": rep.n_captures - 1,
                "mb": os.path.getsize(page) / 1e6,
                "rollout_s": rollout_s,
                "write_s": write_s,
                "load_s": load_s,
                "fps": fps["fps"],
                "measured_frames": frames,
                "software": software,
                "errors": len(errors),
            }
            rows.append(row)
            print(
                f"{env_name:15s} {row['agents']:5d} agents {row['steps']:5d} steps: page {row['mb']:5.1f} MB, "
                f"rollout {rollout_s:6.1f} s, write {write_s:5.1f} s, load {load_s:5.1f} s, "
                f"{row['fps']:5.1f} frames/s ({frames} frames, software WebGL {software}, {len(errors)} console errors)",
                flush=True,
            )
    print()
    print(f"| env | agents | steps | page MB | rollout s | write s | load s | frames/s ({args.size}) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['env']} | {r['agents']} | {r['steps']} | {r['mb']:.1f} | {r['rollout_s']:.1f} | "
            f"{r['write_s']:.1f} | {r['load_s']:.1f} | {r['fps']:.1f} |"
        )
    with chromium(width, height) as driver:
        reference = bare_webgl_fps(driver, args.seconds)
    print(
        f"\nfor scale: a bare WebGL page (one full-window triangle mesh of 32k triangles, no plotly) draws "
        f"{reference:.1f} frames/s here; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    return rows


if __name__ == "__main__":
    main()
