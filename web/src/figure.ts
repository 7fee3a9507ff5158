// The drawable geometry of a body at a configuration q: an arm's links from
// its fixed first joint, or a character's tree on its root (the same
// conventions as crate/src/model/tree/kinematics.rs: body i's joint o_i
// sits on its parent at the attachment point (along, across), its absolute
// angle is its parent's plus q[base + i], and a floating root's first three
// coordinates are x, y and φ_0).

import { comPositions, jointPositions, reach, type Pt } from './problem';
import type { Chain, Problem, Tree } from './types';

/** What moves: an arm on its fixed base, or a character. */
export type Model = { kind: 'arm'; chain: Chain } | { kind: 'character'; tree: Tree };

export function modelOf(p: Problem): Model {
  return p.tree ? { kind: 'character', tree: p.tree } : { kind: 'arm', chain: p.chain };
}

/** One pose, in world metres. */
export interface Figure {
  /** Each body's segment, joint to far end. */
  segments: [Pt, Pt][];
  /** Joints (an arm's first one is its base). */
  joints: Pt[];
  coms: Pt[];
  /** Contact points (a character's heel, toe, feet). */
  contacts: Pt[];
  /** The point whose path is drawn and labelled: an arm's end effector, a character's root. */
  tip: Pt;
  /** The fixed mount, or null on a floating root. */
  base: Pt | null;
}

/** The pose at q = xs[offset …]. */
export function figure(m: Model, q: ArrayLike<number>, offset = 0): Figure {
  if (m.kind === 'arm') {
    const pts = jointPositions(m.chain, q, offset);
    const segments = pts.slice(1).map((p, i): [Pt, Pt] => [pts[i], p]);
    return { segments, joints: pts.slice(0, -1), coms: comPositions(m.chain, q, offset), contacts: [], tip: pts[pts.length - 1], base: pts[0] };
  }
  const t = m.tree;
  const floating = t.root === 'floating';
  const base = floating ? 2 : 0;
  const angle: number[] = [];
  const origin: Pt[] = [];
  const at = (i: number, along: number, across: number): Pt => {
    const c = Math.cos(angle[i]);
    const s = Math.sin(angle[i]);
    return [origin[i][0] + c * along - s * across, origin[i][1] + s * along + c * across];
  };
  t.bodies.forEach((b, i) => {
    if (b.parent == null) {
      origin.push(floating ? [q[offset], q[offset + 1]] : [0, 0]);
      angle.push(q[offset + base]);
    } else {
      const [along, across] = b.attach ?? [t.bodies[b.parent].length, 0];
      origin.push(at(b.parent, along, across));
      angle.push(angle[b.parent] + q[offset + base + i]);
    }
  });
  return {
    segments: t.bodies.map((b, i): [Pt, Pt] => [origin[i], at(i, b.length, 0)]),
    joints: origin,
    coms: t.bodies.map((b, i) => at(i, b.com, 0)),
    contacts: (t.contacts ?? []).map((c) => at(c.body, c.along, c.across ?? 0)),
    tip: origin[0],
    base: floating ? null : origin[0],
  };
}

/** The world box [x0, y0, x1, y1] the view keeps in sight: an arm's reach about its base, or a character's start and goal poses. */
export function extent(m: Model, start: ArrayLike<number>, goal: ArrayLike<number>): [number, number, number, number] {
  if (m.kind === 'arm') {
    const R = Math.max(reach(m.chain), 1e-3);
    return [-R, -R, R, R];
  }
  const pts = [start, goal].flatMap((x) => figure(m, x).segments.flat());
  const xs = pts.map((p) => p[0]);
  const ys = [...pts.map((p) => p[1]), 0];
  return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
}
