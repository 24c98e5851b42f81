// The ertvr viewer: sends the view, transfer function and settings over the session's WebSocket and
// draws the frames that come back. Every request carries the whole state as overrides of the
// session's scene, so the server needs no memory of this page; the server renders the newest request
// of each viewer (older ones not begun are dropped), so sending on every pointer move costs no queue.
"use strict";

const token = new URLSearchParams(location.search).get("token");
const frameCanvas = document.getElementById("frame");
const tfCanvas = document.getElementById("tf");
const statusText = document.getElementById("status");
const connection = document.getElementById("connection");

// What the page shows, and what the browser test reads (window.ertvr).
const state = {
  scene: null, volume: null, tiles: [1, 1],
  azimuth: 0, elevation: 0, zoom: 1,
  points: [], selected: -1,
  shading: false, ert: "global", schedule: "ready",
  interacting: false,
};
window.ertvr = { frames: 0, sizes: [], lastStats: null, lastError: null, connected: false };

let socket = null, nextId = 1, lastSentId = 0, lastShownId = 0, sentAt = 0;
let reconnectDelay = 500, restTimer = null;
const frameTimes = [];

function authHeaders() { return token ? { Authorization: "Bearer " + token } : {}; }
function withToken(path) { return token ? path + (path.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token) : path; }

function showNotice(text) { connection.hidden = !text; connection.textContent = text || ""; }

// ---- colour: the scene's colours are linear RGB, <input type=color> is sRGB hex.
function toSrgb(v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055; }
function toLinear(v) { return v <= 0.04045 ? v / 12.92 : Math.pow((v + 0.055) / 1.055, 2.4); }
function hexOf(rgb) {
  return "#" + rgb.map(c => Math.round(Math.min(1, Math.max(0, toSrgb(c))) * 255).toString(16).padStart(2, "0")).join("");
}
function rgbOf(hex) { return [1, 3, 5].map(i => toLinear(parseInt(hex.substr(i, 2), 16) / 255)); }

// ---- requests
function imageSize(reduced) {
  const w = state.scene.image ? state.scene.image.width || 512 : 512;
  const h = state.scene.image ? state.scene.image.height || 512 : 512;
  if (!reduced) return [w, h];
  return [Math.max(state.tiles[0], Math.round(w / 2)), Math.max(state.tiles[1], Math.round(h / 2))];
}

function boxHalfDiagonal() {
  const d = state.volume.dims, s = state.volume.spacing;
  return 0.5 * Math.hypot(d[0] * s[0], d[1] * s[1], d[2] * s[2]);
}

function overrides(reduced) {
  const camera = state.scene.camera || {};
  const orbit = { azimuth: state.azimuth, elevation: state.elevation };
  const cameraOverride = { orbit };
  if (state.zoom !== 1) {
    if (camera.projection === "perspective") {
      const fov = (camera.fov || 30) * Math.PI / 180;
      const base = (camera.orbit && camera.orbit.distance) || boxHalfDiagonal() / Math.sin(fov / 2);
      orbit.distance = base / state.zoom;
    } else {
      cameraOverride.half_height = (camera.half_height || boxHalfDiagonal()) / state.zoom;
    }
  }
  const [width, height] = imageSize(reduced);
  return {
    camera: cameraOverride,
    transfer_function: { points: state.points.map(p => ({ value: p.value, color: p.color, opacity: p.opacity })) },
    render: { effects: { shading: state.shading } },
    image: { width, height },
    ert: state.ert,
    schedule: state.schedule,
  };
}

// Sends the current state now (at reduced resolution while the user interacts); once the pointer
// has rested for 250 ms the full-resolution frame is asked for.
function requestFrame() {
  if (!socket || socket.readyState !== WebSocket.OPEN || !state.scene) return;
  const id = nextId++;
  socket.send(JSON.stringify({ id, overrides: overrides(state.interacting) }));
  lastSentId = id;
  sentAt = performance.now();
  clearTimeout(restTimer);
  if (state.interacting) restTimer = setTimeout(() => { state.interacting = false; requestFrame(); }, 250);
}

function interact() { state.interacting = true; requestFrame(); }

// ---- frames
async function onFrame(buffer) {
  const view = new DataView(buffer);
  const length = view.getUint32(0, true);
  const stats = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, length)));
  if (stats.error) {
    window.ertvr.lastError = stats.error;
    statusText.textContent = "error: " + stats.error;
    return;
  }
  if (stats.id < lastShownId) return;  // an older frame overtaken by a newer one
  lastShownId = stats.id;
  const bitmap = await createImageBitmap(new Blob([new Uint8Array(buffer, 4 + length)], { type: "image/png" }));
  const ctx = frameCanvas.getContext("2d");
  ctx.imageSmoothingEnabled = true;
  ctx.drawImage(bitmap, 0, 0, frameCanvas.width, frameCanvas.height);
  const now = performance.now();
  frameTimes.push(now);
  while (frameTimes.length && frameTimes[0] < now - 1000) frameTimes.shift();
  window.ertvr.frames += 1;
  window.ertvr.sizes.push(stats.width + "x" + stats.height);
  window.ertvr.lastStats = stats;
  window.ertvr.lastError = null;
  showNotice("");
  const ratio = stats.samples_ratio_to_sequential;
  statusText.textContent =
    `frame ${stats.frame}: ${stats.width}x${stats.height}, ${stats.frame_ms.toFixed(1)} ms (server ${stats.server_ms.toFixed(1)} ms)\n` +
    `N = ${(stats.samples / 1e6).toFixed(3)} M samples, N/N_s ${ratio == null ? "n/a (serve --compare-sequential)" : ratio.toFixed(3)}\n` +
    `ERT ${stats.ert}, schedule ${stats.schedule}${stats.restyled ? ", tables rebuilt" : ""}` +
    `${stats.blocks_loaded ? ", " + stats.blocks_loaded + " blocks read" : ""}\n` +
    `${frameTimes.length} frames/s`;
}

// ---- connection, with a clear message and reconnection when the server is slow or gone.
function connect() {
  const scheme = location.protocol === "https:" ? "wss://" : "ws://";
  socket = new WebSocket(scheme + location.host + withToken("/api/stream"));
  socket.binaryType = "arraybuffer";
  socket.onopen = () => {
    reconnectDelay = 500;
    window.ertvr.connected = true;
    showNotice("");
    requestFrame();
  };
  socket.onmessage = event => { onFrame(event.data); };
  socket.onclose = () => {
    window.ertvr.connected = false;
    showNotice(`The server is gone or unreachable; reconnecting in ${(reconnectDelay / 1000).toFixed(1)} s...`);
    setTimeout(connect, reconnectDelay);
    reconnectDelay = Math.min(5000, reconnectDelay * 2);
  };
}

setInterval(() => {
  if (!window.ertvr.connected || lastShownId >= lastSentId) return;
  const waited = (performance.now() - sentAt) / 1000;
  if (waited > 3) showNotice(`The server is slow: no frame for ${waited.toFixed(0)} s (it is still connected).`);
}, 500);

// ---- orbit and zoom
let drag = null;
frameCanvas.addEventListener("pointerdown", e => {
  drag = { x: e.clientX, y: e.clientY };
  frameCanvas.setPointerCapture(e.pointerId);
});
frameCanvas.addEventListener("pointermove", e => {
  if (!drag) return;
  state.azimuth -= (e.clientX - drag.x) * 0.4;
  state.elevation = Math.max(-89.9, Math.min(89.9, state.elevation + (e.clientY - drag.y) * 0.4));
  drag = { x: e.clientX, y: e.clientY };
  interact();
});
// Released: the full-size frame at once, not after the rest delay.
frameCanvas.addEventListener("pointerup", () => { drag = null; state.interacting = false; requestFrame(); });
frameCanvas.addEventListener("wheel", e => {
  e.preventDefault();
  state.zoom = Math.max(0.1, Math.min(50, state.zoom * Math.exp(-e.deltaY * 0.001)));
  interact();
}, { passive: false });

// ---- transfer-function editor over the histogram
let tfRange = [0, 1], opacityMax = 1, tfDrag = -1;
const tfPad = 8;
function tfX(value) { return tfPad + (value - tfRange[0]) / (tfRange[1] - tfRange[0] || 1) * (tfCanvas.width - 2 * tfPad); }
function tfY(opacity) { return tfCanvas.height - tfPad - opacity / opacityMax * (tfCanvas.height - 2 * tfPad); }
function tfValue(x) { return tfRange[0] + (x - tfPad) / (tfCanvas.width - 2 * tfPad) * (tfRange[1] - tfRange[0]); }
function tfOpacity(y) { return Math.max(0, Math.min(1, (tfCanvas.height - tfPad - y) / (tfCanvas.height - 2 * tfPad) * opacityMax)); }

function drawTf() {
  const ctx = tfCanvas.getContext("2d");
  ctx.clearRect(0, 0, tfCanvas.width, tfCanvas.height);
  const bins = state.volume.histogram.bins, lo = state.volume.histogram.lo, hi = state.volume.histogram.hi;
  const top = Math.log1p(Math.max(...bins));
  ctx.fillStyle = "#3a3f44";
  const binWidth = (hi - lo) / bins.length;
  bins.forEach((count, i) => {
    const x0 = tfX(lo + i * binWidth), x1 = tfX(lo + (i + 1) * binWidth);
    const h = Math.log1p(count) / top * (tfCanvas.height - 2 * tfPad);
    ctx.fillRect(x0, tfCanvas.height - tfPad - h, Math.max(1, x1 - x0), h);
  });
  ctx.strokeStyle = "#ddd";
  ctx.beginPath();
  state.points.forEach((p, i) => (i ? ctx.lineTo : ctx.moveTo).call(ctx, tfX(p.value), tfY(p.opacity)));
  ctx.stroke();
  state.points.forEach((p, i) => {
    ctx.fillStyle = hexOf(p.color);
    ctx.strokeStyle = i === state.selected ? "#fff" : "#777";
    ctx.lineWidth = i === state.selected ? 3 : 1;
    ctx.beginPath();
    ctx.arc(tfX(p.value), tfY(p.opacity), 6, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
  });
  ctx.lineWidth = 1;
  const p = state.points[state.selected];
  document.getElementById("point-info").textContent = p
    ? `point ${state.selected}: value ${p.value.toPrecision(4)}, opacity ${p.opacity.toPrecision(3)}` : "no point selected";
  if (p) {
    document.getElementById("point-colour").value = hexOf(p.color);
    document.getElementById("point-opacity").value = p.opacity;
  }
}

function pointAt(x, y) {
  return state.points.findIndex(p => Math.hypot(tfX(p.value) - x, tfY(p.opacity) - y) <= 8);
}
function canvasXY(e) { const r = tfCanvas.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; }

tfCanvas.addEventListener("pointerdown", e => {
  const [x, y] = canvasXY(e);
  state.selected = tfDrag = pointAt(x, y);
  if (tfDrag >= 0) tfCanvas.setPointerCapture(e.pointerId);
  drawTf();
});
tfCanvas.addEventListener("pointermove", e => {
  if (tfDrag < 0) return;
  const [x, y] = canvasXY(e);
  const pts = state.points, i = tfDrag;
  // Values stay strictly increasing, as the scene parser demands.
  const span = (tfRange[1] - tfRange[0]) * 1e-4;
  const lo = i > 0 ? pts[i - 1].value + span : -Infinity, hi = i + 1 < pts.length ? pts[i + 1].value - span : Infinity;
  pts[i].value = Math.max(lo, Math.min(hi, tfValue(x)));
  pts[i].opacity = tfOpacity(y);
  drawTf();
  interact();
});
tfCanvas.addEventListener("pointerup", () => {
  if (tfDrag >= 0 && state.interacting) { state.interacting = false; requestFrame(); }
  tfDrag = -1;
});
tfCanvas.addEventListener("dblclick", e => {
  const [x, y] = canvasXY(e);
  const value = tfValue(x), pts = state.points;
  if (pts.some(p => p.value === value)) return;
  const after = pts.findIndex(p => p.value > value);
  const at = after < 0 ? pts.length : after;
  const neighbour = pts[Math.min(at, pts.length - 1)] || { color: [1, 1, 1] };
  pts.splice(at, 0, { value, opacity: tfOpacity(y), color: neighbour.color.slice() });
  state.selected = at;
  drawTf();
  requestFrame();
});
function deleteSelected() {
  if (state.selected < 0 || state.points.length <= 1) return;
  state.points.splice(state.selected, 1);
  state.selected = -1;
  drawTf();
  requestFrame();
}
document.getElementById("point-delete").addEventListener("click", deleteSelected);
document.addEventListener("keydown", e => { if (e.key === "Delete" || e.key === "Backspace") deleteSelected(); });
document.getElementById("point-colour").addEventListener("input", e => {
  const p = state.points[state.selected];
  if (!p) return;
  p.color = rgbOf(e.target.value);
  drawTf();
  requestFrame();
});
document.getElementById("point-opacity").addEventListener("input", e => {
  const p = state.points[state.selected];
  if (!p) return;
  p.opacity = parseFloat(e.target.value);
  drawTf();
  interact();
});

// ---- toggles
document.getElementById("shading").addEventListener("change", e => { state.shading = e.target.checked; requestFrame(); });
document.getElementById("ert").addEventListener("change", e => { state.ert = e.target.value; requestFrame(); });
document.getElementById("schedule").addEventListener("change", e => { state.schedule = e.target.value; requestFrame(); });
document.getElementById("reset").addEventListener("click", () => { resetView(); requestFrame(); });

function resetView() {
  const orbit = state.scene.camera.orbit || {};
  state.azimuth = orbit.azimuth || 0;
  state.elevation = orbit.elevation || 0;
  state.zoom = 1;
}

async function getJson(path) {
  const response = await fetch(path, { headers: authHeaders() });
  if (!response.ok) throw new Error(`${path}: HTTP ${response.status}: ${await response.text()}`);
  return response.json();
}

async function start() {
  for (;;) {
    try {
      const [session, volume] = await Promise.all([getJson("/api/session"), getJson("/api/volume")]);
      state.scene = session.scene;
      state.volume = volume;
      state.tiles = session.tiles;
      state.ert = session.ert;
      state.schedule = session.schedule;
      const shading = (state.scene.render && state.scene.render.effects || {}).shading;
      state.shading = !!shading;
      state.points = state.scene.transfer_function.points.map(p => ({ value: p.value, color: p.color.slice(), opacity: p.opacity }));
      const values = state.points.map(p => p.value);
      tfRange = [Math.min(volume.range[0], ...values), Math.max(volume.range[1], ...values)];
      if (tfRange[1] <= tfRange[0]) tfRange = [tfRange[0] - 0.5, tfRange[0] + 0.5];
      opacityMax = Math.min(1, Math.max(0.05, 2 * Math.max(...state.points.map(p => p.opacity))));
      document.getElementById("shading").checked = state.shading;
      document.getElementById("ert").value = state.ert;
      document.getElementById("schedule").value = state.schedule;
      resetView();
      drawTf();
      showNotice("");
      connect();
      return;
    } catch (e) {
      showNotice(`Cannot reach the session (${e.message}); retrying in 2 s...`);
      await new Promise(r => setTimeout(r, 2000));
    }
  }
}
start();
