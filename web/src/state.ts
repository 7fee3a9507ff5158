// The page's state: the problem and solver the URL holds, the solve being
// shown and the playback position within it, the pointer's handle, the
// notice, and the counters the page tests read. Every change goes through a
// method here, which says which views it invalidates; each view redraws from
// this state alone when it is invalid.
//
// Canvases (the arm, the plots) redraw at most once per animation frame, from
// the animation loop. The DOM views (form, status line, notice) redraw at
// the end of the task that invalidated them, so that they never lag the
// state a test reads.

import type { Handle } from './draw';
import { Player, type Mode } from './player';
import type { FromSolver } from './protocol';
import { RunSet, type Run } from './runs';
import type { Search } from './search';
import { problemJson } from './problem';
import { isConverged, SOLVERS, type Problem, type Solver, type SolverChoice } from './types';
import type { PageState } from './url';

export type View = 'form' | 'status' | 'notice' | 'search' | 'arm' | 'plots';

const VIEWS: readonly View[] = ['form', 'status', 'notice', 'search', 'arm', 'plots'];
const CANVASES: ReadonlySet<View> = new Set<View>(['arm', 'plots']);

export class Page {
  /** What the URL holds: preset, solver choice, problem, embed. */
  readonly settings: PageState;
  /** The solver whose run the plots, the status figures and the exports follow. */
  focus: Solver;
  /** Where a solve started by a drag begins: each solver's last answer, or the PD guess. */
  dragStart: 'answer' | 'pd' = 'answer';
  /** The newest solve: what the worker sent for it. */
  runs: RunSet | null = null;
  /** The newest multi-start search, of this problem or an earlier one. */
  search: Search | null = null;
  readonly player = new Player();
  /** The goal or via-point handle under the pointer, and the one being dragged. */
  hover: Handle | null = null;
  dragging: Handle | null = null;
  /** The lines of the notice above the canvas (errors the user should read). */
  notice: string[] = [];
  /** The page is wired and its first solve has started. */
  ready = false;
  solveCount = 0;
  iterationsReceived = 0;
  /** performance.now() when the first converged answer arrived. */
  firstConvergedMs: number | null = null;
  /** Arm canvas frames drawn. */
  frames = 0;

  private readonly invalid = new Set<View>();
  private readonly renderers = new Map<View, (() => void)[]>();
  private domFlushQueued = false;

  constructor(settings: PageState) {
    this.settings = settings;
    this.focus = settings.solver === 'all' ? 'ddp' : settings.solver;
  }

  // ---- views --------------------------------------------------------------

  /** Registers `render` to redraw `view` from this state whenever it is invalid. */
  show(view: View, render: () => void): void {
    const list = this.renderers.get(view) ?? [];
    list.push(render);
    this.renderers.set(view, list);
  }

  /** Marks `views` (all, if none given) for redrawing. */
  invalidate(...views: View[]): void {
    for (const v of views.length ? views : VIEWS) this.invalid.add(v);
    if (!this.domFlushQueued && [...this.invalid].some((v) => !CANVASES.has(v))) {
      this.domFlushQueued = true;
      queueMicrotask(() => {
        this.domFlushQueued = false;
        for (const v of [...this.invalid]) if (!CANVASES.has(v)) this.redraw(v);
      });
    }
  }

  /** Redraws the invalid canvases among `which`: the animation loop's part. Returns those drawn. */
  drawCanvases(which: readonly View[] = [...CANVASES]): View[] {
    const drawn = which.filter((v) => this.invalid.has(v));
    for (const v of drawn) this.redraw(v);
    return drawn;
  }

  /** Redraws `view` now (e.g. the arm before its canvas is saved). */
  redraw(view: View): void {
    this.invalid.delete(view);
    for (const render of this.renderers.get(view) ?? []) render();
  }

  // ---- problem and solver -------------------------------------------------

  setProblem(p: Problem): void {
    this.settings.problem = p;
    this.invalidate('form');
  }

  setSolver(s: SolverChoice): void {
    this.settings.solver = s;
    if (s !== 'all') this.focus = s;
    this.invalidate('form');
  }

  setPreset(name: string): void {
    this.settings.preset = name;
    this.invalidate('form');
  }

  setFocus(s: Solver): void {
    this.focus = s;
    this.invalidate('arm', 'plots', 'status');
  }

  setNotice(lines: string[]): void {
    this.notice = lines;
    this.invalidate('notice');
  }

  setHover(h: Handle | null): void {
    this.hover = h;
    this.invalidate('arm');
  }

  setDragging(h: Handle | null): void {
    this.dragging = h;
    this.invalidate('arm');
  }

  // ---- the solve ----------------------------------------------------------

  /**
   * A new solve `id` of `problem` (JSON) by `solvers` started, `warm` of
   * them from `startName` (a warm start, a start of the search) rather than
   * the PD guess; shown from the start of `mode`.
   */
  startSolve(id: number, solvers: Solver[], problem: string, mode: Mode, warm: Solver[] = [], startName = 'warm start'): void {
    this.runs = new RunSet(id, solvers, problem, warm, startName);
    this.player.reset(mode);
    this.solveCount++;
    this.invalidate('arm', 'plots', 'status');
  }

  /** A reply of the solver worker; replies of superseded solves change nothing. */
  receive(m: FromSolver): void {
    const runs = this.runs;
    if (!runs || !runs.apply(m)) return;
    if (m.type === 'iteration') this.iterationsReceived++;
    if (m.type === 'done' && isConverged(m.result.status)) {
      runs.convergedAt = performance.now();
      if (this.firstConvergedMs === null) this.firstConvergedMs = runs.convergedAt;
    }
    if (this.player.mode === 'follow') this.player.k = runs.maxIteration();
    this.invalidate('arm', 'plots', 'status');
  }

  /** A multi-start search started, or one of its starts ended. */
  setSearch(s: Search): void {
    this.search = s;
    this.invalidate('search', 'arm');
  }

  /** The newest search if it searched the problem now set, else null. */
  currentSearch(): Search | null {
    const s = this.search;
    return s && s.problem === problemJson(this.settings.problem) ? s : null;
  }

  /** The solver worker died without a reply: the current solve will not go on. */
  solveAbandoned(): void {
    if (this.runs) this.runs.finished = true;
    this.invalidate('status');
  }

  focusRun(): Run | null {
    return this.runs?.runs.get(this.focus) ?? this.runs?.list()[0] ?? null;
  }

  /** The focused run's status: "idle" before any solve, then "running" … "converged", "cancelled", or "error". */
  status(): string {
    if (!this.runs) return 'idle';
    const fr = this.focusRun();
    const stopped = this.runs.cancelled ? 'cancelled' : 'running';
    return !fr ? stopped : fr.error ? 'error' : fr.done ? (fr.result?.status ?? 'error') : stopped;
  }

  /** Every run's result with its state, by solver. */
  results(): Record<string, unknown> {
    const out: Record<string, unknown> = {};
    for (const r of this.runs?.list() ?? []) {
      out[r.solver] = { ...(r.result ?? {}), status: r.error ? 'error' : r.done ? r.result?.status : 'running', error: r.error, done: r.done };
    }
    return out;
  }

  /** The focused run converged with a trajectory to play in the engine. */
  canPlayInEngine(): boolean {
    const fr = this.focusRun();
    return !!fr && fr.done && !fr.error && isConverged(fr.result?.status) && fr.iterates.length > 0;
  }

  /** The solvers the solver choice runs, in order. */
  solvers(): Solver[] {
    return this.settings.solver === 'all' ? [...SOLVERS] : [this.settings.solver];
  }

  /** The current solve is finished, not cancelled, and of the problem and solvers now set. */
  solvedAsSet(): boolean {
    const r = this.runs;
    return !!r && r.problem === problemJson(this.settings.problem) && r.solvers.join() === this.solvers().join() && r.allDone() && !r.cancelled;
  }

  /** A solve is running (and can be cancelled). */
  solving(): boolean {
    return !!this.runs && !this.runs.allDone();
  }

  // ---- playback -----------------------------------------------------------

  /** The shown iteration number, clamped to what exists. */
  shownIteration(): number {
    return this.player.shown(this.runs);
  }

  /** Advances playback by `wall` seconds of wall time. */
  tick(wall: number): void {
    const k = this.shownIteration();
    if (this.player.tick(wall, this.runs, this.settings.problem.horizon)) this.invalidate('arm');
    if (this.shownIteration() !== k) this.invalidate('plots');
  }

  togglePlay(): void {
    this.player.playing = !this.player.playing;
    this.invalidate('arm');
  }

  stepIteration(dir: 1 | -1): void {
    this.player.step(this.runs, dir);
    this.invalidate('arm', 'plots');
  }

  /** One time step forward or back, paused. */
  stepTime(dir: 1 | -1): void {
    const p = this.settings.problem;
    const dt = p.horizon / p.steps;
    this.seek((Math.round(this.player.t / dt) + dir) * dt);
  }

  /** Time `t` within the trajectory, paused. */
  seek(t: number): void {
    this.player.playing = false;
    this.player.t = Math.max(0, Math.min(this.settings.problem.horizon, t));
    this.invalidate('arm', 'plots');
  }

  setSpeed(speed: number): void {
    this.player.speed = speed;
  }

  /** The newest iteration, and every newer one as it arrives. */
  toFinal(): void {
    this.player.mode = 'follow';
    this.player.k = this.runs?.maxIteration() ?? 0;
    this.invalidate('arm', 'plots');
  }

  /** The PD guess (iteration 0). */
  toStart(): void {
    this.player.mode = 'manual';
    this.player.k = 0;
    this.invalidate('arm', 'plots');
  }

  /** The final answer played from t = 0 (an engine playback arrived to overlay on it). */
  playFinalFromStart(): void {
    this.toFinal();
    this.player.t = 0;
    this.player.playing = true;
  }

  /** The tour of the iterations again, from the PD guess. */
  replay(): void {
    this.player.reset('tour');
    this.invalidate('arm', 'plots');
  }
}
