// The page's wasm and the native command-line tool compute the same bits:
// the same solve, run by `target/release/spacetime solve --json --out` and
// by the wasm package's Session in Node, must give the same status and
// iteration count and equal doubles for J, the residuals and every state and
// torque. On chain5 a difference in the last bit anywhere sends a solver to
// another local optimum, so this is what makes a page result reproducible
// with the CLI.
//
//   npm test --prefix tests/page        (after the native and wasm-build steps)

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const root = join(here, '..', '..');
const cli = join(root, 'target', 'release', 'spacetime');
const pkg = join(root, 'web', 'pkg');

// Every solver and scheme on the two quick 2-link tasks, arm_obstacle, the
// SQP of luxo_hop and of luxo_hurdle, and the chain5
// solves that finish in seconds (its explicit-Euler iLQR and semi-implicit
// adjoint take thousands of iterations; they were checked by hand).
const CASES = [];
for (const task of ['seed', 'seed_limited']) {
  for (const integrator of ['euler', 'semi-implicit']) {
    for (const solver of ['ddp', 'ilqr', 'adjoint', 'sqp']) CASES.push({ task, integrator, solver });
  }
}
CASES.push({ task: 'swingup2', integrator: 'euler', solver: 'sqp' });
CASES.push({ task: 'swingup2', integrator: 'euler', solver: 'ddp' });
for (const solver of ['sqp', 'ddp', 'adjoint']) CASES.push({ task: 'chain5', integrator: 'euler', solver });
CASES.push({ task: 'chain5', integrator: 'semi-implicit', solver: 'sqp' });
// The path constraints: clearances and their dual-number derivatives.
for (const solver of ['sqp', 'ddp', 'adjoint']) CASES.push({ task: 'arm_obstacle', integrator: 'euler', solver });
// A character: the phased step and impacts, their dual-number derivatives,
// the contact-force rows and the keyframe guess.
CASES.push({ task: 'luxo_hop', integrator: 'semi-implicit', solver: 'sqp' });
// A character's obstacle rows: every body against the hurdle.
CASES.push({ task: 'luxo_hurdle', integrator: 'semi-implicit', solver: 'sqp' });

test('the wasm package and the native CLI give the same bits on every checked solve', async () => {
  assert.ok(existsSync(cli), `${cli} is missing: run the native step (cargo test --release) first`);
  assert.ok(existsSync(join(pkg, 'spacetime_bg.wasm')), 'web/pkg is missing: run the wasm-build step first');
  const wasm = await import(join(pkg, 'spacetime.js'));
  wasm.initSync({ module: readFileSync(join(pkg, 'spacetime_bg.wasm')) });
  const presets = wasm.presets();
  const dir = mkdtempSync(join(tmpdir(), 'spacetime-parity-'));
  try {
    for (const c of CASES) {
      const label = `${c.task}/${c.integrator}/${c.solver}`;
      const out = join(dir, 'trajectory.json');
      const native = JSON.parse(execFileSync(cli, ['solve', '--task', c.task, '--integrator', c.integrator,
        '--solver', c.solver, '--json', '--out', out], { encoding: 'utf8' }));
      const traj = JSON.parse(readFileSync(out, 'utf8'));

      const problem = structuredClone(presets.find((p) => p.name === c.task).problem);
      problem.integrator = c.integrator;
      const s = new wasm.Session(JSON.stringify(problem), c.solver, '');
      while (s.step()) { /* to the end */ }
      const r = s.result();
      const xs = s.states();
      const us = s.controls();
      const nx = s.nx();
      const nu = s.nu();
      s.free();

      assert.equal(r.status, native.status, `${label}: status`);
      assert.equal(r.iterations, native.iterations, `${label}: iterations`);
      for (const k of ['cost', 'terminal_error', 'violation', 'kkt', 'max_torque']) {
        assert.ok(Object.is(r[k], native[k]), `${label}: ${k} ${r[k]} (wasm) against ${native[k]} (native)`);
      }
      const n = nx / 2;
      assert.equal(us.length, traj.u.length * nu, `${label}: control count`);
      assert.equal(xs.length, traj.q.length * nx, `${label}: state count`);
      traj.u.forEach((u, t) => u.forEach((v, i) => {
        assert.ok(Object.is(us[t * nu + i], v), `${label}: u[${t}][${i}] ${us[t * nu + i]} against ${v}`);
      }));
      traj.q.forEach((q, t) => q.forEach((v, i) => {
        assert.ok(Object.is(xs[t * nx + i], v), `${label}: q[${t}][${i}]`);
        assert.ok(Object.is(xs[t * nx + n + i], traj.qd[t][i]), `${label}: qd[${t}][${i}]`);
      }));
    }
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});
