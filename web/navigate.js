// The page of endoproto-navigate: one WebSocket to the program (/ws) brings the state (JSON, about
// 30 a second) and the head camera's frames (binary: a 32-byte header, then a JPEG; see
// stages/navigate/frame_message.hpp); the commands go back as JSON text, each with a seq that
// the frames echo once applied, so that a command's latency is measured here.
import { DuctView } from '/view3d.js';
import { StripChart } from '/strip_chart.js';
import { Controls } from '/controls.js';

const $ = (id) => document.getElementById(id);
const FRAME_HEADER_BYTES = 32;

// What the tests and the benchmark read (window.navStats).
const stats = {
  role: 'none', frames: 0, framesPerSecond: 0, lastFrame: null, state: null, states: 0,
  latenciesMs: [], drawMs: 0, drawn: 0, refused: 0, closed: null, notices: [],
};
window.navStats = stats;

let info = null;
let socket = null;
let seq = 0;
const pending = new Map();  // seq -> performance.now() when sent
const frameTimes = [];

function send(command) {
  if (!socket || socket.readyState !== WebSocket.OPEN) return 0;
  command.seq = ++seq;
  pending.set(command.seq, performance.now());
  socket.send(JSON.stringify(command));
  return command.seq;
}
window.navSend = send;

const cameraCanvas = $('camera');
const cameraContext = cameraCanvas.getContext('2d');
let decoding = false;
let waitingFrame = null;

// The server sends at most two frames ahead of the acknowledgements (server.hpp).
function ack(frame) {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(`{"type":"ack","frame":${frame}}`);
}

// Frames are drawn newest first: while one decodes, a newer one replaces the waiting one.
function showFrame(buffer) {
  const view = new DataView(buffer);
  const magic = String.fromCharCode(view.getUint8(0), view.getUint8(1), view.getUint8(2), view.getUint8(3));
  if (magic !== 'EPF1') return;
  const header = {
    frame: view.getUint32(4, true),
    lastSeq: Number(view.getBigUint64(8, true)),
    width: view.getUint16(16, true),
    height: view.getUint16(18, true),
    simTime: view.getFloat64(24, true),
  };
  const now = performance.now();
  stats.frames += 1;
  stats.lastFrame = header;
  frameTimes.push(now);
  while (frameTimes.length && frameTimes[0] < now - 1000) frameTimes.shift();
  stats.framesPerSecond = frameTimes.length;
  if (waitingFrame) ack(waitingFrame.header.frame);  // passed over for this newer one
  waitingFrame = { header, received: now, blob: new Blob([new Uint8Array(buffer, FRAME_HEADER_BYTES)], { type: 'image/jpeg' }) };
  if (!decoding) drawWaiting();
}

async function drawWaiting() {
  decoding = true;
  while (waitingFrame) {
    const { header, blob, received } = waitingFrame;
    waitingFrame = null;
    try {
      // Decoded off the main thread, which the page's other drawing keeps busy.
      const image = await createImageBitmap(blob);
      if (cameraCanvas.width !== header.width || cameraCanvas.height !== header.height) {
        cameraCanvas.width = header.width;
        cameraCanvas.height = header.height;
      }
      cameraContext.drawImage(image, 0, 0);
      image.close();
      // A command's latency: from its sending to the drawing of the first frame that shows it.
      const drawn = performance.now();
      stats.drawMs += drawn - received;  // from the frame's arrival to its drawing
      stats.drawn += 1;
      for (const [s, t] of pending) {
        if (s <= header.lastSeq) {
          stats.latenciesMs.push(drawn - t);
          pending.delete(s);
        }
      }
      if (stats.latenciesMs.length > 1000) stats.latenciesMs.splice(0, stats.latenciesMs.length - 1000);
      $('frame-info').textContent = `frame ${header.frame}, t = ${header.simTime.toFixed(2)} s, ` +
        `${header.width} x ${header.height}, command ${header.lastSeq} applied`;
    } catch (e) {
      $('frame-info').textContent = `frame ${header.frame} could not be decoded`;
    }
    ack(header.frame);
  }
  decoding = false;
}

const fmt = (v, digits, unit) => (v === null || v === undefined) ? '–' : `${v.toFixed(digits)} ${unit}`;

// The readouts, the chart and the 3D view follow the state at most 10 times a second: each update
// repaints part of the page, which without a GPU takes the time the head camera's frames need.
const READOUT_PERIOD_MS = 100;
let lastReadout = 0;

function showState(s) {
  stats.state = s;
  stats.states += 1;
  const now = performance.now();
  if (now - lastReadout < READOUT_PERIOD_MS && !s.warning !== !stats.warningShown) return;
  lastReadout = now;
  stats.warningShown = s.warning;
  $('time').textContent = fmt(s.time_s, 2, 's') + (s.paused ? ' (paused)' : '');
  $('depth').textContent = fmt(s.insertion_mm, 1, 'mm') + (info ? ` of ${info.max_insertion_mm.toFixed(0)}` : '');
  $('speed').textContent = fmt(s.speed_mm_s, 1, 'mm/s');
  $('controller').textContent = s.controller;
  $('force').textContent = fmt(s.max_link_force_N * 1e3, 2, 'mN');
  $('energy').textContent = fmt(s.sma_energy_J, 3, 'J');
  $('target').textContent = s.target_distance_mm === null ? 'no target'
    : fmt(s.target_distance_mm, 1, 'mm') + (s.target_reached ? ' (reached)' : '');
  $('fps').textContent = `${stats.framesPerSecond} received`;
  $('lag').textContent = fmt(s.lag_ms, 1, 'ms');
  $('warning').hidden = !s.warning;
  if (s.error) $('notice').textContent = `The simulation stopped: ${s.error}. Reset (R) to start again.`;
  document.querySelectorAll('#controllers button').forEach((b) =>
    b.classList.toggle('active', b.dataset.controller === s.controller));
  $('pause').textContent = s.paused ? 'Resume' : 'Pause';
  chart.add(s.time_s, s.links.map((l) => l[6] ?? 0));
  view.update(s);
}

function showRole(role) {
  stats.role = role;
  const badge = $('role');
  badge.textContent = role === 'control' ? 'you control' : 'watching (another browser controls)';
  badge.className = `badge ${role}`;
}

function connect() {
  socket = new WebSocket(`ws://${location.host}/ws`);
  socket.binaryType = 'arraybuffer';
  socket.onopen = () => { $('connection').textContent = 'connected'; };
  socket.onclose = (e) => {
    stats.closed = { code: e.code, reason: e.reason };
    $('connection').textContent = `disconnected (${e.code}${e.reason ? ': ' + e.reason : ''}); reconnecting…`;
    showRole('none');
    setTimeout(connect, 1000);
  };
  socket.onmessage = (e) => {
    if (typeof e.data !== 'string') return showFrame(e.data);
    const m = JSON.parse(e.data);
    if (m.type === 'state') showState(m);
    else if (m.type === 'role') showRole(m.role);
    else if (m.type === 'refused') {
      stats.refused += 1;
      $('notice').textContent = m.reason;
    }
    stats.notices.push(m.type);
    if (stats.notices.length > 50) stats.notices.shift();
  };
}

const chart = new StripChart($('forces'), $('forces-scale'), 10.0);
// ?view3d=0 leaves the 3D view out (a machine without a GPU draws WebGL on its CPU).
const view = new DuctView($('view3d'), new URLSearchParams(location.search).get('view3d') !== '0');

async function start() {
  info = await (await fetch('/info.json')).json();
  stats.info = info;
  chart.setThreshold(info.warn_force_N);
  view.setInfo(info);
  const mesh = await (await fetch('/mesh.bin')).arrayBuffer();
  view.setMesh(mesh);
  new Controls({ send, info, state: () => stats.state, role: () => stats.role });
  connect();
}

start();
