// Live mode: the arm simulated by the engine (Rapier) in real time under the
// receding-horizon controller, in the engine worker. Every animation frame
// sends the frame's elapsed time (capped) as world time to simulate; the
// canvas always shows the newest state the worker posted. The user drags the
// goal (the page's goal handles, through the same IK path as offline), pushes
// a link by dragging it (a spring force from the link's centre of mass to
// the pointer, drawn as an arrow) and changes link masses in the world only.
// A small plot shows the controller's time per tick against the 16.7 ms
// budget of a 60 Hz frame.

import { el } from './dom';
import type { Arrow, Scene } from './draw';
import type { Engine } from './engine';
import { JOINT_COLOURS, Plot } from './plots';
import { comPositions, links, problemJson, type Pt } from './problem';
import type { FromEngine, Push } from './protocol';
import type { Problem } from './types';

/** Longest world time one frame may simulate, s: a stalled tab resumes instead of catching up. */
const MAX_FRAME = 0.05;
/** Push force per metre of drag, N/m, and its cap, N. */
const PUSH_STIFFNESS = 60;
const PUSH_MAX = 80;
/** Ticks kept for the plot. */
const TICKS_SHOWN = 300;
const FRAME_BUDGET_MS = 1000 / 60;
/** Automatic restarts after engine crashes, per entry into live mode. */
const MAX_RESTARTS = 3;

const LIVE_ARM = '#0f766e';
const PUSH = '#dc2626';

/** What live mode knows of the world, as the page tests read it. */
export interface LiveReport {
  active: boolean;
  /** The engine package answered (its wasm is loaded). */
  loaded: boolean;
  loadMs: number | null;
  time: number;
  ticks: number;
  goalError: number;
  state: number[];
  masses: number[];
  /** Controller ms per tick, newest last (up to TICKS_SHOWN). */
  tickMs: number[];
  framesSent: number;
  statesReceived: number;
  pushing: boolean;
  /** Readable errors of live input, newest last. */
  errors: string[];
}

const median = (v: number[]) => (v.length ? [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)] : NaN);

export class LiveMode {
  private readonly status: LiveReport = {
    active: false,
    loaded: false,
    loadMs: null,
    time: 0,
    ticks: 0,
    goalError: NaN,
    state: [],
    masses: [],
    tickMs: [],
    framesSent: 0,
    statesReceived: 0,
    pushing: false,
    errors: [],
  };
  private readonly engine: Engine;
  private problem: Problem | null = null;
  private id = 0;
  private state: Float64Array | null = null;
  private plan: Float64Array | null = null;
  private inFlight = false;
  private restarts = 0;
  private owed = 0;
  private lastNow: number | null = null;
  private push: { link: number; pointer: Pt } | null = null;
  private readonly plot: Plot;
  private plotDirty = true;
  private lastPlot = 0;
  private readonly panel = el('live-panel');
  private readonly readout = el('live-readout');
  private readonly massRow = el('live-masses');
  private readonly error = el('live-error');
  private readonly toggle = el<HTMLButtonElement>('live-toggle');

  constructor(engine: Engine) {
    this.engine = engine;
    this.plot = new Plot(el('plot-tick'), { title: 'Controller time per tick (ms)', xLabel: 'tick' });
  }

  /** A copy of the live state: world time, goal error, tick times, errors. */
  report(): LiveReport {
    const s = this.status;
    return { ...s, state: [...s.state], masses: [...s.masses], tickMs: [...s.tickMs], errors: [...s.errors] };
  }

  get active(): boolean {
    return this.status.active;
  }

  get pushing(): boolean {
    return this.push !== null;
  }

  enter(p: Problem): void {
    this.status.active = true;
    this.restarts = 0;
    this.panel.hidden = false;
    document.body.classList.add('live');
    this.showToggle();
    this.start(p);
  }

  exit(): void {
    if (!this.status.active) return;
    this.engine.post({ type: 'live-stop', id: this.id });
    this.status.active = false;
    this.panel.hidden = true;
    document.body.classList.remove('live');
    this.showToggle();
    this.push = null;
    this.status.pushing = false;
  }

  private showToggle(): void {
    const on = this.status.active;
    this.toggle.textContent = on ? 'Leave live mode' : 'Live mode';
    this.toggle.setAttribute('aria-pressed', String(on));
  }

  /** (Re)starts the session on `p`'s chain, start and goal. */
  start(p: Problem): void {
    this.problem = p;
    this.id++;
    this.state = null;
    this.plan = null;
    this.inFlight = true; // until the start state arrives
    this.owed = 0;
    this.lastNow = null;
    this.status.tickMs = [];
    this.status.errors = [];
    this.showError('');
    this.buildMasses(p);
    this.engine.post({ type: 'live-start', id: this.id, problem: problemJson(p) });
  }

  /** A problem edit while live: a new goal is a goal move, anything else restarts. */
  update(p: Problem): void {
    const old = this.problem;
    const same = (a: Problem, b: Problem) => problemJson({ ...a, goal: [] }) === problemJson({ ...b, goal: [] });
    if (old && same(old, p)) this.setGoal(p);
    else this.start(p);
  }

  setGoal(p: Problem): void {
    this.problem = p;
    this.engine.post({ type: 'live-goal', id: this.id, goal: [...p.goal] });
  }

  /** Called every animation frame while live. */
  frame(now: number): void {
    if (this.lastNow !== null) this.owed = Math.min(MAX_FRAME, this.owed + (now - this.lastNow) / 1000);
    this.lastNow = now;
    if (this.inFlight || !this.state) return;
    const msg = { type: 'live-frame' as const, id: this.id, dt: this.owed, push: this.pushForce() };
    this.owed = 0;
    this.inFlight = true;
    this.status.framesSent++;
    this.engine.post(msg);
    if (this.plotDirty && now - this.lastPlot > 100) this.drawPlot(now);
  }

  onMessage(m: FromEngine): void {
    if (m.type === 'ready') {
      this.status.loaded = true;
      this.status.loadMs = m.loadMs;
      return;
    }
    if (m.type === 'live-state') {
      if (m.id !== this.id) return;
      this.inFlight = false;
      this.state = m.state;
      this.plan = m.plan;
      const h = this.status;
      h.statesReceived++;
      h.time = m.time;
      h.ticks = m.ticks;
      h.goalError = m.goalError;
      h.state = [...m.state];
      h.masses = [...m.masses];
      for (const v of m.tickMs) h.tickMs.push(v);
      if (h.tickMs.length > TICKS_SHOWN) h.tickMs.splice(0, h.tickMs.length - TICKS_SHOWN);
      if (m.tickMs.length) this.plotDirty = true;
      this.renderReadout(m.torque);
      return;
    }
    if (m.type === 'live-error') {
      if (m.id !== this.id) return;
      if (m.field === 'start') this.inFlight = false;
      // The core's messages name the field and the value already.
      this.showError(m.field === 'goal' ? `goal: ${m.message}` : m.message);
    }
  }

  /**
   * After a crash of the engine worker: start again, a few times per entry
   * into live mode (a problem that crashes the engine deterministically
   * would otherwise restart it forever).
   */
  crashed(message: string): void {
    const errors = this.status.errors;
    if (this.status.active && this.problem && this.restarts < MAX_RESTARTS) {
      this.restarts++;
      this.start(this.problem);
      this.status.errors = errors;
      this.showError(`The engine stopped (${message}); the live session was restarted.`);
    } else {
      this.inFlight = true; // no more frames until live mode is entered again
      this.showError(`The engine stopped (${message}). Leave live mode and enter it again to retry.`);
    }
  }

  private showError(message: string): void {
    this.error.textContent = message;
    if (message) this.status.errors.push(message);
  }

  /** The scene to draw: the world's arm, the controller's plan, the goal and any push. */
  scene(base: Omit<Scene, 'arms' | 'trail' | 'via' | 'showStart' | 'arrows' | 'banner'>): Scene {
    // Live mode runs arms only (the toggle is off for a character).
    const p = this.problem;
    const chain = p?.chain ?? (base.model.kind === 'arm' ? base.model.chain : { links: [], gravity: 9.81 });
    const nx = 2 * chain.links.length;
    const arms: Scene['arms'] = [];
    const trail: Scene['trail'] = [];
    const arrows: Arrow[] = [];
    let banner: string | null = null;
    if (this.state && this.state.length === nx) {
      arms.push({ xs: this.state, nx, at: 0, colour: LIVE_ARM, label: 'world' });
      if (this.plan && this.plan.length % nx === 0) trail.push({ xs: this.plan, nx, alpha: 0.5, colour: '#64748b' });
      const f = this.pushForce();
      if (f && this.push) {
        const c = comPositions(chain, this.state)[f.link];
        arrows.push({ from: c, to: this.push.pointer, colour: PUSH, label: `${Math.hypot(f.fx, f.fy).toFixed(0)} N` });
      }
    } else {
      banner = this.status.loaded ? 'Starting the live session…' : 'Loading the engine…';
    }
    return { ...base, model: { kind: 'arm', chain }, via: [], arms, trail, arrows, showStart: false, banner };
  }

  /** The link under a client point of the drawn arm, if any. */
  linkAt(hit: (q: Float64Array) => number | null): number | null {
    if (!this.state || !this.problem) return null;
    return hit(this.state.subarray(0, links(this.problem)));
  }

  startPush(link: number, pointer: Pt): void {
    this.push = { link, pointer };
    this.status.pushing = true;
  }

  movePush(pointer: Pt): void {
    if (this.push) this.push.pointer = pointer;
  }

  endPush(): void {
    this.push = null;
    this.status.pushing = false;
  }

  /** Client-independent world point of a link's centre of mass (for tests). */
  comOf(link: number): Pt | null {
    if (!this.state || !this.problem) return null;
    return comPositions(this.problem.chain, this.state)[link] ?? null;
  }

  /** F = k (pointer − c_link), capped. */
  private pushForce(): Push | null {
    if (!this.push || !this.state || !this.problem) return null;
    const c = comPositions(this.problem.chain, this.state)[this.push.link];
    if (!c) return null;
    let fx = PUSH_STIFFNESS * (this.push.pointer[0] - c[0]);
    let fy = PUSH_STIFFNESS * (this.push.pointer[1] - c[1]);
    const f = Math.hypot(fx, fy);
    if (f > PUSH_MAX) {
      fx *= PUSH_MAX / f;
      fy *= PUSH_MAX / f;
    }
    return { link: this.push.link, fx, fy };
  }

  private buildMasses(p: Problem): void {
    const cells: HTMLElement[] = [];
    p.chain.links.forEach((l, i) => {
      const label = document.createElement('label');
      label.className = 'live-mass';
      const name = document.createElement('span');
      name.textContent = `m${i + 1}`;
      name.style.color = JOINT_COLOURS[i];
      const input = document.createElement('input');
      input.type = 'text';
      input.inputMode = 'decimal';
      input.value = String(l.mass);
      input.id = `live-mass-${i}`;
      input.setAttribute('aria-label', `World mass of link ${i + 1}, kg`);
      input.addEventListener('change', () => this.setMass(i, input));
      label.append(name, input);
      cells.push(label);
    });
    this.massRow.replaceChildren(...cells);
  }

  private setMass(link: number, input: HTMLInputElement): void {
    const text = input.value.trim();
    const v = Number(text);
    if (text === '' || Number.isNaN(v)) {
      input.setAttribute('aria-invalid', 'true');
      this.showError(`world mass of link ${link + 1}: "${text}" is not a number`);
      return;
    }
    input.removeAttribute('aria-invalid');
    this.showError('');
    // Range checks are the core's (a typed error comes back as 'live-error').
    this.engine.post({ type: 'live-mass', id: this.id, link, mass: v });
  }

  private renderReadout(torque: Float64Array): void {
    const h = this.status;
    const recent = h.tickMs.slice(-120);
    const masses = h.masses.map((m) => m.toPrecision(3)).join(', ');
    const model = this.problem?.chain.links.map((l) => l.mass.toPrecision(3)).join(', ') ?? '';
    this.readout.textContent =
      `world t = ${h.time.toFixed(2)} s · goal error ${h.goalError.toExponential(1)} · ` +
      `tick ${median(recent).toFixed(2)} ms median, ${Math.max(...recent, 0).toFixed(2)} max (last ${recent.length}) · ` +
      `u = [${[...torque].map((u) => u.toFixed(1)).join(', ')}] N·m · masses: world [${masses}], model [${model}] kg`;
  }

  private drawPlot(now: number): void {
    this.plotDirty = false;
    this.lastPlot = now;
    const y = this.status.tickMs;
    const x0 = this.status.ticks - y.length;
    const x = Float64Array.from(y, (_, i) => x0 + i);
    this.plot.draw({
      series: [{ x, y, colour: LIVE_ARM, width: 1.5, label: 'per tick' }],
      hlines: [
        { y: FRAME_BUDGET_MS, colour: '#ef4444', label: '16.7 ms frame' },
        { y: 0, colour: '#cbd5e1', dash: [1, 3] },
      ],
      legend: [
        { label: 'per tick', colour: LIVE_ARM },
        { label: '16.7 ms frame', colour: '#ef4444' },
      ],
    });
  }
}
