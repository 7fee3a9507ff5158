// The arm canvas: crisp on high-DPI screens (the backing store follows
// devicePixelRatio and the element's size through a ResizeObserver), world
// coordinates in metres with y up: an arm's first joint at the centre, a
// character's start and goal poses in view above the ground line.
// Draws the start and goal poses as ghosts (an arm's goal with drag
// handles), the via-points, the obstacles with their margin, the path of
// the end effector (a character's root) of the shown trajectory, a fading
// trail of earlier iterations, and the body itself: links, joints, centres
// of mass and contact points.

import type { Flight } from './flight';
import { extent, figure, type Figure, type Model } from './figure';
import { jointPositions, reach, type Pt } from './problem';
import type { Block, Chain, Obstacle, ViaPoint } from './types';

export interface ArmTrajectory {
  xs: Float64Array;
  nx: number;
  /** Index of the shown state, fractional between steps. */
  at: number;
  colour: string;
  label?: string;
}

export interface TrailEntry {
  xs: Float64Array;
  nx: number;
  alpha: number;
  colour: string;
  /** Line width, px (default 1.5). */
  width?: number;
}

export type Handle =
  | { kind: 'ee' }
  | { kind: 'joint'; link: number }
  | { kind: 'via'; index: number }
  | { kind: 'landing' }
  /** An obstacle's centre (drag to move it) or its rim or corner (drag to resize it). */
  | { kind: 'obstacle' | 'obstacle-size'; index: number };

export interface Scene {
  model: Model;
  start: number[];
  goal: number[];
  via: ViaPoint[];
  /** A character's blocks on the ground. */
  ground?: Block[];
  /** Keep-out shapes and the clearance every link keeps from them, m. */
  obstacles?: Obstacle[];
  margin?: number;
  dt: number;
  arms: ArmTrajectory[];
  trail: TrailEntry[];
  /** Show an arm's goal drag handles. */
  editable: boolean;
  /** A character's landing spot (its root's terminal x, m), shown as a handle on the ground line. */
  landing?: number;
  /** Show the obstacles' move and resize handles. */
  obstaclesEditable?: boolean;
  hover: Handle | null;
  active: Handle | null;
  /** A short message drawn on the canvas (e.g. a failed solve). */
  banner: string | null;
  /** Draw the start ghost (default true; live mode has no start). */
  showStart?: boolean;
  /** Force arrows (live mode's push), world coordinates. */
  arrows?: Arrow[];
  /** A character's ground forces at the shown step, drawn on `arms[arm]`'s contact points. */
  forces?: GroundForces;
  /** The shown trajectory's flights: its centre of mass and the ballistic arc (flight.ts). */
  flights?: Flight[];
  /** A character's camera follows its root (`arms[0]`'s) where the whole motion would draw it small. */
  follow?: boolean;
}

export interface GroundForces {
  arm: number;
  /** The character's weight Σ m_i g, N: an arrow of one weight is `WEIGHT_PX` long. */
  weight: number;
  /** μ: held forces keep |f_x| ≤ μ f_y. */
  friction: number;
  /** The held contact points' indices, and each one's force [f_x, f_y], N. */
  held: { contact: number; force: Pt }[];
}

/** A ground force as drawn: where, how large, and whether it sits on the friction cone's edge. */
export interface DrawnForce {
  contact: number;
  at: Pt;
  force: Pt;
  onCone: boolean;
}

/** A character's camera follows its root when the motion is this many pose sizes across (`followRoot`): the presets are at most 3.2, so their views stay whole. */
const FOLLOW_RATIO = 5;
/** The followed view's smaller side, in pose sizes. */
const FOLLOW_WINDOW = 3;

/** Screen length of an arrow of one body weight, px. */
const WEIGHT_PX = 90;
/** |f_x| within this many weights of μ f_y counts as on the cone's edge (the solvers meet it to 1e-8). */
const CONE_EDGE = 1e-6;

export interface Arrow {
  from: Pt;
  to: Pt;
  colour: string;
  label?: string;
}

const INK = '#1e293b';
const GOAL = '#16a34a';
const START = '#64748b';
const VIA = '#db2777';
const OBSTACLE = '#b45309';
const OBSTACLE_HANDLE = '#92400e';
const ARC = '#7c3aed';

export class ArmView {
  readonly canvas: HTMLCanvasElement;
  private ctx: CanvasRenderingContext2D;
  private cssW = 1;
  private cssH = 1;
  private dpr = 1;
  private scale = 100;
  /** The world point at the canvas centre. */
  private centre: Pt = [0, 0];
  private onResize: () => void;
  /** Scene geometry last drawn, for hit tests. */
  private last: Scene | null = null;
  /** The ground forces last drawn. */
  private forces: DrawnForce[] = [];

  constructor(canvas: HTMLCanvasElement, onResize: () => void) {
    this.canvas = canvas;
    const ctx = canvas.getContext('2d');
    if (!ctx) throw new Error('no 2D canvas context');
    this.ctx = ctx;
    this.onResize = onResize;
    new ResizeObserver(() => this.resize()).observe(canvas);
    window.matchMedia?.(`(resolution: ${window.devicePixelRatio}dppx)`).addEventListener?.('change', () => this.resize());
    this.resize();
  }

  /** The half size the view holds during a drag (`fit`), and the last one drawn. */
  private held: number | null = null;
  private half = 1;

  resize(): void {
    const r = this.canvas.getBoundingClientRect();
    this.cssW = Math.max(1, r.width);
    this.cssH = Math.max(1, r.height);
    this.dpr = window.devicePixelRatio || 1;
    const w = Math.round(this.cssW * this.dpr);
    const h = Math.round(this.cssH * this.dpr);
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    this.onResize();
  }

  /**
   * Fits the view to the scene's extent; returns the extent's half size, m.
   * While a handle is dragged the view holds still: a character's goal
   * moves its extent, and a view that followed would move the world under
   * the pointer.
   */
  private fit(s: Scene): number {
    if (s.active && this.held !== null) return this.held;
    this.held = null;
    this.half = this.fitExtent(s);
    if (s.active) this.held = this.half;
    return this.half;
  }

  /**
   * Holds the view as last drawn, from the press that starts a drag: the
   * drag's first move can change the goal before a frame draws it active.
   */
  hold(): void {
    this.held = this.half;
  }

  private fitExtent(s: Scene): number {
    const box = extent(s.model, s.start, s.goal);
    const [x0, y0, x1, y1] = box;
    const w = Math.max(x1 - x0, 1e-3);
    const h = Math.max(y1 - y0, 1e-3);
    // An arm's box is its reach circle's; a character's poses get room to move.
    const room = s.model.kind === 'arm' ? 1.12 : 1.5;
    this.scale = Math.min(this.cssW / (w * room), this.cssH / (h * room));
    this.centre = [(x0 + x1) / 2, (y0 + y1) / 2];
    if (s.follow && s.model.kind === 'character' && s.arms[0]) this.followRoot(s, box);
    return Math.max(w, h) / 2;
  }

  /**
   * The camera on a character's root: where the start-to-goal box is more
   * than `FOLLOW_RATIO` times the start pose's size, the whole motion would
   * draw the body small, so the view frames a window `FOLLOW_WINDOW` poses
   * wide about the shown root instead, its floor as the fixed view's.
   */
  private followRoot(s: Scene, box: [number, number, number, number]): void {
    const [px0, py0, px1, py1] = extent(s.model, s.start, s.start);
    const size = Math.max(px1 - px0, py1 - py0, 1e-3);
    if (Math.max(box[2] - box[0], box[3] - box[1]) <= FOLLOW_RATIO * size) return;
    const a = s.arms[0];
    const root = figure(s.model, stateAt(a.xs, a.nx, a.at)).tip;
    const window = FOLLOW_WINDOW * size;
    this.scale = Math.min(this.cssW, this.cssH) / window;
    const halfH = this.cssH / (2 * this.scale);
    this.centre = [root[0] + (px0 + px1) / 2 - s.start[0], Math.max(root[1] + (py0 + py1) / 2 - s.start[1], box[1] + 0.9 * halfH)];
  }

  /** World point (metres) to CSS pixels. */
  toScreen(p: Pt): Pt {
    return [this.cssW / 2 + (p[0] - this.centre[0]) * this.scale, this.cssH / 2 - (p[1] - this.centre[1]) * this.scale];
  }

  /** Client coordinates of a pointer event to world metres. */
  toWorld(clientX: number, clientY: number): Pt {
    const r = this.canvas.getBoundingClientRect();
    return [this.centre[0] + (clientX - r.left - this.cssW / 2) / this.scale, this.centre[1] - (clientY - r.top - this.cssH / 2) / this.scale];
  }

  /** Screen position of a handle of the last drawn scene. */
  handlePositions(): { handle: Handle; at: Pt; r: number }[] {
    const s = this.last;
    if (!s) return [];
    const out: { handle: Handle; at: Pt; r: number }[] = [];
    s.via.forEach((v, index) => {
      if (v.kind === 'end-effector') out.push({ handle: { kind: 'via', index }, at: this.toScreen([v.x, v.y]), r: 10 });
    });
    if (s.editable && s.model.kind === 'arm') {
      const pts = jointPositions(s.model.chain, s.goal);
      for (let i = 0; i + 1 < s.model.chain.links.length; i++) out.push({ handle: { kind: 'joint', link: i }, at: this.toScreen(pts[i + 1]), r: 11 });
      out.push({ handle: { kind: 'ee' }, at: this.toScreen(pts[pts.length - 1]), r: 14 });
    }
    if (s.landing !== undefined) out.push({ handle: { kind: 'landing' }, at: this.toScreen([s.landing, 0]), r: 12 });
    if (s.obstaclesEditable) {
      (s.obstacles ?? []).forEach((o, index) => {
        const [cx, cy] = o.centre;
        const rim: Pt = o.kind === 'circle' ? [cx + o.size[0], cy] : [cx + o.size[0], cy + o.size[1]];
        out.push({ handle: { kind: 'obstacle', index }, at: this.toScreen([cx, cy]), r: 8 });
        out.push({ handle: { kind: 'obstacle-size', index }, at: this.toScreen(rim), r: 7 });
      });
    }
    return out;
  }

  /** The pose of each trajectory the last scene showed, at its shown time. */
  /** The flights the canvas last drew. */
  shownFlights(): Flight[] {
    return this.last?.flights ?? [];
  }

  /** The ground forces the canvas last drew. */
  shownForces(): DrawnForce[] {
    return this.forces;
  }

  shownFigures(): Figure[] {
    const s = this.last;
    return s ? s.arms.map((a) => figure(s.model, stateAt(a.xs, a.nx, a.at))) : [];
  }

  /** The handle under a client point, goal handles first. */
  hit(clientX: number, clientY: number): Handle | null {
    const r = this.canvas.getBoundingClientRect();
    const x = clientX - r.left;
    const y = clientY - r.top;
    let best: Handle | null = null;
    let bestD = Infinity;
    for (const h of this.handlePositions()) {
      const d = Math.hypot(h.at[0] - x, h.at[1] - y);
      const slack = h.handle.kind === 'via' ? 0 : 6; // generous for touch
      if (d <= h.r + slack && (d < bestD || (best?.kind === 'via' && h.handle.kind !== 'via'))) {
        best = h.handle;
        bestD = d;
      }
    }
    return best;
  }

  draw(s: Scene): void {
    this.last = s;
    const ctx = this.ctx;
    const half = this.fit(s);
    ctx.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    ctx.clearRect(0, 0, this.cssW, this.cssH);
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, this.cssW, this.cssH);
    const m = s.model;
    this.grid(half);
    const n = m.kind === 'arm' ? m.chain.links.length : m.tree.bodies.length;
    const size = m.kind === 'arm' ? 0.06 : 0.02;
    const lw = Math.max(3, Math.min(12, this.scale * size * (2 / Math.max(2, n)) ** 0.5));

    if (m.kind === 'arm') this.reachCircle(m.chain);
    else this.ground(s.ground ?? []);

    for (const o of s.obstacles ?? []) this.obstacle(o, s.margin ?? 0);

    // Ghosts.
    if (s.showStart ?? true) {
      this.arm(m, s.start, 0, { colour: START, alpha: 0.28, width: lw, com: false });
      this.label(figure(m, s.start).tip, 'start', START);
    }
    this.arm(m, s.goal, 0, { colour: GOAL, alpha: 0.35, width: lw, com: false });
    this.label(figure(m, s.goal).tip, 'goal', GOAL);

    // Trail of earlier iterations, then the shown paths.
    for (const t of s.trail) this.path(t.xs, t.nx, m, t.colour, t.alpha, t.width ?? 1.5);
    for (const a of s.arms) this.path(a.xs, a.nx, m, a.colour, 0.9, 2.25);

    for (const f of s.flights ?? []) this.flight(f);

    // Via-points.
    s.via.forEach((v, i) => this.via(s, v, i, lw));

    // The arms at the shown time.
    for (const a of s.arms) {
      const q = stateAt(a.xs, a.nx, a.at);
      this.arm(m, q, 0, { colour: a.colour, alpha: 1, width: lw, com: true });
    }

    this.forces = [];
    const shown = s.forces && s.arms[s.forces.arm];
    if (s.forces && shown) this.groundForces(figure(m, stateAt(shown.xs, shown.nx, shown.at)), s.forces);
    for (const a of s.arrows ?? []) this.arrow(a);
    if (s.editable || s.landing !== undefined || s.obstaclesEditable) this.handles(s);
    if (s.banner) this.bannerText(s.banner);
  }

  /**
   * Each held contact point's friction cone, a faint wedge of half angle
   * atan μ about the normal, and its force as an arrow scaled to the
   * body's weight: red where it sits on the cone's edge (the friction
   * constraint active), green inside it.
   */
  /** A flight: the ballistic arc dashed, the centre of mass at each step a dot, labelled at the apex. */
  private flight(f: Flight): void {
    const ctx = this.ctx;
    ctx.save();
    ctx.strokeStyle = ARC;
    ctx.fillStyle = ARC;
    ctx.lineWidth = 1.5;
    ctx.setLineDash([6, 4]);
    ctx.beginPath();
    f.arc.forEach((p, i) => {
      const [x, y] = this.toScreen(p);
      if (i === 0) ctx.moveTo(x, y);
      else ctx.lineTo(x, y);
    });
    ctx.stroke();
    ctx.setLineDash([]);
    for (const p of f.com) {
      const [x, y] = this.toScreen(p);
      ctx.beginPath();
      ctx.arc(x, y, 1.6, 0, 2 * Math.PI);
      ctx.fill();
    }
    ctx.restore();
    const apex = f.arc.reduce((a, b) => (b[1] > a[1] ? b : a));
    this.label(apex, 'centre of mass: ballistic arc', ARC);
  }

  private groundForces(f: Figure, g: GroundForces): void {
    const ctx = this.ctx;
    const perN = WEIGHT_PX / this.scale / Math.max(g.weight, 1e-9);
    for (const { contact, force } of g.held) {
      const at = f.contacts[contact];
      if (!at) continue;
      const [fx, fy] = force;
      const onCone = fy > 0 && Math.abs(fx) >= g.friction * fy - CONE_EDGE * g.weight;
      this.forces.push({ contact, at, force, onCone });
      const p = this.toScreen(at);
      const side = WEIGHT_PX / Math.hypot(1, g.friction);
      ctx.save();
      ctx.fillStyle = '#0ea5e9';
      ctx.globalAlpha = 0.12;
      ctx.beginPath();
      ctx.moveTo(p[0], p[1]);
      ctx.lineTo(p[0] - side * g.friction, p[1] - side);
      ctx.lineTo(p[0] + side * g.friction, p[1] - side);
      ctx.closePath();
      ctx.fill();
      ctx.restore();
      this.arrow({ from: at, to: [at[0] + fx * perN, at[1] + fy * perN], colour: onCone ? '#dc2626' : '#0d9488' });
    }
  }

  private arrow(a: Arrow): void {
    const ctx = this.ctx;
    const p = this.toScreen(a.from);
    const q = this.toScreen(a.to);
    const len = Math.hypot(q[0] - p[0], q[1] - p[1]);
    if (len < 2) return;
    const ux = (q[0] - p[0]) / len;
    const uy = (q[1] - p[1]) / len;
    const head = Math.min(14, len * 0.5);
    ctx.save();
    ctx.strokeStyle = a.colour;
    ctx.fillStyle = a.colour;
    ctx.lineWidth = 2.5;
    ctx.lineCap = 'round';
    ctx.beginPath();
    ctx.moveTo(p[0], p[1]);
    ctx.lineTo(q[0] - ux * head * 0.8, q[1] - uy * head * 0.8);
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(q[0], q[1]);
    ctx.lineTo(q[0] - ux * head - uy * head * 0.45, q[1] - uy * head + ux * head * 0.45);
    ctx.lineTo(q[0] - ux * head + uy * head * 0.45, q[1] - uy * head - ux * head * 0.45);
    ctx.closePath();
    ctx.fill();
    ctx.restore();
    if (a.label) this.label(a.to, a.label, a.colour);
  }

  /** The link (0-based) whose segment passes within `slack` px of a client point, for pushes. */
  hitLink(chain: Chain, q: ArrayLike<number>, clientX: number, clientY: number, slack = 12): number | null {
    const r = this.canvas.getBoundingClientRect();
    const x = clientX - r.left;
    const y = clientY - r.top;
    const pts = jointPositions(chain, q).map((p) => this.toScreen(p));
    let best: number | null = null;
    let bestD = slack;
    for (let i = 0; i + 1 < pts.length; i++) {
      const [ax, ay] = pts[i];
      const [bx, by] = pts[i + 1];
      const L2 = (bx - ax) ** 2 + (by - ay) ** 2 || 1;
      const t = Math.max(0, Math.min(1, ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / L2));
      const d = Math.hypot(x - (ax + t * (bx - ax)), y - (ay + t * (by - ay)));
      if (d <= bestD) {
        best = i;
        bestD = d;
      }
    }
    return best;
  }

  private reachCircle(chain: Chain): void {
    const ctx = this.ctx;
    ctx.save();
    ctx.strokeStyle = '#e2e8f0';
    ctx.setLineDash([4, 6]);
    ctx.lineWidth = 1;
    ctx.beginPath();
    const o = this.toScreen([0, 0]);
    ctx.arc(o[0], o[1], reach(chain) * this.scale, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.restore();
  }

  /** The ground y = 0 with the half plane below it shaded, and its blocks. */
  private ground(blocks: Block[]): void {
    const ctx = this.ctx;
    const y = Math.round(this.toScreen([0, 0])[1]) + 0.5;
    ctx.save();
    ctx.fillStyle = '#f1f5f9';
    ctx.fillRect(0, y, this.cssW, this.cssH - y);
    ctx.strokeStyle = '#475569';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(0, y);
    ctx.lineTo(this.cssW, y);
    for (const b of blocks) {
      const [l, top] = this.toScreen([b.x[0], b.height]);
      const r = this.toScreen([b.x[1], 0])[0];
      ctx.fillRect(l, top, r - l, y - top);
      ctx.rect(l, top, r - l, y - top);
    }
    ctx.stroke();
    ctx.restore();
  }

  /** Grid lines on round multiples of a step fit to a scene of half size R, metres. */
  private grid(R: number): void {
    const ctx = this.ctx;
    const stepM = R > 4 ? 1 : R > 1.5 ? 0.5 : R > 0.4 ? 0.25 : 0.1;
    ctx.save();
    ctx.strokeStyle = '#f1f5f9';
    ctx.lineWidth = 1;
    const [hw, hh] = [this.cssW / 2 / this.scale, this.cssH / 2 / this.scale];
    const [wx0, wx1, wy0, wy1] = [this.centre[0] - hw, this.centre[0] + hw, this.centre[1] - hh, this.centre[1] + hh];
    ctx.beginPath();
    for (let k = Math.ceil(wx0 / stepM); k * stepM <= wx1; k++) {
      const p = this.toScreen([k * stepM, 0]);
      ctx.moveTo(Math.round(p[0]) + 0.5, 0);
      ctx.lineTo(Math.round(p[0]) + 0.5, this.cssH);
    }
    for (let k = Math.ceil(wy0 / stepM); k * stepM <= wy1; k++) {
      const p = this.toScreen([0, k * stepM]);
      ctx.moveTo(0, Math.round(p[1]) + 0.5);
      ctx.lineTo(this.cssW, Math.round(p[1]) + 0.5);
    }
    ctx.stroke();
    // Gravity arrow and scale bar.
    ctx.fillStyle = '#94a3b8';
    ctx.strokeStyle = '#94a3b8';
    ctx.font = '11px system-ui, sans-serif';
    const gx = 18;
    const gy = 18;
    ctx.beginPath();
    ctx.moveTo(gx, gy);
    ctx.lineTo(gx, gy + 26);
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(gx - 4, gy + 20);
    ctx.lineTo(gx, gy + 28);
    ctx.lineTo(gx + 4, gy + 20);
    ctx.fill();
    ctx.fillText('g', gx + 7, gy + 18);
    const bar = stepM * this.scale;
    const by = this.cssH - 16;
    ctx.beginPath();
    ctx.moveTo(14, by);
    ctx.lineTo(14 + bar, by);
    ctx.moveTo(14, by - 4);
    ctx.lineTo(14, by + 4);
    ctx.moveTo(14 + bar, by - 4);
    ctx.lineTo(14 + bar, by + 4);
    ctx.stroke();
    ctx.fillText(`${stepM} m`, 18 + bar, by + 4);
    ctx.restore();
  }

  /** The body at q = xs[offset …]: its segments, joints, tip (an arm's end effector), mount and contact points, and centres of mass if `o.com`. */
  private arm(m: Model, q: ArrayLike<number>, offset: number, o: { colour: string; alpha: number; width: number; com: boolean }): void {
    const ctx = this.ctx;
    const f = figure(m, q, offset);
    const screen = (ps: Pt[]) => ps.map((p) => this.toScreen(p));
    ctx.save();
    ctx.globalAlpha = o.alpha;
    ctx.lineCap = 'round';
    ctx.lineJoin = 'round';
    ctx.strokeStyle = o.colour;
    ctx.lineWidth = o.width;
    ctx.beginPath();
    for (const [a, b] of f.segments.map(screen)) {
      ctx.moveTo(a[0], a[1]);
      ctx.lineTo(b[0], b[1]);
    }
    ctx.stroke();
    // Joints.
    const jr = Math.max(2.5, o.width * 0.55);
    ctx.lineWidth = Math.max(1.5, o.width * 0.3);
    for (const j of screen(f.joints)) {
      ctx.beginPath();
      ctx.arc(j[0], j[1], jr, 0, 2 * Math.PI);
      ctx.fillStyle = '#ffffff';
      ctx.fill();
      ctx.stroke();
    }
    // An arm's end effector; a character's contact points.
    ctx.fillStyle = o.colour;
    for (const e of screen(m.kind === 'arm' ? [f.tip] : f.contacts)) {
      ctx.beginPath();
      ctx.arc(e[0], e[1], jr * 0.9, 0, 2 * Math.PI);
      ctx.fill();
    }
    // Base mount.
    if (o.alpha === 1 && f.base) {
      const b = this.toScreen(f.base);
      ctx.fillStyle = INK;
      ctx.beginPath();
      ctx.moveTo(b[0], b[1]);
      ctx.lineTo(b[0] - 9, b[1] + 14);
      ctx.lineTo(b[0] + 9, b[1] + 14);
      ctx.closePath();
      ctx.globalAlpha = 0.15;
      ctx.fill();
    }
    if (o.com) {
      // Centre-of-mass symbol: a circle with two opposite quadrants filled.
      ctx.globalAlpha = 1;
      const r = Math.max(3, o.width * 0.5);
      for (const c of screen(f.coms)) {
        ctx.beginPath();
        ctx.arc(c[0], c[1], r, 0, 2 * Math.PI);
        ctx.fillStyle = '#ffffff';
        ctx.fill();
        ctx.fillStyle = INK;
        for (const a of [0, Math.PI]) {
          ctx.beginPath();
          ctx.moveTo(c[0], c[1]);
          ctx.arc(c[0], c[1], r, a, a + Math.PI / 2);
          ctx.closePath();
          ctx.fill();
        }
        ctx.lineWidth = 1;
        ctx.strokeStyle = INK;
        ctx.beginPath();
        ctx.arc(c[0], c[1], r, 0, 2 * Math.PI);
        ctx.stroke();
      }
    }
    ctx.restore();
  }

  /** The path of the figure's tip (an arm's end effector, a character's root). */
  private path(xs: Float64Array, nx: number, m: Model, colour: string, alpha: number, width: number): void {
    const ctx = this.ctx;
    const count = Math.floor(xs.length / nx);
    if (count < 2) return;
    const stride = Math.max(1, Math.floor(count / 600));
    ctx.save();
    ctx.globalAlpha = alpha;
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.lineJoin = 'round';
    ctx.beginPath();
    for (let k = 0; k < count; k += stride) {
      const p = this.toScreen(figure(m, xs, k * nx).tip);
      if (k === 0) ctx.moveTo(p[0], p[1]);
      else ctx.lineTo(p[0], p[1]);
    }
    const e = this.toScreen(figure(m, xs, (count - 1) * nx).tip);
    ctx.lineTo(e[0], e[1]);
    ctx.stroke();
    ctx.restore();
  }

  /** A keep-out shape, filled, and the margin about it as a faint dashed outline. */
  private obstacle(o: Obstacle, margin: number): void {
    const ctx = this.ctx;
    const trace = (grow: number) => {
      ctx.beginPath();
      const c = this.toScreen([o.centre[0], o.centre[1]]);
      if (o.kind === 'circle') {
        ctx.arc(c[0], c[1], (o.size[0] + grow) * this.scale, 0, 2 * Math.PI);
      } else {
        const [w, h] = [(o.size[0] + grow) * this.scale, (o.size[1] + grow) * this.scale];
        if (grow > 0) ctx.roundRect(c[0] - w, c[1] - h, 2 * w, 2 * h, grow * this.scale);
        else ctx.rect(c[0] - w, c[1] - h, 2 * w, 2 * h);
      }
    };
    ctx.save();
    ctx.fillStyle = OBSTACLE;
    ctx.globalAlpha = 0.35;
    trace(0);
    ctx.fill();
    ctx.globalAlpha = 0.9;
    ctx.strokeStyle = OBSTACLE;
    ctx.lineWidth = 1.5;
    ctx.stroke();
    if (margin > 0) {
      ctx.globalAlpha = 0.45;
      ctx.setLineDash([3, 4]);
      ctx.lineWidth = 1;
      trace(margin);
      ctx.stroke();
    }
    ctx.restore();
  }

  private via(s: Scene, v: ViaPoint, i: number, lw: number): void {
    const ctx = this.ctx;
    const hovered = s.hover?.kind === 'via' && s.hover.index === i;
    if (v.kind === 'joints') {
      this.arm(s.model, v.q, 0, { colour: VIA, alpha: 0.3, width: lw * 0.8, com: false });
      this.label(figure(s.model, v.q).tip, `q @ ${v.time.toFixed(2)} s`, VIA);
      return;
    }
    const p = this.toScreen([v.x, v.y]);
    ctx.save();
    ctx.strokeStyle = VIA;
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.arc(p[0], p[1], hovered ? 10 : 7, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(p[0] - 11, p[1]);
    ctx.lineTo(p[0] + 11, p[1]);
    ctx.moveTo(p[0], p[1] - 11);
    ctx.lineTo(p[0], p[1] + 11);
    ctx.lineWidth = 1.25;
    ctx.stroke();
    ctx.restore();
    this.label([v.x, v.y], hovered ? 'click to remove' : `${v.time.toFixed(2)} s`, VIA);
  }

  private handles(s: Scene): void {
    const ctx = this.ctx;
    for (const h of this.handlePositions()) {
      if (h.handle.kind === 'via') continue;
      const isOn = (x: Handle | null) => JSON.stringify(x) === JSON.stringify(h.handle);
      if (h.handle.kind === 'obstacle' || h.handle.kind === 'obstacle-size') {
        ctx.save();
        ctx.strokeStyle = OBSTACLE_HANDLE;
        ctx.fillStyle = isOn(s.hover) || isOn(s.active) ? 'rgba(180,83,9,0.35)' : 'rgba(255,255,255,0.8)';
        ctx.lineWidth = 1.5;
        const r = h.r - 2;
        ctx.beginPath();
        if (h.handle.kind === 'obstacle') ctx.arc(h.at[0], h.at[1], r, 0, 2 * Math.PI);
        else ctx.rect(h.at[0] - r, h.at[1] - r, 2 * r, 2 * r);
        ctx.fill();
        ctx.stroke();
        ctx.restore();
        continue;
      }
      const hot = isOn(s.hover) || isOn(s.active);
      ctx.save();
      ctx.strokeStyle = GOAL;
      ctx.fillStyle = hot ? 'rgba(22,163,74,0.25)' : 'rgba(22,163,74,0.10)';
      ctx.lineWidth = h.handle.kind === 'ee' ? 2 : 1.5;
      if (h.handle.kind === 'joint') ctx.setLineDash([3, 3]);
      ctx.beginPath();
      ctx.arc(h.at[0], h.at[1], h.r, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
      ctx.restore();
      if (h.handle.kind === 'landing' && s.landing !== undefined) {
        // Below the ground line: the goal ghost's label is above it.
        ctx.save();
        ctx.font = '12px system-ui, -apple-system, Segoe UI, sans-serif';
        ctx.fillStyle = GOAL;
        ctx.textAlign = 'center';
        ctx.textBaseline = 'top';
        ctx.fillText(`landing x = ${s.landing.toFixed(3)} m`, h.at[0], h.at[1] + h.r + 4);
        ctx.restore();
      }
    }
  }

  private label(p: Pt, text: string, colour: string): void {
    const ctx = this.ctx;
    const s = this.toScreen(p);
    ctx.save();
    ctx.font = '12px system-ui, -apple-system, Segoe UI, sans-serif';
    ctx.fillStyle = colour;
    ctx.globalAlpha = 0.9;
    ctx.textBaseline = 'bottom';
    const right = s[0] > this.cssW - 90;
    ctx.textAlign = right ? 'right' : 'left';
    ctx.fillText(text, s[0] + (right ? -12 : 12), s[1] - 8);
    ctx.restore();
  }

  private bannerText(text: string): void {
    const ctx = this.ctx;
    ctx.save();
    ctx.font = '600 13px system-ui, sans-serif';
    const w = Math.min(this.cssW - 24, ctx.measureText(text).width + 24);
    ctx.fillStyle = 'rgba(254,242,242,0.95)';
    ctx.strokeStyle = '#fca5a5';
    ctx.beginPath();
    ctx.roundRect(this.cssW / 2 - w / 2, 12, w, 30, 6);
    ctx.fill();
    ctx.stroke();
    ctx.fillStyle = '#b91c1c';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.fillText(text, this.cssW / 2, 27, w - 16);
    ctx.restore();
  }
}

/** Joint angles at a fractional step index, linearly interpolated. */
export function stateAt(xs: Float64Array, nx: number, at: number): Float64Array {
  const count = Math.floor(xs.length / nx);
  const a = Math.max(0, Math.min(count - 1, at));
  const i = Math.min(count - 2, Math.floor(a));
  const n = nx / 2;
  if (count === 1) return xs.slice(0, n);
  const q = new Float64Array(n);
  if (i < 0) return q;
  const f = a - i;
  for (let j = 0; j < n; j++) q[j] = xs[i * nx + j] * (1 - f) + xs[(i + 1) * nx + j] * f;
  return q;
}
