// Each link's contact force over the last seconds, one line per link on a canvas, with the
// warning threshold drawn dashed. The vertical scale grows to the largest force shown.
export class StripChart {
  constructor(canvas, legend, seconds) {
    this.canvas = canvas;
    this.legend = legend;
    this.seconds = seconds;
    this.samples = [];  // {t, forces}
    this.threshold = null;
  }

  setThreshold(forceN) { this.threshold = forceN; }

  add(t, forces) {
    if (this.samples.length && t < this.samples[this.samples.length - 1].t) this.samples = [];  // a reset
    this.samples.push({ t, forces });
    while (this.samples.length && this.samples[0].t < t - this.seconds) this.samples.shift();
    this.draw();
  }

  draw() {
    const c = this.canvas.getContext('2d');
    const w = this.canvas.width, h = this.canvas.height;
    c.clearRect(0, 0, w, h);
    if (!this.samples.length) return;
    const tEnd = this.samples[this.samples.length - 1].t;
    let top = this.threshold ? this.threshold * 1.25 : 1e-3;
    for (const s of this.samples) for (const f of s.forces) top = Math.max(top, f);
    const x = (t) => w * (1 - (tEnd - t) / this.seconds);
    const y = (f) => h - 4 - (h - 8) * f / top;
    if (this.threshold) {
      c.strokeStyle = '#c0392b';
      c.setLineDash([4, 4]);
      c.beginPath();
      c.moveTo(0, y(this.threshold));
      c.lineTo(w, y(this.threshold));
      c.stroke();
      c.setLineDash([]);
    }
    const links = this.samples[this.samples.length - 1].forces.length;
    for (let k = 0; k < links; ++k) {
      c.strokeStyle = `hsl(${Math.round(360 * k / Math.max(links, 1))}, 70%, 40%)`;
      c.beginPath();
      this.samples.forEach((s, i) => {
        const f = s.forces[k] ?? 0;
        if (i === 0) c.moveTo(x(s.t), y(f)); else c.lineTo(x(s.t), y(f));
      });
      c.stroke();
    }
    this.legend.textContent = `0 to ${(top * 1e3).toFixed(1)} mN, one line per link (base red)` +
      (this.threshold ? `; dashed: the warning threshold, ${(this.threshold * 1e3).toFixed(1)} mN` : '');
  }
}
