// The types that cross the wasm boundary come from the Rust types, through
// the declarations tsify writes into the package's .d.ts; this module gives
// them the page's names and adds the solvers' labels and colours.

import type {
  Chain as ChainInput,
  FieldError,
  Integrator,
  PdGains,
  PresetInfo,
  Problem as ProblemInput,
  SolverKind,
  Summary,
  Tree,
} from '../pkg/spacetime.js';

export type {
  Block,
  FieldError,
  Integrator,
  IterationReport,
  Limits,
  Link,
  Multipliers,
  Obstacle,
  Phase,
  Terminal,
  Tree,
  ViaPoint,
} from '../pkg/spacetime.js';

/**
 * A problem in the form the crate writes it. The declarations are those of
 * its input, where fields with defaults may be absent; written, every field
 * is present, no torque limit is `null`, and `tree` is null for an arm
 * (whose `chain` then holds its links) or a character (whose `chain` is
 * empty).
 */
export type Problem = Required<Omit<ProblemInput, 'chain' | 'torque_limit' | 'pd' | 'tree'>> & {
  chain: Chain;
  torque_limit: number[] | null;
  pd: Required<PdGains>;
  tree: Tree | null;
};
export type Chain = Required<ChainInput>;

export const INTEGRATORS: readonly Integrator[] = ['euler', 'semi-implicit', 'rk4'];

/** The kinds of constraint `Session.violations()` measures, in its order (the crate's `Violations::to_array`), with their plot colours. */
export const VIOLATION_KINDS = ['dynamics', 'terminal', 'torque', 'contact', 'ground', 'obstacles'] as const;
export const VIOLATION_COLOUR: Record<(typeof VIOLATION_KINDS)[number], string> = {
  dynamics: '#7c3aed',
  terminal: '#16a34a',
  torque: '#ef4444',
  contact: '#0d9488',
  ground: '#475569',
  obstacles: '#b45309',
};

export type Solver = SolverKind;
export const SOLVERS: readonly Solver[] = ['ddp', 'ilqr', 'adjoint', 'sqp'];
export type SolverChoice = Solver | 'all';
/**
 * The page's and the element's solver when the URL or the attributes name
 * none: the SQP, because a drag re-solves from the last answer and there the
 * SQP needs 3–4 iterations a move where DDP needs 8–19, and from the PD
 * guess it takes chain5 in 131 iterations where DDP takes 673
 * (docs/performance.md, drag latency). The CLI's default stays DDP, the
 * surer of the two across many starts (docs/solvers.md).
 */
export const DEFAULT_SOLVER: Solver = 'sqp';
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

/** A search's answers on the arm canvas: every start's, and its best optimum's. */
export const SEARCH_FAINT = '#7c3aed';
export const SEARCH_BEST = '#e11d48';

/** Session.result(): the current iterate's figures and the solve status. */
export type SolveResult = Summary;
export type Status = Summary['status'];

/** `e` if it is the `{field, message}` object the package throws, else null. */
export function fieldErrorOf(e: unknown): FieldError | null {
  if (typeof e !== 'object' || e === null) return null;
  const { field, message } = e as Record<string, unknown>;
  return typeof field === 'string' && typeof message === 'string' ? { field, message } : null;
}

/** Whether a finished solve has an answer: `converged`, or `converged-at-floor` (DDP and iLQR optimal to the precision of their merit). */
export function isConverged(status: string | undefined): boolean {
  return status === 'converged' || status === 'converged-at-floor';
}

/** Why a solve stalled or diverged, or the measure it stopped at on the merit's rounding floor; '' for every other status. */
export function reasonOf(r: SolveResult): string {
  if (r.status === 'converged-at-floor') return `at the merit's rounding floor, first-order measure ${r.reason.toExponential(1)}`;
  return 'reason' in r ? r.reason : '';
}

export type Preset = Omit<PresetInfo, 'problem'> & { problem: Problem };
