// A character's ground forces along an iterate (each step's [f_x, f_y] on
// every contact point, from the crate's contact dynamics, sent with the
// iterate by the solver worker) and the contact points its schedule holds
// at each step.

import type { Pt } from './problem';
import type { Iterate } from './runs';
import type { Problem } from './types';

/** The contact points' names, in the crate's order. */
export function contactNames(p: Problem): string[] {
  return (p.tree?.contacts ?? []).map((c) => c.name);
}

/** Contact point c's force at step t of an iterate of a character with `nc` contact points (zero where it is not held). */
export function forceAt(it: Iterate, nc: number, t: number, c: number): Pt {
  const k = (t * nc + c) * 2;
  return [it.forces[k], it.forces[k + 1]];
}

/** For each step t = 0 … N − 1, the indices of the contact points its phase holds. */
export function heldSteps(p: Problem): number[][] {
  const names = contactNames(p);
  return p.phases.flatMap((ph) => {
    const held = (ph.contacts ?? []).map((n) => names.indexOf(n)).filter((c) => c >= 0);
    return Array.from({ length: ph.steps }, () => held);
  });
}

/** The character's weight Σ m_i g, N (NaN for an arm). */
export function weight(p: Problem): number {
  // The crate writes every field of the problem it parsed, gravity included.
  return p.tree ? p.tree.bodies.reduce((w, b) => w + b.mass, 0) * (p.tree.gravity ?? NaN) : NaN;
}
