// The page's side of the engine worker (live_worker.ts): started on first
// use, so that the engine's wasm (web/pkg-live, several times the solver
// package) is fetched only when the user enters live mode or plays a plan in
// the engine. A crash of the worker is reported once and the worker is
// replaced on the next use.

import type { FromEngine, ToEngine } from './protocol';
import { WorkerClient } from './worker_client';

export class Engine {
  private readonly worker: WorkerClient<ToEngine, FromEngine>;

  constructor(onMessage: (m: FromEngine) => void, onCrash: (message: string) => void) {
    this.worker = new WorkerClient<ToEngine, FromEngine>(new URL('./live_worker.js', import.meta.url), (m) => (m.type === 'fatal' ? m.message : null), {
      reply: onMessage,
      crashed: (message) => onCrash(message || 'the engine worker stopped'),
    });
  }

  post(m: ToEngine, transfer: Transferable[] = []): void {
    this.worker.post(m, transfer);
  }

  /** Times the worker was replaced after a crash. */
  get restarts(): number {
    return this.worker.restarts;
  }

  /** Whether the worker has been started at all (the live wasm requested). */
  get started(): boolean {
    return this.worker.started;
  }
}
