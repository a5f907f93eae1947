// The rollout viewer: one self-contained HTML file (three.js inlined, the recordings as JSON) that
// replays recorded rollouts offline. Written by fabrics-eval --record DIR and fabrics-view.
//
// Page controls: problem selection, play/pause, time slider, speed; drag to orbit, wheel to zoom.
// URL parameters: ?problem=K (0-based), t=SECONDS (start there), paused=1, probe=1 (the browser
// test: renders the first and the last frame, measures the canvas and writes the figures as JSON
// into <pre id="probe">, then sets the title to "probe-done").
#pragma once

#include <fabrics/core/types.hpp>
#include <fabrics/io.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/stat.h>

namespace viewer {

/// Where CMake found three.js (tools/node_modules, installed by tools/install_deps.sh with npm).
#ifndef FABRICS_THREE_JS
#define FABRICS_THREE_JS ""
#endif

/// three.min.js: \p override if given, else the FABRICS_THREE_JS environment variable, else the
/// path CMake found. \throws fabrics::Error saying how to install it.
inline std::string load_three(const std::string& override_path = "") {
  std::string path = override_path;
  if (path.empty() && std::getenv("FABRICS_THREE_JS")) path = std::getenv("FABRICS_THREE_JS");
  if (path.empty()) path = FABRICS_THREE_JS;
  if (path.empty() || !std::ifstream(path, std::ios::binary))
    throw fabrics::Error("three.js not found" + (path.empty() ? std::string() : " at '" + path + "'") +
                         ": run `npm ci --prefix tools` (tools/install_deps.sh does) or pass --three FILE (three.min.js of three 0.149)");
  return fabrics::read_file(path, "three.js");
}

/// The page: \p three (three.min.js source) and \p data (JSON {"title", "robot", "rollouts": [...]},
/// see fabrics/sim/recording.hpp) inlined.
inline std::string html(const std::string& three, const std::string& data) {
  std::string json = data;
  // "</" inside a script element would end it.
  for (std::size_t at = 0; (at = json.find("</", at)) != std::string::npos; at += 3) json.replace(at, 2, "<\\/");
  static const char* head = R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>fabrics rollout viewer</title>
<style>
 body { margin: 0; font: 13px sans-serif; background: #20242c; color: #e8e8e8; display: flex; height: 100vh; }
 #view { flex: 1; position: relative; }
 #side { width: 270px; padding: 10px; overflow-y: auto; background: #2b303a; }
 #side h1 { font-size: 15px; margin: 0 0 8px 0; }
 select, button, input { width: 100%; margin: 3px 0; }
 table { border-collapse: collapse; width: 100%; margin-top: 8px; }
 td { padding: 2px 4px; border-bottom: 1px solid #3c424f; }
 td.v { text-align: right; font-variant-numeric: tabular-nums; }
 .ok { color: #7fd47f; } .bad { color: #ff7f7f; }
 #legend { margin-top: 10px; color: #b8bcc6; line-height: 1.5; }
 #probe { display: none; }
</style></head><body>
<div id="view"></div>
<div id="side">
 <h1 id="title">fabrics rollouts</h1>
 <label>problem <select id="problem"></select></label>
 <button id="play">pause</button>
 <label>time <span id="time">0.00 s</span><input id="slider" type="range" min="0" max="0" value="0" step="1"></label>
 <label>speed <select id="speed"><option>0.25</option><option>0.5</option><option selected>1</option><option>2</option><option>4</option></select></label>
 <table id="metrics"></table>
 <div id="legend">orange: collision spheres of the robot<br>grey: obstacles (moving ones blue)<br>axes and green ball: goal frame<br>cyan: end-effector path<br>drag: orbit &middot; wheel: zoom</div>
</div>
<pre id="probe"></pre>
<script>
)HTML";
  static const char* tail = R"HTML(
</script>
<script>
(function () {
  const data = JSON.parse(document.getElementById('data').textContent);
  const params = new URLSearchParams(location.search);
  const probe = params.get('probe') === '1';
  const bg = 0x20242c;
  const view = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({ antialias: !probe, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setClearColor(bg);
  view.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 50);
  camera.up.set(0, 0, 1);
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const sun = new THREE.DirectionalLight(0xffffff, 0.75);
  sun.position.set(2, -1.5, 3);
  scene.add(sun);
  const grid = new THREE.GridHelper(2, 20, 0x555b66, 0x3a3f4a);
  grid.rotation.x = Math.PI / 2;
  scene.add(grid);
  document.getElementById('title').textContent = data.title || 'fabrics rollouts';

  // Robot: one group per link (base = -1), spheres at their link-frame centres.
  const robotMat = new THREE.MeshLambertMaterial({ color: 0xff8c1a });
  const links = [];
  const base = new THREE.Group();
  scene.add(base);
  for (let i = 0; i < data.robot.dof; ++i) { const g = new THREE.Group(); scene.add(g); links.push(g); }
  for (const s of data.robot.spheres) {
    const m = new THREE.Mesh(new THREE.SphereGeometry(s.r, 20, 14), robotMat);
    m.position.set(s.c[0], s.c[1], s.c[2]);
    (s.link < 0 ? base : links[s.link]).add(m);
  }
  const world = new THREE.Group();
  scene.add(world);
  let rollout = null, obstacles = [], path = null, frame = 0, time = 0, playing = !probe && params.get('paused') !== '1';

  function pose(obj, a, k) {
    obj.position.set(a[k], a[k + 1], a[k + 2]);
    obj.quaternion.set(a[k + 3], a[k + 4], a[k + 5], a[k + 6]);
  }
  function shape(o) {
    let g;
    if (o.type === 'box') g = new THREE.BoxGeometry(o.size[0], o.size[1], o.size[2]);
    else if (o.type === 'sphere') g = new THREE.SphereGeometry(o.radius, 24, 16);
    else if (o.type === 'cylinder') { g = new THREE.CylinderGeometry(o.radius, o.radius, o.length, 24); g.rotateX(Math.PI / 2); }
    else { g = new THREE.CapsuleGeometry(o.radius, o.length, 6, 16); g.rotateX(Math.PI / 2); }
    const m = new THREE.MeshLambertMaterial({ color: o.moving ? 0x4f7fd6 : 0x9aa0aa, transparent: true, opacity: 0.45, depthWrite: false });
    return new THREE.Mesh(g, m);
  }
  const units = { time_to_goal: ['s', 1], time_to_keypoint: ['s', 1], duration: ['s', 1], path_length: ['m', 1],
                  peak_jerk: ['rad/s\u00b3', 1], reaction_time: ['\u00b5s', 1e6], final_position_error: ['m', 1],
                  final_angle_error: ['rad', 1], final_keypoint_error: ['m', 1], goal_clearance: ['m', 1] };
  function fmt(key, v) {
    if (v === null || v === undefined) return '\u2014';
    if (typeof v === 'boolean') return v ? 'yes' : 'no';
    if (typeof v === 'number') {
      const u = units[key] || ['', 1], x = v * u[1];
      return (Math.abs(x) >= 100 ? x.toFixed(0) : x.toPrecision(3)) + (u[0] ? ' ' + u[0] : '');
    }
    return String(v);
  }
  function select(k) {
    rollout = data.rollouts[k];
    while (world.children.length) world.remove(world.children[0]);
    obstacles = rollout.obstacles.map(o => { const m = shape(o); world.add(m); return m; });
    const axes = new THREE.AxesHelper(0.15);
    pose(axes, rollout.goal, 0);
    axes.add(new THREE.Mesh(new THREE.SphereGeometry(0.025, 16, 12), new THREE.MeshBasicMaterial({ color: 0x5fd35f, transparent: true, opacity: 0.6 })));
    world.add(axes);
    const pts = [];
    for (let f = 0; f < rollout.frames; ++f) pts.push(new THREE.Vector3(rollout.ee[3 * f], rollout.ee[3 * f + 1], rollout.ee[3 * f + 2]));
    path = new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), new THREE.LineBasicMaterial({ color: 0x3fd0e0 }));
    world.add(path);
    const slider = document.getElementById('slider');
    slider.max = rollout.frames - 1;
    const table = document.getElementById('metrics');
    table.innerHTML = '';
    for (const [key, v] of Object.entries(rollout.metrics)) {
      const tr = table.insertRow();
      tr.insertCell().textContent = key.replace(/_/g, ' ');
      const c = tr.insertCell();
      c.className = 'v' + (typeof v === 'boolean' ? ((key.startsWith('success') ? v : !v) ? ' ok' : ' bad') : '');
      c.textContent = fmt(key, v);
    }
    seek(0);
  }
  function seek(t) {
    const last = rollout.time[rollout.frames - 1];
    time = Math.max(0, Math.min(t, last));
    frame = 0;
    while (frame + 1 < rollout.frames && rollout.time[frame + 1] <= time + 1e-9) ++frame;
    for (let i = 0; i < links.length; ++i) pose(links[i], rollout.link_poses, 7 * (frame * rollout.links + i));
    for (let i = 0; i < obstacles.length; ++i) pose(obstacles[i], rollout.obstacle_poses, 7 * (frame * obstacles.length + i));
    path.geometry.setDrawRange(0, frame + 1);
    document.getElementById('slider').value = frame;
    document.getElementById('time').textContent = rollout.time[frame].toFixed(2) + ' / ' + last.toFixed(2) + ' s';
  }

  // Orbit camera around a target: drag rotates, wheel zooms.
  const target = new THREE.Vector3(0.25, 0, 0.35);
  let az = -0.6, el = 0.5, dist = 3.0, drag = null;
  function place() {
    camera.position.set(target.x + dist * Math.cos(el) * Math.cos(az), target.y + dist * Math.cos(el) * Math.sin(az), target.z + dist * Math.sin(el));
    camera.lookAt(target);
  }
  renderer.domElement.addEventListener('pointerdown', e => { drag = [e.clientX, e.clientY]; });
  addEventListener('pointerup', () => { drag = null; });
  addEventListener('pointermove', e => {
    if (!drag) return;
    az -= 0.01 * (e.clientX - drag[0]);
    el = Math.max(-1.4, Math.min(1.4, el + 0.01 * (e.clientY - drag[1])));
    drag = [e.clientX, e.clientY];
  });
  renderer.domElement.addEventListener('wheel', e => { dist = Math.max(0.3, Math.min(10, dist * Math.exp(0.001 * e.deltaY))); e.preventDefault(); }, { passive: false });
  function resize() {
    const w = view.clientWidth || 800, h = view.clientHeight || 600;
    renderer.setSize(w, h);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  addEventListener('resize', resize);

  const problem = document.getElementById('problem');
  data.rollouts.forEach((r, k) => { const o = document.createElement('option'); o.value = k; o.textContent = r.name; problem.appendChild(o); });
  problem.addEventListener('change', () => select(+problem.value));
  const play = document.getElementById('play');
  function label() { play.textContent = playing ? 'pause' : 'play'; }
  play.addEventListener('click', () => {
    if (!playing && frame + 1 >= rollout.frames) seek(0);
    playing = !playing;
    label();
  });
  document.getElementById('slider').addEventListener('input', e => { playing = false; label(); seek(rollout.time[+e.target.value]); });

  const k0 = Math.max(0, Math.min(data.rollouts.length - 1, parseInt(params.get('problem') || '0', 10) || 0));
  problem.value = k0;
  resize();
  select(k0);
  if (params.has('t')) seek(parseFloat(params.get('t')));
  label();
  place();

  if (probe) {  // the browser test: the first and the last frame, measured on the canvas
    const gl = renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    function measure() {
      place();
      renderer.render(scene, camera);
      const px = new Uint8Array(4 * w * h);
      gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
      const br = (bg >> 16) & 255, bgc = (bg >> 8) & 255, bb = bg & 255;
      let drawn = 0, robot = 0, sx = 0, sy = 0;
      const mask = new Uint8Array(w * h);
      for (let i = 0; i < w * h; ++i) {
        const r = px[4 * i], g = px[4 * i + 1], b = px[4 * i + 2];
        if (Math.abs(r - br) + Math.abs(g - bgc) + Math.abs(b - bb) > 30) ++drawn;
        if (r > 120 && g > 40 && g < r - 25 && b < g - 20) { ++robot; mask[i] = 1; sx += i % w; sy += Math.floor(i / w); }
      }
      return { drawn: drawn / (w * h), robot: robot / (w * h), cx: robot ? sx / robot : -1, cy: robot ? sy / robot : -1, mask: mask };
    }
    seek(0);
    const a = measure();
    seek(rollout.time[rollout.frames - 1]);
    const b = measure();
    let changed = 0;
    for (let i = 0; i < w * h; ++i) changed += a.mask[i] !== b.mask[i] ? 1 : 0;
    document.getElementById('probe').textContent = JSON.stringify({
      width: w, height: h, frames: rollout.frames, first: { drawn: a.drawn, robot: a.robot, cx: a.cx, cy: a.cy },
      last: { drawn: b.drawn, robot: b.robot, cx: b.cx, cy: b.cy }, robot_pixels_changed: changed / (w * h) });
    document.title = 'probe-done';
    return;
  }
  let before = performance.now();
  function loop(now) {
    const dt = (now - before) / 1000;
    before = now;
    if (playing) {
      const last = rollout.time[rollout.frames - 1];
      seek(time + dt * parseFloat(document.getElementById('speed').value));
      if (time >= last) { playing = false; label(); }
    }
    place();
    renderer.render(scene, camera);
    requestAnimationFrame(loop);
  }
  requestAnimationFrame(loop);
})();
</script>
</body></html>
)HTML";
  return std::string(head) + three + "\n</script>\n<script id=\"data\" type=\"application/json\">" + json + tail;
}

}  // namespace viewer
