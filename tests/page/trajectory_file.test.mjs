// The JSON trajectory file (docs/trajectory-file.md) carries what an
// independent check of the physics needs: scripts/check_trajectory.mjs
// (virtual work of its own, from the file alone) must accept every arm
// preset's answer under every integrator and every character preset's
// under its own, written by `spacetime solve --out`, and must reject a file
// whose torque, pose, gravity, integrator, contact force, friction or
// contact schedule is wrong, or whose ground is not the one it stood on.
//
//   node --test tests/page/trajectory_file.test.mjs   (after the native step)

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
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

const presets = () => JSON.parse(execFileSync(cli, ['presets', '--json'], { encoding: 'utf8' }));

test('every arm preset\'s answer, under every integrator, passes the file\'s independent physics check', () => {
  assert.ok(existsSync(cli), `${cli} is missing: run the native step first`);
  for (const { name } of presets().filter((p) => p.problem.tree == null)) {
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

test('every character preset\'s answer passes the check: dynamics with contacts and impacts, forces, friction, ground', () => {
  const characters = presets().filter((p) => p.problem.tree != null);
  assert.ok(characters.length > 0, 'no character preset');
  for (const { name, problem } of characters) {
    const file = written(name, problem.integrator, 'sqp');
    const { failures, maxima } = check(file);
    assert.deepEqual(failures, [], name);
    assert.equal(file.root, 'floating');
    assert.equal(file.held.length, file.u.length);
    assert.ok(file.held.some((h) => h.length < file.contacts.length), `${name}: no point ever leaves the ground`);
    assert.ok(maxima.terminal <= 1e-8, `${name}: terminal error ${maxima.terminal}`);
  }
});

test('the check rejects a character\'s wrong torque, force, friction, mass or schedule', () => {
  const good = written('luxo_hop', 'semi-implicit', 'sqp');
  assert.deepEqual(check(good).failures, []);
  const wrong = (edit) => {
    const f = structuredClone(good);
    edit(f);
    return check(f).failures;
  };
  const stance = good.held.findIndex((h) => h.length > 0);
  const flight = good.held.findIndex((h) => h.length === 0);
  const umax = Math.max(...good.u.flat().map(Math.abs));
  // A torque off in stance moves the forces, not only the motion: the step fails.
  assert.match(wrong((f) => (f.u[stance + 5][0] += 1e-4 * umax)).join(), new RegExp(`step ${stance + 5} \\(semi-implicit\\): defect`));
  assert.match(wrong((f) => (f.u[flight + 5][1] += 1e-4 * umax)).join(), new RegExp(`step ${flight + 5} \\(semi-implicit\\): defect`));
  // The ground's force off by a millinewton.
  const c = good.held[stance][0];
  assert.match(wrong((f) => (f.contact_force[stance][c][0] += 1e-3)).join(), new RegExp(`contact forces at step ${stance}`));
  // The push-off uses the friction cone to its edge: a lower μ fails it.
  assert.match(wrong((f) => (f.friction *= 0.9)).join(), /outside the friction cone/);
  assert.ok(wrong((f) => (f.bodies[2].mass *= 1 + 1e-6)).length > 0, 'another mass passed');
  assert.ok(wrong((f) => (f.bodies[1].attach[0] += 1e-6)).length > 0, 'another attachment passed');
  // A stance step claimed as flight: the points would fall, so the replay misses.
  assert.ok(wrong((f) => (f.held[stance + 3] = [])).length > 0, 'a dropped contact passed');
  // A touchdown one step late: the impact falls elsewhere.
  const land = good.held.findIndex((h, t) => t > flight && h.length > 0);
  assert.ok(wrong((f) => (f.held[land] = [])).length > 0, 'a moved touchdown passed');
});

test('a hop up onto a block passes the check; the check rejects it on flat ground and through a wider block', () => {
  const hop = presets().find((p) => p.name === 'luxo_hop').problem;
  const block = { x: [0.45, 0.9], height: 0.05 };
  const problem = { ...hop, ground: [block], goal: hop.goal.map((v, i) => (i === 1 ? v + block.height : v)) };
  const dir = mkdtempSync(join(tmpdir(), 'spacetime-block-'));
  let good;
  try {
    const [input, out] = [join(dir, 'problem.json'), join(dir, 'answer.json')];
    writeFileSync(input, JSON.stringify(problem));
    execFileSync(cli, ['solve', '--problem', input, '--solver', 'sqp', '--json', '--out', out], { encoding: 'utf8' });
    good = JSON.parse(readFileSync(out, 'utf8'));
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
  const { failures, maxima } = check(good);
  assert.deepEqual(failures, []);
  assert.deepEqual(good.ground, [block]);
  assert.ok(maxima.terminal <= 1e-8, `terminal error ${maxima.terminal}`);
  const wrong = (edit) => {
    const f = structuredClone(good);
    edit(f);
    return check(f).failures.join('\n');
  };
  // Without the block the feet land 5 cm above the floor.
  assert.match(wrong((f) => (f.ground = [])), /held from state \d+ is off the surface/);
  // A block reaching back under the take-off: the foot starts inside it and flies through it.
  assert.match(wrong((f) => (f.ground = [{ x: [-0.2, 0.9], height: 0.05 }])), /inside the ground|off the surface/);
});
