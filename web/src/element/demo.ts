// One element's wiring: its own page state, solver worker and animation
// loop, and the page's components (arm view, pointer, status line,
// transport, actions) given the element's shadow root instead of the
// document. It never writes the address bar (the page around it is someone
// else's) and runs no engine. Solver replies of the current solve are
// re-announced on the host as `iteration` and `converged` events.

import { Actions } from '../actions';
import { animate } from '../animation';
import { el } from '../dom';
import { ArmView } from '../draw';
import { pageSolver } from '../page_solver';
import { CanvasPointer } from '../pointer';
import { normalise, problemJson, validateProblem } from '../problem';
import type { FromSolver } from '../protocol';
import type { SolverClient } from '../solver_client';
import { drawArm } from '../scene';
import { Page } from '../state';
import { StatusLine } from '../status';
import { Transport } from '../transport';
import { isConverged, type Problem } from '../types';
import { parseSearch, toSearch, type PageState } from '../url';
import { attributeMessage, type ControlsLevel } from './attributes';
import { noEnginePlay, noLive } from './no_engine';
import { Selectors } from './selectors';
import type { Package } from './wasm_package';

export interface DemoEventDetail {
  J: number;
  iteration: number;
  status: string;
  solver: string;
}

/** The full page (index.html beside the module) at `s`. */
function fullPageUrl(s: PageState): string {
  return new URL(`./index.html?${toSearch({ ...s, embed: false })}`, import.meta.url).href;
}

export class Demo {
  readonly page: Page;
  private readonly actions: Actions;
  private readonly frame: HTMLElement;
  private readonly solver: SolverClient;
  private stopAnimation: (() => void) | null;

  constructor(
    root: ShadowRoot,
    private readonly pkg: Package,
    private readonly host: HTMLElement,
  ) {
    const page = new Page(pkg.defaults());
    this.page = page;
    const solver = pageSolver(page, (m) => this.announce(m));
    this.solver = solver;
    const actions = new Actions(page, solver, noLive, noEnginePlay, pkg.presets, validateProblem, false);
    this.actions = actions;
    this.frame = root.querySelector<HTMLElement>('.demo')!;

    const canvas = el<HTMLCanvasElement>('arm', root);
    const view = new ArmView(canvas, () => page.invalidate('arm'));
    const status = new StatusLine(root);
    const transport = new Transport(page, () => actions.replay(), root);
    const selectors = new Selectors(root, actions, pkg.presets);
    const notice = el('notice', root);
    const full = el<HTMLAnchorElement>('open-full', root);
    page.show('form', () => {
      selectors.render(page.settings);
      full.href = fullPageUrl(page.settings);
    });
    page.show('status', () => status.render(page));
    page.show('notice', () => {
      notice.hidden = page.notice.length === 0;
      notice.textContent = page.notice.join('\n');
    });
    page.show('arm', () => {
      drawArm(view, page, noLive, noEnginePlay);
      transport.render();
    });

    new CanvasPointer(canvas, view, page, actions, noLive);
    el('cancel-solve', root).addEventListener('click', () => actions.cancel());
    root.addEventListener('keydown', (e) => {
      if ((e as KeyboardEvent).key === 'Escape' && page.solving()) actions.cancel();
    });
    page.ready = true;
    this.stopAnimation = animate(page, noLive);
  }

  /** The element left the document: its worker and its animation loop stop (a course page may swap many in and out). */
  suspend(): void {
    this.stopAnimation?.();
    this.stopAnimation = null;
    this.solver.terminate();
    // A solve cut short is not an answer: resume() solves it again.
    const runs = this.page.runs;
    if (runs && !runs.allDone()) runs.cancelled = true;
    this.page.solveAbandoned();
  }

  /** The element came back: the loop runs again, and a solve cut short by suspend() starts afresh. */
  resume(): void {
    if (this.stopAnimation) return;
    this.stopAnimation = animate(this.page, noLive);
    if (!this.page.solvedAsSet()) this.actions.solve('tour');
  }

  /**
   * Applies the element's attributes (as a query string) and controls level;
   * solves again unless the problem and the solvers are those of the current
   * solve. Bad attributes are named in the notice and left at the defaults.
   */
  configure(search: string, controls: ControlsLevel, extraErrors: string[]): void {
    const page = this.page;
    const { state, errors } = parseSearch(search, this.pkg.presets, validateProblem, this.pkg.defaults());
    this.frame.dataset.controls = controls;
    // A figure (controls="none") offers nothing to drag or click.
    page.settings.embed = controls === 'none';
    page.settings.camera = state.camera;
    const same = !!page.runs && page.runs.problem === problemJson(state.problem) && page.settings.solver === state.solver;
    page.setPreset(state.preset);
    page.setSolver(state.solver);
    page.setProblem(normalise(state.problem));
    page.setNotice([...extraErrors, ...errors.map((e) => attributeMessage(e.param, e.message))]);
    page.invalidate();
    // Out of the document nothing runs: resume() solves what is set.
    if (!same && this.stopAnimation) this.actions.solve('tour');
  }

  /** Solves `p` as set by the host page's script; an invalid one is named in the notice and changes nothing. */
  setProblem(p: Problem): void {
    let err: string | null;
    if (this.stopAnimation) err = this.actions.commit(p, 'general');
    else {
      err = validateProblem(p)?.message ?? null;
      if (err === null) this.page.setProblem(normalise(p));
    }
    this.page.setNotice(err ? [`problem rejected: ${err}`] : []);
  }

  setPlaying(on: boolean): void {
    if (this.page.player.playing !== on) this.page.togglePlay();
  }

  /** The focused run's figures and its newest trajectory (the final one once it is done); null until there is one. */
  result(): Record<string, unknown> | null {
    const page = this.page;
    const fr = page.focusRun();
    const last = fr?.iterates[fr.iterates.length - 1];
    if (!fr || !fr.result) return null;
    return {
      ...fr.result,
      J: fr.result.cost,
      status: page.status(),
      done: fr.done,
      error: fr.error,
      trajectory: last ? { iteration: last.iteration, nx: fr.nx, nu: fr.nu, dt: fr.dt, xs: last.xs.slice(), us: last.us.slice() } : null,
    };
  }

  private announce(m: FromSolver): void {
    if (!('id' in m) || m.id !== this.page.runs?.id) return;
    const fire = (type: string, detail: DemoEventDetail) => this.host.dispatchEvent(new CustomEvent(type, { detail, bubbles: true, composed: true }));
    if (m.type === 'iteration') fire('iteration', { J: m.report.cost, iteration: m.report.iteration, status: m.result.status, solver: m.solver });
    else if (m.type === 'done' && isConverged(m.result.status)) fire('converged', { J: m.result.cost, iteration: m.result.iterations, status: m.result.status, solver: m.solver });
  }
}
