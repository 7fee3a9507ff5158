// Small canvas line plots (no library: a few hundred lines stay lighter
// than any charting package): J and constraint violation per iteration on a
// log scale, and u(t), q(t) of the shown iteration with the torque limits.

export interface Series {
  x: ArrayLike<number>;
  y: ArrayLike<number>;
  colour: string;
  width?: number;
  dash?: number[];
  label?: string;
}

export interface HLine {
  y: number;
  colour: string;
  dash?: number[];
  label?: string;
}

export interface PlotData {
  series: Series[];
  hlines?: HLine[];
  /** A vertical marker (the shown time or iteration). */
  marker?: number | null;
  xRange?: [number, number];
  legend?: { label: string; colour: string }[];
}

const AXIS = '#94a3b8';
const TEXT = '#475569';
const GRID = '#f1f5f9';
const FLOOR = 1e-14;

export class Plot {
  readonly canvas: HTMLCanvasElement;
  private ctx: CanvasRenderingContext2D;
  private title: string;
  private log: boolean;
  private xLabel: string;
  private data: PlotData = { series: [] };

  constructor(canvas: HTMLCanvasElement, opts: { title: string; log?: boolean; xLabel: string }) {
    this.canvas = canvas;
    const ctx = canvas.getContext('2d');
    if (!ctx) throw new Error('no 2D canvas context');
    this.ctx = ctx;
    this.title = opts.title;
    this.log = opts.log ?? false;
    this.xLabel = opts.xLabel;
    new ResizeObserver(() => this.render()).observe(canvas);
  }

  setTitle(t: string): void {
    this.title = t;
  }

  draw(d: PlotData): void {
    this.data = d;
    this.render();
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
    ctx.font = '11px system-ui, -apple-system, Segoe UI, sans-serif';
    const left = 52;
    const right = 10;
    const top = 22;
    const bottom = 26;
    const pw = W - left - right;
    const ph = H - top - bottom;
    ctx.fillStyle = TEXT;
    ctx.font = '600 12px system-ui, -apple-system, Segoe UI, sans-serif';
    ctx.fillText(this.title, left, 14);
    ctx.font = '11px system-ui, -apple-system, Segoe UI, sans-serif';
    if (pw < 20 || ph < 20) return;

    const d = this.data;
    const tf = (v: number) => (this.log ? Math.log10(Math.max(FLOOR, Math.abs(v))) : v);
    let x0 = Infinity;
    let x1 = -Infinity;
    let y0 = Infinity;
    let y1 = -Infinity;
    for (const s of d.series) {
      for (let i = 0; i < s.x.length; i++) {
        const xv = s.x[i];
        const yv = s.y[i];
        if (!Number.isFinite(xv) || !Number.isFinite(yv)) continue;
        x0 = Math.min(x0, xv);
        x1 = Math.max(x1, xv);
        const t = tf(yv);
        y0 = Math.min(y0, t);
        y1 = Math.max(y1, t);
      }
    }
    for (const h of d.hlines ?? []) {
      y0 = Math.min(y0, tf(h.y));
      y1 = Math.max(y1, tf(h.y));
    }
    if (d.xRange) [x0, x1] = d.xRange;
    if (!Number.isFinite(x0)) {
      x0 = 0;
      x1 = 1;
    }
    if (!Number.isFinite(y0)) {
      y0 = this.log ? -1 : -1;
      y1 = 1;
    }
    if (x1 - x0 < 1e-12) x1 = x0 + 1;
    if (this.log) {
      y0 = Math.floor(y0);
      y1 = Math.ceil(y1);
      if (y1 - y0 < 1) y1 = y0 + 1;
    } else {
      const pad = (y1 - y0) * 0.08 || Math.max(1, Math.abs(y0) * 0.1);
      y0 -= pad;
      y1 += pad;
    }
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
    ctx.fillText(this.xLabel, left + pw, top + ph + 14);
    ctx.strokeStyle = AXIS;
    ctx.strokeRect(left + 0.5, top + 0.5, pw, ph);

    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, pw, ph);
    ctx.clip();
    for (const h of d.hlines ?? []) {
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
    for (const s of d.series) {
      ctx.strokeStyle = s.colour;
      ctx.lineWidth = s.width ?? 1.5;
      ctx.setLineDash(s.dash ?? []);
      ctx.beginPath();
      let pen = false;
      const stride = Math.max(1, Math.floor(s.x.length / (pw * 2)));
      for (let i = 0; i < s.x.length; i += stride) {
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
      if (s.x.length <= 60) {
        ctx.fillStyle = s.colour;
        for (let i = 0; i < s.x.length; i++) {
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
    ctx.restore();

    // Legend, right-aligned in the title row.
    let lx = W - right;
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    for (const item of [...(d.legend ?? [])].reverse()) {
      const w = ctx.measureText(item.label).width;
      ctx.fillStyle = TEXT;
      ctx.fillText(item.label, lx, 11);
      ctx.fillStyle = item.colour;
      ctx.fillRect(lx - w - 14, 9, 10, 3);
      lx -= w + 24;
    }
  }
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
