// A multi-start search: K solves of one problem by one solver, start k from
// the crate's multistart_guess(problem, k) (start 0 is the PD guess), run
// across a pool of workers. It holds what each start found, in the order the
// starts end, and groups the converged answers into distinct local optima.

import type { WarmStart } from './protocol';
import { isConverged, type Solver, type SolveResult } from './types';

/** What start `k` ended with: its result and answer, or the error that stopped it. */
export interface StartAnswer {
  k: number;
  result: SolveResult | null;
  error: string | null;
  xs: Float64Array;
  us: Float64Array;
}

/** A local optimum: the converged starts whose J agree to SAME_OPTIMUM_RTOL, lowest J first. */
export interface Optimum {
  cost: number;
  starts: number[];
}

/**
 * Two converged answers whose J agree to this relative tolerance are one
 * optimum: the solvers stop within about 1e-9 of it (seed's PD start and
 * start 1 reach 17075.49838 and 17075.49837), while seed's distinct optima
 * differ by more than 1 %.
 */
export const SAME_OPTIMUM_RTOL = 1e-6;

export class Search {
  /** performance.now() when the search was asked for, and when its last start ended. */
  readonly startedAt = performance.now();
  finishedAt: number | null = null;
  cancelled = false;
  /** The start whose answer the page shows (a row of the optima's table was chosen). */
  shown: number | null = null;
  /** Every start's guess, once handed to a worker. */
  readonly starts = new Map<number, WarmStart>();
  readonly answers = new Map<number, StartAnswer>();

  constructor(
    readonly id: number,
    /** The problem, as JSON. */
    readonly problem: string,
    readonly solver: Solver,
    readonly k: number,
    /** Workers the search runs on. */
    readonly workers: number,
  ) {}

  record(a: StartAnswer): void {
    this.answers.set(a.k, a);
    if (this.answers.size === this.k) this.finishedAt = performance.now();
  }

  /** Every start has ended, or the search was cancelled. */
  finished(): boolean {
    return this.cancelled || this.answers.size === this.k;
  }

  /** The converged answers grouped into distinct optima, lowest J first. */
  optima(): Optimum[] {
    const converged = [...this.answers.values()]
      .filter((a) => a.result && isConverged(a.result.status) && Number.isFinite(a.result.cost))
      .sort((a, b) => a.result!.cost - b.result!.cost || a.k - b.k);
    const out: Optimum[] = [];
    for (const a of converged) {
      const cost = a.result!.cost;
      const last = out[out.length - 1];
      if (last && cost - last.cost <= SAME_OPTIMUM_RTOL * Math.abs(last.cost)) last.starts.push(a.k);
      else out.push({ cost, starts: [a.k] });
    }
    return out;
  }

  /** The starts that ended without converging (an error, a stall, a divergence), in order. */
  unconverged(): number[] {
    return [...this.answers.values()]
      .filter((a) => !a.result || !isConverged(a.result.status))
      .map((a) => a.k)
      .sort((a, b) => a - b);
  }
}
