// Small canvas line plots (no library: a few hundred lines stay lighter
// than any charting package): J and constraint violation per iteration on a
// log scale, and u(t), q(t) of the shown iteration with the torque limits.
// A plot reads out the values under the pointer, hides and shows a series
// from its legend entry, and (when asked) zooms its x range by wheel or
// drag; that state belongs to the plot, so it outlasts each new PlotData.

export interface Series {
  x: ArrayLike<number>;
  y: ArrayLike<number>;
  colour: string;
  width?: number;
  dash?: number[];
  /** Names the series in the read-out; a legend entry of the same label shows and hides it. */
  label?: string;
}

export interface HLine {
  y: number;
  colour: string;
  dash?: number[];
  /** A legend entry of the same label shows and hides the line with its series. */
  label?: string;
}

export interface PlotData {
  series: Series[];
  hlines?: HLine[];
  /** A vertical marker (the shown time or iteration). */
  marker?: number | null;
  xRange?: [number, number];
  legend?: { label: string; colour: string }[];
  /** Shaded x intervals behind the series (a character's phases), each labelled at its top. */
  bands?: Band[];
}

export interface Band {
  x0: number;
  x1: number;
  colour: string;
  label: string;
}

export interface PlotOptions {
  title: string;
  log?: boolean;
  xLabel: string;
  /** The read-out's heading for a sample at x (default: "<xLabel> <x>"). */
  xText?: (x: number) => string;
  /** Wheel and drag-select zoom the x range; the narrowest range it allows. */
  zoom?: { minSpan: number };
}

/** The values under the pointer: every visible series with a sample at x. */
export interface Readout {
  x: number;
  heading: string;
  values: { label: string; colour: string; y: number; text: string }[];
}

export interface PlotReport {
  readout: Readout | null;
  hidden: string[];
  /** The drawn x range, and the range of the data (or the given xRange) it is zoomed within. */
  xRange: [number, number];
  fullXRange: [number, number];
  /** The drawn y range (in data units, on log plots too). */
  yRange: [number, number];
  zoomed: boolean;
  /** The labels of the shaded bands, in order. */
  bands: string[];
}

const AXIS = '#94a3b8';
const TEXT = '#475569';
const GRID = '#f1f5f9';
const MUTED = '#cbd5e1';
const FLOOR = 1e-14;
const FONT = '11px system-ui, -apple-system, Segoe UI, sans-serif';
/** A drag narrower than this (px) is a click, not a range selection. */
const MIN_DRAG = 4;

interface Frame {
  left: number;
  top: number;
  pw: number;
  ph: number;
  x0: number;
  x1: number;
  y0: number;
  y1: number;
  full: [number, number];
}

interface LegendBox {
  label: string;
  x0: number;
  x1: number;
  y0: number;
  y1: number;
}

export class Plot {
  readonly canvas: HTMLCanvasElement;
  private ctx: CanvasRenderingContext2D;
  private title: string;
  private log: boolean;
  private xLabel: string;
  private xText: (x: number) => string;
  private zoomSpan: number | null;
  private data: PlotData = { series: [] };
  /** Keyed by label so that a hidden series stays hidden as new data arrives. */
  private hidden = new Set<string>();
  /** The user's x range; kept over new data until a double-click resets it. */
  private zoom: [number, number] | null = null;
  /** The pointer in CSS px relative to the canvas, while it is over the canvas. */
  private pointer: { x: number; y: number } | null = null;
  private drag: { id: number; from: number; to: number } | null = null;
  private frame: Frame | null = null;
  private legendBoxes: LegendBox[] = [];
  private readout: Readout | null = null;

  constructor(canvas: HTMLCanvasElement, opts: PlotOptions) {
    this.canvas = canvas;
    const ctx = canvas.getContext('2d');
    if (!ctx) throw new Error('no 2D canvas context');
    this.ctx = ctx;
    this.title = opts.title;
    this.log = opts.log ?? false;
    this.xLabel = opts.xLabel;
    this.xText = opts.xText ?? ((x) => `${opts.xLabel} ${fmt(x)}`);
    this.zoomSpan = opts.zoom?.minSpan ?? null;
    // A horizontal finger drag reads values along the plot; a vertical one still scrolls the page.
    canvas.style.touchAction = 'pan-y';
    new ResizeObserver(() => this.render()).observe(canvas);
    canvas.addEventListener('pointermove', (e) => this.onMove(e));
    canvas.addEventListener('pointerdown', (e) => this.onDown(e));
    canvas.addEventListener('pointerup', (e) => this.onUp(e));
    canvas.addEventListener('pointercancel', () => this.onLeave());
    canvas.addEventListener('pointerleave', () => this.onLeave());
    canvas.addEventListener('click', (e) => this.onClick(e));
    if (this.zoomSpan !== null) {
      canvas.addEventListener('wheel', (e) => this.onWheel(e), { passive: false });
      canvas.addEventListener('dblclick', (e) => this.onDoubleClick(e));
    }
  }

  setTitle(t: string): void {
    this.title = t;
  }

  draw(d: PlotData): void {
    this.data = d;
    this.render();
  }

  report(): PlotReport {
    const f = this.frame;
    return {
      readout: this.readout,
      hidden: [...this.hidden].filter((l) => this.isHidden(l)),
      xRange: f ? [f.x0, f.x1] : [0, 1],
      fullXRange: f ? [f.full[0], f.full[1]] : [0, 1],
      yRange: f ? (this.log ? [10 ** f.y0, 10 ** f.y1] : [f.y0, f.y1]) : [0, 1],
      zoomed: this.zoom !== null,
      bands: (this.data.bands ?? []).map((b) => b.label),
    };
  }

  /** Client coordinates of data x at mid height of the plot area, for pointer tests. */
  clientAt(x: number): { x: number; y: number } | null {
    const f = this.frame;
    if (!f) return null;
    const r = this.canvas.getBoundingClientRect();
    return { x: r.left + f.left + ((x - f.x0) / (f.x1 - f.x0)) * f.pw, y: r.top + f.top + f.ph / 2 };
  }

  /** Client coordinates of the legend entry `label`, for pointer tests. */
  clientOfLegend(label: string): { x: number; y: number } | null {
    const b = this.legendBoxes.find((l) => l.label === label);
    if (!b) return null;
    const r = this.canvas.getBoundingClientRect();
    return { x: r.left + (b.x0 + b.x1) / 2, y: r.top + (b.y0 + b.y1) / 2 };
  }

  private local(e: { clientX: number; clientY: number }): { x: number; y: number } {
    const r = this.canvas.getBoundingClientRect();
    return { x: e.clientX - r.left, y: e.clientY - r.top };
  }

  private inPlot(p: { x: number; y: number }): boolean {
    const f = this.frame;
    return !!f && p.x >= f.left && p.x <= f.left + f.pw && p.y >= f.top && p.y <= f.top + f.ph;
  }

  private legendAt(p: { x: number; y: number }): LegendBox | undefined {
    return this.legendBoxes.find((b) => p.x >= b.x0 && p.x <= b.x1 && p.y >= b.y0 && p.y <= b.y1);
  }

  private toData(px: number): number {
    const f = this.frame!;
    return f.x0 + ((px - f.left) / f.pw) * (f.x1 - f.x0);
  }

  private onMove(e: PointerEvent): void {
    const p = this.local(e);
    this.pointer = p;
    if (this.drag && this.drag.id === e.pointerId) this.drag.to = p.x;
    this.canvas.style.cursor = this.legendAt(p) ? 'pointer' : this.inPlot(p) ? 'crosshair' : '';
    this.render();
  }

  private onDown(e: PointerEvent): void {
    const p = this.local(e);
    // Touch drags read values (and leave vertical scrolling to the page); mouse and pen drags select a range.
    if (this.zoomSpan === null || e.pointerType === 'touch' || e.button !== 0 || !this.inPlot(p)) return;
    this.drag = { id: e.pointerId, from: p.x, to: p.x };
    this.canvas.setPointerCapture(e.pointerId);
  }

  private onUp(e: PointerEvent): void {
    const d = this.drag;
    if (!d || d.id !== e.pointerId) return;
    this.drag = null;
    const f = this.frame;
    if (f && Math.abs(d.to - d.from) >= MIN_DRAG) {
      const clampPx = (x: number) => Math.min(f.left + f.pw, Math.max(f.left, x));
      const a = this.toData(clampPx(Math.min(d.from, d.to)));
      const b = this.toData(clampPx(Math.max(d.from, d.to)));
      this.setZoom(a, b);
    }
    this.render();
  }

  private onLeave(): void {
    if (this.drag) return;
    this.pointer = null;
    this.canvas.style.cursor = '';
    this.render();
  }

  private onClick(e: MouseEvent): void {
    const b = this.legendAt(this.local(e));
    if (!b) return;
    if (this.hidden.has(b.label)) this.hidden.delete(b.label);
    else this.hidden.add(b.label);
    this.render();
  }

  private onWheel(e: WheelEvent): void {
    const p = this.local(e);
    const f = this.frame;
    if (!f || !this.inPlot(p) || e.deltaY === 0) return;
    e.preventDefault();
    const lines = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1;
    const k = Math.exp(Math.max(-1, Math.min(1, e.deltaY * lines * 0.002)));
    const at = this.toData(p.x);
    this.setZoom(at - (at - f.x0) * k, at + (f.x1 - at) * k);
    this.render();
  }

  private onDoubleClick(e: MouseEvent): void {
    if (this.legendAt(this.local(e))) return;
    this.zoom = null;
    this.render();
  }

  /** Sets the zoom to [a, b] within the full range; a range as wide as the full one resets it. */
  private setZoom(a: number, b: number): void {
    const f = this.frame;
    if (!f || this.zoomSpan === null) return;
    const [lo, hi] = f.full;
    const min = Math.min(this.zoomSpan, hi - lo);
    if (b - a >= hi - lo) {
      this.zoom = null;
      return;
    }
    if (b - a < min) {
      const mid = (a + b) / 2;
      a = mid - min / 2;
      b = mid + min / 2;
    }
    if (a < lo) [a, b] = [lo, b + (lo - a)];
    if (b > hi) [a, b] = [a - (b - hi), hi];
    this.zoom = [Math.max(lo, a), Math.min(hi, b)];
  }

  /** Whether `label` is hidden; only a label with a legend entry can be, or nothing could show it again. */
  private isHidden(label: string | undefined): boolean {
    return label !== undefined && this.hidden.has(label) && (this.data.legend ?? []).some((l) => l.label === label);
  }

  private render(): void {
    const c = this.canvas;
    const r = c.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    const W = Math.max(1, r.width);
    const H = Math.max(1, r.height);
    if (c.width !== Math.round(W * dpr) || c.height !== Math.round(H * dpr)) {
      c.width = Math.round(W * dpr);
      c.height = Math.round(H * dpr);
    }
    const ctx = this.ctx;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, W, H);
    ctx.textAlign = 'left';
    ctx.textBaseline = 'alphabetic';
    const left = 52;
    const right = 10;
    const top = 22;
    const bottom = 26;
    const pw = W - left - right;
    const ph = H - top - bottom;
    ctx.fillStyle = TEXT;
    ctx.font = '600 12px system-ui, -apple-system, Segoe UI, sans-serif';
    ctx.fillText(this.title, left, 14);
    ctx.font = FONT;
    this.legendBoxes = this.drawLegend(W - right);
    if (pw < 20 || ph < 20) {
      this.frame = null;
      this.readout = null;
      return;
    }

    const d = this.data;
    const shown = d.series.filter((s) => !this.isHidden(s.label));
    const lines = (d.hlines ?? []).filter((h) => !this.isHidden(h.label));
    const tf = (v: number) => (this.log ? Math.log10(Math.max(FLOOR, Math.abs(v))) : v);
    let x0 = Infinity;
    let x1 = -Infinity;
    for (const s of d.series) {
      for (let i = 0; i < s.x.length; i++) {
        const xv = s.x[i];
        if (!Number.isFinite(xv) || !Number.isFinite(s.y[i])) continue;
        x0 = Math.min(x0, xv);
        x1 = Math.max(x1, xv);
      }
    }
    if (d.xRange) [x0, x1] = d.xRange;
    if (!Number.isFinite(x0)) {
      x0 = 0;
      x1 = 1;
    }
    if (x1 - x0 < 1e-12) x1 = x0 + 1;
    const full: [number, number] = [x0, x1];
    if (this.zoom) {
      x0 = Math.max(full[0], this.zoom[0]);
      x1 = Math.min(full[1], this.zoom[1]);
      if (!(x1 > x0)) [x0, x1] = full;
    }
    // The y range fits the visible series within the drawn x range, so that a zoom into the tail shows its detail.
    let y0 = Infinity;
    let y1 = -Infinity;
    for (const s of shown) {
      for (let i = 0; i < s.x.length; i++) {
        const xv = s.x[i];
        const yv = s.y[i];
        if (!Number.isFinite(xv) || !Number.isFinite(yv) || xv < x0 || xv > x1) continue;
        const t = tf(yv);
        y0 = Math.min(y0, t);
        y1 = Math.max(y1, t);
      }
    }
    for (const h of lines) {
      y0 = Math.min(y0, tf(h.y));
      y1 = Math.max(y1, tf(h.y));
    }
    if (!Number.isFinite(y0)) {
      y0 = -1;
      y1 = 1;
    }
    if (this.log) {
      y0 = Math.floor(y0);
      y1 = Math.ceil(y1);
      if (y1 - y0 < 1) y1 = y0 + 1;
    } else {
      const pad = (y1 - y0) * 0.08 || Math.max(1, Math.abs(y0) * 0.1);
      y0 -= pad;
      y1 += pad;
    }
    this.frame = { left, top, pw, ph, x0, x1, y0, y1, full };
    const sx = (x: number) => left + ((x - x0) / (x1 - x0)) * pw;
    const sy = (t: number) => top + ph - ((t - y0) / (y1 - y0)) * ph;

    // Grid and ticks.
    ctx.strokeStyle = GRID;
    ctx.lineWidth = 1;
    ctx.fillStyle = TEXT;
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    const yt = this.log ? logTicks(y0, y1) : niceTicks(y0, y1, Math.max(2, Math.floor(ph / 28)));
    for (const t of yt) {
      const y = Math.round(sy(t)) + 0.5;
      ctx.beginPath();
      ctx.moveTo(left, y);
      ctx.lineTo(left + pw, y);
      ctx.stroke();
      ctx.fillText(this.log ? `1e${t}` : fmt(t), left - 5, y);
    }
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    for (const t of niceTicks(x0, x1, Math.max(2, Math.floor(pw / 60)))) {
      const x = Math.round(sx(t)) + 0.5;
      ctx.beginPath();
      ctx.moveTo(x, top);
      ctx.lineTo(x, top + ph);
      ctx.stroke();
      ctx.fillText(fmt(t), x, top + ph + 4);
    }
    ctx.textAlign = 'right';
    ctx.fillText(this.zoom ? `${this.xLabel} (zoomed: double-click resets)` : this.xLabel, left + pw, top + ph + 14);
    ctx.strokeStyle = AXIS;
    ctx.strokeRect(left + 0.5, top + 0.5, pw, ph);

    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, pw, ph);
    ctx.clip();
    ctx.textAlign = 'left';
    ctx.textBaseline = 'top';
    for (const b of d.bands ?? []) {
      ctx.fillStyle = b.colour;
      ctx.fillRect(sx(b.x0), top, sx(b.x1) - sx(b.x0), ph);
      ctx.fillStyle = TEXT;
      ctx.fillText(b.label, sx(b.x0) + 3, top + 2);
    }
    for (const h of lines) {
      ctx.strokeStyle = h.colour;
      ctx.setLineDash(h.dash ?? [5, 4]);
      ctx.lineWidth = 1.25;
      const y = sy(tf(h.y));
      ctx.beginPath();
      ctx.moveTo(left, y);
      ctx.lineTo(left + pw, y);
      ctx.stroke();
    }
    ctx.setLineDash([]);
    for (const s of shown) {
      // Only the samples in the drawn range (and one either side, so lines reach the edges) count towards the stride.
      const [i0, i1] = sampleSpan(s.x, x0, x1);
      ctx.strokeStyle = s.colour;
      ctx.lineWidth = s.width ?? 1.5;
      ctx.setLineDash(s.dash ?? []);
      ctx.beginPath();
      let pen = false;
      const stride = Math.max(1, Math.floor((i1 - i0) / (pw * 2)));
      for (let i = i0; i < i1; i += stride) {
        const xv = s.x[i];
        const yv = s.y[i];
        if (!Number.isFinite(xv) || !Number.isFinite(yv)) {
          pen = false;
          continue;
        }
        const px = sx(xv);
        const py = sy(tf(yv));
        if (pen) ctx.lineTo(px, py);
        else ctx.moveTo(px, py);
        pen = true;
      }
      ctx.stroke();
      if (i1 - i0 <= 60) {
        ctx.fillStyle = s.colour;
        for (let i = i0; i < i1; i++) {
          if (!Number.isFinite(s.y[i])) continue;
          ctx.beginPath();
          ctx.arc(sx(s.x[i]), sy(tf(s.y[i])), 2, 0, 2 * Math.PI);
          ctx.fill();
        }
      }
    }
    ctx.setLineDash([]);
    if (d.marker !== undefined && d.marker !== null && Number.isFinite(d.marker)) {
      ctx.strokeStyle = '#0f172a';
      ctx.globalAlpha = 0.35;
      ctx.lineWidth = 1;
      const x = Math.round(sx(d.marker)) + 0.5;
      ctx.beginPath();
      ctx.moveTo(x, top);
      ctx.lineTo(x, top + ph);
      ctx.stroke();
      ctx.globalAlpha = 1;
    }
    if (this.drag && Math.abs(this.drag.to - this.drag.from) >= MIN_DRAG) {
      ctx.fillStyle = 'rgba(37, 99, 235, 0.12)';
      ctx.fillRect(Math.min(this.drag.from, this.drag.to), top, Math.abs(this.drag.to - this.drag.from), ph);
    }
    ctx.restore();

    const p = this.pointer;
    this.readout = p && this.inPlot(p) && !this.drag ? this.readAt(shown, this.toData(p.x)) : null;
    if (this.readout) this.drawReadout(this.readout, sx, (y) => sy(tf(y)));
  }

  /** The read-out at the sample nearest to data x over all shown series. */
  private readAt(shown: Series[], x: number): Readout | null {
    let best = NaN;
    for (const s of shown) {
      const i = nearest(s.x, x);
      if (i >= 0 && Number.isFinite(s.y[i]) && !(Math.abs(s.x[i] - x) >= Math.abs(best - x))) best = s.x[i];
    }
    if (!Number.isFinite(best)) return null;
    const f = this.frame!;
    const tol = (f.x1 - f.x0) * 1e-9;
    const values: Readout['values'] = [];
    shown.forEach((s, n) => {
      const i = nearest(s.x, best);
      if (i < 0 || Math.abs(s.x[i] - best) > tol || !Number.isFinite(s.y[i])) return;
      const y = s.y[i];
      values.push({ label: s.label ?? `series ${n + 1}`, colour: s.colour, y, text: fmtValue(y) });
    });
    return { x: best, heading: this.xText(best), values };
  }

  private drawReadout(r: Readout, sx: (x: number) => number, sy: (y: number) => number): void {
    const ctx = this.ctx;
    const f = this.frame!;
    const gx = Math.round(sx(r.x)) + 0.5;
    ctx.save();
    ctx.strokeStyle = '#0f172a';
    ctx.lineWidth = 1;
    ctx.setLineDash([3, 3]);
    ctx.beginPath();
    ctx.moveTo(gx, f.top);
    ctx.lineTo(gx, f.top + f.ph);
    ctx.stroke();
    ctx.setLineDash([]);
    for (const v of r.values) {
      ctx.fillStyle = '#fff';
      ctx.strokeStyle = v.colour;
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(gx, Math.min(f.top + f.ph, Math.max(f.top, sy(v.y))), 3.5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
    ctx.font = FONT;
    ctx.textBaseline = 'middle';
    ctx.textAlign = 'left';
    const rows = [r.heading, ...r.values.map((v) => `${v.label}: ${v.text}`)];
    const lh = 14;
    const w = Math.max(...rows.map((t) => ctx.measureText(t).width)) + 26;
    const h = rows.length * lh + 6;
    const bx = gx + 8 + w <= f.left + f.pw ? gx + 8 : Math.max(f.left, gx - 8 - w);
    const by = f.top + 4;
    ctx.fillStyle = 'rgba(255, 255, 255, 0.92)';
    ctx.strokeStyle = AXIS;
    ctx.lineWidth = 1;
    ctx.fillRect(bx, by, w, h);
    ctx.strokeRect(bx + 0.5, by + 0.5, w - 1, h - 1);
    rows.forEach((t, i) => {
      const y = by + 3 + lh * (i + 0.5);
      if (i > 0) {
        ctx.fillStyle = r.values[i - 1].colour;
        ctx.fillRect(bx + 6, y - 1.5, 10, 3);
      }
      ctx.fillStyle = i === 0 ? '#0f172a' : TEXT;
      ctx.fillText(t, bx + (i === 0 ? 6 : 20), y);
    });
    ctx.restore();
  }

  /** Draws the legend right-aligned in the title row; returns each entry's hit box. */
  private drawLegend(rightEdge: number): LegendBox[] {
    const ctx = this.ctx;
    const boxes: LegendBox[] = [];
    let lx = rightEdge;
    ctx.font = FONT;
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    for (const item of [...(this.data.legend ?? [])].reverse()) {
      const w = ctx.measureText(item.label).width;
      const off = this.isHidden(item.label);
      ctx.fillStyle = off ? MUTED : TEXT;
      ctx.fillText(item.label, lx, 11);
      ctx.fillStyle = off ? MUTED : item.colour;
      ctx.fillRect(lx - w - 14, 9, 10, 3);
      if (off) {
        ctx.strokeStyle = MUTED;
        ctx.lineWidth = 1;
        ctx.beginPath();
        ctx.moveTo(lx - w - 1, 11.5);
        ctx.lineTo(lx + 1, 11.5);
        ctx.stroke();
      }
      boxes.push({ label: item.label, x0: lx - w - 18, x1: lx + 4, y0: 0, y1: 21 });
      lx -= w + 24;
    }
    return boxes;
  }
}

/** Index of the sample of ascending `xs` nearest to x (-1 when empty). */
function nearest(xs: ArrayLike<number>, x: number): number {
  const n = xs.length;
  if (n === 0) return -1;
  let lo = 0;
  let hi = n - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (xs[mid] <= x) lo = mid;
    else hi = mid;
  }
  return Math.abs(xs[hi] - x) < Math.abs(xs[lo] - x) ? hi : lo;
}

/** The index range [i0, i1) of ascending `xs` that covers [a, b], with one sample either side. */
function sampleSpan(xs: ArrayLike<number>, a: number, b: number): [number, number] {
  const n = xs.length;
  if (n === 0) return [0, 0];
  let i0 = nearest(xs, a);
  let i1 = nearest(xs, b);
  i0 = Math.max(0, xs[i0] > a ? i0 - 1 : i0);
  i1 = Math.min(n, (xs[i1] < b ? i1 + 1 : i1) + 1);
  return [i0, i1];
}

/** The read-out's figures, with the status line's precision for J. */
function fmtValue(v: number): string {
  if (v === 0) return '0';
  const a = Math.abs(v);
  return a >= 1e5 || a < 1e-2 ? v.toExponential(4) : v.toPrecision(6);
}

function fmt(v: number): string {
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e4 || a < 1e-3) return v.toExponential(0);
  return String(Number(v.toPrecision(4)));
}

function logTicks(a: number, b: number): number[] {
  const out: number[] = [];
  const span = b - a;
  const step = Math.max(1, Math.ceil(span / 5));
  for (let t = Math.ceil(a); t <= b; t += step) out.push(t);
  return out;
}

export function niceTicks(a: number, b: number, count: number): number[] {
  const span = b - a;
  if (!(span > 0)) return [a];
  const raw = span / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const norm = raw / mag;
  const step = (norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10) * mag;
  const out: number[] = [];
  for (let t = Math.ceil(a / step) * step; t <= b + step * 1e-9; t += step) out.push(Math.abs(t) < step * 1e-9 ? 0 : t);
  return out;
}

/** Distinct colours for joints 1–8 in u(t), q(t). */
export const JOINT_COLOURS = ['#2563eb', '#dc2626', '#059669', '#d97706', '#7c3aed', '#0891b2', '#db2777', '#4b5563'];
