"""Size and speed of the Web3D replay: page size, write time against rollout time, and the
frame rate in headless Chromium with software WebGL (SwiftShader).

    python examples/bench_web3d.py --out bench_web3d     # the table: 100 and 1000 agents, 1000 steps, both envs
    python examples/bench_web3d.py --out bench_web3d --agents 100 --steps 200
    python examples/bench_web3d.py --out bench_web3d --steps 300 --one-scene    # each page also as one scene

Each row is one real rollout of the aco team (leaders plan, followers follow), recorded by
ReplayRecorder and written as a page, then opened in one headless Chromium (1280x720 window).
The frame rate is measured in the page by ``antmarchReplay.measureFps``: for ``--seconds`` every
requestAnimationFrame callback draws the next frame, and the rate is the callbacks counted over
the span of their timestamps. In the same browser, right after, a bare WebGL page with a canvas
of the same size (one mesh of 32k triangles, no plotly) is measured the same way: the ratio of
the two is what a loaded machine cannot blur much. Beside each rate, the CPU the browser's
processes spent per frame (user + system, read from /proc), and the load average. It is not a
timed test; software WebGL shares the CPU with everything else on the machine.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from antmarch.agents.cli.parser import Parser
from antmarch.agents.evaluation.compare import make_env, make_team
from antmarch.agents.output.tables import add_record_option, command_of, publish, table_from
from antmarch.agents.replay.recorder import ReplayRecorder
from antmarch.envs.mountain_march.spec import PAPER_SNIPERS

ROOT = Path(__file__).resolve().parents[1]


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


_BARE = """<body style="margin:0"><canvas id=c style="position:fixed;left:0;top:0"></canvas><script>
var c = document.getElementById("c"), size = location.hash.slice(1).split("x");
c.width = +size[0]; c.height = +size[1]; c.style.width = size[0] + "px"; c.style.height = size[1] + "px";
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


def bare_webgl_fps(driver, seconds: float, width: int, height: int) -> tuple[float, float]:
    """Frames/s and CPU ms per frame of a bare WebGL page (a width x height canvas) in the same browser."""
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".html", delete=False) as fh:
        fh.write(_BARE)
    try:
        driver.get(f"{Path(fh.name).as_uri()}#{width}x{height}")
        cpu = browser_cpu_s(driver)
        fps = float(
            driver.execute_async_script(
                f"var done = arguments[arguments.length - 1]; bare({int(seconds * 1000)}, done);"
            )
        )
        return fps, 1000 * (browser_cpu_s(driver) - cpu) / max(fps * seconds, 1.0)
    finally:
        os.unlink(fh.name)


def browser_cpu_s(driver) -> float:
    """CPU seconds (user + system) spent so far by chromedriver and every process under it (Linux)."""
    parent, cpu = {}, {}
    tick = os.sysconf("SC_CLK_TCK")
    for pid in (p for p in os.listdir("/proc") if p.isdigit()):
        try:
            with open(f"/proc/{pid}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue  # the process ended meanwhile
        parent[int(pid)] = int(fields[1])
        cpu[int(pid)] = (int(fields[11]) + int(fields[12])) / tick
    tree, todo = set(), [driver.service.process.pid]
    while todo:
        pid = todo.pop()
        tree.add(pid)
        todo.extend(c for c, p in parent.items() if p == pid and c not in tree)
    return sum(cpu.get(p, 0.0) for p in tree)


def measure(driver, page: Path, seconds: float) -> dict:
    """Load ``page``, play it from a third of the way for ``seconds``; the page's and the bare page's figures."""
    from antmarch.agents.replay.browser import console_errors, open_replay

    started = time.monotonic()
    open_replay(driver, page, timeout_s=300)
    load_s = time.monotonic() - started
    driver.execute_script("antmarchReplay.seek(Math.floor(antmarchReplay.nFrames / 3))")
    cpu = browser_cpu_s(driver)
    fps = driver.execute_async_script(
        "var done = arguments[arguments.length - 1];"
        f"antmarchReplay.measureFps({int(seconds * 1000)}).then(done);"
    )
    cpu_ms = 1000 * (browser_cpu_s(driver) - cpu) / max(fps["frames"], 1)
    w, h = driver.execute_script(
        "var c = document.querySelector('#antmarch-plot canvas'); return [c.width, c.height]"
    )
    software = driver.execute_script("return antmarchReplay.software")
    errors = console_errors(driver)
    bare_fps, bare_cpu_ms = bare_webgl_fps(driver, seconds, w, h)
    return {
        "load_s": load_s, "fps": fps["fps"], "measured_frames": fps["frames"], "cpu_ms": cpu_ms,
        "canvas": f"{w}x{h}", "bare_fps": bare_fps, "bare_cpu_ms": bare_cpu_ms,
        "software": software, "errors": len(errors), "loadavg": os.getloadavg()[0],
    }  # fmt: skip


MARK = '"layers":true'


def one_scene(page: Path) -> Path:
    """A copy of ``page`` that draws the static scene and the agents in one plotly scene."""
    text = page.read_text()
    if text.count(MARK) != 1:
        raise ValueError(f"page {page}: expected {MARK} once in its data, found it {text.count(MARK)} times")
    out = page.with_name(page.stem + "-one-scene.html")
    out.write_text(text.replace(MARK, '"layers":false'))
    return out


def report(row: dict) -> None:
    """Print one measured page."""
    print(
        f"{row['env']:26s} {row['agents']:5d} agents {row['steps']:5d} steps: page {row['mb']:5.1f} MB, "
        f"rollout {row['rollout_s']:6.1f} s, write {row['write_s']:5.1f} s, load {row['load_s']:5.1f} s, "
        f"{row['fps']:5.1f} frames/s ({row['measured_frames']} frames, {row['cpu_ms']:.0f} CPU ms each), "
        f"bare WebGL {row['bare_fps']:5.1f} frames/s ({row['bare_cpu_ms']:.0f} CPU ms each), "
        f"canvas {row['canvas']}, software WebGL {row['software']}, {row['errors']} console errors, "
        f"load average {row['loadavg']:.1f}",
        flush=True,
    )


def main(argv=None) -> list[dict]:
    p = Parser(description=__doc__.split("\n\n")[0])
    p.add_argument("--agents", default="100,1000", help="comma-separated agent counts")
    p.add_argument("--steps", type=int, default=1000, help="max_cycles of each rollout")
    p.add_argument("--envs", default="mountain-march,evacuation")
    p.add_argument("--seconds", type=float, default=5.0, help="how long each frame rate is measured")
    p.add_argument("--size", default="1280x720", help="browser window, px")
    p.add_argument("--out", type=Path, required=True, help="folder for the pages (created)")
    p.add_argument("--one-scene", action="store_true",
                   help="also measure each page with the static scene and the agents in one scene, "
                        "redrawn whole every frame, alternating with the page as written")  # fmt: skip
    add_record_option(p)
    args = p.parse_args(argv)
    from antmarch.agents.replay.browser import chromium

    width, height = (int(v) for v in args.size.split("x"))
    rows = []
    with chromium(width, height, timeout_s=600) as driver:
        for env_name in args.envs.split(","):
            for n in (int(v) for v in args.agents.split(",")):
                env, rollout_s = rollout(env_name, n, args.steps, 0)
                started = time.monotonic()
                page = env.write_html(args.out / f"{env_name}-{n}.html")
                write_s = time.monotonic() - started
                rep = env.replay
                pages = [("", page)]
                if args.one_scene:
                    pages = [("one scene", one_scene(page)), ("", page)] * 2
                for variant, path in pages:
                    row = {"env": env_name + (f" ({variant})" if variant else ""), "agents": len(rep.agents),
                           "steps": rep.n_captures - 1, "mb": os.path.getsize(page) / 1e6, "rollout_s": rollout_s,
                           "write_s": write_s, **measure(driver, path, args.seconds)}  # fmt: skip
                    rows.append(row)
                    report(row)
    print()
    columns = [
        "env",
        "agents",
        "steps",
        "page MB",
        "rollout s",
        "write s",
        "load s",
        "frames/s",
        "CPU ms/frame",
    ]
    columns += ["bare WebGL frames/s", "page / bare", "load avg"]
    cells = [
        [r["env"], r["agents"], r["steps"], f"{r['mb']:.1f}", f"{r['rollout_s']:.1f}", f"{r['write_s']:.1f}"]
        + [f"{r['load_s']:.1f}", f"{r['fps']:.1f}", f"{r['cpu_ms']:.0f}", f"{r['bare_fps']:.1f}"]
        + [f"{r['fps'] / r['bare_fps']:.2f}", f"{r['loadavg']:.1f}"]
        for r in rows
    ]
    caption = (
        f"{args.size} window, canvas {rows[-1]['canvas'] if rows else '-'}; the bare page is one canvas of the "
        f"same size with one mesh of 32k triangles and no plotly; {os.cpu_count()} cores"
    )
    name = "web3d-one-scene" if args.one_scene else "web3d"
    publish(table_from(name, command_of(__file__, argv), columns, cells, caption), ROOT, args.record)
    return rows


if __name__ == "__main__":
    main()
