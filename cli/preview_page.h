// The page `odoru preview` writes (see cli/preview.h): the template, filled by preview.cc.
// %LANG% the page's language (en, ja); %TITLE% its title (HTML-escaped); %DATA% the JSON data
// (script-safe); %THREE% Debian's three.js scripts, each in its own <script>.
//
// What the page does: it decodes the model and the two VMDs (before / after the style) from the
// data, loads the model twice with three.js's MMDLoader (textures through a URL modifier that
// hands out the inlined ones; a texture not inlined is drawn grey), plays both VMDs with
// MMDAnimationHelper's mixers, IK and grant solvers (physics off: ammo.js is not in Debian), and
// draws both views into one canvas with one camera (OrbitControls): side by side when the canvas
// is wider than tall, one above the other on a phone held upright. Under the views: play/pause,
// the frame slider, the IK switch and a strip with the segment letters, the beats and the Weight
// Effort curve (with a song: its beats, bar lines, waveform envelope and energy under the curve);
// with a song, the audio's clock drives the frame.
//
// Test hook: a URL hash "#test=frames:0,100,500;shot:100" stops the playback, hides the floor
// grid, poses both models at each listed frame and writes, into <pre id="odoru-test">, JSON with
// every bone's world position per frame and view (three.js space: MMD's with z negated), the
// resource URLs the page requested (performance's resource entries), textures asked for that
// were not inlined, script errors, the views' rectangles (CSS pixels), the background colour and
// the time from navigation to the first frame drawn; then it shows frame `shot`.
#pragma once

namespace odoru::cli {

inline constexpr const char* kPreviewPage = R"odoru_page(<!DOCTYPE html>
<html lang="%LANG%"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width,initial-scale=1">
<title>%TITLE%</title>
<style>
html,body{margin:0;height:100%;font-family:sans-serif;background:#f4f5f7;color:#222;font-size:14px}
body{display:flex;flex-direction:column}
header{padding:4px 8px;line-height:1.35}
header b{margin-right:8px}
#stage{position:relative;flex:1 1 auto;min-height:240px}
#view{position:absolute;left:0;top:0;width:100%;height:100%;display:block;touch-action:none}
.label{position:absolute;padding:2px 6px;background:rgba(255,255,255,.8);border-radius:3px;pointer-events:none}
#msg{position:absolute;left:8px;bottom:8px;color:#a00}
#controls{display:flex;flex-wrap:wrap;align-items:center;gap:6px 12px;padding:4px 8px}
#bar{flex:1 1 200px;min-width:120px}
button{font-size:14px;min-width:72px;min-height:32px}
#strip{display:block;width:100%;height:72px;cursor:pointer}
#song{width:100%;height:32px}
details{padding:0 8px 4px}
@media (max-width:600px){body{font-size:12px}header{padding:2px 4px}#strip{height:56px}}
</style></head><body>
<header><b id="title"></b><span id="info"></span></header>
<div id="stage"><canvas id="view"></canvas><div class="label" id="label-before"></div>
<div class="label" id="label-after"></div><div id="msg"></div></div>
<div id="controls"><button id="play"></button><span><span id="frame-word"></span> <span id="frame">0</span> /
<span id="frames">0</span></span><input id="bar" type="range" min="0" max="0" value="0">
<label><input type="checkbox" id="ik" checked> <span id="ik-word"></span></label>
<label><input type="checkbox" id="physics" disabled> <span id="physics-word"></span></label></div>
<canvas id="strip"></canvas>
<details id="missing" hidden><summary id="missing-word"></summary><ul id="missing-list"></ul></details>
<script id="odoru-data" type="application/json">%DATA%</script>
%THREE%
<script>
'use strict';
const D = JSON.parse(document.getElementById('odoru-data').textContent), T = D.text;
const $ = (id) => document.getElementById(id);
const errors = [];
window.addEventListener('error', (e) => { errors.push(String(e.message)); $('msg').textContent = e.message; });
function bytes(b64) {
  const s = atob(b64), a = new Uint8Array(s.length);
  for (let i = 0; i < s.length; ++i) a[i] = s.charCodeAt(i);
  return a;
}
const blob = (b64) => URL.createObjectURL(new Blob([bytes(b64)]));
// Texture names as the model stores them, '\' as '/', ASCII lower case (the key odoru used).
const norm = (p) => p.replace(/\\/g, '/').replace(/[A-Z]/g, (c) => c.toLowerCase());

// ---- the words and the facts the page shows
$('title').textContent = T.title;
document.title = T.title + ': ' + D.input;
const tempo = D.bpm > 0 ? D.bpm.toFixed(1) + ' BPM' + (D.bpm_given ? '' : ' (' + D.bpm_source + ')') : T.tempo_none;
$('info').textContent = T.input + ' ' + D.input + ' | ' + T.model + ' ' + D.model_name + ' | ' + T.style + ' ' +
  D.style + ' (' + D.strength + ') | ' + T.tempo + ' ' + tempo + ' | ' + T.frames + ' ' + D.frames +
  (D.song ? ' | ' + T.song + ' ' + decodeURIComponent(D.song) : '');
$('label-before').textContent = T.before;
$('label-after').textContent = T.after + ' ' + D.style;
$('frame-word').textContent = T.frame;
$('ik-word').textContent = T.ik;
$('physics-word').textContent = T.physics;
$('missing-word').textContent = T.missing;
$('msg').textContent = T.loading;
let audio = null;
if (D.song) {
  audio = document.createElement('audio');
  audio.id = 'song'; audio.controls = true; audio.preload = 'auto'; audio.src = D.song;
  document.body.insertBefore(audio, $('missing'));
}

// ---- the model's files, from the data: model, VMDs, textures (missing ones grey)
const files = { ['odoru/model.' + D.model_ext]: blob(D.model), 'odoru/before.vmd': blob(D.before),
                'odoru/after.vmd': blob(D.after) };
const notInlined = [];
const manager = new THREE.LoadingManager();
manager.setURLModifier((url) => {
  if (files[url]) return files[url];
  if (url.startsWith('odoru/')) {
    const key = norm(url.slice(6));
    if (D.textures[key]) return D.textures[key];
    if (!notInlined.includes(key)) notInlined.push(key);
    return key.endsWith('.tga') ? D.grey_tga : D.grey_png;
  }
  return url;
});
if (D.missing.length) {
  $('missing').hidden = false;
  for (const m of D.missing) { const li = document.createElement('li'); li.textContent = m; $('missing-list').appendChild(li); }
}

// ---- two scenes, one camera
const canvas = $('view');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setScissorTest(true);
const BG = 0xe8ecf2;
function makeView() {
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(BG);
  scene.add(new THREE.AmbientLight(0x777777));
  const sun = new THREE.DirectionalLight(0x887766);
  sun.position.set(-1, 1.2, 1).normalize();
  scene.add(sun);
  const grid = new THREE.GridHelper(40, 20, 0xa8b0bc, 0xc6ccd6);  // MMD units: 2 units = 16 cm a cell
  scene.add(grid);
  return { scene, grid, mesh: null };
}
const views = [makeView(), makeView()];
const camera = new THREE.PerspectiveCamera(35, 1, 0.5, 2000);
camera.position.set(0, 12, 55);
const controls = new THREE.OrbitControls(camera, canvas);
controls.target.set(0, 10, 0);
controls.update();
let layoutSide = true;
function layout() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  layoutSide = w >= h;
  const vw = layoutSide ? w / 2 : w, vh = layoutSide ? h : h / 2;
  return views.map((v, i) => ({ x: layoutSide ? i * vw : 0, y: layoutSide ? 0 : i * vh, w: vw, h: vh }));
}
function render() {
  const rects = layout();
  renderer.setSize(canvas.clientWidth, canvas.clientHeight, false);
  camera.aspect = rects[0].w / rects[0].h;
  camera.updateProjectionMatrix();
  const H = canvas.clientHeight;
  views.forEach((v, i) => {
    const r = rects[i], yGl = H - r.y - r.h;  // WebGL counts rows from the bottom
    renderer.setViewport(r.x, yGl, r.w, r.h);
    renderer.setScissor(r.x, yGl, r.w, r.h);
    renderer.render(v.scene, camera);
  });
  $('label-before').style.left = (rects[0].x + 6) + 'px'; $('label-before').style.top = (rects[0].y + 6) + 'px';
  $('label-after').style.left = (rects[1].x + 6) + 'px'; $('label-after').style.top = (rects[1].y + 6) + 'px';
  if (firstFrameMs === null && views[0].mesh) firstFrameMs = performance.now();
}
let firstFrameMs = null;

// ---- the strip: segments and their letters, beats, the Weight Effort curve, the cursor
const strip = $('strip');
function drawStrip(frame) {
  const w = strip.clientWidth, h = strip.clientHeight, g = strip.getContext('2d');
  strip.width = w; strip.height = h;
  const N = Math.max(1, D.frames - 1), X = (f) => f / N * w;
  g.fillStyle = '#fff'; g.fillRect(0, 0, w, h);
  const colour = { A: '#f3c6c6', B: '#c6e8c9', C: '#c9d7f3' };
  g.font = '11px sans-serif'; g.textBaseline = 'top';
  D.segments.forEach((s, k) => {
    const L = D.letters[k] || '?';
    g.fillStyle = colour[L] || '#ddd'; g.fillRect(X(s[0]), 0, Math.max(1, X(s[1]) - X(s[0])), 14);
    g.fillStyle = '#333'; g.fillText(L, X(s[0]) + 2, 1);
  });
  g.strokeStyle = '#999'; g.beginPath();
  for (const b of D.beats) { g.moveTo(X(b) + 0.5, 15); g.lineTo(X(b) + 0.5, 21); }
  g.stroke();
  const top = 23, hh = h - top - 2;
  // The song under the W curve (issue 12): its waveform envelope (grey, +-peak about the
  // middle), its energy (orange, 0 dBFS at the top, -60 at the bottom) and the bars (green).
  if (D.song_wave) {
    const mid = top + hh / 2;
    g.fillStyle = '#e4e4e4'; g.beginPath(); g.moveTo(0, mid);
    D.song_wave.peak.forEach((v, f) => g.lineTo(X(f), mid - v * hh / 2));
    for (let f = D.song_wave.peak.length - 1; f >= 0; --f) g.lineTo(X(f), mid + D.song_wave.peak[f] * hh / 2);
    g.closePath(); g.fill();
    g.strokeStyle = '#d07000'; g.beginPath();
    D.song_wave.energy_db.forEach((v, f) => {
      const y = top + hh * Math.min(1, Math.max(0, -v / 60));
      if (f) g.lineTo(X(f), y); else g.moveTo(X(f), y);
    });
    g.stroke();
    g.fillStyle = '#a05000'; g.fillText(T.song_wave, w - g.measureText(T.song_wave).width - 4, top);
  }
  g.strokeStyle = '#2a2'; g.beginPath();
  for (const b of D.bars || []) { g.moveTo(X(b) + 0.5, 14); g.lineTo(X(b) + 0.5, h); }
  g.stroke();
  let max = 1e-9;
  for (const v of D.effort) max = Math.max(max, v);
  g.strokeStyle = '#1f5fbf'; g.beginPath();
  D.effort.forEach((v, f) => { const y = top + hh - v / max * hh; if (f) g.lineTo(X(f), y); else g.moveTo(X(f), y); });
  g.stroke();
  g.fillStyle = '#555'; g.fillText(T.effort + ' (max ' + max.toFixed(2) + ')', 4, top);
  g.strokeStyle = '#d22'; g.beginPath(); g.moveTo(X(frame) + 0.5, 0); g.lineTo(X(frame) + 0.5, h); g.stroke();
}
strip.title = T.segments;

// ---- playback
const loader = new THREE.MMDLoader(manager);
const helper = new THREE.MMDAnimationHelper({ afterglow: 0 });
let duration = 0, time = 0, playing = true, lastTick = null;
const ik = $('ik');
// The pose at `t` seconds: MMDAnimationHelper's own step (restore the keyed pose, let the
// mixer set the keys of time t, keep them, then IK and grant) with the mixer put at t.
function pose(mesh, t) {
  const o = helper.objects.get(mesh);
  helper._restoreBones(mesh);
  o.mixer.setTime(Math.min(t, duration - 1e-6));
  helper._saveBones(mesh);
  mesh.updateMatrixWorld(true);
  if (ik.checked && o.ikSolver) o.ikSolver.update();
  if (o.grantSolver) o.grantSolver.update();
  mesh.updateMatrixWorld(true);
}
function show(t) {
  time = Math.max(0, Math.min(t, duration));
  for (const v of views) pose(v.mesh, time);
  const frame = Math.round(time * 30);
  $('frame').textContent = frame; $('bar').value = frame;
  drawStrip(frame);
  render();
}
function setPlaying(p) {
  playing = p; $('play').textContent = p ? T.pause : T.play; lastTick = null;
  if (audio) { if (p) { audio.currentTime = time; audio.play().catch(() => {}); } else audio.pause(); }
}
function tick(now) {
  if (playing && views[0].mesh) {
    if (audio && !audio.paused) show(audio.currentTime);
    else { if (lastTick !== null) show((time + (now - lastTick) / 1000) % Math.max(duration, 1e-3)); lastTick = now; }
  } else render();
  requestAnimationFrame(tick);
}
$('play').onclick = () => setPlaying(!playing);
$('bar').oninput = () => { show(+$('bar').value / 30); if (audio) audio.currentTime = time; };
strip.onclick = (e) => { show(e.offsetX / strip.clientWidth * (D.frames - 1) / 30); if (audio) audio.currentTime = time; };
ik.onchange = () => show(time);
controls.addEventListener('change', render);
window.addEventListener('resize', () => show(time));

const loadModel = () => new Promise((ok, bad) => loader.load('odoru/model.' + D.model_ext, ok, undefined, bad));
const loadVmd = (name, mesh) => new Promise((ok, bad) => loader.loadAnimation('odoru/' + name, mesh, ok, undefined, bad));
function frameCamera(mesh) {
  const box = new THREE.Box3().setFromObject(mesh), size = box.getSize(new THREE.Vector3());
  const c = box.getCenter(new THREE.Vector3()), height = Math.max(size.y, 1);
  controls.target.copy(c);
  camera.position.set(c.x, c.y + 0.1 * height, c.z + 0.7 * height / Math.tan(camera.fov * Math.PI / 360));
  controls.update();
}
function testHook(spec) {
  const want = {};
  for (const part of spec.split(';')) { const [k, v] = part.split(':'); want[k] = v; }
  setPlaying(false);
  for (const v of views) v.grid.visible = false;
  const out = { bones: views[0].mesh.skeleton.bones.map((b) => b.name), frames: {} };
  for (const f of (want.frames || '').split(',').filter((s) => s !== '')) {
    show(+f / 30);
    out.frames[f] = views.map((v) => v.mesh.skeleton.bones.map((b) => {
      const p = b.getWorldPosition(new THREE.Vector3());
      return [p.x, p.y, p.z];
    }));
  }
  show((+want.shot || 0) / 30);
  const r = canvas.getBoundingClientRect();
  out.views = layout().map((v) => [r.left + v.x, r.top + v.y, v.w, v.h]);
  out.background = BG;
  out.resources = performance.getEntriesByType('resource').map((e) => e.name);
  out.not_inlined = notInlined;
  out.errors = errors;
  out.first_frame_ms = firstFrameMs;
  out.duration_frames = duration * 30;
  const pre = document.createElement('pre');
  pre.id = 'odoru-test'; pre.hidden = true; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
}
(async () => {
  const meshes = [await loadModel(), await loadModel()];
  const clips = [await loadVmd('before.vmd', meshes[0]), await loadVmd('after.vmd', meshes[1])];
  meshes.forEach((m, i) => { views[i].mesh = m; views[i].scene.add(m); helper.add(m, { animation: clips[i], physics: false }); });
  duration = Math.max(clips[0].duration, clips[1].duration, 1 / 30);
  $('frames').textContent = Math.round(duration * 30); $('bar').max = Math.round(duration * 30);
  $('msg').textContent = '';
  frameCamera(meshes[0]);
  setPlaying(!audio);
  show(0);
  const m = location.hash.match(/test=([^&]*)/);
  if (m) testHook(decodeURIComponent(m[1]));  // and no playback: the test's screenshot shows frame `shot`
  else requestAnimationFrame(tick);
})().catch((e) => {
  errors.push(String(e && e.message || e));
  $('msg').textContent = String(e && e.message || e);
  const pre = document.createElement('pre');  // the test hook's report, with the error
  pre.id = 'odoru-test'; pre.hidden = true; pre.textContent = JSON.stringify({ errors });
  if (/test=/.test(location.hash)) document.body.appendChild(pre);
});
</script></body></html>
)odoru_page";

}  // namespace odoru::cli
