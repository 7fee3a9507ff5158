// Every problem setting lives in the URL. This module turns a query string
// into a problem (validating every parameter: a bad one is reported against
// its field and ignored, the rest applies; a problem the wasm validator
// rejects as a whole keeps the last valid one) and a problem back into a
// query string. Nothing parsed here is ever inserted into the page as HTML.
//
// Parameters (lists are comma-separated, angles in radians, SI units):
//   preset   seed | swingup2 | chain5 | seed_limited | arm_obstacle | luxo_hop |
//            luxo_hurdle | hopper | biped_step   base problem; a character's
//            (luxo_hop …) takes the parameters not marked "arm"
//   solver   ddp | ilqr | adjoint | sqp | all
//   n        arm: link count 1–8
//   m, l     arm: masses (kg) and lengths (m), one per link (or one for all)
//   com, I   arm: centre-of-mass distances (m) and inertias (kg·m²); default: uniform rods
//   g        arm: gravity (m/s²), default 9.81
//   T, N     horizon (s) and steps; T/N ≤ 0.1 s
//   int      euler | semi-implicit | rk4
//   q0, qd0  arm: start angles and velocities; qg, qdg goal angles and velocities
//   umax     torque limits (N·m), one per joint or one for all; absent = none
//   via      via-points separated by ';': "ee,t,x,y" (end effector at time t)
//            or "q,t,q1,…,qn" (every coordinate at time t)
//   obs      keep-out shapes separated by ';': "c,x,y,r" (disc) or
//            "b,x,y,hw,hh" (box of half width and height); empty = none
//   margin   how far every link keeps from them (m), default 0
//   R, Q     diagonal control weights (n) and, arm, state weights (2n)
//   term     hard | soft,W
//   kp, kv   arm: gains of the PD initial guess
//   mu       character: friction coefficient μ of the ground, 0–10
//   ph       character: the contact schedule, phases separated by ';', each
//            "name:steps:contact,contact" (no contacts = flight); the steps
//            add up to N
//   land     character: the floating root's terminal x (m)
//   embed    1 = only the canvas and a minimal control strip
//   cam      character: follow (default) | fixed, whether the camera
//            follows the root of a motion too long to show whole at size

import { controls, dof, hasLanding, limits, isRod, links, normalise, reach, rod, withLinkCount } from './problem';
import type { FieldError as WasmFieldError, Obstacle, Phase, Preset, Problem, SolverChoice, ViaPoint } from './types';
import { INTEGRATORS, SOLVER_CHOICES } from './types';

/** The form fields an error message can be attached to. */
export type FieldKey =
  | 'preset'
  | 'solver'
  | 'links'
  | 'gravity'
  | 'horizon'
  | 'steps'
  | 'integrator'
  | 'start'
  | 'goal'
  | 'torque'
  | 'via'
  | 'obstacles'
  | 'weights'
  | 'terminal'
  | 'pd'
  | 'embed'
  | 'camera'
  | 'friction'
  | 'phases'
  | 'landing'
  | 'general';

export interface FieldError {
  field: FieldKey;
  param: string;
  message: string;
}

export type Camera = 'follow' | 'fixed';

export interface PageState {
  preset: string;
  solver: SolverChoice;
  problem: Problem;
  embed: boolean;
  camera: Camera;
}

/** Thrown by the parsers below; the message names the value and the rule. */
export class InputError extends Error {}

const NUMBER = /^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/;

/** A finite decimal number (no hex, no empty string, no Infinity). */
export function parseNumber(text: string, what: string): number {
  const s = text.trim();
  if (!NUMBER.test(s)) throw new InputError(`${what}: “${clip(s)}” is not a number`);
  const v = Number(s);
  if (!Number.isFinite(v)) throw new InputError(`${what}: “${clip(s)}” is not finite`);
  return v;
}

export interface Range {
  min?: number;
  max?: number;
  /** min is exclusive */
  above?: number;
  integer?: boolean;
}

export function checkRange(v: number, what: string, r: Range): number {
  if (r.integer && !Number.isInteger(v)) throw new InputError(`${what} must be a whole number, got ${v}`);
  if (r.above !== undefined && !(v > r.above)) throw new InputError(`${what} must be greater than ${r.above}, got ${v}`);
  if (r.min !== undefined && v < r.min) throw new InputError(`${what} must be at least ${r.min}, got ${v}`);
  if (r.max !== undefined && v > r.max) throw new InputError(`${what} must be at most ${r.max}, got ${v}`);
  return v;
}

export function parseRanged(text: string, what: string, r: Range): number {
  return checkRange(parseNumber(text, what), what, r);
}

/** A comma-separated list of `len` numbers (or one, repeated, if `broadcast`). */
export function parseList(text: string, what: string, len: number, r: Range = {}, broadcast = false): number[] {
  const parts = text.split(',');
  if (parts.length === 1 && broadcast && len > 1) {
    const v = parseRanged(parts[0], what, r);
    return new Array<number>(len).fill(v);
  }
  if (parts.length !== len) {
    throw new InputError(`${what}: expected ${len} value${len === 1 ? '' : 's'}${broadcast ? ' (or one for all)' : ''}, got ${parts.length}`);
  }
  return parts.map((p, i) => parseRanged(p, `${what} [${i + 1}]`, r));
}

function clip(s: string): string {
  return s.length > 40 ? `${s.slice(0, 40)}…` : s;
}

const ANGLE: Range = { min: -100, max: 100 };
const SPEED: Range = { min: -1000, max: 1000 };

/** The form field of a path into the problem, as the crate's errors name it. */
export function fieldKeyOf(path: string): FieldKey {
  const root = path.split(/[.[]/)[0];
  switch (root) {
    case 'chain':
      return path.startsWith('chain.gravity') ? 'gravity' : 'links';
    case 'via_points':
      return 'via';
    case 'obstacles':
    case 'obstacle_margin':
      return 'obstacles';
    case 'torque_limit':
      return 'torque';
    case 'phases':
    case 'friction':
      return root;
    case 'control_weight':
    case 'state_weight':
      return 'weights';
    case 'horizon':
    case 'steps':
    case 'start':
    case 'goal':
    case 'terminal':
    case 'pd':
    case 'integrator':
      return root;
    default:
      return 'general';
  }
}

function parseVia(text: string, p: Problem): ViaPoint[] {
  const n = dof(p);
  // A character's floating root reaches anywhere.
  const r = p.tree ? Infinity : reach(p.chain);
  return text.split(';').map((entry, i) => {
    const what = `via-point ${i + 1}`;
    const parts = entry.split(',');
    const kind = parts[0].trim();
    const time = parseRanged(parts[1] ?? '', `${what} time`, { above: 0 });
    if (!(time < p.horizon)) throw new InputError(`${what} time must be inside (0, T = ${p.horizon}), got ${time}`);
    if (kind === 'ee') {
      if (parts.length !== 4) throw new InputError(`${what}: "ee,t,x,y" needs 4 entries, got ${parts.length}`);
      const x = parseNumber(parts[2], `${what} x`);
      const y = parseNumber(parts[3], `${what} y`);
      if (Math.hypot(x, y) > r) throw new InputError(`${what}: (${x}, ${y}) is out of reach (${r.toFixed(3)} m)`);
      return { time, kind: 'end-effector', x, y };
    }
    if (kind === 'q') {
      if (parts.length !== 2 + n) throw new InputError(`${what}: "q,t,q1..q${n}" needs ${2 + n} entries, got ${parts.length}`);
      return { time, kind: 'joints', q: parts.slice(2).map((s, j) => parseRanged(s, `${what} q${j + 1}`, ANGLE)) };
    }
    throw new InputError(`${what}: kind must be "ee" or "q", got “${clip(kind)}”`);
  });
}

const PLACE: Range = { min: -100, max: 100 };
const SIZE: Range = { above: 0, max: 100 };

function parseObstacles(text: string): Obstacle[] {
  const shapes = text.split(';');
  if (shapes.length > limits().max_obstacles) throw new InputError(`at most ${limits().max_obstacles} obstacles, got ${shapes.length}`);
  return shapes.map((entry, i) => {
    const what = `obstacle ${i + 1}`;
    const parts = entry.split(',');
    const kind = parts[0].trim();
    const want = kind === 'c' ? 4 : kind === 'b' ? 5 : 0;
    if (want === 0) throw new InputError(`${what}: kind must be "c" or "b", got “${clip(kind)}”`);
    if (parts.length !== want) throw new InputError(`${what}: "${kind === 'c' ? 'c,x,y,r' : 'b,x,y,hw,hh'}" needs ${want} entries, got ${parts.length}`);
    const centre: [number, number] = [parseRanged(parts[1], `${what} x`, PLACE), parseRanged(parts[2], `${what} y`, PLACE)];
    const size = parts.slice(3).map((s, j) => parseRanged(s, `${what} size ${j + 1}`, SIZE));
    return { kind: kind === 'c' ? 'circle' : 'box', centre, size };
  });
}

/**
 * A contact schedule "name:steps:contact,contact;…" for problem `p`:
 * phases of whole steps ≥ 1, named uniquely, each holding contacts of the
 * character's (none: flight). The sum is not checked here.
 */
export function parsePhases(text: string, p: Problem): Phase[] {
  const names = (p.tree?.contacts ?? []).map((c) => c.name);
  const entries = text.split(';');
  if (entries.length > limits().max_steps) throw new InputError(`at most ${limits().max_steps} phases, got ${entries.length}`);
  const seen = new Set<string>();
  return entries.map((entry, i) => {
    const what = `phase ${i + 1}`;
    const parts = entry.split(':');
    if (parts.length !== 3) throw new InputError(`${what}: "name:steps:contacts" needs 3 parts, got ${parts.length}`);
    const name = parts[0].trim();
    if (name === '' || name.length > 40) throw new InputError(`${what}: a name of 1 to 40 characters, got “${clip(name)}”`);
    if (seen.has(name)) throw new InputError(`${what}: the name “${clip(name)}” is taken`);
    seen.add(name);
    const steps = parseRanged(parts[1], `${what} steps`, { min: 1, max: limits().max_steps, integer: true });
    const contacts = parts[2].trim() === '' ? [] : parts[2].split(',').map((c) => c.trim());
    for (const c of contacts) {
      if (!names.includes(c)) throw new InputError(`${what}: no contact “${clip(c)}” (the character has ${names.join(', ')})`);
    }
    if (new Set(contacts).size !== contacts.length) throw new InputError(`${what}: a contact listed twice`);
    return { name, steps, contacts };
  });
}

/** The schedule as `parsePhases` reads it. */
export function phasesText(phases: Phase[]): string {
  return phases.map((ph) => `${ph.name}:${ph.steps}:${(ph.contacts ?? []).join(',')}`).join(';');
}

/** The URL parameters parseSearch reads. */
export const KNOWN = new Set([
  'preset', 'solver', 'n', 'm', 'l', 'com', 'I', 'g', 'T', 'N', 'int', 'q0', 'qd0', 'qg', 'qdg',
  'umax', 'via', 'obs', 'margin', 'R', 'Q', 'term', 'kp', 'kv', 'embed', 'cam', 'mu', 'ph', 'land',
]);

/**
 * Parses a query string. `validate` is the wasm validator (returns the
 * `{field, message}` it throws, or null); `fallback` is the last valid state, kept if the parsed
 * problem is rejected as a whole.
 */
export function parseSearch(
  search: string,
  presets: Preset[],
  validate: (p: Problem) => WasmFieldError | null,
  fallback: PageState,
): { state: PageState; errors: FieldError[] } {
  const q = new URLSearchParams(search);
  const errors: FieldError[] = [];
  const attempt = (param: string, field: FieldKey, f: (text: string) => void) => {
    const text = q.get(param);
    if (text === null) return;
    try {
      f(text);
    } catch (e) {
      if (!(e instanceof InputError)) throw e;
      errors.push({ field, param, message: `URL parameter ${param}: ${e.message}` });
    }
  };
  for (const key of q.keys()) {
    if (!KNOWN.has(key)) errors.push({ field: 'general', param: key, message: `unknown URL parameter “${clip(key)}” ignored` });
  }

  let preset = fallback.preset;
  let p: Problem = normalise(presets.find((x) => x.name === preset)?.problem ?? fallback.problem);
  attempt('preset', 'preset', (t) => {
    const found = presets.find((x) => x.name === t);
    if (!found) throw new InputError(`unknown preset “${clip(t)}” (one of ${presets.map((x) => x.name).join(', ')})`);
    preset = found.name;
    p = normalise(found.problem);
  });
  let solver: SolverChoice = fallback.solver;
  attempt('solver', 'solver', (t) => {
    if (!(SOLVER_CHOICES as readonly string[]).includes(t)) throw new InputError(`unknown solver “${clip(t)}” (one of ${SOLVER_CHOICES.join(', ')})`);
    solver = t as SolverChoice;
  });
  // A character's bodies, start and goal are its preset's: the arm's parameters are refused.
  const arm = p.tree === null;
  const armAttempt = (param: string, field: FieldKey, f: (text: string) => void) => {
    if (arm) attempt(param, field, f);
    else if (q.get(param) !== null) errors.push({ field, param, message: `URL parameter ${param}: an arm's, not for the character ${preset}; ignored` });
  };
  // And a character's schedule, friction and landing spot are refused for an arm.
  const characterAttempt = (param: string, field: FieldKey, f: (text: string) => void) => {
    if (!arm) attempt(param, field, f);
    else if (q.get(param) !== null) errors.push({ field, param, message: `URL parameter ${param}: a character's, not for the arm ${preset}; ignored` });
  };
  let embed = false;
  attempt('embed', 'embed', (t) => {
    if (t !== '0' && t !== '1') throw new InputError(`must be 0 or 1, got “${clip(t)}”`);
    embed = t === '1';
  });
  let camera: Camera = 'follow';
  characterAttempt('cam', 'camera', (t) => {
    if (t !== 'follow' && t !== 'fixed') throw new InputError(`must be follow or fixed, got “${clip(t)}”`);
    camera = t;
  });

  armAttempt('n', 'links', (t) => {
    p = withLinkCount(p, parseRanged(t, 'link count n', { min: 1, max: limits().max_links, integer: true }));
  });
  const n = links(p);
  let masses = p.chain.links.map((l) => l.mass);
  let lengths = p.chain.links.map((l) => l.length);
  let changed = false;
  armAttempt('m', 'links', (t) => {
    masses = parseList(t, 'masses m', n, { above: 0, max: 1000 }, true);
    changed = true;
  });
  armAttempt('l', 'links', (t) => {
    lengths = parseList(t, 'lengths l', n, { above: 0, max: 100 }, true);
    changed = true;
  });
  if (changed) p.chain.links = p.chain.links.map((_, i) => rod(masses[i], lengths[i]));
  armAttempt('com', 'links', (t) => {
    const c = parseList(t, 'centres of mass com', n, { min: 0 }, true);
    c.forEach((v, i) => {
      if (v > p.chain.links[i].length) throw new InputError(`centre of mass of link ${i + 1} (${v}) lies beyond its length ${p.chain.links[i].length}`);
    });
    c.forEach((v, i) => (p.chain.links[i].com = v));
  });
  armAttempt('I', 'links', (t) => {
    const c = parseList(t, 'inertias I', n, { min: 0 }, true);
    c.forEach((v, i) => (p.chain.links[i].inertia = v));
  });
  armAttempt('g', 'gravity', (t) => {
    p.chain.gravity = parseRanged(t, 'gravity g', { min: -100, max: 100 });
  });
  attempt('T', 'horizon', (t) => {
    p.horizon = parseRanged(t, 'horizon T', { above: 0, max: 100 });
  });
  attempt('N', 'steps', (t) => {
    p.steps = parseRanged(t, 'steps N', { min: 1, max: limits().max_steps, integer: true });
  });
  characterAttempt('ph', 'phases', (t) => {
    const phases = parsePhases(t, p);
    const sum = phases.reduce((a, ph) => a + ph.steps, 0);
    if (sum !== p.steps) throw new InputError(`the phases add up to ${sum} steps, not N = ${p.steps}`);
    p.phases = phases;
  });
  characterAttempt('mu', 'friction', (t) => {
    p.friction = parseRanged(t, 'friction μ', { min: 0, max: 10 });
  });
  characterAttempt('land', 'landing', (t) => {
    if (!hasLanding(p)) throw new InputError(`${preset} leaves its root's terminal x free`);
    p.goal[0] = parseRanged(t, 'landing x', PLACE);
  });
  if (p.horizon / p.steps > limits().max_dt) {
    errors.push({
      field: 'steps',
      param: 'N',
      message: `time step T/N = ${(p.horizon / p.steps).toPrecision(3)} s is above ${limits().max_dt} s: raise N or lower T`,
    });
  }
  attempt('int', 'integrator', (t) => {
    if (!(INTEGRATORS as readonly string[]).includes(t)) throw new InputError(`unknown integrator “${clip(t)}” (one of ${INTEGRATORS.join(', ')})`);
    p.integrator = t as Problem['integrator'];
  });
  armAttempt('q0', 'start', (t) => p.start.splice(0, n, ...parseList(t, 'start angles q0', n, ANGLE)));
  armAttempt('qd0', 'start', (t) => p.start.splice(n, n, ...parseList(t, 'start velocities qd0', n, SPEED)));
  armAttempt('qg', 'goal', (t) => p.goal.splice(0, n, ...parseList(t, 'goal angles qg', n, ANGLE)));
  armAttempt('qdg', 'goal', (t) => p.goal.splice(n, n, ...parseList(t, 'goal velocities qdg', n, SPEED)));
  const nu = controls(p);
  attempt('umax', 'torque', (t) => {
    p.torque_limit = t === 'none' ? null : parseList(t, 'torque limit umax', nu, { above: 0, max: 1e6 }, true);
  });
  attempt('via', 'via', (t) => {
    p.via_points = t === '' ? [] : parseVia(t, p);
  });
  attempt('obs', 'obstacles', (t) => {
    p.obstacles = t === '' ? [] : parseObstacles(t);
  });
  attempt('margin', 'obstacles', (t) => {
    p.obstacle_margin = parseRanged(t, 'obstacle margin', { min: 0, max: 10 });
  });
  attempt('R', 'weights', (t) => {
    p.control_weight = parseList(t, 'control weights R', nu, { above: 0, max: 1e9 });
  });
  armAttempt('Q', 'weights', (t) => {
    p.state_weight = parseList(t, 'state weights Q', 2 * n, { min: 0, max: 1e9 });
  });
  attempt('term', 'terminal', (t) => {
    if (t === 'hard') p.terminal = { kind: 'hard' };
    else if (t.startsWith('soft,')) p.terminal = { kind: 'soft', weight: parseRanged(t.slice(5), 'soft terminal weight', { above: 0, max: 1e12 }) };
    else throw new InputError(`must be "hard" or "soft,W", got “${clip(t)}”`);
  });
  armAttempt('kp', 'pd', (t) => {
    p.pd.kp = parseRanged(t, 'PD gain kp', { above: 0, max: 1e6 });
  });
  armAttempt('kv', 'pd', (t) => {
    p.pd.kv = parseRanged(t, 'PD gain kv', { min: 0, max: 1e6 });
  });

  // A time step beyond the limit has been reported against its field above.
  const tooCoarse = p.horizon / p.steps > limits().max_dt;
  const problemError = tooCoarse ? null : validate(p);
  if (tooCoarse || problemError !== null) {
    if (problemError !== null) {
      errors.push({ field: fieldKeyOf(problemError.field), param: '', message: `URL problem rejected: ${problemError.message}` });
    }
    return { state: { ...fallback, embed, camera, solver }, errors };
  }
  return { state: { preset, solver, problem: p, embed, camera }, errors };
}

const num = (x: number) => String(x);
const list = (v: number[]) => v.map(num).join(',');

/** The query string (without "?") of a state: every problem setting. */
export function toSearch(s: PageState): string {
  const p = s.problem;
  const n = links(p);
  const arm = p.tree === null;
  const out: [string, string][] = [
    ['preset', s.preset],
    ['solver', s.solver],
  ];
  if (arm) {
    out.push(['n', String(n)], ['m', list(p.chain.links.map((l) => l.mass))], ['l', list(p.chain.links.map((l) => l.length))]);
    if (!p.chain.links.every(isRod)) {
      out.push(['com', list(p.chain.links.map((l) => l.com))], ['I', list(p.chain.links.map((l) => l.inertia))]);
    }
    if (p.chain.gravity !== 9.81) out.push(['g', num(p.chain.gravity)]);
  }
  out.push(['T', num(p.horizon)], ['N', String(p.steps)], ['int', p.integrator]);
  if (arm) {
    out.push(['q0', list(p.start.slice(0, n))]);
    if (p.start.slice(n).some((v) => v !== 0)) out.push(['qd0', list(p.start.slice(n))]);
    out.push(['qg', list(p.goal.slice(0, n))]);
    if (p.goal.slice(n).some((v) => v !== 0)) out.push(['qdg', list(p.goal.slice(n))]);
  }
  if (p.torque_limit) out.push(['umax', p.torque_limit.every((v) => v === p.torque_limit![0]) ? num(p.torque_limit[0]) : list(p.torque_limit)]);
  if (p.via_points.length) {
    out.push([
      'via',
      p.via_points
        .map((v) => (v.kind === 'end-effector' ? `ee,${num(v.time)},${num(v.x)},${num(v.y)}` : `q,${num(v.time)},${list(v.q)}`))
        .join(';'),
    ]);
  }
  if (p.obstacles.length) {
    out.push(['obs', p.obstacles.map((o) => `${o.kind === 'circle' ? 'c' : 'b'},${num(o.centre[0])},${num(o.centre[1])},${list(o.size)}`).join(';')]);
  }
  if (p.obstacles.length || p.obstacle_margin !== 0) out.push(['margin', num(p.obstacle_margin)]);
  if (p.control_weight.length) out.push(['R', list(p.control_weight)]);
  if (arm && p.state_weight.length) out.push(['Q', list(p.state_weight)]);
  if (p.terminal.kind === 'soft') out.push(['term', `soft,${num(p.terminal.weight)}`]);
  if (arm && (p.pd.kp !== 25 || p.pd.kv !== 10)) out.push(['kp', num(p.pd.kp)], ['kv', num(p.pd.kv)]);
  if (!arm) {
    out.push(['ph', phasesText(p.phases)], ['mu', num(p.friction)]);
    if (hasLanding(p)) out.push(['land', num(p.goal[0])]);
  }
  if (s.embed) out.push(['embed', '1']);
  if (!arm && s.camera === 'fixed') out.push(['cam', 'fixed']);
  return out
    .map(([k, v]) => `${k}=${encodeURIComponent(v).replace(/%2C/g, ',').replace(/%3B/g, ';').replace(/%3A/g, ':')}`)
    .join('&');
}
