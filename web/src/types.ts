// The types that cross the wasm boundary: the serde form of the Rust
// `Problem` (crate/src/problem.rs), the solvers' names, and what a Session
// reports; with the solvers' labels and colours on the page.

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
