// The messages between the page and its two workers: the solver worker
// (solver_client.ts ⇄ solver_worker.ts) and the engine worker (engine.ts ⇄
// live_worker.ts). Every reply of a solve or a live session carries the id
// of the request it answers, so that the page drops replies of superseded
// ones.

import type { IterationReport, Multipliers, Solver, SolveResult } from './types';

// The solver worker.

/** A warm start: the trajectory (and multipliers, where known) a solver starts from instead of the PD guess. */
export interface WarmStart {
  xs: Float64Array;
  us: Float64Array;
  multipliers: Multipliers | null;
}

export type ToSolver =
  /** `starts`: each solver's warm start; a solver without one starts from the PD guess. */
  | { type: 'solve'; id: number; problem: string; solvers: Solver[]; starts: Partial<Record<Solver, WarmStart>> }
  /**
   * Start `k` of search `id`: `solver` from `start` (the crate's
   * multistart_guess), run to its end without reporting iterations, replied
   * to by 'searched'. A 'cancel' of `id` stops it without a reply.
   */
  | { type: 'search'; id: number; k: number; problem: string; solver: Solver; start: WarmStart }
  | { type: 'cancel'; id: number }
  /** Test hook: the worker calls the wasm `panic_for_test(message)`. */
  | { type: 'panic-for-test'; message: string };

export type FromSolver =
  | { type: 'ready'; version: string }
  | { type: 'start'; id: number; solver: Solver; nx: number; nu: number; steps: number; dt: number }
  | {
      type: 'iteration';
      id: number;
      solver: Solver;
      report: IterationReport;
      result: SolveResult;
      xs: Float64Array;
      us: Float64Array;
      /** Each kind's violation at the iterate, in the order of `VIOLATION_KINDS`. */
      violations: Float64Array;
      /** A character's ground forces along the iterate, flat N · contacts · 2 (empty for an arm). */
      forces: Float64Array;
    }
  /**
   * `gains`: the DDP/iLQR feedback K_t of the final trajectory (empty for the
   * other solvers); `multipliers`: the solver's, for the next warm start.
   */
  | { type: 'done'; id: number; solver: Solver; result: SolveResult; gains: Float64Array; multipliers: Multipliers | null }
  /**
   * Solve `id` was cancelled by a 'cancel' or superseded by a newer 'solve':
   * `solver`'s run stopped with `result` (status "cancelled", the figures of
   * its newest iterate); null when no run had started. No reply follows.
   */
  | { type: 'cancelled'; id: number; solver: Solver | null; result: SolveResult | null; multipliers: Multipliers | null }
  | { type: 'finished'; id: number }
  /** Start `k` of search `id` ended with `result` at states `xs` and controls `us`. */
  | { type: 'searched'; id: number; k: number; result: SolveResult; xs: Float64Array; us: Float64Array }
  | { type: 'error'; id: number; solver: Solver | null; message: string; fatal: boolean };

// The engine worker (live mode and "play in the engine").

/** One engine motion under a plan (crate::world::Motion); NaN for a figure that does not apply. */
export interface EngineMotion {
  /** States at the plan's steps, flat (N + 1)·nx. */
  states: Float64Array;
  /** max-abs of x_N − x_goal over the fixed components. */
  terminalError: number;
  /** A character's root x at N less the plan's, m; NaN for an arm. */
  landingError: number;
  /** The least clearance of any body from any obstacle, m; NaN without obstacles. */
  clearance: number;
}

/** A force on a link's centre of mass during one frame, N. */
export interface Push {
  link: number;
  fx: number;
  fy: number;
}

export type ToEngine =
  /** Starts (or restarts) the live session on the problem's chain, start and goal. */
  | { type: 'live-start'; id: number; problem: string }
  /** Simulates `dt` s of world time, under `push` if the mouse drags a link. */
  | { type: 'live-frame'; id: number; dt: number; push: Push | null }
  | { type: 'live-goal'; id: number; goal: number[] }
  | { type: 'live-mass'; id: number; link: number; mass: number }
  | { type: 'live-stop'; id: number }
  | { type: 'play'; id: number; problem: string; xs: Float64Array; us: Float64Array; gains: Float64Array };

export type LiveField = 'start' | 'frame' | 'goal' | 'mass';

export type FromEngine =
  | { type: 'ready'; loadMs: number }
  | {
      type: 'live-state';
      id: number;
      time: number;
      ticks: number;
      /** x = [q; q̇] of the world. */
      state: Float64Array;
      /** The controller's plan x̄_0 … x̄_N. */
      plan: Float64Array;
      goal: Float64Array;
      torque: Float64Array;
      masses: Float64Array;
      goalError: number;
      /** Controller time of each control tick run this frame, ms. */
      tickMs: Float64Array;
    }
  /** Bad input to the live session: a readable message, the session goes on. */
  | { type: 'live-error'; id: number; field: LiveField; link: number | null; message: string }
  | {
      type: 'played';
      id: number;
      /** Whether the feedback gains were the plan's own (DDP, iLQR), not the tracking LQR's about it. */
      planGains: boolean;
      openLoop: EngineMotion;
      feedback: EngineMotion;
    }
  | { type: 'play-error'; id: number; message: string }
  /** A crash of the engine's wasm code (a panic): the page replaces the worker. */
  | { type: 'fatal'; message: string };
