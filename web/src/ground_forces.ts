// A character's ground forces along an iterate (each step's [f_x, f_y] on
// every contact point, from the crate's contact dynamics, sent with the
// iterate by the solver worker) and the contact points the schedule holds
// at a step.

import type { Pt } from './problem';
import type { Iterate } from './runs';
import type { Problem } from './types';

/** The contact points' names, in the crate's order. */
export function contactNames(p: Problem): string[] {
  return (p.tree?.contacts ?? []).map((c) => c.name);
}

/** Contact point c's force at step t of the iterate (zero where it is not held). */
export function forceAt(p: Problem, it: Iterate, t: number, c: number): Pt {
  const k = (t * contactNames(p).length + c) * 2;
  return [it.forces[k], it.forces[k + 1]];
}

/** The indices of the contact points held at step t (clamped to 0 … N − 1). */
export function heldAt(p: Problem, t: number): number[] {
  const step = Math.max(0, Math.min(p.steps - 1, t));
  const names = contactNames(p);
  let end = 0;
  const phase = p.phases.find((ph) => (end += ph.steps) > step);
  return (phase?.contacts ?? []).map((n) => names.indexOf(n)).filter((c) => c >= 0);
}

/** The character's weight Σ m_i g, N (NaN for an arm). */
export function weight(p: Problem): number {
  // The crate writes every field of the problem it parsed, gravity included.
  return p.tree ? p.tree.bodies.reduce((w, b) => w + b.mass, 0) * (p.tree.gravity ?? NaN) : NaN;
}
