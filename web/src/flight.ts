// A character's flights: over each phase that holds no contact point the
// whole body's centre of mass c = Σ m_i c_i / Σ m_i (web/src/figure.ts's
// body centres), and the ballistic arc that c follows in continuous time
// once the ground lets go, c(t) = c₀ + v₀ (t − t₀) − ½ g (t − t₀)² e_y,
// the parabola through the centres of the flight's first two steps:
// c₀ = c(t₀), v₀ = (c(t₀ + 1) − c₀) / dt + ½ g dt e_y. The step integrates the coordinates,
// not c, so c leaves the arc by O(dt) a step: the two show how closely the
// discrete motion flies.

import { figure, type Model } from './figure';
import type { Pt } from './problem';
import type { Problem } from './types';

export interface Flight {
  /** First and last step (state indices) of the flight. */
  from: number;
  to: number;
  /** The centre of mass at each step from `from` to `to`. */
  com: Pt[];
  /** The ballistic arc at the same steps. */
  arc: Pt[];
}

/** The body's centre of mass at q = xs[t·nx …]. */
export function centreOfMass(m: Model & { kind: 'character' }, xs: ArrayLike<number>, offset: number): Pt {
  const f = figure(m, xs, offset);
  let mass = 0;
  let x = 0;
  let y = 0;
  m.tree.bodies.forEach((b, i) => {
    mass += b.mass;
    x += b.mass * f.coms[i][0];
    y += b.mass * f.coms[i][1];
  });
  return [x / mass, y / mass];
}

/** Every flight of the trajectory `xs` (flat, nx a state) of problem `p`; none for an arm. */
export function flights(p: Problem, xs: Float64Array, nx: number): Flight[] {
  if (!p.tree) return [];
  const m = { kind: 'character' as const, tree: p.tree };
  const dt = p.horizon / p.steps;
  const g = p.tree.gravity ?? 9.81;
  const count = Math.floor(xs.length / nx);
  const out: Flight[] = [];
  let start = 0;
  for (const ph of p.phases) {
    const from = start;
    const to = Math.min(start + ph.steps, count - 1);
    start += ph.steps;
    if ((ph.contacts ?? []).length > 0 || to - from < 1) continue;
    const com: Pt[] = [];
    for (let t = from; t <= to; t++) com.push(centreOfMass(m, xs, t * nx));
    const [c0, c1] = com;
    const v: Pt = [(c1[0] - c0[0]) / dt, (c1[1] - c0[1]) / dt + 0.5 * g * dt];
    const arc = com.map((_, k): Pt => {
      const s = k * dt;
      return [c0[0] + v[0] * s, c0[1] + v[1] * s - 0.5 * g * s * s];
    });
    out.push({ from, to, com, arc });
  }
  return out;
}
