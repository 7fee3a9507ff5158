// The page's side of the solver worker (solver_worker.ts). One solve runs at
// a time: a new solve supersedes the running one, which the worker stops at
// its next iteration boundary, and every reply carries its solve's id so that
// the page drops replies of superseded solves. After a crash (a panic in the
// wasm code, or the worker itself dying) a new worker starts at once, so the
// next solve finds its wasm loaded.

import type { FromSolver, ToSolver, WarmStart } from './protocol';
import type { Solver } from './types';
import { WorkerClient } from './worker_client';

export interface SolverEvents {
  /** Every reply of every solve, in order (a fatal error after `crashed`). */
  reply(m: FromSolver): void;
  /** The wasm code crashed with `message`; the worker was replaced. */
  crashed(message: string): void;
  /** The worker stopped without a reply (not a wasm panic); it was replaced. */
  stopped(message: string): void;
}

export class SolverClient {
  private readonly worker: WorkerClient<ToSolver, FromSolver>;
  private lastId = 0;

  constructor(events: SolverEvents) {
    const fatal = (m: FromSolver) => (m.type === 'error' && m.fatal ? m.message : null);
    this.worker = new WorkerClient<ToSolver, FromSolver>(new URL('./solver_worker.js', import.meta.url), fatal, {
      reply: (m) => {
        if (m.type !== 'ready') events.reply(m);
      },
      crashed: (message, report) => {
        this.worker.start();
        if (report) {
          events.crashed(message);
          events.reply(report);
        } else {
          events.stopped(message || 'error');
        }
      },
    });
    this.worker.start();
  }

  /** Times the worker was replaced after a crash. */
  get restarts(): number {
    return this.worker.restarts;
  }

  /** Starts solving `problem` (JSON) with `solvers` in turn, each from its warm start in `starts` or the PD guess; returns the solve's id. */
  solve(problem: string, solvers: Solver[], starts: Partial<Record<Solver, WarmStart>> = {}): number {
    const id = ++this.lastId;
    this.post({ type: 'solve', id, problem, solvers, starts });
    return id;
  }

  /** Stops solve `id` at its next iteration boundary, if it is still running. */
  cancel(id: number): void {
    this.post({ type: 'cancel', id });
  }

  /** Stops the worker and whatever it runs; the next solve starts a fresh one. */
  terminate(): void {
    this.worker.terminate();
  }

  /** Makes the worker's wasm code panic with `message` (the page tests' proof of the crash path). */
  panicForTest(message: string): void {
    this.post({ type: 'panic-for-test', message });
  }

  private post(m: ToSolver): void {
    this.worker.post(m);
  }
}
