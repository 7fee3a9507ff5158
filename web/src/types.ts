// Shared types: the serde form of the Rust `Problem` (crate/src/problem.rs)
// and the messages between the page and its solver worker.

export interface Link {
  mass: number;
  length: number;
  /** Distance from the proximal joint to the centre of mass. */
  com: number;
  /** Rotational inertia about the centre of mass. */
  inertia: number;
}

export interface Chain {
  links: Link[];
  gravity: number;
}

export const INTEGRATORS = ['euler', 'semi-implicit', 'rk4'] as const;
export type Integrator = (typeof INTEGRATORS)[number];

export type Terminal = { kind: 'hard' } | { kind: 'soft'; weight: number };

export type ViaPoint =
  | { time: number; kind: 'joints'; q: number[] }
  | { time: number; kind: 'end-effector'; x: number; y: number };

export interface Problem {
  chain: Chain;
  /** x0 = [q; qdot], length 2n. */
  start: number[];
  /** goal = [q; qdot], length 2n. */
  goal: number[];
  horizon: number;
  steps: number;
  integrator: Integrator;
  control_weight: number[];
  state_weight: number[];
  terminal: Terminal;
  torque_limit: number[] | null;
  via_points: ViaPoint[];
  pd: { kp: number; kv: number };
}

export const SOLVERS = ['ddp', 'ilqr', 'adjoint', 'sqp'] as const;
export type Solver = (typeof SOLVERS)[number];
export type SolverChoice = Solver | 'all';
export const SOLVER_CHOICES: readonly SolverChoice[] = [...SOLVERS, 'all'];

export const SOLVER_LABEL: Record<Solver, string> = {
  ddp: 'DDP',
  ilqr: 'iLQR',
  adjoint: 'Adjoint',
  sqp: 'SQP',
};

/** Colours of the solvers when overlaid ("all"). */
export const SOLVER_COLOUR: Record<Solver, string> = {
  ddp: '#2563eb',
  ilqr: '#d97706',
  adjoint: '#9333ea',
  sqp: '#059669',
};

export type Status = 'running' | 'converged' | 'iteration-limit' | 'stalled' | 'diverged' | 'cancelled';

/** Session.report(): one iteration. */
export interface IterationReport {
  iteration: number;
  cost: number;
  violation: number;
  kkt: number;
  step: number;
  regularization: number;
  elapsed_ms: number;
}

/** Session.result(): the current iterate's figures and the solve status. */
export interface SolveResult {
  status: Status;
  reason: string;
  solver: string;
  iterations: number;
  cost: number;
  terminal_error: number;
  violation: number;
  kkt: number;
  max_torque: number;
  solve_ms: number;
}

export interface Preset {
  name: string;
  description: string;
  problem: Problem;
}

// ---- worker protocol ------------------------------------------------------

export type ToWorker =
  | { type: 'solve'; id: number; problem: string; solvers: Solver[] }
  | { type: 'cancel'; id: number }
  /** Test hook: the worker calls the wasm `panic_for_test(message)`. */
  | { type: 'panic-for-test'; message: string };

export type FromWorker =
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
    }
  /** `gains`: the DDP/iLQR feedback K_t of the final trajectory (empty for the other solvers). */
  | { type: 'done'; id: number; solver: Solver; result: SolveResult; gains: Float64Array }
  | { type: 'finished'; id: number }
  | { type: 'error'; id: number; solver: Solver | null; message: string; fatal: boolean };

// ---- engine worker protocol (live mode and "play in the engine") -----------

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
  | { type: 'played'; id: number; openLoop: Float64Array; feedback: Float64Array; openLoopError: number; feedbackError: number }
  | { type: 'play-error'; id: number; message: string }
  /** A crash of the engine's wasm code (a panic): the page replaces the worker. */
  | { type: 'fatal'; message: string };
