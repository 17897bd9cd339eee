// mocapctl view: the page. Draws the frames `mocapctl view` sends over /stream on a 2D canvas.
//
// Messages (mocapctl/view/server.py): a JSON header (names, side of each point, bones, palette,
// mode "file" or "live"; the figure's size, dot and bone radii and the links between markers, as
// render draws them), then binary blocks: four float64 (first index, frame count, time in s,
// wall clock in Unix s, 0 when unknown) and float32 positions (frames x points x 3, NaN: not seen),
// Y up; for live input a JSON "figure" message (size, radii, links) after its first second,
// and a JSON "end" message when the input ends.
// #status always reads "frame N ..." with N the index of the frame on screen.

const canvas = document.getElementById("view");
const g = canvas.getContext("2d");
const statusEl = document.getElementById("status");
const liveEl = document.getElementById("live");
const nameEl = document.getElementById("name");
const slider = document.getElementById("slider");
const playButton = document.getElementById("play");

const BACKGROUND = "#e8ebf0", GRID = "#bfc2c8", GRID_AXIS = "#a6a9b0";
const FOV = 40 * Math.PI / 180;

let header = null;          // the header message
let frames = null;          // file: Float32Array of every frame; live: the latest frame's positions
let loaded = 0;             // file: frames received so far
let playing = true;
let shown = -1;             // the index of the frame on screen
let fileClock = { start: performance.now(), from: 0 };   // playback: frame `from` at time `start`
const live = { index: -1, time: 0, wall: 0, positions: null, drawn: -1, dropped: 0, latency: [],
               drawTimes: [], ended: null };
const cam = { yaw: 0.6, pitch: 0.25, dist: 5, target: [0, 1, 0], framed: false, scale: 1, ground: 0, extent: 1 };

// ---------------------------------------------------------------------------- the stream

function connect() {
  const ws = new WebSocket(`ws://${location.host}/stream`);
  ws.binaryType = "arraybuffer";
  ws.onmessage = (e) => (typeof e.data === "string" ? onJson(JSON.parse(e.data)) : onBlock(e.data));
  ws.onclose = () => { nameEl.textContent = (header ? header.name + " · " : "") + "disconnected from mocapctl view"; };
}

function onJson(msg) {
  if (msg.type === "header") {
    header = msg;
    nameEl.textContent = `${msg.name} · ${msg.count} ${msg.markers ? "markers" : "joints"}` +
                         (msg.units ? ` · ${msg.units}` : "");
    if (msg.mode === "file") {
      frames = new Float32Array(msg.frame_count * msg.count * 3);
      slider.max = String(Math.max(0, msg.frame_count - 1));
      slider.hidden = false;
      fileClock = { start: performance.now(), from: 0 };   // plays from frame 0 as it arrives
    } else {
      liveEl.hidden = false;
    }
  } else if (msg.type === "figure") {
    Object.assign(header, msg, { type: "header" });
    if (header.scale) cam.scale = header.scale;
  } else if (msg.type === "end") {
    live.ended = msg.error ? `input failed: ${msg.error}` : `input ended (${msg.reason}, ${msg.frames} frames)`;
  }
}

function onBlock(buffer) {
  const [first, n, time, wall] = new Float64Array(buffer, 0, 4);
  const values = new Float32Array(buffer, 32);
  if (header.mode === "file") {
    frames.set(values, first * header.count * 3);
    loaded = Math.max(loaded, first + n);
    if (!cam.framed || loaded === header.frame_count) frame(frames.subarray(0, loaded * header.count * 3));
  } else {
    Object.assign(live, { index: first, time, wall, positions: values });
    if (!cam.framed) frame(values);
  }
}

// ---------------------------------------------------------------------------- the camera

// aim at the points' bounding box (all of a file's frames, a live stream's first frame)
function frame(points) {
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < points.length; i += 3) {
    if (Number.isNaN(points[i])) continue;
    for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], points[i + k]); hi[k] = Math.max(hi[k], points[i + k]); }
  }
  if (!(lo[0] <= hi[0])) return;
  const size = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
  cam.target = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  cam.dist = size / 2 / Math.tan(FOV / 2) * 1.15 + size * 0.1;
  if (header.follow && header.follow_radius) {   // render's camera: near the figure, following it
    const aspect = canvas.width / canvas.height || 16 / 9, half = Math.min(FOV / 2, Math.atan(Math.tan(FOV / 2) * aspect));
    cam.dist = 1.08 * header.follow_radius / Math.sin(half);
    const first = points.subarray(0, header.count * 3);
    let n = 0, x = 0, z = 0;
    for (let i = 0; i < first.length; i += 3) if (!Number.isNaN(first[i])) { x += first[i]; z += first[i + 2]; n++; }
    if (n) { cam.target[0] = x / n; cam.target[2] = z / n; }
  }
  cam.ground = lo[1];
  cam.extent = Math.max(hi[0] - lo[0], hi[2] - lo[2], size / 2);
  cam.scale = header.scale || (header.mode === "file" ? figureSize(points) : size);
  cam.framed = true;
}

// the size of the figure itself: the largest bounding-box diagonal of a few frames
function figureSize(points) {
  const stride = header.count * 3, count = points.length / stride;
  let best = 0;
  for (let f = 0; f < count; f += Math.max(1, Math.floor(count / 16))) {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let i = f * stride; i < (f + 1) * stride; i += 3) {
      if (Number.isNaN(points[i])) continue;
      for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], points[i + k]); hi[k] = Math.max(hi[k], points[i + k]); }
    }
    if (lo[0] <= hi[0]) best = Math.max(best, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
  }
  return best || 1;
}

function view() {
  const cp = Math.cos(cam.pitch), t = cam.target;
  const eye = [t[0] + cam.dist * cp * Math.sin(cam.yaw), t[1] + cam.dist * Math.sin(cam.pitch),
               t[2] + cam.dist * cp * Math.cos(cam.yaw)];
  const f = norm(sub(t, eye)), r = norm(cross(f, [0, 1, 0])), u = cross(r, f);
  const focal = canvas.height / 2 / Math.tan(FOV / 2);
  return { eye, f, r, u, focal, cx: canvas.width / 2, cy: canvas.height / 2, near: cam.dist * 0.01 };
}

// camera coordinates of a point: [x right, y up, z depth]
function toCamera(v, p) {
  const d = sub(p, v.eye);
  return [dot(d, v.r), dot(d, v.u), dot(d, v.f)];
}

function toScreen(v, c) { return [v.cx + v.focal * c[0] / c[2], v.cy - v.focal * c[1] / c[2]]; }

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => { const n = Math.hypot(...a) || 1; return [a[0] / n, a[1] / n, a[2] / n]; };

// ---------------------------------------------------------------------------- drawing

function draw(now) {
  requestAnimationFrame(draw);
  resize();
  g.fillStyle = BACKGROUND;
  g.fillRect(0, 0, canvas.width, canvas.height);
  if (!header) return;
  const points = currentFrame(now);
  if (points && (header.mode === "live" || header.follow)) follow(points);
  const v = view();
  grid(v);
  if (points) { shadow(v, points); figure(v, points); }
  report(now);
}

function currentFrame(now) {
  if (header.mode === "file") {
    if (loaded === 0) return null;
    let index = shown < 0 ? 0 : shown;
    if (playing) {
      const elapsed = (now - fileClock.start) / 1000;
      index = (fileClock.from + Math.floor(elapsed * header.frame_rate)) % header.frame_count;
      if (index >= loaded) index = loaded - 1;   // still arriving
    }
    if (index !== shown) { shown = index; slider.value = String(index); }
    const stride = header.count * 3;
    return frames.subarray(index * stride, (index + 1) * stride);
  }
  if (!live.positions) return null;
  if (playing && live.index !== live.drawn) {
    if (live.drawn >= 0 && live.index > live.drawn + 1) live.dropped += live.index - live.drawn - 1;
    live.drawn = live.index;
    frames = live.positions;
    shown = live.index;
    if (live.wall > 0) push(live.latency, Date.now() - live.wall * 1000);
    push(live.drawTimes, performance.now());
  }
  return frames;
}

function push(list, value) { list.push(value); if (list.length > 60) list.shift(); }

// a live figure (or a file's that travels, as render follows it) walks away: keep the target
// on it, smoothly, over the ground
function follow(points) {
  let n = 0, x = 0, z = 0;
  for (let i = 0; i < points.length; i += 3) {
    if (!Number.isNaN(points[i])) { x += points[i]; z += points[i + 2]; n++; }
  }
  if (!n || dragging) return;
  cam.target[0] += (x / n - cam.target[0]) * 0.1;
  cam.target[2] += (z / n - cam.target[2]) * 0.1;
}

function niceStep(x) {
  const p = Math.pow(10, Math.floor(Math.log10(x))), m = x / p;
  return (m < 2 ? 1 : m < 5 ? 2 : 5) * p;
}

function grid(v) {
  const step = niceStep(cam.scale / 2), n = Math.min(40, Math.ceil(cam.extent / step) + 2), y = cam.ground;
  const cx = Math.round(cam.target[0] / step) * step, cz = Math.round(cam.target[2] / step) * step;
  g.lineWidth = Math.max(1, canvas.height / 900);
  for (let i = -n; i <= n; i++) {
    const a = cx + i * step, b = cz + i * step;
    g.strokeStyle = Math.abs(a) < step / 2 ? GRID_AXIS : GRID;
    line(v, [a, y, cz - n * step], [a, y, cz + n * step]);
    g.strokeStyle = Math.abs(b) < step / 2 ? GRID_AXIS : GRID;
    line(v, [cx - n * step, y, b], [cx + n * step, y, b]);
  }
}

// a segment in the world, clipped at the near plane
function line(v, p, q) {
  let a = toCamera(v, p), b = toCamera(v, q);
  if (a[2] < v.near && b[2] < v.near) return;
  if (a[2] < v.near || b[2] < v.near) {
    const t = (v.near - a[2]) / (b[2] - a[2]);
    const m = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), v.near];
    if (a[2] < v.near) a = m; else b = m;
  }
  const [x0, y0] = toScreen(v, a), [x1, y1] = toScreen(v, b);
  g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1); g.stroke();
}

// the figure flattened onto the ground: where it stands
function shadow(v, points) {
  g.strokeStyle = "rgba(0, 0, 0, 0.12)";
  g.lineCap = "round";
  g.lineWidth = Math.max(2, 0.02 * cam.scale * v.focal / cam.dist);
  const at = (i) => [points[3 * i], cam.ground, points[3 * i + 2]];
  for (const [a, b] of header.bones.concat(header.links)) {
    if (!Number.isNaN(points[3 * a]) && !Number.isNaN(points[3 * b])) line(v, at(a), at(b));
  }
}

// bones as round-capped thick lines, joints and markers as dots, far ones first
function figure(v, points) {
  const cams = [], colours = header.palette, sides = header.sides;
  for (let i = 0; i < header.count; i++) {
    const p = [points[3 * i], points[3 * i + 1], points[3 * i + 2]];
    cams.push(Number.isNaN(p[0]) || Number.isNaN(p[1]) || Number.isNaN(p[2]) ? null : toCamera(v, p));
  }
  // render's sizes (header.radius, header.bone_radius: world units) once known
  const radius = header.radius || cam.scale * (header.bones.length ? 0.012 : 0.016) * 1.3;
  const boneRadius = header.bone_radius || cam.scale * (header.bones.length ? 0.012 : 0.005);
  const items = [];
  const segment = (a, b, side) => {
    const ca = cams[a], cb = cams[b];
    if (ca && cb && ca[2] > v.near && cb[2] > v.near) items.push({ z: (ca[2] + cb[2]) / 2, bone: [ca, cb], side });
  };
  for (const [a, b] of header.bones) segment(a, b, sides[b]);
  header.links.forEach(([a, b], i) => segment(a, b, header.link_sides[i]));
  cams.forEach((c, i) => { if (c && c[2] > v.near) items.push({ z: c[2], dot: c, side: sides[i] }); });
  items.sort((x, y) => y.z - x.z);
  g.lineCap = "round";
  for (const it of items) {
    if (it.bone) {
      const [x0, y0] = toScreen(v, it.bone[0]), [x1, y1] = toScreen(v, it.bone[1]);
      g.strokeStyle = colours[it.side];
      g.lineWidth = Math.max(1, 2 * boneRadius * v.focal / it.z);
      g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1); g.stroke();
    } else {
      const [x, y] = toScreen(v, it.dot);
      g.fillStyle = shade(colours[it.side], 0.8);
      g.beginPath(); g.arc(x, y, Math.max(1.5, radius * v.focal / it.z), 0, 2 * Math.PI); g.fill();
    }
  }
}

function shade(hex, k) {
  const n = parseInt(hex.slice(1), 16);
  const c = [(n >> 16) & 255, (n >> 8) & 255, n & 255].map((x) => Math.round(x * k));
  return `rgb(${c[0]}, ${c[1]}, ${c[2]})`;
}

function report() {
  if (shown < 0) return;
  const rate = `${+header.frame_rate.toFixed(3)} Hz`;
  if (header.mode === "file") {
    statusEl.textContent = `frame ${shown} / ${header.frame_count} · ${(shown / header.frame_rate).toFixed(3)} s · ${rate}` +
                           (loaded < header.frame_count ? ` · loading ${loaded}` : "");
    return;
  }
  statusEl.textContent = `frame ${shown} · ${live.time.toFixed(3)} s · ${rate}`;
  const t = live.drawTimes, fps = t.length > 1 ? (t.length - 1) / ((t[t.length - 1] - t[0]) / 1000) : 0;
  const lat = live.latency.length ? live.latency.reduce((a, b) => a + b) / live.latency.length : NaN;
  liveEl.textContent = `live · latency ${Number.isNaN(lat) ? "?" : lat.toFixed(0) + " ms"} · dropped ${live.dropped}` +
                       ` · drawing ${fps.toFixed(0)} fps` + (live.ended ? ` · ${live.ended}` : "");
}

function resize() {
  const k = window.devicePixelRatio || 1;
  const w = Math.round(canvas.clientWidth * k), h = Math.round(canvas.clientHeight * k);
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
}

// ---------------------------------------------------------------------------- controls

function setPlaying(on) {
  playing = on;
  playButton.textContent = on ? "pause" : "play";
  if (on && header && header.mode === "file") fileClock = { start: performance.now(), from: Math.max(0, shown) };
  if (on && header && header.mode === "live") live.drawn = -1;   // frames missed while paused are not drops
}

function step(delta) {
  if (!header || header.mode !== "file") return;
  setPlaying(false);
  shown = (Math.max(0, shown) + delta + header.frame_count) % header.frame_count;
  slider.value = String(shown);
}

let dragging = null;
canvas.addEventListener("pointerdown", (e) => { dragging = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button !== 0 };
                                               canvas.setPointerCapture(e.pointerId); });
canvas.addEventListener("pointerup", () => { dragging = null; });
canvas.addEventListener("pointermove", (e) => {
  if (!dragging) return;
  const dx = e.clientX - dragging.x, dy = e.clientY - dragging.y;
  dragging.x = e.clientX; dragging.y = e.clientY;
  if (dragging.pan) {
    const v = view(), k = cam.dist / v.focal * (window.devicePixelRatio || 1);
    for (let i = 0; i < 3; i++) cam.target[i] += (-dx * v.r[i] + dy * v.u[i]) * k;
  } else {
    cam.yaw -= dx * 0.008;
    cam.pitch = Math.max(-1.5, Math.min(1.5, cam.pitch + dy * 0.008));
  }
});
canvas.addEventListener("contextmenu", (e) => e.preventDefault());
canvas.addEventListener("wheel", (e) => { e.preventDefault(); cam.dist *= Math.exp(e.deltaY * 0.001); }, { passive: false });
canvas.addEventListener("dblclick", () => { cam.framed = false; if (frames) frame(header.mode === "file" ? frames.subarray(0, loaded * header.count * 3) : frames); });
playButton.addEventListener("click", () => setPlaying(!playing));
slider.addEventListener("input", () => { setPlaying(false); shown = Number(slider.value); });
window.addEventListener("keydown", (e) => {
  if (e.target === slider) return;
  if (e.key === " ") { e.preventDefault(); setPlaying(!playing); }
  else if (e.key === "ArrowRight") step(1);
  else if (e.key === "ArrowLeft") step(-1);
});

connect();
requestAnimationFrame(draw);
