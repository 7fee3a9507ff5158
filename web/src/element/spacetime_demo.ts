// <spacetime-demo>: the solver animation as one element for course notes.
// Its attributes are the page's URL parameters (see attributes.ts) plus
// controls="none|playback|full"; it renders inside a shadow root, runs its
// own solver worker (solver_worker.js beside this module) and loads the
// wasm from beside this module, so several elements on a page are
// independent. The wiring is demo.ts; this is the element's public face:
// attributes, `problem`, result(), play(), pause(), and the `iteration`
// and `converged` events.

import pageCss from '../../style.css';
import { normalise } from '../problem';
import type { Problem } from '../types';
import { controlsOf, OBSERVED, searchOf } from './attributes';
import { Demo } from './demo';
import elementCss from './spacetime_demo.css';
import { demoTree } from './template';
import { loadPackage } from './wasm_package';

let sheets: CSSStyleSheet[] | null = null;

/** The two stylesheets every element's shadow root adopts, parsed once. */
function styleSheets(): CSSStyleSheet[] {
  return (sheets ??= [pageCss, elementCss].map((css) => {
    const s = new CSSStyleSheet();
    s.replaceSync(css);
    return s;
  }));
}

export class SpacetimeDemo extends HTMLElement {
  static get observedAttributes(): readonly string[] {
    return OBSERVED;
  }

  private readonly root: ShadowRoot;
  private demo: Demo | null = null;
  private started = false;
  private configureQueued = false;
  /** What the host page's script asks while the wasm loads. */
  private pendingProblem: Problem | null = null;
  private pendingPlaying: boolean | null = null;

  constructor() {
    super();
    this.root = this.attachShadow({ mode: 'open' });
    this.root.adoptedStyleSheets = styleSheets();
    this.root.append(demoTree());
  }

  connectedCallback(): void {
    this.demo?.resume();
    if (this.started) return;
    this.started = true;
    loadPackage()
      .then((pkg) => {
        this.demo = new Demo(this.root, pkg, this);
        this.configure();
        if (this.pendingProblem) this.demo.setProblem(this.pendingProblem);
        if (this.pendingPlaying !== null) this.demo.setPlaying(this.pendingPlaying);
      })
      .catch((e) => {
        const status = this.root.getElementById('status');
        if (status) {
          status.textContent = `The solvers could not start: ${e instanceof Error ? e.message : String(e)}`;
          status.dataset.status = 'error';
        }
        console.error(e);
      });
  }

  disconnectedCallback(): void {
    this.demo?.suspend();
  }

  /** Attributes set together (as by a script setting several) make one solve. */
  attributeChangedCallback(): void {
    if (!this.demo || this.configureQueued) return;
    this.configureQueued = true;
    queueMicrotask(() => {
      this.configureQueued = false;
      this.configure();
    });
  }

  /** The problem being solved (a copy); null until the wasm has loaded. Setting it solves it. */
  get problem(): Problem | null {
    return this.demo ? normalise(this.demo.page.settings.problem) : this.pendingProblem;
  }

  set problem(p: Problem) {
    if (this.demo) this.demo.setProblem(p);
    else this.pendingProblem = p;
  }

  /** The focused run's result figures and newest (once done, final) trajectory; null until the first iteration. */
  result(): Record<string, unknown> | null {
    return this.demo?.result() ?? null;
  }

  /** The focused run's status: idle, running, converged, … (as the status line's). */
  get status(): string {
    return this.demo?.page.status() ?? 'idle';
  }

  get playing(): boolean {
    return this.demo?.page.player.playing ?? this.pendingPlaying ?? true;
  }

  play(): void {
    this.setPlaying(true);
  }

  pause(): void {
    this.setPlaying(false);
  }

  private setPlaying(on: boolean): void {
    if (this.demo) this.demo.setPlaying(on);
    else this.pendingPlaying = on;
  }

  private configure(): void {
    const controls = controlsOf(this);
    this.demo?.configure(searchOf(this), controls.level, controls.error ? [controls.error] : []);
  }
}

if (!customElements.get('spacetime-demo')) customElements.define('spacetime-demo', SpacetimeDemo);
