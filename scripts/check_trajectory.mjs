#!/usr/bin/env node
// Checks the physics of a JSON trajectory file (docs/trajectory-file.md)
// from the file alone, by a formulation of its own: the principle of
// virtual work over the planar tree its `bodies` describe (an arm is the
// tree whose body i hangs from the far end of body i − 1), with gravity
// `gravity` along −y. For every body k with centre of mass c_k, angle φ_k
// and the point o_j where body j's joint sits, the generalised force of
// coordinate j is
//
//   τ_x, τ_y = Σ_k m_k (c̈_k + g ŷ)                         (a floating root)
//   τ_j      = Σ_{k below j} [ I_k φ̈_k + (c_k − o_j) × m_k (c̈_k + g ŷ) ]
//
// so that M q̈ + h = τ(q, q̇, q̈): inverse dynamics without a mass-matrix
// algorithm, M by columns from it. Held contact points p (the file's `held`)
// add Jᵀf with ∂p/∂q_j = R(p − o_j) below j; their accelerations vanish
// (J q̈ + J̇q̇ = 0, the forces from J M⁻¹ Jᵀ by its pseudo-inverse, since
// heel and toe on one foot are redundant), and at a touchdown (a step whose
// held points include one the step before did not hold) a plastic impact
// stops them first: q̇⁺ = q̇ + M⁻¹JᵀΛ with J q̇⁺ = 0. It checks
//
//   * the start: the first state is `x0`;
//   * the poses: `body_angle` and `body_com` follow from q and the bodies;
//   * every step: replayed from x_t under u_t by the file's `integrator`
//     (explicit Euler, semi-implicit Euler or RK4), it must land on x_{t+1};
//   * the contact forces: at each step's start (after its impact) the file's
//     `contact_force` must give the same generalised force Jᵀf as the
//     dynamics, zero on points not held; the ground only pushes, f_y ≥ 0,
//     inside the friction cone |f_x| ≤ μ f_y;
//   * the impacts: no kinetic energy is gained;
//   * the ground (the floor y = 0 and the file's `ground` blocks, each
//     [x0, x1] × [0, height]): a contact point not held during a step is
//     inside neither at that step's end, and a point the schedule starts
//     holding (at the start or at a touchdown) is on the surface there,
//     y = the height of the block under it, or 0;
//
// and reports the terminal error |x_N − goal| over the entries the terminal
// condition fixes (not `free_terminal`), and the drift of held points.
// Tolerances: a dynamics defect of at most DEFECT (1e-8, the solvers' own
// bar) in every state entry, poses to 1e-12 m and rad, the start exactly,
// force rows and ground clearance to INEQUALITY (the solvers' bar on
// inequalities), Jᵀf to FORCE times the total weight.
//
//   node scripts/check_trajectory.mjs FILE.json     exit 0 if it holds, 1 if not

import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';

const cross = (a, b) => a[0] * b[1] - a[1] * b[0];
/** The quarter turn R(x, y) = (−y, x). */
const perp = (a) => [-a[1], a[0]];

/** Largest dynamics defect |x_{t+1} − F(x_t, u_t)| accepted: the solvers' bar (docs/solvers.md). */
export const DEFECT = 1e-8;
/** Largest violation of a force row or of the ground clearance accepted, N or m. */
export const INEQUALITY = 1e-8;
/** Largest mismatch of the file's Jᵀf with the dynamics', in units of the total weight. */
export const FORCE = 1e-8;

/** The height of the ground's surface over x: the top of a block [x0, x1] there (the higher of two), else 0. */
export function surface(blocks, x) {
  return blocks.reduce((h, b) => (b.x[0] <= x && x <= b.x[1] ? Math.max(h, b.height) : h), 0);
}

/** How deep p is inside the floor y ≤ 0 or a block (the least of its distances to the block's faces), ≤ 0 outside. */
export function depth(blocks, p) {
  const [x, y] = p;
  return blocks.reduce((d, b) => Math.max(d, Math.min(x - b.x[0], b.x[1] - x, b.height - y)), -y);
}

/** The tree the file describes: bodies, root kind, coordinates. */
export function treeOf(file) {
  const bodies = file.bodies;
  const floating = file.root === 'floating';
  const base = floating ? 2 : 0;
  const nq = bodies.length + base;
  const nu = floating ? bodies.length - 1 : bodies.length;
  const attach = bodies.map((b) => b.attach ?? (b.parent == null ? [0, 0] : [bodies[b.parent].length, 0]));
  // below[j][k]: body k is body j or hangs (through others) from it.
  const below = bodies.map((_, j) => bodies.map((_, k) => {
    for (let i = k; i != null; i = bodies[i].parent) if (i === j) return true;
    return false;
  }));
  return { bodies, floating, base, nq, nu, attach, below, g: file.gravity, contacts: file.contacts ?? [] };
}

/**
 * Positions, rates and accelerations of every body at (q, q̇, q̈): joint
 * points o, angles φ, centres of mass c, and their derivatives.
 */
function motion(tree, q, qd, qdd) {
  const { bodies, base, attach } = tree;
  const n = bodies.length;
  const s = { o: [], v: [], a: [], phi: [], w: [], al: [], c: [], ac: [] };
  for (let i = 0; i < n; i++) {
    const j = base + i;
    const p = bodies[i].parent;
    let o, v, a, phi, w, al;
    if (p == null) {
      o = tree.floating ? [q[0], q[1]] : [0, 0];
      v = tree.floating ? [qd[0], qd[1]] : [0, 0];
      a = tree.floating ? [qdd[0], qdd[1]] : [0, 0];
      [phi, w, al] = [q[j], qd[j], qdd[j]];
    } else {
      const e = [Math.cos(s.phi[p]), Math.sin(s.phi[p])];
      const r = [attach[i][0] * e[0] - attach[i][1] * e[1], attach[i][0] * e[1] + attach[i][1] * e[0]];
      o = [s.o[p][0] + r[0], s.o[p][1] + r[1]];
      v = [s.v[p][0] - s.w[p] * r[1], s.v[p][1] + s.w[p] * r[0]];
      a = [s.a[p][0] - s.al[p] * r[1] - s.w[p] ** 2 * r[0], s.a[p][1] + s.al[p] * r[0] - s.w[p] ** 2 * r[1]];
      [phi, w, al] = [s.phi[p] + q[j], s.w[p] + qd[j], s.al[p] + qdd[j]];
    }
    s.o.push(o); s.v.push(v); s.a.push(a); s.phi.push(phi); s.w.push(w); s.al.push(al);
    const rc = [bodies[i].com * Math.cos(phi), bodies[i].com * Math.sin(phi)];
    s.c.push([o[0] + rc[0], o[1] + rc[1]]);
    s.ac.push([a[0] - al * rc[1] - w * w * rc[0], a[1] + al * rc[0] - w * w * rc[1]]);
  }
  return s;
}

/** A point (along, across) of body b: its position, velocity and acceleration. */
function point(s, b, along, across) {
  const e = [Math.cos(s.phi[b]), Math.sin(s.phi[b])];
  const r = [along * e[0] - across * e[1], along * e[1] + across * e[0]];
  const w = s.w[b];
  const al = s.al[b];
  return {
    p: [s.o[b][0] + r[0], s.o[b][1] + r[1]],
    v: [s.v[b][0] - w * r[1], s.v[b][1] + w * r[0]],
    a: [s.a[b][0] - al * r[1] - w * w * r[0], s.a[b][1] + al * r[0] - w * w * r[1]],
  };
}

/** τ(q, q̇, q̈) = M q̈ + h by virtual work (see the head of the file). */
export function inverseDynamics(tree, q, qd, qdd) {
  const { bodies, base, nq, below, g } = tree;
  const s = motion(tree, q, qd, qdd);
  const f = bodies.map((b, k) => [b.mass * s.ac[k][0], b.mass * (s.ac[k][1] + g)]);
  const tau = new Array(nq).fill(0);
  if (tree.floating) {
    for (const fk of f) {
      tau[0] += fk[0];
      tau[1] += fk[1];
    }
  }
  for (let j = 0; j < bodies.length; j++) {
    for (let k = 0; k < bodies.length; k++) {
      if (!below[j][k]) continue;
      const r = [s.c[k][0] - s.o[j][0], s.c[k][1] - s.o[j][1]];
      tau[base + j] += bodies[k].inertia * s.al[k] + cross(r, f[k]);
    }
  }
  return tau;
}

/** Rows ∂p/∂q of the held points (x then y per point) and their drift J̇q̇ at (q, q̇). */
function contactRows(tree, q, qd, held) {
  const { base, nq, below, contacts } = tree;
  const s = motion(tree, q, qd, new Array(nq).fill(0));
  const J = [];
  const drift = [];
  for (const c of held) {
    const { body, point: [along, across] } = contacts[c];
    const pt = point(s, body, along, across);
    const rx = new Array(nq).fill(0);
    const ry = new Array(nq).fill(0);
    if (tree.floating) {
      rx[0] = 1;
      ry[1] = 1;
    }
    for (let j = 0; j < tree.bodies.length; j++) {
      if (!below[j][body]) continue;
      const d = perp([pt.p[0] - s.o[j][0], pt.p[1] - s.o[j][1]]);
      rx[base + j] = d[0];
      ry[base + j] = d[1];
    }
    J.push(rx, ry);
    drift.push(pt.a[0], pt.a[1]);
  }
  return { J, drift };
}

/** x of A x = b by Gaussian elimination with partial pivoting (A square, copied). */
function solve(A, b) {
  const n = b.length;
  const m = A.map((r) => r.slice());
  const x = b.slice();
  for (let k = 0; k < n; k++) {
    let p = k;
    for (let i = k + 1; i < n; i++) if (Math.abs(m[i][k]) > Math.abs(m[p][k])) p = i;
    [m[k], m[p]] = [m[p], m[k]];
    [x[k], x[p]] = [x[p], x[k]];
    for (let i = k + 1; i < n; i++) {
      const f = m[i][k] / m[k][k];
      for (let j = k; j < n; j++) m[i][j] -= f * m[k][j];
      x[i] -= f * x[k];
    }
  }
  for (let i = n - 1; i >= 0; i--) {
    let v = x[i];
    for (let j = i + 1; j < n; j++) v -= m[i][j] * x[j];
    x[i] = v / m[i][i];
  }
  return x;
}

/** A⁺ b for symmetric positive semi-definite A, by Jacobi's eigenvalue method. */
function pseudoSolve(A, b) {
  const n = b.length;
  const a = A.map((r) => r.slice());
  const V = a.map((_, i) => a.map((_, j) => (i === j ? 1 : 0)));
  for (let sweep = 0; sweep < 100; sweep++) {
    let off = 0;
    for (let i = 0; i < n; i++) for (let j = i + 1; j < n; j++) off += a[i][j] ** 2;
    if (off < 1e-30 * (1 + a.reduce((s, r, i) => s + r[i] ** 2, 0))) break;
    for (let p = 0; p < n; p++) {
      for (let r = p + 1; r < n; r++) {
        if (a[p][r] === 0) continue;
        const th = (a[r][r] - a[p][p]) / (2 * a[p][r]);
        const t = Math.sign(th || 1) / (Math.abs(th) + Math.sqrt(th * th + 1));
        const c = 1 / Math.sqrt(t * t + 1);
        const s = t * c;
        for (let k = 0; k < n; k++) {
          const [akp, akr] = [a[k][p], a[k][r]];
          a[k][p] = c * akp - s * akr;
          a[k][r] = s * akp + c * akr;
        }
        for (let k = 0; k < n; k++) {
          const [apk, ark] = [a[p][k], a[r][k]];
          a[p][k] = c * apk - s * ark;
          a[r][k] = s * apk + c * ark;
        }
        for (let k = 0; k < n; k++) {
          const [vkp, vkr] = [V[k][p], V[k][r]];
          V[k][p] = c * vkp - s * vkr;
          V[k][r] = s * vkp + c * vkr;
        }
      }
    }
  }
  const top = Math.max(...a.map((r, i) => Math.abs(r[i])));
  const x = new Array(n).fill(0);
  for (let k = 0; k < n; k++) {
    const lam = a[k][k];
    if (!(lam > 1e-12 * top)) continue;
    let proj = 0;
    for (let i = 0; i < n; i++) proj += V[i][k] * b[i];
    for (let i = 0; i < n; i++) x[i] += (V[i][k] * proj) / lam;
  }
  return x;
}

const matVec = (A, x) => A.map((r) => r.reduce((s, v, j) => s + v * x[j], 0));
const transVec = (A, y, n) => {
  const out = new Array(n).fill(0);
  A.forEach((r, i) => r.forEach((v, j) => (out[j] += v * y[i])));
  return out;
};

/** M(q) by columns of the inverse dynamics, and h(q, q̇). */
function massAndBias(tree, q, qd) {
  const zero = new Array(tree.nq).fill(0);
  const h = inverseDynamics(tree, q, qd, zero);
  const still = inverseDynamics(tree, q, zero, zero);
  const M = zero.map(() => []);
  for (let j = 0; j < tree.nq; j++) {
    const e = zero.slice();
    e[j] = 1;
    const col = inverseDynamics(tree, q, zero, e);
    for (let i = 0; i < tree.nq; i++) M[i][j] = col[i] - still[i];
  }
  return { M, h };
}

/** S u: the torques on the last nu coordinates. */
function actuation(tree, u) {
  const tau = new Array(tree.nq).fill(0);
  for (let i = 0; i < tree.nu; i++) tau[tree.nq - tree.nu + i] = u[i];
  return tau;
}

/** q̈ and the held points' forces at (q, q̇) under u (the contact dynamics). */
export function contactDynamics(tree, q, qd, u, held) {
  const { M, h } = massAndBias(tree, q, qd);
  const rhs = actuation(tree, u).map((v, i) => v - h[i]);
  const free = solve(M, rhs);
  if (held.length === 0) return { qdd: free, force: [], M };
  const { J, drift } = contactRows(tree, q, qd, held);
  const MinvJt = J.map((row) => solve(M, row));
  const A = J.map((ri) => MinvJt.map((cj) => ri.reduce((s, v, k) => s + v * cj[k], 0)));
  const b = matVec(J, free).map((v, i) => -(v + drift[i]));
  const force = pseudoSolve(A, b);
  const qdd = free.map((v, k) => v + MinvJt.reduce((s, c, i) => s + c[k] * force[i], 0));
  return { qdd, force, M };
}

/** The plastic impact: q̇⁺ with the held points stopped. */
export function impact(tree, q, qd, held) {
  const { M } = massAndBias(tree, q, qd);
  const { J } = contactRows(tree, q, qd, held);
  const MinvJt = J.map((row) => solve(M, row));
  const A = J.map((ri) => MinvJt.map((cj) => ri.reduce((s, v, k) => s + v * cj[k], 0)));
  const impulse = pseudoSolve(A, matVec(J, qd).map((v) => -v));
  return qd.map((v, k) => v + MinvJt.reduce((s, c, i) => s + c[k] * impulse[i], 0));
}

const kinetic = (M, qd) => {
  const p = matVec(M, qd);
  return 0.5 * qd.reduce((s, v, i) => s + v * p[i], 0);
};

/** One step of `integrator` from (q, q̇) under u with `held` points, as docs/model.md states the three schemes. */
export function step(integrator, tree, q, qd, u, held, dt) {
  const n = tree.nq;
  const acc = (x) => contactDynamics(tree, x.slice(0, n), x.slice(n), u, held).qdd;
  const f = (x) => [...x.slice(n), ...acc(x)];
  const x = [...q, ...qd];
  const add = (a, b, s) => a.map((v, i) => v + s * b[i]);
  if (integrator === 'euler') return add(x, f(x), dt);
  if (integrator === 'semi-implicit') {
    const qd1 = add(qd, acc(x), dt);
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
  const n = bodies?.length ?? 0;
  if (!(n > 0) || !(dt > 0) || !Number.isFinite(file.gravity) || !Array.isArray(q) || !Array.isArray(u)) {
    return { failures: ['the file lacks bodies, dt, gravity, q or u'], maxima: {} };
  }
  if (bodies.some((b, i) => (i === 0 ? b.parent != null : !(b.parent >= 0 && b.parent < i)))) {
    return { failures: ['bodies: the root must be body 0 and every parent an earlier body'], maxima: {} };
  }
  const tree = treeOf(file);
  const N = u.length;
  const held = file.held ?? new Array(N).fill([]);
  const mu = file.friction;
  const weight = tree.g * bodies.reduce((s, b) => s + b.mass, 0);
  const blocks = file.ground ?? [];
  const maxima = { dynamics: 0, poses: 0, start: 0, force: 0, friction: 0, ground: 0, landing: 0, impact_energy: 0, held_drift: 0 };
  const worst = (key, v, what, tol) => {
    if (!(v <= tol)) failures.push(`${what}: residual ${v} above ${tol}`);
    if (!(v <= maxima[key])) maxima[key] = Number.isFinite(v) ? Math.max(maxima[key], v) : v;
  };
  const x0 = [...q[0], ...qd[0]];
  worst('start', Math.max(...x0.map((v, i) => Math.abs(v - file.x0[i]))), 'x_0 against x0', 0);
  for (let t = 0; t <= N; t++) {
    const s = motion(tree, q[t], qd[t], new Array(tree.nq).fill(0));
    for (let i = 0; i < n; i++) {
      const r = Math.max(Math.abs(s.phi[i] - file.body_angle[t][i]), Math.abs(s.c[i][0] - file.body_com[t][i][0]), Math.abs(s.c[i][1] - file.body_com[t][i][1]));
      worst('poses', r, `pose of body ${i} at state ${t}`, 1e-12);
    }
    tree.contacts.forEach((c, k) => {
      const p = point(s, c.body, c.point[0], c.point[1]).p;
      // A point taken hold of at state t stands on the surface under it.
      if (t < N && held[t].includes(k) && (t === 0 || !held[t - 1].includes(k))) {
        worst('landing', Math.abs(p[1] - surface(blocks, p[0])), `contact ${c.name} held from state ${t} is off the surface`, INEQUALITY);
      }
      // The points that flew through step t − 1 are out of the ground.
      if (t > 0 && !held[t - 1].includes(k)) {
        worst('ground', Math.max(0, depth(blocks, p)), `contact ${c.name} inside the ground at state ${t}`, INEQUALITY);
      }
    });
  }
  for (let t = 0; t < N; t++) {
    let x1;
    let qdt = qd[t];
    const touchdown = t > 0 && held[t].some((c) => !held[t - 1].includes(c));
    try {
      if (touchdown) {
        const after = impact(tree, q[t], qd[t], held[t]);
        const { M } = massAndBias(tree, q[t], qd[t]);
        const gain = kinetic(M, after) - kinetic(M, qd[t]);
        worst('impact_energy', Math.max(0, gain), `impact at step ${t}: kinetic energy gained`, 1e-12 * (1 + kinetic(M, qd[t])));
        qdt = after;
      }
      x1 = step(file.integrator, tree, q[t], qdt, u[t], held[t], dt);
    } catch (e) {
      failures.push(`integrator: ${e.message}`);
      break;
    }
    const want = [...q[t + 1], ...qd[t + 1]];
    worst('dynamics', Math.max(...x1.map((v, i) => Math.abs(v - want[i]))), `step ${t} (${file.integrator}): defect`, DEFECT);
    // The file's forces against the dynamics at the step's start.
    const fileForce = file.contact_force?.[t] ?? [];
    tree.contacts.forEach((c, k) => {
      const f = fileForce[k] ?? [0, 0];
      if (!held[t].includes(k)) {
        worst('force', Math.max(Math.abs(f[0]), Math.abs(f[1])) / weight, `contact ${c.name} not held at step ${t} has a force`, 0);
        return;
      }
      worst('friction', Math.max(0, -f[1]), `contact ${c.name} pulls on the ground at step ${t}`, INEQUALITY);
      worst('friction', Math.max(0, Math.abs(f[0]) - mu * f[1]), `contact ${c.name} outside the friction cone at step ${t}`, INEQUALITY);
    });
    if (held[t].length > 0) {
      const { force } = contactDynamics(tree, q[t], qdt, u[t], held[t]);
      const { J } = contactRows(tree, q[t], qdt, held[t]);
      const mine = transVec(J, force, tree.nq);
      const theirs = transVec(J, held[t].flatMap((k) => fileForce[k] ?? [NaN, NaN]), tree.nq);
      worst('force', Math.max(...mine.map((v, i) => Math.abs(v - theirs[i]))) / weight, `contact forces at step ${t} against the dynamics' Jᵀf`, FORCE);
      // Drift of the held points over the step, reported.
      const s0 = motion(tree, q[t], qd[t], new Array(tree.nq).fill(0));
      const s1 = motion(tree, q[t + 1], qd[t + 1], new Array(tree.nq).fill(0));
      for (const k of held[t]) {
        const c = tree.contacts[k];
        const [a, b] = [point(s0, c.body, ...c.point).p, point(s1, c.body, ...c.point).p];
        maxima.held_drift = Math.max(maxima.held_drift, Math.hypot(b[0] - a[0], b[1] - a[1]));
      }
    }
  }
  const xN = [...q[N], ...qd[N]];
  const free = new Set(file.free_terminal ?? []);
  maxima.terminal = Math.max(0, ...xN.map((v, i) => (free.has(i) ? 0 : Math.abs(v - file.goal[i]))));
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
