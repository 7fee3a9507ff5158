// "Play in the engine": the focused solver's final torques sent to the
// engine (Rapier) in the engine worker, open loop and with feedback
// u = ū_t + K_t (x − x̄): DDP's and iLQR's own gains, or for a solver that
// keeps none the tracking LQR the crate makes about its plan. Both engine
// motions are overlaid on the planned one with their own colours, animated
// by the same player, with their terminal errors, a character's landing
// error and the obstacles' clearance as numbers.

import { span, swatch } from './dom';
import type { ArmTrajectory } from './draw';
import type { Engine } from './engine';
import type { EngineMotion, FromEngine } from './protocol';
import type { Run } from './runs';
import { SOLVER_LABEL } from './types';

export const OPEN_LOOP = '#dc2626';
export const FEEDBACK = '#0d9488';

/** The playback's state, as the page tests read it. */
export interface EngineReport {
  status: 'idle' | 'running' | 'done' | 'error';
  openLoopError: number | null;
  feedbackError: number | null;
  /** A character's root x at N less the plan's, m (null for an arm). */
  openLoopLanding: number | null;
  feedbackLanding: number | null;
  /** The least clearance from the obstacles, m (null without obstacles). */
  openLoopClearance: number | null;
  feedbackClearance: number | null;
  /** Whose gains the feedback used: the plan's own, or the tracking LQR's. */
  gains: 'plan' | 'lqr' | null;
  message: string;
}

const IDLE: EngineReport = {
  status: 'idle',
  openLoopError: null,
  feedbackError: null,
  openLoopLanding: null,
  feedbackLanding: null,
  openLoopClearance: null,
  feedbackClearance: null,
  gains: null,
  message: '',
};

/** NaN (a figure that does not apply) as null. */
const known = (v: number) => (Number.isNaN(v) ? null : v);

/** The figures of one motion, as shown. */
function describe(m: EngineMotion): string {
  const parts = [`terminal error ${fmt(m.terminalError)}`];
  if (!Number.isNaN(m.landingError)) parts.push(`lands ${signedMetres(m.landingError)} from the mark`);
  if (!Number.isNaN(m.clearance)) parts.push(m.clearance >= 0 ? `clears the obstacles by ${cm(m.clearance)}` : `enters an obstacle by ${cm(-m.clearance)}`);
  return parts.join(', ');
}

const cm = (v: number) => `${(100 * v).toFixed(1)} cm`;
const signedMetres = (v: number) => (Number.isFinite(v) ? `${v >= 0 ? '+' : '−'}${Math.abs(v).toFixed(3)} m` : '–');

interface Played {
  key: string;
  nx: number;
  openLoop: Float64Array;
  feedback: Float64Array;
}

const fmt = (v: number) => (Number.isFinite(v) ? v.toExponential(2) : '–');

export class EnginePlay {
  private status: EngineReport = { ...IDLE };
  private readonly engine: Engine;
  private readonly out: HTMLElement;
  private id = 0;
  private pending: { id: number; key: string; nx: number; solver: Run['solver'] } | null = null;
  private played: Played | null = null;

  constructor(engine: Engine, out: HTMLElement) {
    this.engine = engine;
    this.out = out;
  }

  report(): EngineReport {
    return { ...this.status };
  }

  /** Plays `run`'s final iterate; `key` names the solve (its id and solver). */
  play(run: Run, problem: string, key: string): void {
    const last = run.iterates[run.iterates.length - 1];
    if (!last) return;
    this.id++;
    this.pending = { id: this.id, key, nx: run.nx, solver: run.solver };
    this.status.status = 'running';
    this.status.message = '';
    this.show(`Playing ${SOLVER_LABEL[run.solver]}'s torques in the engine…`, []);
    this.engine.post({
      type: 'play',
      id: this.id,
      problem,
      xs: last.xs.slice(),
      us: last.us.slice(),
      gains: run.gains ? run.gains.slice() : new Float64Array(0),
    });
  }

  /** Forgets the shown playback (a new solve). */
  clear(): void {
    this.played = null;
    this.pending = null;
    this.status = { ...IDLE };
    this.out.hidden = true;
  }

  /** Returns true if a playback arrived (the caller then shows the final answer from t = 0). */
  onMessage(m: FromEngine): boolean {
    const p = this.pending;
    if (!p || !('id' in m) || m.id !== p.id) return false;
    if (m.type === 'play-error') {
      this.pending = null;
      this.status.status = 'error';
      this.status.message = m.message;
      this.show(`Could not play in the engine: ${m.message}`, []);
      return false;
    }
    if (m.type !== 'played') return false;
    this.pending = null;
    this.played = { key: p.key, nx: p.nx, openLoop: m.openLoop.states, feedback: m.feedback.states };
    const [o, f] = [m.openLoop, m.feedback];
    this.status = {
      status: 'done',
      openLoopError: o.terminalError,
      feedbackError: f.terminalError,
      openLoopLanding: known(o.landingError),
      feedbackLanding: known(f.landingError),
      openLoopClearance: known(o.clearance),
      feedbackClearance: known(f.clearance),
      gains: m.planGains ? 'plan' : 'lqr',
      message: '',
    };
    const name = SOLVER_LABEL[p.solver];
    const gains = m.planGains ? `with ${name}'s feedback gains` : `with an LQR about ${name}'s plan`;
    this.show(`${name}'s torques in the engine (Rapier):`, [
      [OPEN_LOOP, `open loop: ${describe(o)}`],
      [FEEDBACK, `${gains}: ${describe(f)}`],
    ]);
    return true;
  }

  /** The engine worker crashed: a pending playback will not come. */
  failed(message: string): void {
    if (!this.pending) return;
    this.pending = null;
    this.status.status = 'error';
    this.status.message = message;
    this.show(`Could not play in the engine: ${message}`, []);
  }

  /** The engine arms to overlay on the solve `key` at step index `at`. */
  arms(key: string, at: number): ArmTrajectory[] {
    const p = this.played;
    if (!p || p.key !== key) return [];
    return [
      { xs: p.openLoop, nx: p.nx, at, colour: OPEN_LOOP, label: 'engine, open loop' },
      { xs: p.feedback, nx: p.nx, at, colour: FEEDBACK, label: 'engine, feedback' },
    ];
  }

  private show(title: string, parts: [string, string][]): void {
    const head = document.createElement('span');
    head.textContent = title;
    const items = parts.map(([colour, text]) => {
      const s = span('fig', text);
      s.prepend(swatch(colour));
      return s;
    });
    this.out.replaceChildren(head, ...items);
    this.out.hidden = false;
  }
}
