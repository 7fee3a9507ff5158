#!/usr/bin/env node
// Checks the physics of a JSON trajectory file (docs/trajectory-file.md)
// from the file alone, by a formulation of its own: recursive Newton–Euler
// inverse dynamics of the planar chain its `bodies` describe, with gravity
// `gravity` along −y. It checks
//
//   * the start: the first state is `x0`;
//   * the poses: `body_angle` and `body_com` follow from q and the bodies;
//   * every step: replayed from x_t under u_t by the file's `integrator`
//     (explicit Euler, semi-implicit Euler or RK4, with q̈ from M q̈ = u − h,
//     M and h from the inverse dynamics), it must land on x_{t+1};
//
// and reports the terminal error |x_N − goal|. Tolerances: a dynamics defect
// of at most DEFECT (1e-8, the solvers' own bar) in every state entry, poses
// to 1e-12 m and rad, and the start exactly.
//
//   node scripts/check_trajectory.mjs FILE.json     exit 0 if it holds, 1 if not

import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';

const cross = (a, b) => a[0] * b[1] - a[1] * b[0];

/** Largest dynamics defect |x_{t+1} − F(x_t, u_t)| accepted: the solvers' bar (docs/solvers.md). */
export const DEFECT = 1e-8;

/** Joint torques that give the chain `bodies` accelerations qdd at (q, qd), by Newton–Euler. */
export function inverseDynamics(bodies, g, q, qd, qdd) {
  const n = bodies.length;
  let phi = 0, w = 0, al = 0;
  let a = [0, 0];
  const e = [], aCom = [], omega = [], alpha = [];
  for (let i = 0; i < n; i++) {
    phi += q[i];
    w += qd[i];
    al += qdd[i];
    const u = [Math.cos(phi), Math.sin(phi)];
    const c = bodies[i].com;
    // a_c = a_joint + α × r − ω² r, r = c·e (planar: α × r = α·(−r_y, r_x)).
    aCom.push([a[0] - al * c * u[1] - w * w * c * u[0], a[1] + al * c * u[0] - w * w * c * u[1]]);
    const l = bodies[i].length;
    a = [a[0] - al * l * u[1] - w * w * l * u[0], a[1] + al * l * u[0] - w * w * l * u[1]];
    e.push(u);
    omega.push(w);
    alpha.push(al);
  }
  const tau = new Array(n).fill(0);
  let fNext = [0, 0];
  let tNext = 0;
  for (let i = n - 1; i >= 0; i--) {
    const b = bodies[i];
    // Force from the parent at joint i: m (a_c + g ŷ) plus what link i passes to its child.
    const f = [b.mass * aCom[i][0] + fNext[0], b.mass * (aCom[i][1] + g) + fNext[1]];
    const rc = [b.com * e[i][0], b.com * e[i][1]];
    const rl = [b.length * e[i][0], b.length * e[i][1]];
    tau[i] = b.inertia * alpha[i] + cross(rc, [b.mass * aCom[i][0], b.mass * (aCom[i][1] + g)]) + cross(rl, fNext) + tNext;
    fNext = f;
    tNext = tau[i];
  }
  return tau;
}

/** q̈ from M q̈ = u − h, M and h from inverse dynamics, by Gaussian elimination. */
function forwardDynamics(bodies, g, q, qd, u) {
  const n = bodies.length;
  const zero = new Array(n).fill(0);
  const h = inverseDynamics(bodies, g, q, qd, zero);
  const m = [];
  for (let j = 0; j < n; j++) {
    const ej = zero.slice();
    ej[j] = 1;
    const col = inverseDynamics(bodies, g, q, qd, ej);
    for (let i = 0; i < n; i++) (m[i] ??= [])[j] = col[i] - h[i];
  }
  const rhs = u.map((v, i) => v - h[i]);
  for (let k = 0; k < n; k++) {
    let p = k;
    for (let i = k + 1; i < n; i++) if (Math.abs(m[i][k]) > Math.abs(m[p][k])) p = i;
    [m[k], m[p]] = [m[p], m[k]];
    [rhs[k], rhs[p]] = [rhs[p], rhs[k]];
    for (let i = k + 1; i < n; i++) {
      const f = m[i][k] / m[k][k];
      for (let j = k; j < n; j++) m[i][j] -= f * m[k][j];
      rhs[i] -= f * rhs[k];
    }
  }
  const x = new Array(n).fill(0);
  for (let i = n - 1; i >= 0; i--) {
    let s = rhs[i];
    for (let j = i + 1; j < n; j++) s -= m[i][j] * x[j];
    x[i] = s / m[i][i];
  }
  return x;
}

/** One step of `integrator` from (q, q̇) under u, as docs/model.md states the three schemes. */
export function step(integrator, bodies, g, q, qd, u, dt) {
  const n = bodies.length;
  const f = (x) => [...x.slice(n), ...forwardDynamics(bodies, g, x.slice(0, n), x.slice(n), u)];
  const x = [...q, ...qd];
  const add = (a, b, s) => a.map((v, i) => v + s * b[i]);
  if (integrator === 'euler') return add(x, f(x), dt);
  if (integrator === 'semi-implicit') {
    const qd1 = add(qd, forwardDynamics(bodies, g, q, qd, u), dt);
    return [...add(q, qd1, dt), ...qd1];
  }
  if (integrator !== 'rk4') throw new Error(`unknown integrator ${integrator}`);
  const k1 = f(x);
  const k2 = f(add(x, k1, dt / 2));
  const k3 = f(add(x, k2, dt / 2));
  const k4 = f(add(x, k3, dt));
  return x.map((v, i) => v + (dt / 6) * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]));
}

/** The file's failures (empty if its physics holds) and the largest residuals. */
export function check(file) {
  const failures = [];
  const { bodies, dt, q, qd, u } = file;
  const g = file.gravity;
  const n = bodies?.length ?? 0;
  if (!(n > 0) || !(dt > 0) || !Number.isFinite(g) || !Array.isArray(q) || !Array.isArray(u)) {
    return { failures: ['the file lacks bodies, dt, gravity, q or u'], maxima: {} };
  }
  if (bodies.some((b, i) => b.parent !== (i === 0 ? null : i - 1))) failures.push('bodies: only chains (each body the child of the one before) are checked');
  const N = u.length;
  const maxima = { dynamics: 0, poses: 0, start: 0 };
  const worst = (key, v, what, tol) => {
    if (!(v <= tol)) failures.push(`${what}: residual ${v} above ${tol}`);
    if (!(v <= maxima[key])) maxima[key] = Number.isFinite(v) ? Math.max(maxima[key], v) : v;
  };
  const x0 = [...q[0], ...qd[0]];
  worst('start', Math.max(...x0.map((v, i) => Math.abs(v - file.x0[i]))), 'x_0 against x0', 0);
  for (let t = 0; t <= N; t++) {
    let phi = 0;
    let joint = [0, 0];
    for (let i = 0; i < n; i++) {
      phi += q[t][i];
      const c = [joint[0] + bodies[i].com * Math.cos(phi), joint[1] + bodies[i].com * Math.sin(phi)];
      const r = Math.max(Math.abs(phi - file.body_angle[t][i]), Math.abs(c[0] - file.body_com[t][i][0]), Math.abs(c[1] - file.body_com[t][i][1]));
      worst('poses', r, `pose of body ${i} at state ${t}`, 1e-12);
      joint = [joint[0] + bodies[i].length * Math.cos(phi), joint[1] + bodies[i].length * Math.sin(phi)];
    }
  }
  for (let t = 0; t < N; t++) {
    let x1;
    try {
      x1 = step(file.integrator, bodies, g, q[t], qd[t], u[t], dt);
    } catch (e) {
      failures.push(`integrator: ${e.message}`);
      break;
    }
    const want = [...q[t + 1], ...qd[t + 1]];
    worst('dynamics', Math.max(...x1.map((v, i) => Math.abs(v - want[i]))), `step ${t} (${file.integrator}): defect`, DEFECT);
  }
  const xN = [...q[N], ...qd[N]];
  maxima.terminal = Math.max(...xN.map((v, i) => Math.abs(v - file.goal[i])));
  return { failures, maxima };
}

if (process.argv[1] === fileURLToPath(import.meta.url)) {
  const path = process.argv[2];
  if (!path) {
    console.error('usage: node scripts/check_trajectory.mjs FILE.json');
    process.exit(2);
  }
  const { failures, maxima } = check(JSON.parse(readFileSync(path, 'utf8')));
  console.log(JSON.stringify(maxima));
  for (const f of failures.slice(0, 20)) console.error(f);
  process.exit(failures.length ? 1 : 0);
}
