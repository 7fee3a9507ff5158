// The page's side of the solver worker (solver_worker.ts). One solve runs at
// a time: a new solve supersedes the running one, which the worker stops at
// its next iteration boundary, and every reply carries its solve's id so that
// the page drops replies of superseded solves. A crash (a panic in the wasm
// code, or the worker itself dying) replaces the worker at once, so the next
// solve finds a fresh one.

import type { FromSolver, ToSolver } from './protocol';
import type { Solver } from './types';

export interface SolverEvents {
  /** Every reply of every solve, in order (a fatal error after `crashed`). */
  reply(m: FromSolver): void;
  /** The wasm code crashed with `message`; the worker was replaced. */
  crashed(message: string): void;
  /** The worker stopped without a reply (not a wasm panic); it was replaced. */
  stopped(message: string): void;
}

export class SolverClient {
  /** Times the worker was replaced after a crash. */
  restarts = 0;
  private worker: Worker;
  private lastId = 0;
  private readonly events: SolverEvents;

  constructor(events: SolverEvents) {
    this.events = events;
    this.worker = this.start();
  }

  /** Starts solving `problem` (JSON) with `solvers` in turn; returns the solve's id. */
  solve(problem: string, solvers: Solver[]): number {
    const id = ++this.lastId;
    this.post({ type: 'solve', id, problem, solvers });
    return id;
  }

  /** Stops solve `id` at its next iteration boundary, if it is still running. */
  cancel(id: number): void {
    this.post({ type: 'cancel', id });
  }

  /** Makes the worker's wasm code panic with `message` (the page tests' proof of the crash path). */
  panicForTest(message: string): void {
    this.post({ type: 'panic-for-test', message });
  }

  private post(m: ToSolver): void {
    this.worker.postMessage(m);
  }

  private start(): Worker {
    const w = new Worker(new URL('./solver_worker.js', import.meta.url), { type: 'module' });
    w.onmessage = (e: MessageEvent<FromSolver>) => {
      const m = e.data;
      if (m.type === 'ready') return;
      if (m.type === 'error' && m.fatal) {
        this.replace();
        this.events.crashed(m.message);
      }
      this.events.reply(m);
    };
    w.onerror = (e) => {
      e.preventDefault();
      if (w !== this.worker) return;
      this.replace();
      this.events.stopped(e.message || 'error');
    };
    return w;
  }

  private replace(): void {
    this.restarts++;
    this.worker.terminate();
    this.worker = this.start();
  }
}
