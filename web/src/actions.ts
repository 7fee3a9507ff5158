// What the user can ask of the page, where it takes more than the page state:
// a new problem is validated by the wasm, written to the URL, and then either
// solved by the solver worker or, in live mode, handed to the engine;
// entering live mode stops the solve (the solver worker would take the other
// core from the controller), leaving it solves again what changed.

import type { ControlsHost } from './controls';
import type { EnginePlay } from './engine_play';
import type { LiveMode } from './live';
import { Search } from './search';
import type { SearchPool } from './search_pool';
import type { SearchHost } from './search_panel';
import type { Mode } from './player';
import { controls, normalise, problemJson } from './problem';
import type { SolverClient } from './solver_client';
import type { Page } from './state';
import type { WarmStart } from './protocol';
import type { FieldError, Preset, Problem, Solver, SolverChoice } from './types';
import { toSearch, type Camera, type FieldKey } from './url';

export class Actions implements ControlsHost, SearchHost {
  private searches = 0;
  /** The address bar lags the problem (a drag is under way). */
  private urlStale = false;

  constructor(
    private readonly page: Page,
    private readonly solver: SolverClient,
    private readonly live: Pick<LiveMode, 'active' | 'update' | 'enter' | 'exit'>,
    private readonly enginePlay: Pick<EnginePlay, 'clear' | 'play'>,
    private readonly presets: Preset[],
    /** The wasm validator: an error message, or null. */
    private readonly validate: (p: Problem) => FieldError | null,
    /** The problem goes into the address bar (false for an element on someone else's page). */
    private readonly ownsUrl = true,
    private readonly pool: SearchPool | null = null,
  ) {}

  /**
   * Solves the problem now set with the solvers now chosen, shown from the
   * start of `mode`; `warm`: each solver from its newest iterate of the
   * current solve (Cohen's interactive spacetime control), where it has one
   * of this problem's size, else from the PD guess.
   */
  solve(mode: Mode, warm = false): void {
    const page = this.page;
    const solvers = page.solvers();
    const p = page.settings.problem;
    const json = problemJson(p);
    const starts: Partial<Record<Solver, WarmStart>> = {};
    if (warm && page.runs) {
      for (const s of solvers) {
        const w = page.runs.warmStart(s, p.steps, controls(p));
        if (w) starts[s] = w;
      }
    }
    const id = this.solver.solve(json, solvers, starts);
    page.startSolve(id, solvers, json, mode, Object.keys(starts) as Solver[]);
    this.enginePlay.clear();
  }

  /**
   * Validates and applies a candidate problem; returns an error message or
   * null. `drag`: the edit comes from dragging a handle, so the solve starts
   * where the drag start setting says.
   */
  commit(p: Problem, _field: FieldKey, mode: Mode = 'tour', drag = false): string | null {
    const err = this.validate(p);
    if (err !== null) return err.message;
    this.page.setProblem(normalise(p));
    this.writeUrl();
    // A search belongs to its problem: the rest of its starts would be wasted.
    this.stopSearch();
    // Live mode steers the engine instead; leaving it solves what changed.
    if (this.live.active) this.live.update(this.page.settings.problem);
    else this.solve(mode, drag && this.page.dragStart === 'answer');
    return null;
  }

  /** A fresh solve from the PD guess (a warm-started answer may be another local optimum). */
  restartFromPd(): void {
    if (!this.live.active) this.solve('tour');
  }

  /** Searches `k` starts of the problem now set with the focused solver, on `workers` workers. */
  search(k: number, workers: number): void {
    if (!this.pool) return;
    const page = this.page;
    const s = new Search(++this.searches, problemJson(page.settings.problem), page.focus, k, workers);
    page.setSearch(s);
    this.pool.run(s);
  }

  stopSearch(): void {
    this.pool?.cancel();
    this.page.invalidate('search');
  }

  /**
   * Shows the optimum that start `k` of the current search reached: the
   * page's worker solves again from that start, to the same bits, so that
   * its iterations play and plot like any solve's.
   */
  showStart(k: number): void {
    const page = this.page;
    const s = page.currentSearch();
    const start = s?.starts.get(k);
    if (!s || !start || this.live.active) return;
    if (page.settings.solver !== s.solver) {
      page.setSolver(s.solver);
      this.writeUrl();
    }
    s.shown = k;
    // Start 0 is the PD guess itself.
    const starts = k === 0 ? {} : { [s.solver]: start };
    const id = this.solver.solve(s.problem, [s.solver], starts);
    page.startSolve(id, [s.solver], s.problem, 'tour', Object.keys(starts) as Solver[], `start ${k} of the search`);
    page.invalidate('search');
    this.enginePlay.clear();
  }

  /** Whether a character's camera follows its root; kept in the URL. */
  setCamera(camera: Camera): void {
    this.page.settings.camera = camera;
    this.writeUrl();
    this.page.invalidate('arm');
  }

  setDragStart(start: 'answer' | 'pd'): void {
    this.page.dragStart = start;
  }

  setSolver(s: SolverChoice): void {
    this.page.setSolver(s);
    this.writeUrl();
    if (!this.live.active) this.solve('tour');
  }

  setFocus(s: Solver): void {
    this.page.setFocus(s);
  }

  loadPreset(name: string): void {
    const p = this.presets.find((x) => x.name === name);
    if (!p) return;
    this.page.setPreset(name);
    this.page.setNotice([]);
    this.commit(p.problem, 'preset');
  }

  /** Stops the running solve at its next iteration boundary; the worker replies 'cancelled'. */
  cancel(): void {
    const runs = this.page.runs;
    if (runs && this.page.solving()) this.solver.cancel(runs.id);
  }

  /** ↺: the finished, error-free, uncancelled tour again; otherwise a new solve. */
  replay(): void {
    const runs = this.page.runs;
    if (runs && runs.allDone() && !runs.cancelled && runs.list().every((r) => !r.error)) this.page.replay();
    else this.solve('tour');
  }

  setLive(on: boolean): void {
    const page = this.page;
    if (on === this.live.active) return;
    if (on) {
      this.cancel();
      this.live.enter(normalise(page.settings.problem));
    } else {
      this.live.exit();
      if (!page.solvedAsSet()) this.solve('tour');
    }
    page.invalidate('arm', 'plots');
  }

  /** Plays the focused run's final iterate in the engine. */
  playInEngine(): void {
    const page = this.page;
    const fr = page.focusRun();
    if (!fr || !page.runs || !page.canPlayInEngine()) return;
    this.enginePlay.play(fr, page.runs.problem, `${page.runs.id}/${fr.solver}`);
  }

  /**
   * Writes the problem into the address bar. While a handle is dragged it
   * only marks the address stale and `endDrag` writes it once: a
   * `history.replaceState` per pointer move costs the browser process about
   * as much CPU as the solve (a Chromium trace of a 30-move drag on seed),
   * and Chromium ignores the history API past a couple of hundred calls in
   * ten seconds.
   */
  private writeUrl(): void {
    const s = this.page.settings;
    if (s.embed || !this.ownsUrl) return;
    if (this.page.dragging) {
      this.urlStale = true;
      return;
    }
    this.urlStale = false;
    history.replaceState(null, '', `${location.pathname}?${toSearch(s)}${location.hash}`);
  }

  /** A drag of a handle ended (released or cancelled): the address bar gets the problem it left. */
  endDrag(): void {
    if (this.urlStale) this.writeUrl();
  }
}
