// The page's side of a worker, shared by the solver and the engine clients:
// starts the worker (on demand, or at once with start()), posts typed
// requests, and after a crash terminates it and reports the crash once; the
// next request starts a fresh worker.

export interface WorkerEvents<From> {
  /** Every reply that does not report a crash, in order. */
  reply(m: From): void;
  /**
   * The worker crashed and was terminated: `report` is its reply saying so,
   * or null if the worker itself stopped (then `message` may be empty).
   */
  crashed(message: string, report: From | null): void;
}

export class WorkerClient<To, From> {
  /** Times the worker was replaced after a crash. */
  restarts = 0;
  /** Whether a worker was ever started (its wasm requested). */
  started = false;
  private worker: Worker | null = null;
  private readonly url: URL;
  private readonly crashOf: (m: From) => string | null;
  private readonly events: WorkerEvents<From>;

  /** `crashOf`: the message of a reply that reports a crash, else null. */
  constructor(url: URL, crashOf: (m: From) => string | null, events: WorkerEvents<From>) {
    this.url = url;
    this.crashOf = crashOf;
    this.events = events;
  }

  /** Starts the worker now, if none is running, so that its wasm loads before the first request. */
  start(): void {
    this.ensure();
  }

  /** Stops the worker without a crash report; the next request starts a fresh one. */
  terminate(): void {
    this.worker?.terminate();
    this.worker = null;
  }

  post(m: To, transfer: Transferable[] = []): void {
    this.ensure().postMessage(m, transfer);
  }

  private ensure(): Worker {
    if (this.worker) return this.worker;
    this.started = true;
    const w = new Worker(this.url, { type: 'module' });
    w.onmessage = (e: MessageEvent<From>) => {
      if (w !== this.worker) return;
      const crash = this.crashOf(e.data);
      if (crash === null) this.events.reply(e.data);
      else this.crash(crash, e.data);
    };
    w.onerror = (e) => {
      e.preventDefault();
      if (w === this.worker) this.crash(e.message, null);
    };
    this.worker = w;
    return w;
  }

  private crash(message: string, report: From | null): void {
    this.worker?.terminate();
    this.worker = null;
    this.restarts++;
    this.events.crashed(message, report);
  }
}
