// A character's ground forces along an iterate: each step's [f_x, f_y] on
// every contact point, from the crate's contact dynamics through the
// package (computed once per iterate), and the contact points the schedule
// holds at a step.

import { contact_forces } from '../pkg/spacetime.js';
import type { Iterate } from './runs';
import type { Problem } from './types';

const cache = new WeakMap<Iterate, Float64Array>();

/** Flat N · contacts · 2 (zero where a point is not held); null for an arm or a problem the package refuses. */
export function contactForces(problemJson: string, p: Problem, it: Iterate): Float64Array | null {
  if (!p.tree || (p.tree.contacts ?? []).length === 0) return null;
  let all = cache.get(it);
  if (!all) {
    try {
      all = contact_forces(problemJson, it.xs, it.us);
    } catch {
      return null;
    }
    cache.set(it, all);
  }
  return all;
}

/** The contact points' names, in the package's order. */
export function contactNames(p: Problem): string[] {
  return (p.tree?.contacts ?? []).map((c) => c.name);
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
