#include "cli/preview.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <span>
#include <string>

#include "cli/common.h"
#include "cli/convert.h"
#include "expressive/style.h"
#include "formats/file_io.h"

namespace odoru::cli {
namespace f = odoru::formats;
namespace rt = odoru::retarget;
namespace ex = odoru::expressive;
namespace fs = std::filesystem;

namespace {

// World joint positions of every frame, centimetres rounded to 0.1 (plenty for a stick figure,
// and a tenth the size of full doubles), flattened frame-major: x, y, z per joint.
nlohmann::json positions_cm(const rt::Skeleton& s, const rt::Motion& m) {
  nlohmann::json out = nlohmann::json::array();
  rt::WorldFrame w;
  for (std::size_t f = 0; f < m.frames; ++f) {
    rt::forward_kinematics(s, m, f, w);
    for (const rt::Vec3& p : w.position)
      for (int k = 0; k < 3; ++k) out.push_back(std::round(p[k] * 1000.0) / 10.0);
  }
  return out;
}

// The page: two canvases (before, after), front view on the left half of each and side view on
// the right, play / pause, a frame slider and the segment letters under it.
constexpr const char* kPage = R"odoru_html(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>odoru preview: %TITLE%</title>
<style>
body{font-family:sans-serif;margin:16px;background:#fafafa;color:#222}
.row{display:flex;gap:16px}.panel{background:#fff;border:1px solid #ccc;padding:8px}
canvas{display:block}#bar{margin-top:8px;width:100%}#letters{font-size:11px;white-space:nowrap;overflow:hidden;position:relative;height:14px}
</style></head><body>
<h2>odoru preview: %TITLE%</h2>
<p id="info"></p>
<div class="row"><div class="panel"><b>before</b><canvas id="a" width="520" height="420"></canvas></div>
<div class="panel"><b>after: style <span id="style"></span></b><canvas id="b" width="520" height="420"></canvas></div></div>
<div><button id="play">pause</button> frame <span id="fr">0</span>
<input id="bar" type="range" min="0" value="0"><div id="letters"></div></div>
<script id="data" type="application/json">%DATA%</script>
<script>
const D = JSON.parse(document.getElementById('data').textContent);
const J = D.parents.length, N = D.frames;
document.getElementById('style').textContent = D.style;
document.getElementById('info').textContent = N + ' frames at ' + D.fps + ' fps; ' + D.segments.length +
  ' segments (' + D.letters + '); front view left, side view right; centimetres.';
const bar = document.getElementById('bar'); bar.max = N - 1;
let lo = [1e9, 1e9, 1e9], hi = [-1e9, -1e9, -1e9];
for (const P of [D.before, D.after]) for (let i = 0; i < P.length; i += 3)
  for (let k = 0; k < 3; ++k) { lo[k] = Math.min(lo[k], P[i + k]); hi[k] = Math.max(hi[k], P[i + k]); }
const span = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) * 1.1;
function draw(id, P, f) {
  const c = document.getElementById(id), g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  const s = (c.height - 20) / span, half = c.width / 2;
  g.strokeStyle = '#bbb'; g.beginPath(); g.moveTo(0, c.height - 10 - (0 - lo[1]) * s); g.lineTo(c.width, c.height - 10 - (0 - lo[1]) * s); g.stroke();
  for (const [view, ox, axis] of [['front', 0, 0], ['side', half, 2]]) {
    const X = (j) => ox + half / 2 + (P[(f * J + j) * 3 + axis] - (lo[axis] + hi[axis]) / 2) * s * (axis == 2 ? -1 : 1);
    const Y = (j) => c.height - 10 - (P[(f * J + j) * 3 + 1] - lo[1]) * s;
    g.strokeStyle = '#1f5fbf'; g.lineWidth = 3; g.beginPath();
    for (let j = 0; j < J; ++j) { const p = D.parents[j]; if (p < 0) continue; g.moveTo(X(p), Y(p)); g.lineTo(X(j), Y(j)); }
    g.stroke(); g.fillStyle = '#666'; g.fillText(view, ox + 6, 14);
  }
}
const letters = document.getElementById('letters');
for (let k = 0; k < D.segments.length; ++k) {
  const e = document.createElement('span'); e.textContent = D.letters[k];
  e.style.position = 'absolute'; e.style.left = (100 * (D.segments[k][0] + D.segments[k][1]) / 2 / Math.max(1, N - 1)) + '%';
  e.style.color = D.letters[k] == 'A' ? '#c33' : '#393'; letters.appendChild(e);
}
let f = 0, playing = true, last = 0;
function show() { draw('a', D.before, f); draw('b', D.after, f); bar.value = f; document.getElementById('fr').textContent = f; }
bar.oninput = () => { f = +bar.value; show(); };
document.getElementById('play').onclick = () => { playing = !playing; document.getElementById('play').textContent = playing ? 'pause' : 'play'; };
function tick(t) { if (playing && t - last >= 1000 / D.fps) { last = t; f = (f + 1) % N; show(); } requestAnimationFrame(tick); }
show(); requestAnimationFrame(tick);
</script></body></html>
)odoru_html";

// JSON inside a <script> element must not contain "</": every '/' after '<' is escaped.
std::string script_safe(std::string s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '/' && i > 0 && s[i - 1] == '<') out += "\\/";
    else out += s[i];
  }
  return out;
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else if (c == '"') out += "&quot;";
    else out += c;
  }
  return out;
}

}  // namespace

int preview_file(const fs::path& in, const fs::path& out, const AnalyzeOptions& o) {
  std::error_code ec;
  if (fs::exists(out, ec) && fs::equivalent(in, out, ec))
    return fail(out, {"the output is the input; odoru never overwrites an input", "write", 0, 0});
  auto style = load_style(o.style);
  if (!style.ok()) return fail(in, style.error());
  auto model = load_model_or_default(o.model);
  if (!model.ok()) return fail(o.model, model.error());
  auto take = load_take(in, model.value(), "preview");
  if (!take.ok()) return fail(in, take.error());
  const Take& t = take.value();
  ex::StyleOptions so = style_options(o.strength, o.part, o.bpm, o.beat_offset);
  so.euler_orders = t.orders;
  ex::StyleReport r;
  const rt::Motion after = ex::apply_style(t.skeleton, t.motion, style.value(), so, &r);

  nlohmann::json parents = nlohmann::json::array();
  for (const rt::Joint& j : t.skeleton.joints) parents.push_back(j.parent);
  nlohmann::json segs = nlohmann::json::array();
  for (const auto& s : r.segments) segs.push_back({s.first, s.last});
  const nlohmann::json data = {{"fps", t.motion.fps},       {"frames", t.motion.frames},
                               {"style", style.value().name}, {"parents", parents},
                               {"segments", segs},          {"letters", r.letters},
                               {"before", positions_cm(t.skeleton, t.motion)},
                               {"after", positions_cm(t.skeleton, after)}};
  std::string page = kPage;
  const std::string title = html_escape(f::path_utf8(in.filename()));
  for (std::size_t p; (p = page.find("%TITLE%")) != std::string::npos;) page.replace(p, 7, title);
  page.replace(page.find("%DATA%"), 6, script_safe(data.dump()));
  auto done = f::write_file_atomic(out, std::span(reinterpret_cast<const std::uint8_t*>(page.data()), page.size()),
                                   o.force ? f::Overwrite::kAllow : f::Overwrite::kRefuse);
  if (!done.ok()) return fail(out, done.error());
  fmt::print("{}: {} frames, before and after style {} side by side ({} segments {})\n", f::path_utf8(out),
             t.motion.frames, style.value().name, r.segments.size(), r.letters);
  return 0;
}

}  // namespace odoru::cli
