"""The Web3D replay page's HTML shell and its JavaScript player (see :mod:`antmarch.agents.replay.page`)."""

TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title} - antmarch replay</title>
<style>
html, body {{ margin: 0; height: 100%; font: 14px/1.35 system-ui, sans-serif; color: #1a1a1a; background: #fafaf8; }}
#head {{ padding: 6px 10px 4px; border-bottom: 1px solid #bbb; background: #fcfcfa; }}
#head h1 {{ font-size: 16px; margin: 0 12px 0 0; display: inline; }}
#status {{ font-variant-numeric: tabular-nums; font-weight: 600; }}
#controls {{ margin-top: 4px; display: flex; flex-wrap: wrap; gap: 6px 14px; align-items: center; }}
#controls input[type=range] {{ width: 280px; }}
#legend {{ margin-top: 3px; font-size: 12px; color: #333; }}
.lg {{ margin-right: 12px; white-space: nowrap; }}
.sw {{ display: inline-block; width: 11px; height: 11px; margin-right: 4px; vertical-align: -1px; background: var(--c); border: 1px solid #444; }}
.sw.dot {{ border-radius: 50%; border: 0; }}
.sw.diamond {{ transform: rotate(45deg) scale(0.8); border-color: #dc1414; border-width: 2px; }}
.sw.ring {{ border-radius: 50%; background: none; border: 2px solid var(--c); }}
.sw.line {{ height: 3px; width: 16px; vertical-align: 3px; border: 1px solid #555; }}
.sw.cross {{ background: none; border: 0; width: auto; height: auto; }}
.sw.cross::before {{ content: "\\2715"; color: var(--c); font-style: normal; font-weight: 700; }}
#antmarch-scene {{ position: absolute; left: 0; right: 0; bottom: 0; top: 90px; }}
</style></head>
<body>
<div id="head">
 <h1>{title}</h1><span id="status">loading</span>
 <div id="controls">
  <button id="play" type="button">&#9654; play</button>
  <input id="timeline" type="range" min="0" max="0" value="0" step="1" aria-label="timeline">
  <label>speed <select id="speed"><option>0.25</option><option>0.5</option><option selected>1</option><option>2</option><option>4</option><option>8</option></select>x</label>
  <label>camera <select id="follow"><option value="-1">free</option>{groups}</select></label>
  {toggles}
 </div>
 <div id="legend">{legend}</div>
</div>
<div id="antmarch-scene"><div id="antmarch-plot"></div></div>
<script>{plotlyjs}</script>
<script type="application/json" id="antmarch-figure">{figure}</script>
<script type="application/json" id="antmarch-data">{data}</script>
<script type="text/plain" id="antmarch-positions">{positions}</script>
<script>{player}</script>
</body></html>
"""

PLAYER = r"""
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("antmarch-data").textContent);
  var raw = atob(document.getElementById("antmarch-positions").textContent.trim());
  var bytes = new Uint8Array(raw.length);
  for (var b = 0; b < raw.length; b++) bytes[b] = raw.charCodeAt(b);
  var Q = new Uint16Array(bytes.buffer);
  var N = D.n, F = D.frames, DIMS = D.dims, q = D.quant, T = D.traces;
  var holder = document.getElementById("antmarch-scene");
  var gd = document.getElementById("antmarch-plot");
  var FIG = JSON.parse(document.getElementById("antmarch-figure").textContent);
  var head = document.getElementById("head");
  var statusEl = document.getElementById("status");
  var playBtn = document.getElementById("play");
  var timeline = document.getElementById("timeline");
  var speedSel = document.getElementById("speed");
  var followSel = document.getElementById("follow");
  var BASE_FPS = 30;  // frames shown per second at speed 1
  var frame = 0, playing = false, acc = 0, last = null, routeV = -2, fireV = -2, deadV = -1, waitV = -1, follow = -1;
  var measuring = null;
  var LAYERS = !!D.layers, DEPTH = [], EXTENT = [], staleBelow = false;  // the depth-only occluders' and the extents' traces
  timeline.max = String(F - 1);

  function layoutHolder() {
    holder.style.top = head.offsetHeight + "px";
    gd.style.height = (window.innerHeight - head.offsetHeight) + "px";
    gd.style.width = "100%";
  }
  function coord(f, a, out) {
    var o = (f * N + a) * DIMS;
    out[0] = q.x0 + Q[o] * q.dx;
    out[1] = q.y0 + Q[o + 1] * q.dy;
    out[2] = DIMS === 3 ? q.z0 + Q[o + 2] * q.dz : q.z0;
    return out;
  }
  function stateAt(f, a) {  // 0 inside, 1 out (evacuated / arrived), 2 dead, 3 waiting to enter
    if (f < D.entered[a]) return 3;
    var fin = D.finish[a];
    return fin >= 0 && f >= fin ? D.outcome[a] : 0;
  }
  function version(list, f) {
    var v = -1;
    for (var i = 0; i < list.length && list[i].frame <= f; i++) v = i;
    return v;
  }
  function fill(idx, f, want) {  // the agents of idx in state want (0 walking, 2 dead, 3 waiting) at frame f
    var n = idx.length, x = new Float64Array(n), y = new Float64Array(n), z = new Float64Array(n), c = [0, 0, 0];
    for (var i = 0; i < n; i++) {
      var a = idx[i], s = stateAt(f, a);
      if (s !== want) { x[i] = NaN; y[i] = NaN; z[i] = NaN; continue; }
      coord(want === 2 ? D.finish[a] : f, a, c);
      x[i] = c[0]; y[i] = c[1]; z[i] = c[2];
    }
    return [x, y, z];
  }
  var ALL = [], DEAD_BY = new Int32Array(F);  // DEAD_BY[f]: how many lie dead at frame f
  for (var a0 = 0; a0 < N; a0++) {
    ALL.push(a0);
    if (D.outcome[a0] === 2 && D.finish[a0] >= 0) DEAD_BY[D.finish[a0]]++;
  }
  for (var f0 = 1; f0 < F; f0++) DEAD_BY[f0] += DEAD_BY[f0 - 1];
  function header(f) {
    var c = D.counts[f], t = D.times[f];
    var ts = D.timeUnit === "h" ? "t = " + (t / 3600).toFixed(2) + " h" : "t = " + t.toFixed(1) + " s";
    var s = ts + "   " + D.words.walking + " " + c[0] + "   " + D.words.out + " " + c[1] + "   " + D.words.dead + " " + c[2];
    if (D.waiting[f] > 0) s += "   " + D.words.waiting + " " + D.waiting[f];
    if (c[3] > 0) s += "   truncated " + c[3];
    statusEl.textContent = s + "   (frame " + (f + 1) + " of " + F + ")";
  }
  function toScene(axis, v) {
    // data -> the camera's (model) coordinates, through the scene's own scale and model matrix
    var i = {x: 0, y: 1, z: 2}[axis], sc = scene3d(), M = sc.glplot.cameraParams.model;
    return M[5 * i] * v * sc.dataScale[i] + M[12 + i];
  }
  function cameraFor(f) {
    if (follow < 0) return null;
    var sx = 0, sy = 0, sz = 0, k = 0, c = [0, 0, 0];
    for (var a = 0; a < N; a++) {
      if (D.groups[a] !== follow || stateAt(f, a) !== 0) continue;
      coord(f, a, c); sx += c[0]; sy += c[1]; sz += c[2]; k++;
    }
    if (!k) return null;
    var cam = top3d().getCamera();
    var eye = cam.eye, ctr = cam.center;
    var n = {x: toScene("x", sx / k), y: toScene("y", sy / k), z: toScene("z", sz / k)};
    return {up: cam.up, center: n,
            eye: {x: n.x + eye.x - ctr.x, y: n.y + eye.y - ctr.y, z: n.z + eye.z - ctr.z}};
  }
  function scene3d() { return gd._fullLayout.scene._scene; }  // the static scene (terrain, walls, routes)
  function top3d() { return (gd._fullLayout.scene2 || gd._fullLayout.scene)._scene; }  // agents; takes the mouse
  function scenes() { return LAYERS ? [scene3d(), top3d()] : [scene3d()]; }
  function sceneOf(ti) { return gd._fullLayout[gd._fullData[ti].scene || "scene"]._scene; }
  var camKeys = ["", ""];  // the cameras of the static scene and the agents' scene as last synced
  function camKey(sc) {
    var c = sc.getCamera(), e = c.eye, t = c.center, u = c.up;
    return [e.x, e.y, e.z, t.x, t.y, t.z, u.x, u.y, u.z].join();
  }
  function syncCamera() {
    // the agents' scene takes the mouse (and the follow camera); the static scene takes its camera
    // and is drawn again, only then
    if (!LAYERS) return;
    var b = scene3d(), t = top3d(), kb = camKey(b), kt = camKey(t);
    if (kb === camKeys[0] && kt === camKeys[1]) return;
    copyCamera(kt !== camKeys[1] ? t : b, kt !== camKeys[1] ? b : t);
  }
  function copyCamera(src, dst) {
    var c = src.getCamera();
    dst.camera.lookAt([c.eye.x, c.eye.y, c.eye.z], [c.center.x, c.center.y, c.center.z], [c.up.x, c.up.y, c.up.z]);
    dst.glplot.redraw();
    camKeys = [camKey(scene3d()), camKey(top3d())];
  }
  function relayoutCamera(ev) {
    // A camera set by relayout ("scene.camera" from the API, "scene2.camera" when a drag ends) goes to
    // the other scene too, and into its layout, so that a later replot sets both alike.
    var keys = Object.keys(ev || {}), from = null;
    keys.forEach(function (k) { if (/^scene2?\.camera/.test(k)) from = k.split(".")[0]; });
    if (!LAYERS || !from) return;
    var to = from === "scene" ? "scene2" : "scene", src = gd._fullLayout[from]._scene;
    gd.layout[to].camera = src.getCamera();
    copyCamera(src, gd._fullLayout[to]._scene);
  }
  function seed(ti, props) {
    // a trace drawn from no points gets no WebGL object, so each starts with at least one
    var tr = FIG.data[ti];
    for (var key in props) tr[key] = props[key];
    if (!tr.x.length) { tr.x = [NaN]; tr.y = [NaN]; tr.z = [NaN]; }
  }
  function put(ti, props) {
    // Set a trace's arrays and hand them to its WebGL object directly: Plotly.restyle would
    // re-run the whole figure (every trace, the text labels) on every frame.
    var full = gd._fullData[ti], user = gd.data[ti];
    if (!props.x.length) { props.x = [NaN]; props.y = [NaN]; props.z = [NaN]; }
    for (var key in props) { full[key] = props[key]; user[key] = props[key]; }
    full._length = full.x.length;
    var sc = sceneOf(ti), obj = sc.traces[full.uid];
    if (obj) obj.update(full);
    if (LAYERS && sc === scene3d()) staleBelow = true;
  }
  function picking(on) {
    // gl-plot3d redraws every object into its pick buffer whenever one changes; while the replay
    // plays nothing is hovered, so that second pass (as costly as the picture) is left out.
    scenes().forEach(function (sc) {
      sc.glplot.objects.forEach(function (o) {
        if (!("_drawPick" in o)) o._drawPick = o.drawPick;
        o.drawPick = on ? o._drawPick : null;
      });
      if (on) sc.glplot.update({});
    });
  }
  function render(f) {
    frame = f;
    syncCamera();
    var fo = fill(D.followers, f, 0), le = fill(D.leaders, f, 0);
    put(T.followers, {x: fo[0], y: fo[1], z: fo[2]});
    put(T.leaders, {x: le[0], y: le[1], z: le[2]});
    var dv = DEAD_BY[f];  // the dead only grow with time, so their count names the set
    if (dv !== deadV) {
      deadV = dv;
      var de = fill(ALL, f, 2);
      put(T.dead, {x: de[0], y: de[1], z: de[2]});
    }
    if (T.waiting !== null && D.waiting[f] !== waitV) {  // those waiting only leave, so their count names the set
      waitV = D.waiting[f];
      var wa = fill(ALL, f, 3);
      put(T.waiting, {x: wa[0], y: wa[1], z: wa[2]});
    }
    var rv = version(D.routes, f);
    if (rv !== routeV) {
      routeV = rv;
      var r = rv >= 0 ? D.routes[rv] : {x: [], y: [], z: []};
      put(T.routes, {x: r.x.slice(), y: r.y.slice(), z: r.z.slice()});
    }
    if (T.fire !== null) {
      var fv = version(D.fires, f);
      if (fv !== fireV) {
        fireV = fv;
        var m = fv >= 0 ? D.fires[fv] : {x: [], y: [], z: [], i: [], j: [], k: []};
        m = {x: m.x.slice(), y: m.y.slice(), z: m.z.slice(), i: m.i, j: m.j, k: m.k};
        put(T.fire, {x: m.x, y: m.y, z: m.z, i: m.i, j: m.j, k: m.k});
      }
    }
    var cam = cameraFor(f);
    if (cam) {
      var sc = top3d();
      sc.camera.lookAt([cam.eye.x, cam.eye.y, cam.eye.z], [cam.center.x, cam.center.y, cam.center.z],
                       [cam.up.x, cam.up.y, cam.up.z]);
    }
    syncCamera();
    top3d().glplot.redraw();  // redraw() draws even when nothing changed: the static scene only when it did
    if (LAYERS && staleBelow) scene3d().glplot.redraw();
    staleBelow = false;
    timeline.value = String(f);
    header(f);
  }
  function setPlaying(p) {
    playing = p && F > 1;
    picking(!playing);
    if (playing && frame >= F - 1) render(0);
    playBtn.innerHTML = playing ? "&#10074;&#10074; pause" : "&#9654; play";
    last = null; acc = 0;
  }
  function tick(ts) {
    syncCamera();
    if (measuring) {
      measuring.stamps.push(ts);
      render((frame + 1) % F);
      if (ts - measuring.stamps[0] >= measuring.ms) {
        var m = measuring; measuring = null;
        var s = m.stamps, fps = (s.length - 1) * 1000 / (s[s.length - 1] - s[0]);
        picking(true);
        m.resolve({fps: fps, frames: s.length - 1, ms: s[s.length - 1] - s[0]});
      }
    } else if (playing) {
      if (last !== null) {
        acc += (ts - last) / 1000 * BASE_FPS * parseFloat(speedSel.value);
        var k = Math.floor(acc);
        if (k >= 1) {
          acc -= k;
          var f = Math.min(frame + k, F - 1);
          render(f);
          if (f >= F - 1) setPlaying(false);
        }
      }
      last = ts;
    }
    requestAnimationFrame(tick);
  }
  playBtn.addEventListener("click", function () { setPlaying(!playing); });
  timeline.addEventListener("input", function () { render(parseInt(timeline.value, 10)); });
  followSel.addEventListener("change", function () { follow = parseInt(followSel.value, 10); render(frame); });
  Array.prototype.forEach.call(document.querySelectorAll("input[data-toggle]"), function (box) {
    box.addEventListener("change", function () { setToggle(box.getAttribute("data-toggle"), box.checked); });
  });
  window.addEventListener("resize", function () { layoutHolder(); Plotly.Plots.resize(gd).then(vertexLit); });

  window.antmarchReplay = {
    nFrames: F, agents: D.agents, times: D.times, quant: q, stride: D.stride, captures: D.captures,
    get frame() { return frame; },
    get playing() { return playing; },
    counts: function (k) { return D.counts[k]; },
    seek: function (k) { render(Math.max(0, Math.min(F - 1, k | 0))); return frame; },
    play: function () { setPlaying(true); },
    pause: function () { setPlaying(false); },
    recorded: function (k) {
      var out = [];
      for (var a = 0; a < N; a++) out.push(coord(k, a, [0, 0, 0]));
      return out;
    },
    shown: function () {
      var out = new Array(N).fill(null);
      [[T.followers, D.followers], [T.leaders, D.leaders], [T.dead, ALL], [T.waiting, ALL]].forEach(function (p) {
        if (p[0] === null) return;
        var t = gd.data[p[0]];
        for (var i = 0; i < p[1].length; i++) {
          if (!isNaN(t.x[i])) out[p[1][i]] = [t.x[i], t.y[i], t.z[i]];
        }
      });
      return out;
    },
    measureFps: function (ms) {
      setPlaying(false);
      picking(false);
      return new Promise(function (resolve) { measuring = {ms: ms || 2000, stamps: [], resolve: resolve}; });
    },
    get picking() {  // whether the scene's objects are drawn into the pick buffer (hover)
      return scenes().some(function (sc) { return sc.glplot.objects.some(function (o) { return !!o.drawPick; }); });
    },
    lit: function () {  // [meshes lit per vertex, meshes]
      var lit = 0, all = 0;
      scenes().forEach(function (sc) {
        for (var uid in sc.traces) {
          var sh = sc.traces[uid].mesh && sc.traces[uid].mesh.triShader;
          if (sh) { all++; if (sh._antmarchLit) lit++; }
        }
      });
      return [lit, all];
    },
    software: null,
    ready: false,
  };
  function unpack(b64) {
    var s = atob(b64), out = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }
  function colours(b64) {
    var c = unpack(b64), out = new Array(c.length / 3);
    for (var i = 0; i < out.length; i++) out[i] = "rgb(" + c[3 * i] + "," + c[3 * i + 1] + "," + c[3 * i + 2] + ")";
    return out;
  }
  var terrainColours = null;
  function terrainMesh(t) {
    // the terrain grid as one mesh: a vertex per node, two triangles per cell
    var nx = t.xs.length, ny = t.ys.length, x = [], y = [], ii = [], jj = [], kk = [];
    for (var r = 0; r < ny; r++) for (var c = 0; c < nx; c++) { x.push(t.xs[c]); y.push(t.ys[r]); }
    for (r = 0; r < ny - 1; r++) for (c = 0; c < nx - 1; c++) {
      var a = r * nx + c;
      ii.push(a, a); jj.push(a + 1, a + nx + 1); kk.push(a + nx + 1, a + nx);
    }
    terrainColours = {plain: colours(t.rgb), seen: t.rgbSeen ? colours(t.rgbSeen) : null};
    var tr = FIG.data[t.trace];
    tr.x = x; tr.y = y; tr.z = t.z; tr.i = ii; tr.j = jj; tr.k = kk;
    tr.vertexcolor = terrainColours.seen || terrainColours.plain;
  }
  // Every mesh (terrain, floor, walls, fire) is lit per vertex by the same diffuse term plotly
  // computes per pixel (its ambient and diffuse; the specular highlight, at most 0.05 here, is
  // left out). plotly's own fragment shader (Cook-Torrance, a texture read) costs software WebGL
  // more than all the rest of a frame.
  var LIT_VERT = [
    "precision highp float;",
    "attribute vec3 position, normal; attribute vec4 color; attribute vec2 uv;",
    "uniform mat4 model, view, projection, inverseModel; uniform vec3 lightPosition; uniform float kambient, kdiffuse;",
    "varying vec3 f_data; varying vec4 f_color;",
    "void main() {",
    "  gl_Position = projection * (view * (model * vec4(position, 1.0)));",
    "  vec4 c = view * vec4(position, 1.0);",
    "  vec3 L = normalize(lightPosition - c.xyz / c.w), N = normalize((vec4(normal, 0.0) * inverseModel).xyz);",
    "  f_color = vec4(min(kambient + kdiffuse * abs(dot(N, L)), 1.0) * color.rgb, color.a);",
    "  f_data = position;",
    "}"].join("\n");
  var LIT_FRAG = [
    "precision highp float;",
    "uniform vec3 clipBounds[2]; varying vec3 f_data; varying vec4 f_color;",
    "void main() {",
    "  vec3 lo = min(clipBounds[0], clipBounds[1]), hi = max(clipBounds[0], clipBounds[1]);",
    "  if (f_color.a == 0.0 || any(lessThan(f_data, lo)) || any(greaterThan(f_data, hi))) discard;",
    "  gl_FragColor = vec4(f_color.rgb, 1.0) * f_color.a;",
    "}"].join("\n");
  function vertexLit() {
    var n = 0;
    scenes().forEach(function (sc) { n += litScene(sc.traces); });
    depthOnly();
    return n;
  }
  function litScene(traces) {
    var n = 0;
    for (var uid in traces) {
      var sh = traces[uid].mesh && traces[uid].mesh.triShader;
      if (!sh || sh._antmarchLit || !sh.types || !sh.update) continue;
      var at = sh.types.attributes, attrs = Object.keys(at).map(function (a) {
        return {name: a, type: at[a], location: sh.attributes[a].location};  // the mesh's buffers stay bound
      });
      try {
        sh.update(LIT_VERT, LIT_FRAG, undefined, attrs);
        sh._antmarchLit = true;
        n++;
      } catch (e) {  // a plotly.js whose meshes differ: keep its own shading, say so (lit() tells)
        console.warn("antmarch: a mesh keeps plotly's per-pixel lighting: " + e);
      }
    }
    return n;
  }
  // Two scenes in the same place. Below, the static one (terrain, walls, routes, the dead, the axes),
  // drawn again only when the camera, a toggle or its contents change; above it, on a transparent
  // canvas, the agents and the fire, drawn every frame. So that the ground still hides an agent
  // behind it, the scene above first writes the depth (no colour) of what can: a coarse copy of the
  // terrain that lies nowhere above the real one (each node the lowest of the real nodes around it),
  // and every other mesh that rises above the lowest marker (the walls).
  function layers() {
    // plotly ignores the range of a hidden axis, so no axis is hidden: the two scenes' scales must agree
    var L = FIG.layout, s2 = JSON.parse(JSON.stringify(L.scene));
    ["xaxis", "yaxis", "zaxis"].forEach(function (a) {
      if (L.scene[a].visible === false) blankAxis(L.scene[a]);
      blankAxis(s2[a]);
    });
    s2.bgcolor = "rgba(0,0,0,0)";
    L.scene.domain = s2.domain = {x: [0, 1], y: [0, 1]};  // (plotly would set two scenes side by side)
    L.scene2 = s2;
    [T.followers, T.leaders, T.fire].forEach(function (ti) { if (ti !== null) FIG.data[ti].scene = "scene2"; });
    var n0 = FIG.data.length;
    for (var ti = 0; ti < n0; ti++) {
      var tr = FIG.data[ti];
      if (tr.type !== "mesh3d" || ti === T.fire || (D.terrain && ti === D.terrain.trace)) continue;
      if (Math.max.apply(null, tr.z) > q.z0) occluder(tr.x, tr.y, tr.z, tr.i, tr.j, tr.k);
    }
    if (D.terrain) coarseTerrain(D.terrain, 4);
    extent(n0);
  }
  function extent(n0) {
    // plotly scales a scene to its data's bounding box, so each scene gets one (undrawn) trace
    // spanning the box of both: the same scale, so one camera puts both in the same place
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity], keys = ["x", "y", "z"];
    function span(v, d) {
      for (var i = 0; i < v.length; i++) if (typeof v[i] === "number" && isFinite(v[i])) { lo[d] = Math.min(lo[d], v[i]); hi[d] = Math.max(hi[d], v[i]); }
    }
    for (var ti = 0; ti < FIG.data.length; ti++) {
      var tr = FIG.data[ti];
      if (ti < n0 || tr.type === "mesh3d") keys.forEach(function (k, d) { if (tr[k]) span(tr[k], d); });
    }
    for (var d = 0; d < DIMS; d++) {  // and every position the agents take
      var qlo = 65535, qhi = 0;
      for (var o = d; o < Q.length; o += DIMS) { qlo = Math.min(qlo, Q[o]); qhi = Math.max(qhi, Q[o]); }
      var k0 = keys[d] + "0", kd = "d" + keys[d];
      if (qlo <= qhi) span([q[k0] + qlo * q[kd], q[k0] + qhi * q[kd]], d);
    }
    ["scene", "scene2"].forEach(function (sc) {
      EXTENT.push(FIG.data.length);
      FIG.data.push({type: "scatter3d", mode: "markers", name: "extent", scene: sc, x: [lo[0], hi[0]],
                     y: [lo[1], hi[1]], z: [lo[2], hi[2]], hoverinfo: "skip", marker: {size: 1}});
    });
  }
  function blankAxis(a) {
    a.visible = true;
    ["showgrid", "showline", "zeroline", "showticklabels", "showbackground", "showspikes", "showaxeslabels"].forEach(
      function (k) { a[k] = false; });
    a.ticks = "";
    a.title = {text: ""};
  }
  function occluder(x, y, z, i, j, k) {
    DEPTH.push(FIG.data.length);
    FIG.data.push({type: "mesh3d", name: "occluder", scene: "scene2", x: x, y: y, z: z, i: i, j: j, k: k,
                   color: "rgb(0,0,0)", hoverinfo: "skip", showscale: false});
  }
  function coarseTerrain(t, step) {
    var nx = t.xs.length, ny = t.ys.length, cs = [], rs = [], x = [], y = [], z = [], ii = [], jj = [], kk = [];
    for (var c = 0; c < nx - 1; c += step) cs.push(c);
    cs.push(nx - 1);
    for (var r = 0; r < ny - 1; r += step) rs.push(r);
    rs.push(ny - 1);
    rs.forEach(function (r) {
      cs.forEach(function (c) {
        var lo = Infinity;
        for (var rr = Math.max(0, r - step); rr <= Math.min(ny - 1, r + step); rr++)
          for (var cc = Math.max(0, c - step); cc <= Math.min(nx - 1, c + step); cc++) lo = Math.min(lo, t.z[rr * nx + cc]);
        x.push(t.xs[c]); y.push(t.ys[r]); z.push(lo);
      });
    });
    var m = cs.length;
    for (var a = 0; a < rs.length - 1; a++) for (var b = 0; b < m - 1; b++) {
      var v = a * m + b;
      ii.push(v, v); jj.push(v + 1, v + m + 1); kk.push(v + m + 1, v + m);
    }
    occluder(x, y, z, ii, jj, kk);
  }
  function depthOnly() {
    // the occluders write depth only, and are drawn before the agents
    if (!LAYERS) return;
    var sc = top3d(), gp = sc.glplot, gl = gp.gl, fresh = false;
    gp.axes.enable = false;  // the static scene draws them
    EXTENT.forEach(function (ti) {
      var o = sceneOf(ti).traces[gd._fullData[ti].uid];
      if (o) ["scatterPlot", "linePlot", "textMarkers", "delaunayMesh", "errorBars"].forEach(function (k) {
        if (o[k]) { o[k].draw = function () {}; o[k].drawPick = o[k]._drawPick = null; }
      });
    });
    DEPTH.forEach(function (ti) {
      var o = sc.traces[gd._fullData[ti].uid], m = o && o.mesh;
      if (!m || m._antmarchDepth) return;
      var draw = m.draw;
      m.draw = function (p) {
        gl.colorMask(false, false, false, false);
        draw.call(m, p);
        gl.colorMask(true, true, true, true);
      };
      m.drawPick = m._drawPick = null;
      m._antmarchDepth = fresh = true;
    });
    if (fresh) gp.objects.slice().forEach(function (o) { if (!o._antmarchDepth) { gp.remove(o); gp.add(o); } });
  }
  function setToggle(name, on) {
    var idx = D.toggles[name] || [];
    if (idx.length) Plotly.restyle(gd, {visible: on}, idx).then(vertexLit);
    if (name === "viewsheds" && terrainColours && terrainColours.seen) {
      var full = gd._fullData[D.terrain.trace];
      full.vertexcolor = gd.data[D.terrain.trace].vertexcolor = on ? terrainColours.seen : terrainColours.plain;
      scene3d().traces[full.uid].update(full);
      scene3d().glplot.redraw();
    }
  }
  // Software WebGL (SwiftShader, as in headless browsers without a GPU) pays for antialiasing on
  // every pixel of every frame; there the scene's context is made without it.
  var software = (function () {
    try {
      var g = document.createElement("canvas").getContext("webgl");
      var ext = g && g.getExtension("WEBGL_debug_renderer_info");
      return !!ext && /swiftshader|llvmpipe|software/i.test(String(g.getParameter(ext.UNMASKED_RENDERER_WEBGL)));
    } catch (e) { return false; }
  })();
  window.antmarchReplay.software = software;
  if (software) {
    var getContext = HTMLCanvasElement.prototype.getContext;
    HTMLCanvasElement.prototype.getContext = function (type, attrs) {
      if (/webgl/.test(String(type))) attrs = Object.assign({}, attrs || {}, {antialias: false});
      return getContext.call(this, type, attrs);
    };
  }
  if (D.terrain) terrainMesh(D.terrain);
  (function () {
    var fo = fill(D.followers, 0, 0), le = fill(D.leaders, 0, 0), de = fill(ALL, 0, 2);
    seed(T.followers, {x: fo[0], y: fo[1], z: fo[2]});
    seed(T.leaders, {x: le[0], y: le[1], z: le[2]});
    seed(T.dead, {x: de[0], y: de[1], z: de[2]});
    if (T.waiting !== null) { var wa = fill(ALL, 0, 3); seed(T.waiting, {x: wa[0], y: wa[1], z: wa[2]}); }
    seed(T.routes, {x: [], y: [], z: []});
    if (T.fire !== null) {
      var m = D.fires[0];
      seed(T.fire, {x: m.x, y: m.y, z: m.z, i: m.i, j: m.j, k: m.k});
      fireV = D.fires[0].frame === 0 ? 0 : -2;
    }
  })();
  if (LAYERS) layers();
  layoutHolder();
  Plotly.newPlot(gd, FIG.data, FIG.layout, FIG.config).then(function () {
    vertexLit();
    gd.on("plotly_relayout", relayoutCamera);
    render(0);
    window.antmarchReplay.ready = true;
    requestAnimationFrame(tick);
  });
})();
"""
