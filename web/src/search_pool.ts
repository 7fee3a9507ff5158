// The workers of the multi-start search: each runs web/src/solver_worker.ts
// and takes one start at a time; the next start goes to whichever worker
// ends first. Workers stay alive between searches (each holds its own wasm
// instance, so a new one costs a download from the cache and a compile), and
// a crashed worker is replaced, its start recorded as failed.

import type { FromSolver, ToSolver, WarmStart } from './protocol';
import type { Search, StartAnswer } from './search';
import { WorkerClient } from './worker_client';

/** The default pool size: every core but the page's own, at least one. */
export function defaultWorkers(): number {
  return Math.max(1, (navigator.hardwareConcurrency || 1) - 1);
}

export class SearchPool {
  private readonly workers: WorkerClient<ToSolver, FromSolver>[] = [];
  /** The start each worker is running, by worker index. */
  private readonly running = new Map<number, number>();
  private search: Search | null = null;
  private next = 0;

  constructor(
    /** Start k's guess (the crate's multistart_guess). */
    private readonly guess: (problem: string, k: number) => WarmStart,
    /** Start `a.k` of `search` ended. */
    private readonly answered: (search: Search, a: StartAnswer) => void,
  ) {}

  /** Workers ever started (the page tests read it). */
  get size(): number {
    return this.workers.length;
  }

  /** Times a worker was replaced after a crash. */
  get restarts(): number {
    return this.workers.reduce((n, w) => n + w.restarts, 0);
  }

  /** Runs `search`, stopping the search before it. */
  run(search: Search): void {
    this.cancel();
    this.search = search;
    this.next = 0;
    while (this.workers.length < search.workers) this.workers.push(this.spawn(this.workers.length));
    for (let w = 0; w < Math.min(search.workers, search.k); w++) this.dispatch(w);
  }

  /** Makes the worker running start `k` panic with `message` (the page tests' proof of the crash path); false if none runs it. */
  panicForTest(k: number, message: string): boolean {
    for (const [w, running] of this.running) {
      if (running === k) {
        this.workers[w].post({ type: 'panic-for-test', message });
        return true;
      }
    }
    return false;
  }

  /** Stops the running search at its workers' next yield; its answers so far stay. */
  cancel(): void {
    const s = this.search;
    if (!s || s.finished()) return;
    s.cancelled = true;
    for (const w of this.running.keys()) this.workers[w].post({ type: 'cancel', id: s.id });
    this.running.clear();
  }

  private spawn(w: number): WorkerClient<ToSolver, FromSolver> {
    const fatal = (m: FromSolver) => (m.type === 'error' && m.fatal ? m.message : null);
    return new WorkerClient<ToSolver, FromSolver>(new URL('./solver_worker.js', import.meta.url), fatal, {
      reply: (m) => {
        if (m.type === 'searched') this.ended(w, m.id, { k: m.k, result: m.result, error: null, xs: m.xs, us: m.us });
        else if (m.type === 'error') this.failed(w, m.id, m.message);
      },
      crashed: (message, report) => {
        if (report?.type === 'error') this.failed(w, report.id, message);
        else if (this.search) this.failed(w, this.search.id, message || 'the worker stopped');
      },
    });
  }

  private failed(w: number, id: number, message: string): void {
    const k = this.running.get(w);
    if (k !== undefined) this.ended(w, id, { k, result: null, error: message, xs: new Float64Array(), us: new Float64Array() });
  }

  private ended(w: number, id: number, a: StartAnswer): void {
    const s = this.search;
    if (!s || s.id !== id || s.cancelled || this.running.get(w) !== a.k) return;
    this.running.delete(w);
    s.record(a);
    this.answered(s, a);
    this.dispatch(w);
  }

  private dispatch(w: number): void {
    const s = this.search;
    if (!s || s.cancelled || this.next >= s.k) return;
    const k = this.next++;
    this.running.set(w, k);
    let start: WarmStart;
    try {
      start = this.guess(s.problem, k);
    } catch (e) {
      this.ended(w, s.id, { k, result: null, error: e instanceof Error ? e.message : String(e), xs: new Float64Array(), us: new Float64Array() });
      return;
    }
    s.starts.set(k, start);
    // The guess stays on this side (the page shows and tests it): send a copy.
    this.workers[w].post({ type: 'search', id: s.id, k, problem: s.problem, solver: s.solver, start: { xs: start.xs.slice(), us: start.us.slice(), multipliers: null } });
  }
}
