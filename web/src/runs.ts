// What the solver worker sent for the current solve: one run per solver,
// with its stored iterates, its convergence history and its result.

import type { FromSolver, WarmStart } from './protocol';
import { VIOLATION_KINDS, type Multipliers, type Solver, type SolveResult } from './types';

export interface Iterate {
  iteration: number;
  xs: Float64Array;
  us: Float64Array;
  /** A character's ground forces, flat N · contacts · 2 (empty for an arm). */
  forces: Float64Array;
}

export interface Run {
  solver: Solver;
  nx: number;
  nu: number;
  steps: number;
  dt: number;
  /** Stored trajectories, thinned beyond MAX_STORED (iteration 0 and the newest are kept). */
  iterates: Iterate[];
  /** Per iteration: J, the solver's violation and each kind's (`VIOLATION_KINDS`, one array per kind). */
  history: { iteration: number[]; cost: number[]; violation: number[]; kinds: number[][] };
  result: SolveResult | null;
  done: boolean;
  error: string | null;
  /** Feedback gains K_t of the final trajectory (DDP, iLQR), for "play in the engine". */
  gains: Float64Array | null;
  /** The solver's multipliers once it ended (done or cancelled), for a warm start. */
  multipliers: Multipliers | null;
}

const MAX_STORED = 240;

export class RunSet {
  readonly id: number;
  readonly solvers: Solver[];
  readonly problem: string;
  readonly runs = new Map<Solver, Run>();
  /** The solvers that started from a warm start rather than the PD guess. */
  readonly warm: ReadonlySet<Solver>;
  finished = false;
  /** performance.now() when the page sent this solve to the worker. */
  readonly startedAt = performance.now();
  /** performance.now() when a run of this solve last converged. */
  convergedAt: number | null = null;
  /** The solve was cancelled: the runs not yet started never will be. */
  cancelled = false;

  /** What the warm solvers started from, as the iteration label names it. */
  readonly startName: string;

  constructor(id: number, solvers: Solver[], problem: string, warm: Iterable<Solver> = [], startName = 'warm start') {
    this.id = id;
    this.solvers = solvers;
    this.problem = problem;
    this.warm = new Set(warm);
    this.startName = startName;
  }

  /**
   * Where `solver` would warm-start a problem of `steps` steps and `nu`
   * torques: its newest iterate (a running solve's too, which the new one
   * supersedes) with its multipliers if it has ended; null if it has none of
   * that size, failed, or its newest iterate is not finite. Only a drag asks,
   * and a drag moves the goal alone, so the multipliers fit the new problem's
   * constraints (the crate refuses, naming the field, any that do not).
   */
  warmStart(solver: Solver, steps: number, nu: number): WarmStart | null {
    const r = this.runs.get(solver);
    const last = r?.iterates[r.iterates.length - 1];
    if (!r || !last || r.error || r.steps !== steps || r.nu !== nu) return null;
    if (!last.us.every(Number.isFinite) || !last.xs.every(Number.isFinite)) return null;
    return { xs: last.xs, us: last.us, multipliers: r.multipliers };
  }

  /** Applies a worker message of this solve; returns true if anything changed. */
  apply(m: FromSolver): boolean {
    if (!('id' in m) || m.id !== this.id) return false;
    switch (m.type) {
      case 'start':
        this.runs.set(m.solver, {
          solver: m.solver,
          nx: m.nx,
          nu: m.nu,
          steps: m.steps,
          dt: m.dt,
          iterates: [],
          history: { iteration: [], cost: [], violation: [], kinds: VIOLATION_KINDS.map(() => []) },
          result: null,
          done: false,
          error: null,
          gains: null,
          multipliers: null,
        });
        return true;
      case 'iteration': {
        const r = this.runs.get(m.solver);
        if (!r) return false;
        r.iterates.push({ iteration: m.report.iteration, xs: m.xs, us: m.us, forces: m.forces });
        if (r.iterates.length > MAX_STORED) {
          const keep = r.iterates.filter((_, i) => i === 0 || i === r.iterates.length - 1 || i % 2 === 0);
          r.iterates = keep;
        }
        r.history.iteration.push(m.report.iteration);
        r.history.cost.push(m.result.cost);
        r.history.violation.push(m.result.violation);
        VIOLATION_KINDS.forEach((_, i) => r.history.kinds[i].push(m.violations[i]));
        r.result = m.result;
        return true;
      }
      case 'done': {
        const r = this.runs.get(m.solver);
        if (!r) return false;
        r.result = m.result;
        r.done = true;
        r.gains = m.gains.length > 0 ? m.gains : null;
        r.multipliers = m.multipliers;
        return true;
      }
      case 'error': {
        let r = m.solver ? this.runs.get(m.solver) : undefined;
        if (m.solver && !r) {
          r = {
            solver: m.solver,
            nx: 0,
            nu: 0,
            steps: 0,
            dt: 0,
            iterates: [],
            history: { iteration: [], cost: [], violation: [], kinds: VIOLATION_KINDS.map(() => []) },
            result: null,
            done: true,
            error: m.message,
            gains: null,
            multipliers: null,
          };
          this.runs.set(m.solver, r);
        }
        if (r) {
          r.error = m.message;
          r.done = true;
        }
        if (m.fatal) this.finished = true;
        return true;
      }
      case 'cancelled': {
        const r = m.solver ? this.runs.get(m.solver) : undefined;
        if (r && m.result) {
          r.result = m.result;
          r.multipliers = m.multipliers;
          r.done = true;
        }
        this.cancelled = true;
        this.finished = true;
        return true;
      }
      case 'finished':
        this.finished = true;
        return true;
      default:
        return false;
    }
  }

  list(): Run[] {
    return this.solvers.map((s) => this.runs.get(s)).filter((r): r is Run => !!r);
  }

  /** Sorted iteration numbers stored by any run. */
  storedIterations(): number[] {
    const set = new Set<number>();
    for (const r of this.runs.values()) for (const it of r.iterates) set.add(it.iteration);
    return [...set].sort((a, b) => a - b);
  }

  maxIteration(): number {
    let m = 0;
    for (const r of this.runs.values()) {
      const last = r.iterates[r.iterates.length - 1];
      if (last) m = Math.max(m, last.iteration);
    }
    return m;
  }

  allDone(): boolean {
    return this.finished || (this.runs.size === this.solvers.length && this.list().every((r) => r.done));
  }
}

/** The newest stored iterate of `r` with iteration ≤ k. */
export function iterateAt(r: Run, k: number): Iterate | null {
  let best: Iterate | null = null;
  for (const it of r.iterates) {
    if (it.iteration <= k) best = it;
    else break;
  }
  return best ?? r.iterates[0] ?? null;
}
