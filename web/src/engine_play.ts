// "Play in the engine": the focused solver's final torques sent to the
// engine (Rapier) in the engine worker, open loop and, for DDP/iLQR, with the
// plan's feedback gains u = ū_t + K_t (x − x̄_t). Both engine motions are
// overlaid on the planned one with their own colours, animated by the same
// player, and their terminal errors are shown as numbers.

import { span, swatch } from './dom';
import type { ArmTrajectory } from './draw';
import type { Engine } from './engine';
import type { FromEngine } from './protocol';
import type { Run } from './runs';
import { SOLVER_LABEL } from './types';

export const OPEN_LOOP = '#dc2626';
export const FEEDBACK = '#0d9488';

/** The playback's state, as the page tests read it. */
export interface EngineReport {
  status: 'idle' | 'running' | 'done' | 'error';
  openLoopError: number | null;
  feedbackError: number | null;
  message: string;
}

interface Played {
  key: string;
  nx: number;
  openLoop: Float64Array;
  feedback: Float64Array;
}

const fmt = (v: number) => (Number.isFinite(v) ? v.toExponential(2) : '–');

export class EnginePlay {
  private readonly status: EngineReport = { status: 'idle', openLoopError: null, feedbackError: null, message: '' };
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
    this.status.status = 'idle';
    this.status.openLoopError = null;
    this.status.feedbackError = null;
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
    this.played = { key: p.key, nx: p.nx, openLoop: m.openLoop, feedback: m.feedback };
    this.status.status = 'done';
    this.status.openLoopError = m.openLoopError;
    this.status.feedbackError = m.feedback.length ? m.feedbackError : null;
    const name = SOLVER_LABEL[p.solver];
    const parts: [string, string][] = [[OPEN_LOOP, `open loop: terminal error ${fmt(m.openLoopError)}`]];
    if (m.feedback.length) parts.push([FEEDBACK, `with ${name}'s feedback gains: ${fmt(m.feedbackError)}`]);
    else parts.push(['#94a3b8', `no feedback: ${name} keeps no gains (DDP and iLQR do)`]);
    this.show(`${name}'s torques in the engine (Rapier), max-abs x_N − x_goal:`, parts);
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
    const out: ArmTrajectory[] = [{ xs: p.openLoop, nx: p.nx, at, colour: OPEN_LOOP, label: 'engine, open loop' }];
    if (p.feedback.length) out.push({ xs: p.feedback, nx: p.nx, at, colour: FEEDBACK, label: 'engine, feedback' });
    return out;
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
