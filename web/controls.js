// The user's controls: keyboard, mouse (buttons, the speed slider) and a gamepad (the browser's
// Gamepad API, polled every animation frame). Each becomes a command message (messages.hpp of
// the program): push, pause, resume, reset, controller, bend. Holding Up or Down pushes or pulls
// at the chosen speed, releasing stops; the head's bend (manual controller) moves while W A S D
// (or Left / Right) are held and stays where it is left; C straightens it.
const $ = (id) => document.getElementById(id);
const BEND_RATE = 1.0;    // bend units per second while a key is held
const DEAD_ZONE = 0.15;   // of a gamepad axis

export class Controls {
  constructor({ send, info, state }) {
    this.send = send;
    this.info = info;
    this.state = state;
    this.speed = 5;
    this.pushing = 0;       // -1, 0, +1 from keys and buttons
    this.bend = { x: 0, y: 0 };
    this.bendKeys = new Set();
    this.lastBendSent = 0;
    this.gamepadPush = 0;
    this.gamepadButtons = [];
    const slider = $('speed-slider');
    slider.max = String(info.max_speed_mm_s);
    slider.addEventListener('input', () => this.setSpeed(Number(slider.value)));
    this.setSpeed(Number(slider.value));
    this.bindButtons();
    window.addEventListener('keydown', (e) => this.key(e, true));
    window.addEventListener('keyup', (e) => this.key(e, false));
    window.addEventListener('blur', () => this.setPushing(0));
    let last = performance.now();
    const tick = (now) => {
      this.poll((now - last) / 1000);
      last = now;
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  setSpeed(v) {
    this.speed = Math.min(Math.max(v, 0.5), this.info.max_speed_mm_s);
    $('speed-slider').value = String(this.speed);
    $('speed-value').textContent = this.speed.toFixed(1);
    if (this.pushing) this.send({ type: 'push', speed_mm_s: this.pushing * this.speed });
  }

  setPushing(direction) {
    if (direction === this.pushing) return;
    this.pushing = direction;
    this.send({ type: 'push', speed_mm_s: direction * this.speed });
  }

  togglePause() {
    const s = this.state();
    this.send({ type: s && s.paused ? 'resume' : 'pause' });
  }

  controller(name) { this.send({ type: 'controller', name }); }

  bindButtons() {
    const hold = (id, direction) => {
      const b = $(id);
      b.addEventListener('mousedown', () => this.setPushing(direction));
      b.addEventListener('mouseup', () => this.setPushing(0));
      b.addEventListener('mouseleave', () => { if (this.pushing === direction) this.setPushing(0); });
    };
    hold('push', 1);
    hold('pull', -1);
    $('stop').addEventListener('click', () => this.setPushing(0));
    $('pause').addEventListener('click', () => this.togglePause());
    $('reset').addEventListener('click', () => this.send({ type: 'reset' }));
    $('centre').addEventListener('click', () => this.setBend(0, 0));
    document.querySelectorAll('#controllers button').forEach((b) =>
      b.addEventListener('click', () => this.controller(b.dataset.controller)));
  }

  key(e, down) {
    if (e.target && e.target.tagName === 'INPUT') return;
    const k = e.key;
    const handled = () => e.preventDefault();
    if (k === 'ArrowUp' || k === 'ArrowDown') {
      handled();
      const direction = k === 'ArrowUp' ? 1 : -1;
      if (down) this.setPushing(direction);
      else if (this.pushing === direction) this.setPushing(0);
      return;
    }
    const bendKeys = ['w', 'a', 's', 'd', 'W', 'A', 'S', 'D', 'ArrowLeft', 'ArrowRight'];
    if (bendKeys.includes(k)) {
      handled();
      const name = k.length === 1 ? k.toLowerCase() : k;
      if (down) this.bendKeys.add(name); else this.bendKeys.delete(name);
      return;
    }
    if (!down || e.repeat) return;
    if (k === ' ') { handled(); this.togglePause(); }
    else if (k === 'r' || k === 'R') this.send({ type: 'reset' });
    else if (k === '+' || k === '=') this.setSpeed(this.speed + 1);
    else if (k === '-' || k === '_') this.setSpeed(this.speed - 1);
    else if (k === 'c' || k === 'C') this.setBend(0, 0);
    else if (k >= '1' && k <= '4') this.controller(['passive', 'follow', 'agents', 'manual'][Number(k) - 1]);
  }

  setBend(x, y) {
    const clamp = (v) => Math.min(Math.max(v, -1), 1);
    x = clamp(x); y = clamp(y);
    if (x === this.bend.x && y === this.bend.y) return;
    this.bend = { x, y };
    $('bend').textContent = `${x.toFixed(2)}, ${y.toFixed(2)}`;
    // At most 20 bend messages a second (the server allows 100 a second in all).
    const now = performance.now();
    if (now - this.lastBendSent < 50 && !(x === 0 && y === 0)) { this.bendDirty = true; return; }
    this.lastBendSent = now;
    this.bendDirty = false;
    this.send({ type: 'bend', x, y });
  }

  poll(dt) {
    // Keys move the bend while held: W/S about the head's x axis, A/D (Left/Right) about its y axis.
    let dx = 0, dy = 0;
    if (this.bendKeys.has('w')) dx += 1;
    if (this.bendKeys.has('s')) dx -= 1;
    if (this.bendKeys.has('d') || this.bendKeys.has('ArrowRight')) dy += 1;
    if (this.bendKeys.has('a') || this.bendKeys.has('ArrowLeft')) dy -= 1;
    if (dx || dy) this.setBend(this.bend.x + dx * BEND_RATE * dt, this.bend.y + dy * BEND_RATE * dt);
    if (this.bendDirty && performance.now() - this.lastBendSent >= 50) {
      this.lastBendSent = performance.now();
      this.bendDirty = false;
      this.send({ type: 'bend', x: this.bend.x, y: this.bend.y });
    }
    this.pollGamepad();
  }

  pollGamepad() {
    const pads = navigator.getGamepads ? Array.from(navigator.getGamepads()).filter(Boolean) : [];
    if (!pads.length) return;
    const pad = pads[0];
    $('gamepad').textContent = `gamepad: ${pad.id}`;
    const axis = (i) => (Math.abs(pad.axes[i] ?? 0) > DEAD_ZONE ? pad.axes[i] : 0);
    // Left stick up (negative) pushes, in steps of a tenth of the speed bound so that a steady
    // stick sends nothing.
    const step = this.info.max_speed_mm_s / 10;
    const push = Math.round(-axis(1) * 10) * step;
    if (push !== this.gamepadPush) {
      this.gamepadPush = push;
      this.send({ type: 'push', speed_mm_s: push });
    }
    if (pad.axes.length >= 4) {
      const bx = Math.round(-axis(3) * 20) / 20, by = Math.round(axis(2) * 20) / 20;
      if (bx !== this.bend.x || by !== this.bend.y) this.setBend(bx, by);
    }
    const pressed = pad.buttons.map((b) => b.pressed);
    const rising = (i) => pressed[i] && !this.gamepadButtons[i];
    ['passive', 'follow', 'agents', 'manual'].forEach((name, i) => { if (rising(i)) this.controller(name); });
    if (rising(9)) this.togglePause();
    if (rising(8)) this.send({ type: 'reset' });
    this.gamepadButtons = pressed;
  }
}
