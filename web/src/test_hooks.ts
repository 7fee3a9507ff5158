// window.__spacetime: what the page tests (tests/page/) read. Every hook is
// a getter over the page's state or a component's, so a hook can never
// disagree with what the page shows; the functions compute client
// coordinates for synthetic pointers, and one makes the solver panic.

import type { Actions } from './actions';
import type { ArmView, DrawnForce } from './draw';
import type { Figure } from './figure';
import type { Engine } from './engine';
import type { Flight } from './flight';
import type { EnginePlay, EngineReport } from './engine_play';
import type { LiveMode, LiveReport } from './live';
import type { SearchPool } from './search_pool';
import type { PlotReport } from './plots';
import type { PlotName, SolvePlots } from './solve_plots';
import type { SolverClient } from './solver_client';
import type { Page } from './state';
import type { SolverChoice } from './types';

export interface TestHooks {
  readonly ready: boolean;
  readonly version: string;
  readonly solveId: number;
  readonly solveCount: number;
  /** The newest solve's problem (JSON). */
  readonly problem: string;
  readonly solver: SolverChoice;
  /** Status of the focused run ("running" … "converged"); "idle" before any solve. */
  readonly status: string;
  /** J of the focused run's latest iterate. */
  readonly cost: number | null;
  readonly results: Record<string, unknown>;
  readonly finished: boolean;
  readonly firstConvergedMs: number | null;
  /** performance.now() when the current solve was sent to the worker (null before any). */
  readonly startedAt: number | null;
  /** performance.now() when a run of the current solve last converged (null before). */
  readonly convergedAt: number | null;
  /** The solvers of the current solve that started from a warm start. */
  readonly warm: string[];
  readonly frames: number;
  readonly errors: string[];
  readonly workerRestarts: number;
  readonly iterationsReceived: number;
  readonly embed: boolean;
  /** Client coordinates of a world point (m) in the canvas's current view, for pointer tests. */
  clientOf(x: number, y: number): { x: number; y: number };
  /** Client coordinates of a handle ('ee', a joint link index, a character's 'landing', or an obstacle's `{kind, index}`), for pointer tests. */
  handle(which: 'ee' | 'landing' | number | { kind: 'obstacle' | 'obstacle-size'; index: number }): { x: number; y: number } | null;
  /** The poses the canvas last drew at the shown time, one per shown trajectory, in world metres. */
  readonly figures: Figure[];
  /** The flights the canvas last drew: centre of mass and ballistic arc (flight.ts). */
  readonly flights: Flight[];
  /** The ground forces the canvas last drew on the focused run's character (empty for an arm or in flight). */
  readonly forces: DrawnForce[];
  /** Client coordinates of the world point (x, y) m on the arm canvas. */
  client(x: number, y: number): { x: number; y: number };
  /**
   * Makes the solver worker's wasm code panic with `message`, so that tests
   * can check the panic path: the message shows in #notice (and `errors`),
   * and the worker is restarted (`workerRestarts`).
   */
  panicForTest(message: string): void;
  /** Live mode's state (world time, goal error, tick times, errors). */
  readonly live: LiveReport;
  /** "Play in the engine": status and both terminal errors. */
  readonly engine: EngineReport;
  /** Whether the engine worker (and its wasm) was ever started. */
  engineStarted(): boolean;
  readonly engineRestarts: number;
  /** Client coordinates of link `i`'s centre of mass in live mode, for pointer tests. */
  liveCom(link: number): { x: number; y: number } | null;
  /** The newest multi-start search (null before any), as the panel shows it. */
  readonly search: SearchReport | null;
  /** Searches `k` starts on `workers` workers, as the panel's button does with its own count. */
  searchStarts(k: number, workers: number): void;
  /** Makes the pool worker running start `k` panic with `message`; false if no worker runs it. */
  searchPanicForTest(k: number, message: string): boolean;
  /** Start `k` of the newest search: its guess and its answer, as plain arrays (null if it has not ended). */
  searchTrajectories(k: number): { start: { xs: number[]; us: number[] }; answer: { xs: number[]; us: number[] } } | null;
  /** Each plot under the canvas: its read-out under the pointer, hidden series, drawn and full x range. */
  readonly plots: Record<PlotName, PlotReport>;
  /**
   * Client coordinates on plot `name`: of data x at mid height, or of the
   * legend entry `legend`, for pointer tests.
   */
  plotClient(name: PlotName, at: { x: number } | { legend: string }): { x: number; y: number } | null;
}

export interface SearchReport {
  id: number;
  k: number;
  workers: number;
  /** Workers the pool has ever started, and how often one was replaced after a crash. */
  poolSize: number;
  poolRestarts: number;
  solver: string;
  /** Whether it searched the problem now set. */
  current: boolean;
  finished: boolean;
  cancelled: boolean;
  /** From the request to the last start's end, ms (null while running). */
  wallMs: number | null;
  answers: { k: number; status: string; cost: number | null; iterations: number | null; terminal_error: number | null; error: string | null }[];
  optima: { cost: number; starts: number[] }[];
  unconverged: number[];
  shown: number | null;
}

/** What a page that could not start exposes. */
export interface StartupFailure {
  readonly ready: false;
  readonly errors: string[];
}

declare global {
  interface Window {
    __spacetime: TestHooks | StartupFailure;
  }
}

export interface HookSources {
  page: Page;
  version: string;
  canvas: HTMLCanvasElement;
  view: ArmView;
  solver: SolverClient;
  engine: Engine;
  live: LiveMode;
  enginePlay: EnginePlay;
  actions: Actions;
  pool: SearchPool;
  plots: SolvePlots;
}

export function exposeTestHooks(s: HookSources): void {
  const { page, canvas, view, solver, engine, live, enginePlay, plots } = s;
  const client = (at: [number, number]) => {
    const r = canvas.getBoundingClientRect();
    return { x: r.left + at[0], y: r.top + at[1] };
  };
  const hooks: TestHooks = {
    get ready() {
      return page.ready;
    },
    version: s.version,
    get solveId() {
      return page.runs?.id ?? 0;
    },
    get solveCount() {
      return page.solveCount;
    },
    get problem() {
      return page.runs?.problem ?? '';
    },
    get solver() {
      return page.settings.solver;
    },
    get status() {
      return page.status();
    },
    get cost() {
      return page.focusRun()?.result?.cost ?? null;
    },
    get results() {
      return page.results();
    },
    get finished() {
      return page.runs?.allDone() ?? false;
    },
    get firstConvergedMs() {
      return page.firstConvergedMs;
    },
    get startedAt() {
      return page.runs?.startedAt ?? null;
    },
    get convergedAt() {
      return page.runs?.convergedAt ?? null;
    },
    get warm() {
      return [...(page.runs?.warm ?? [])];
    },
    get frames() {
      return page.frames;
    },
    get errors() {
      return [...page.notice];
    },
    get workerRestarts() {
      return solver.restarts;
    },
    get iterationsReceived() {
      return page.iterationsReceived;
    },
    embed: page.settings.embed,
    clientOf: (x, y) => client(view.toScreen([x, y])),
    handle: (which) => {
      const h = view
        .handlePositions()
        .find((x) =>
          typeof which === 'string'
            ? x.handle.kind === which
            : typeof which === 'number'
              ? x.handle.kind === 'joint' && x.handle.link === which
              : JSON.stringify(x.handle) === JSON.stringify(which),
        );
      return h ? client(h.at) : null;
    },
    get flights() {
      return view.shownFlights();
    },
    get figures() {
      return view.shownFigures();
    },
    get forces() {
      return view.shownForces();
    },
    client: (x, y) => client(view.toScreen([x, y])),
    panicForTest: (message) => solver.panicForTest(message),
    get live() {
      return live.report();
    },
    get engine() {
      return enginePlay.report();
    },
    engineStarted: () => engine.started,
    get engineRestarts() {
      return engine.restarts;
    },
    liveCom: (link) => {
      const c = live.comOf(link);
      return c ? client(view.toScreen(c)) : null;
    },
    get search() {
      const r = page.search;
      if (!r) return null;
      return {
        id: r.id,
        k: r.k,
        workers: r.workers,
        poolSize: s.pool.size,
        poolRestarts: s.pool.restarts,
        solver: r.solver,
        current: page.currentSearch() === r,
        finished: r.finished(),
        cancelled: r.cancelled,
        wallMs: r.finishedAt === null ? null : r.finishedAt - r.startedAt,
        answers: [...r.answers.values()]
          .sort((a, b) => a.k - b.k)
          .map((a) => ({
            k: a.k,
            status: a.result?.status ?? 'error',
            cost: a.result?.cost ?? null,
            iterations: a.result?.iterations ?? null,
            terminal_error: a.result?.terminal_error ?? null,
            error: a.error,
          })),
        optima: r.optima(),
        unconverged: r.unconverged(),
        shown: r.shown,
      };
    },
    searchStarts: (k, workers) => s.actions.search(k, workers),
    searchPanicForTest: (k, message) => s.pool.panicForTest(k, message),
    searchTrajectories: (k) => {
      const start = page.search?.starts.get(k);
      const answer = page.search?.answers.get(k);
      if (!start || !answer) return null;
      return { start: { xs: [...start.xs], us: [...start.us] }, answer: { xs: [...answer.xs], us: [...answer.us] } };
    },
    get plots() {
      return plots.report();
    },
    plotClient: (name, at) => {
      const p = plots.plot(name);
      return 'legend' in at ? p.clientOfLegend(at.legend) : p.clientAt(at.x);
    },
  };
  window.__spacetime = hooks;
}

export function exposeStartupFailure(message: string): void {
  window.__spacetime = { ready: false, errors: [message] };
}
