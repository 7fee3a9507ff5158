// Problem helpers: normal form, link-count changes and the arm's kinematics
// (the same conventions as crate/src/model/dynamics.rs: joint 1 at the
// origin, its angle measured from +x, every further angle relative to its
// parent link, gravity along −y).

import { limits as packageLimits, presets as packagePresets, validate_problem, type PresetInfo } from '../pkg/spacetime.js';
import { fieldErrorOf, type Chain, type FieldError, type Limits, type Link, type Preset, type Problem, type ViaPoint } from './types';

let cachedLimits: Limits | null = null;

/** The bounds the crate's validation enforces, read from the package (after its init). */
export function limits(): Limits {
  return (cachedLimits ??= packageLimits());
}

/** The package's presets (after its init), each problem in normal form. */
export function presets(): Preset[] {
  // Written by the crate, so every field is present (see types.ts, Problem).
  return (packagePresets() as PresetInfo[]).map((p) => ({ ...p, problem: normalise(p.problem as Problem) }));
}

/** The wasm validator's verdict on `p`: the `{field, message}` it throws, or null. */
export function validateProblem(p: Problem): FieldError | null {
  try {
    validate_problem(problemJson(p));
    return null;
  } catch (e) {
    return fieldErrorOf(e) ?? { field: 'problem', message: e instanceof Error ? e.message : String(e) };
  }
}

export function rod(mass: number, length: number): Link {
  return { mass, length, com: 0.5 * length, inertia: (mass * length * length) / 12 };
}

export function isRod(l: Link): boolean {
  const r = rod(l.mass, l.length);
  return l.com === r.com && l.inertia === r.inertia;
}

export function links(p: Problem): number {
  return p.chain.links.length;
}

/** Generalised coordinates, nq = nx / 2: an arm's joints, or a tree's bodies and two more on a floating root. */
export function dof(p: Problem): number {
  return p.tree ? p.tree.bodies.length + (p.tree.root === 'floating' ? 2 : 0) : p.chain.links.length;
}

/** Controls nu: an arm's joints, a character's actuated hinges (the last nu coordinates). */
export function controls(p: Problem): number {
  return p.tree ? dof(p) - (p.tree.root === 'floating' ? 3 : 0) : p.chain.links.length;
}

/** Whether the floating root's terminal x is held (so the landing spot can be edited). */
export function hasLanding(p: Problem): boolean {
  return p.tree?.root === 'floating' && !(p.free_terminal ?? []).includes(0);
}

/** A deep copy with a fixed key order, so JSON.stringify is canonical. */
export function normalise(p: Problem): Problem {
  return {
    chain: {
      links: p.chain.links.map((l) => ({ mass: l.mass, length: l.length, com: l.com, inertia: l.inertia })),
      gravity: p.chain.gravity,
    },
    tree: p.tree ? structuredClone(p.tree) : null,
    phases: (p.phases ?? []).map((ph) => ({ name: ph.name, steps: ph.steps, contacts: [...(ph.contacts ?? [])] })),
    friction: p.friction ?? 1,
    ground: (p.ground ?? []).map((b) => ({ x: [b.x[0], b.x[1]], height: b.height })),
    start: [...p.start],
    goal: [...p.goal],
    horizon: p.horizon,
    steps: p.steps,
    integrator: p.integrator,
    control_weight: [...p.control_weight],
    state_weight: [...p.state_weight],
    terminal: p.terminal.kind === 'soft' ? { kind: 'soft', weight: p.terminal.weight } : { kind: 'hard' },
    free_terminal: [...(p.free_terminal ?? [])],
    torque_limit: p.torque_limit ? [...p.torque_limit] : null,
    via_points: p.via_points.map(
      (v): ViaPoint =>
        v.kind === 'joints' ? { time: v.time, kind: 'joints', q: [...v.q] } : { time: v.time, kind: 'end-effector', x: v.x, y: v.y },
    ),
    obstacles: (p.obstacles ?? []).map((o) => ({ kind: o.kind, centre: [o.centre[0], o.centre[1]], size: [...o.size] })),
    obstacle_margin: p.obstacle_margin ?? 0,
    pd: { kp: p.pd.kp, kv: p.pd.kv },
  };
}

export function problemJson(p: Problem): string {
  return JSON.stringify(normalise(p));
}

function resize(v: number[], n: number, fill: number): number[] {
  const out = v.slice(0, n);
  while (out.length < n) out.push(out.length > 0 && fill !== 0 ? out[out.length - 1] : fill);
  return out;
}

/** The problem with `n` links: new links copy the last one, new joints start at 0. */
export function withLinkCount(p: Problem, n: number): Problem {
  const q = normalise(p);
  const old = links(q);
  if (n === old) return q;
  const last = q.chain.links[old - 1];
  const ls: Link[] = q.chain.links.slice(0, n);
  while (ls.length < n) ls.push({ ...last });
  q.chain.links = ls;
  const split = (x: number[]) => [resize(x.slice(0, old), n, 0), resize(x.slice(old), n, 0)].flat();
  q.start = split(q.start);
  q.goal = split(q.goal);
  if (q.control_weight.length) q.control_weight = resize(q.control_weight, n, 1);
  if (q.state_weight.length) q.state_weight = split(q.state_weight);
  if (q.torque_limit) q.torque_limit = resize(q.torque_limit, n, q.torque_limit[q.torque_limit.length - 1]);
  const reach = ls.reduce((s, l) => s + l.length, 0);
  q.via_points = q.via_points
    .map((v): ViaPoint => (v.kind === 'joints' ? { ...v, q: resize(v.q, n, 0) } : v))
    .filter((v) => v.kind === 'joints' || Math.hypot(v.x, v.y) <= reach);
  return q;
}

export function reach(c: Chain): number {
  return c.links.reduce((s, l) => s + l.length, 0);
}

export type Pt = [number, number];

/** Joint positions p_0 = origin … p_n = end effector. */
export function jointPositions(c: Chain, q: ArrayLike<number>, offset = 0): Pt[] {
  const out: Pt[] = [[0, 0]];
  let phi = 0;
  let x = 0;
  let y = 0;
  for (let i = 0; i < c.links.length; i++) {
    phi += q[offset + i];
    x += c.links[i].length * Math.cos(phi);
    y += c.links[i].length * Math.sin(phi);
    out.push([x, y]);
  }
  return out;
}

/** Centres of mass of the links. */
export function comPositions(c: Chain, q: ArrayLike<number>, offset = 0): Pt[] {
  const out: Pt[] = [];
  let phi = 0;
  let x = 0;
  let y = 0;
  for (let i = 0; i < c.links.length; i++) {
    phi += q[offset + i];
    const l = c.links[i];
    out.push([x + l.com * Math.cos(phi), y + l.com * Math.sin(phi)]);
    x += l.length * Math.cos(phi);
    y += l.length * Math.sin(phi);
  }
  return out;
}

export function endEffector(c: Chain, q: ArrayLike<number>, offset = 0): Pt {
  const p = jointPositions(c, q, offset);
  return p[p.length - 1];
}

/** Rounds to `digits` decimals (drag results), so URLs stay short and exact. */
export function round(x: number, digits: number): number {
  const f = 10 ** digits;
  const r = Math.round(x * f) / f;
  return Object.is(r, -0) ? 0 : r;
}

/** Wraps an angle into (−π, π]. */
export function wrapAngle(a: number): number {
  let r = a % (2 * Math.PI);
  if (r > Math.PI) r -= 2 * Math.PI;
  if (r <= -Math.PI) r += 2 * Math.PI;
  return r;
}
