// The JSON trajectory file (docs/trajectory-file.md) carries what an
// independent check of the physics needs: scripts/check_trajectory.mjs
// (Newton–Euler of its own, from the file alone) must accept every preset's
// answer under every integrator, written by `spacetime solve --out`, and
// must reject a file whose torque, pose, gravity or integrator is wrong.
//
//   node --test tests/page/trajectory_file.test.mjs   (after the native step)

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { check } from '../../scripts/check_trajectory.mjs';
import { root } from './browser.mjs';

const cli = join(root, 'target', 'release', 'spacetime');

function written(task, integrator, solver) {
  const dir = mkdtempSync(join(tmpdir(), 'spacetime-file-'));
  try {
    const out = join(dir, 'answer.json');
    execFileSync(cli, ['solve', '--task', task, '--integrator', integrator, '--solver', solver, '--json', '--out', out], { encoding: 'utf8' });
    return JSON.parse(readFileSync(out, 'utf8'));
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
}

test('every arm preset\'s answer, under every integrator, passes the file\'s independent physics check', () => {
  assert.ok(existsSync(cli), `${cli} is missing: run the native step first`);
  // The check integrates an arm's dynamics; a character's contacts and
  // impacts are not in it (docs/trajectory-file.md).
  const presets = JSON.parse(execFileSync(cli, ['presets', '--json'], { encoding: 'utf8' }))
    .filter((p) => p.problem.tree == null);
  for (const { name } of presets) {
    for (const integrator of ['euler', 'semi-implicit', 'rk4']) {
      const file = written(name, integrator, 'sqp');
      const { failures, maxima } = check(file);
      assert.deepEqual(failures, [], `${name}/${integrator}`);
      assert.equal(file.integrator, integrator);
      assert.equal(file.phase.length, file.u.length);
      assert.ok(maxima.terminal <= 1e-8, `${name}/${integrator}: terminal error ${maxima.terminal}`);
    }
  }
});

test('the check rejects a wrong torque, pose, gravity or integrator', () => {
  const good = written('seed', 'euler', 'ddp');
  assert.deepEqual(check(good).failures, []);
  const wrong = (edit) => {
    const f = structuredClone(good);
    edit(f);
    return check(f).failures;
  };
  // One torque off by 1e-4 of the largest (a defect of about 1e-7): that step fails, and only it.
  const umax = Math.max(...good.u.flat().map(Math.abs));
  const torque = wrong((f) => (f.u[57][1] += 1e-4 * umax));
  assert.equal(torque.length, 1, torque.join('\n'));
  assert.match(torque[0], /step 57 \(euler\): defect/);
  assert.match(wrong((f) => (f.body_com[30][1][0] += 1e-9)).join(), /pose of body 1 at state 30/);
  assert.ok(wrong((f) => (f.gravity = 9.8)).length > 0, 'another gravity passed');
  assert.ok(wrong((f) => (f.integrator = 'semi-implicit')).length > 0, 'another integrator passed');
  assert.match(wrong((f) => (f.integrator = 'leapfrog')).join(), /unknown integrator/);
  assert.ok(wrong((f) => (f.bodies[0].mass *= 1 + 1e-6)).length > 0, 'another mass passed');
  assert.match(wrong((f) => (f.q[0][0] += 1e-12)).join(), /x_0 against x0/);
  assert.ok(wrong((f) => (f.u[3][0] = NaN)).length > 0, 'a NaN torque passed');
});
