// The page's side of the engine worker (live_worker.ts): started on first
// use, so that the engine's wasm (web/pkg-live, several times the solver
// package) is fetched only when the user enters live mode or plays a plan in
// the engine. A crash of the worker is reported once and the worker is
// replaced on the next use.

import type { FromEngine, ToEngine } from './protocol';

export class Engine {
  private worker: Worker | null = null;
  private readonly onMessage: (m: FromEngine) => void;
  private readonly onCrash: (message: string) => void;
  /** Times the worker was replaced after a crash. */
  restarts = 0;
  /** Whether the worker has been started at all (the live wasm requested). */
  started = false;

  constructor(onMessage: (m: FromEngine) => void, onCrash: (message: string) => void) {
    this.onMessage = onMessage;
    this.onCrash = onCrash;
  }

  post(m: ToEngine, transfer: Transferable[] = []): void {
    this.ensure().postMessage(m, transfer);
  }

  private ensure(): Worker {
    if (this.worker) return this.worker;
    this.started = true;
    const w = new Worker(new URL('./live_worker.js', import.meta.url), { type: 'module' });
    w.onmessage = (e: MessageEvent<FromEngine>) => {
      if (e.data.type === 'fatal') this.crash(e.data.message);
      else this.onMessage(e.data);
    };
    w.onerror = (e) => {
      e.preventDefault();
      this.crash(e.message || 'the engine worker stopped');
    };
    this.worker = w;
    return w;
  }

  private crash(message: string): void {
    this.worker?.terminate();
    this.worker = null;
    this.restarts++;
    this.onCrash(message);
  }
}
