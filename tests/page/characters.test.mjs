// Page tests of the character presets (a planar tree on a floating root,
// with ground contact in phases): each loads from its URL, converges,
// exports a trajectory file that scripts/check_trajectory.mjs accepts, and
// is drawn where that file puts it; the URL reproduces it, and the arm's
// parameters are refused for it.

import { describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { check } from '../../scripts/check_trajectory.mjs';
import { artifacts, browser, finished, metric, open, setScrub } from './harness.mjs';

/** The presets of the page's menu. */
async function menuPresets() {
  const { page } = await open('');
  const names = await page.evaluate(() => [...document.querySelectorAll('#preset option')].map((o) => o.value));
  await page.close();
  return names;
}

/**
 * The arrows the canvas drew (the `forces` hook) against the exported
 * file at step t: one per held contact point, at the drawn point, of the
 * file's force, red exactly where |f_x| reaches μ f_y (to 1e-6 weights),
 * and every force inside the cone (the solver's inequality tolerance).
 */
async function drawnForcesMatch(page, name, file, t, figure) {
  const drawn = await page.evaluate(() => window.__spacetime.forces);
  const weight = file.bodies.reduce((w, b) => w + b.mass, 0) * file.gravity;
  assert.deepEqual(drawn.map((d) => d.contact).sort(), [...file.held[t]].sort(), `${name}: contacts with arrows at step ${t}`);
  for (const d of drawn) {
    const [fx, fy] = file.contact_force[t][d.contact];
    assert.ok(Math.hypot(d.force[0] - fx, d.force[1] - fy) <= 1e-9 * weight, `${name}: step ${t} contact ${d.contact} drawn ${d.force}, file [${fx}, ${fy}]`);
    const at = figure.contacts[d.contact];
    assert.ok(Math.hypot(d.at[0] - at[0], d.at[1] - at[1]) <= 1e-12, `${name}: arrow at ${d.at}, contact drawn at ${at}`);
    assert.ok(fy >= -1e-8 && Math.abs(fx) <= file.friction * fy + 1e-8, `${name}: step ${t} force [${fx}, ${fy}] outside the cone`);
    assert.equal(d.onCone, fy > 0 && Math.abs(fx) >= file.friction * fy - 1e-6 * weight, `${name}: step ${t} contact ${d.contact} colour`);
  }
}

/**
 * The ground-force plot read out under the pointer at step t against the
 * file: each held point's f_n and f_t and the bounds ±μ f_n; the torque
 * and force plots shade the problem's phases in order.
 */
async function plottedForcesMatch(page, name, p, file, t) {
  await page.click('#final');
  if ((await page.locator('#play').textContent()) !== '▶') await page.click('#play');
  await page.locator('#plot-force').scrollIntoViewIfNeeded();
  const x = t * file.dt;
  const at = await page.evaluate((v) => window.__spacetime.plotClient('force', { x: v }), x);
  assert.ok(at, `${name}: the force plot has no frame`);
  await page.mouse.move(at.x, at.y);
  await page.waitForFunction((v) => window.__spacetime.plots.force.readout?.x === v, x, { timeout: 5000 });
  const plots = await page.evaluate(() => JSON.parse(JSON.stringify(window.__spacetime.plots)));
  const phases = p.phases.map((ph) => ph.name);
  assert.deepEqual(plots.force.bands, phases, `${name}: force plot's bands`);
  assert.deepEqual(plots.u.bands, phases, `${name}: torque plot's bands`);
  const values = plots.force.readout.values;
  const weight = file.bodies.reduce((w, b) => w + b.mass, 0) * file.gravity;
  const near = (a, b) => Math.abs(a - b) <= 1e-9 * weight;
  assert.ok(file.held[t].length > 0, `${name}: nothing held at step ${t}`);
  for (const c of file.held[t]) {
    const contact = file.contacts[c].name;
    const [fx, fy] = file.contact_force[t][c];
    const of = (label) => values.filter((v) => v.label === label).map((v) => v.y);
    assert.ok(near(of(`${contact} f_n`)[0], fy), `${name}: ${contact} f_n read ${of(`${contact} f_n`)}, file ${fy}`);
    assert.ok(near(of(`${contact} f_t`)[0], fx), `${name}: ${contact} f_t read ${of(`${contact} f_t`)}, file ${fx}`);
    const bounds = of(`${contact} ±μ f_n`).sort((a, b) => a - b);
    assert.ok(bounds.length === 2 && near(bounds[0], -file.friction * fy) && near(bounds[1], file.friction * fy), `${name}: ${contact} bounds ${bounds}`);
  }
  await page.locator('#plot-force').screenshot({ path: join(artifacts, `character-${name}-forces.png`) });
  // The root's height and x at step t are the file's.
  await page.locator('#plot-root').scrollIntoViewIfNeeded();
  const rootAt = await page.evaluate((v) => window.__spacetime.plotClient('root', { x: v }), x);
  await page.mouse.move(rootAt.x, rootAt.y);
  await page.waitForFunction((v) => window.__spacetime.plots.root.readout?.x === v, x, { timeout: 5000 });
  const root = await page.evaluate(() => JSON.parse(JSON.stringify(window.__spacetime.plots.root)));
  assert.deepEqual(root.bands, phases, `${name}: root plot's bands`);
  const read = Object.fromEntries(root.readout.values.map((v) => [v.label, v.y]));
  assert.ok(Math.abs(read.y - file.q[t][1]) <= 1e-12 && Math.abs(read.x - file.q[t][0]) <= 1e-12, `${name}: root read ${JSON.stringify(read)}, file ${file.q[t].slice(0, 2)}`);
  await page.mouse.move(0, 0);
}

/**
 * The violation plot at iteration 1 of the SQP: the solver's figure and
 * each kind of constraint that some iteration breaks, dashed; the figure
 * is the kinds' largest (computed apart, from the trajectory alone), and
 * a character's dynamics defects are among them.
 */
async function violationKindsMatch(page, name) {
  await page.locator('#plot-violation').scrollIntoViewIfNeeded();
  const at = await page.evaluate(() => window.__spacetime.plotClient('violation', { x: 1 }));
  await page.mouse.move(at.x, at.y);
  await page.waitForFunction(() => window.__spacetime.plots.violation.readout?.x === 1, null, { timeout: 5000 });
  const values = await page.evaluate(() => JSON.parse(JSON.stringify(window.__spacetime.plots.violation.readout.values)));
  const [total, ...kinds] = values;
  assert.equal(total.label, 'SQP', `${name}: ${JSON.stringify(values)}`);
  assert.ok(kinds.some((k) => k.label === 'dynamics' && k.y > 0), `${name}: no dynamics defect at iteration 1: ${JSON.stringify(values)}`);
  const worst = Math.max(...kinds.map((k) => k.y));
  assert.ok(Math.abs(worst - total.y) <= 1e-12 * (1 + total.y), `${name}: the kinds' largest ${worst}, the solver's ${total.y}`);
  await page.locator('#plot-violation').screenshot({ path: join(artifacts, `character-${name}-violations.png`) });
  await page.mouse.move(0, 0);
}

describe('characters', () => {
  test('every character preset loads from its URL, converges by the SQP, exports a file the physics check accepts, and is drawn where the file puts it', async () => {
    const names = await menuPresets();
    let characters = 0;
    for (const name of names) {
      const { page, problems } = await open(`?preset=${name}&solver=sqp`);
      const h = await finished(page);
      const p = JSON.parse(h.problem);
      if (p.tree === null) {
        assert.ok(await page.locator('#plot-force-box').isHidden(), `${name}: an arm shows a ground-force plot`);
        assert.ok(await page.locator('#plot-root-box').isHidden(), `${name}: an arm shows a root plot`);
        await page.close();
        continue;
      }
      characters++;
      metric(`character_first_converged_ms preset=${name} ${h.firstConvergedMs === null ? 'never' : h.firstConvergedMs.toFixed(0)} (page load to the converged SQP answer)`);
      assert.equal(h.status, 'converged', `${name}: ${JSON.stringify(h.results)}`);
      assert.ok(await page.locator('#arm-fields').isHidden(), `${name}: the arm's fields are shown`);
      assert.ok(await page.locator('#live-toggle').isDisabled(), `${name}: live mode is offered`);
      assert.equal(await page.locator('#restart-pd').innerText(), 'Restart from keyframe guess');
      await page.click('#final');
      await setScrub(page, 1000);
      await page.waitForTimeout(300);
      const [f] = await page.evaluate(() => window.__spacetime.figures);
      assert.ok(f, `${name}: no figure drawn`);
      assert.equal(f.segments.length, p.tree.bodies.length, `${name}: bodies drawn`);
      assert.equal(f.contacts.length, p.tree.contacts.length, `${name}: contact points drawn`);
      // The fixed terminal components of the root are where the goal puts them.
      for (const i of [0, 1]) {
        if ((p.free_terminal ?? []).includes(i)) continue;
        assert.ok(Math.abs(f.tip[i] - p.goal[i]) <= 1e-6, `${name}: root coordinate ${i} drawn at ${f.tip[i]}, goal ${p.goal[i]}`);
      }
      // The page's trajectory file passes the independent physics check,
      // and every body is drawn where the file (the crate's kinematics)
      // puts it: its joint at its centre of mass less l_c along its angle.
      const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#export-json')]);
      const file = JSON.parse(readFileSync(await dl.path(), 'utf8'));
      assert.deepEqual(check(file).failures, [], name);
      const N = file.q.length - 1;
      // The CSV of the same iterate: a column per coordinate (more than the
      // torques), the file's numbers to the bit.
      const [dc] = await Promise.all([page.waitForEvent('download'), page.click('#export-csv')]);
      const rows = readFileSync(await dc.path(), 'utf8').trim().split('\n').map((r) => r.split(','));
      const nq = file.q[0].length;
      const nu = file.u[0].length;
      assert.equal(rows[0].length, 1 + 2 * nq + nu, `${name}: CSV header ${rows[0]}`);
      assert.equal(rows.length, N + 2, `${name}: CSV rows`);
      assert.ok(rows.every((r) => r.length === rows[0].length), `${name}: ragged CSV`);
      assert.deepEqual(rows[N + 1].slice(1, 1 + nq).map(Number), file.q[N], `${name}: CSV q at t = T`);
      assert.deepEqual(rows[1].slice(1 + 2 * nq).map(Number), file.u[0], `${name}: CSV u at t = 0`);
      file.bodies.forEach((b, i) => {
        const phi = file.body_angle[N][i];
        const [cx, cy] = file.body_com[N][i];
        const joint = [cx - b.com * Math.cos(phi), cy - b.com * Math.sin(phi)];
        const drawn = f.joints[i];
        assert.ok(Math.hypot(drawn[0] - joint[0], drawn[1] - joint[1]) <= 1e-9, `${name}: body ${i}'s joint drawn at ${drawn}, the file's ${joint}`);
        assert.ok(Math.hypot(f.coms[i][0] - cx, f.coms[i][1] - cy) <= 1e-9, `${name}: body ${i}'s centre of mass`);
      });
      // The ground forces drawn at the last step are the file's, on the
      // drawn contact points, coloured by the friction cone; none in flight.
      await drawnForcesMatch(page, name, file, N - 1, f);
      await page.screenshot({ path: join(artifacts, `character-${name}.png`), fullPage: true });
      // Mid first phase, and the first step of the next (flight, or single support).
      const next = file.phase.findIndex((ph) => ph !== file.phase[0]);
      assert.ok(next > 0, `${name}: one phase only`);
      for (const t of [Math.floor(next / 2), next]) {
        await setScrub(page, Math.round(((t + 0.5) / N) * 1000));
        await page.waitForTimeout(200);
        const [g] = await page.evaluate(() => window.__spacetime.figures);
        await drawnForcesMatch(page, name, file, t, g);
      }
      await plottedForcesMatch(page, name, p, file, Math.floor(next / 2));
      await violationKindsMatch(page, name);
      assert.deepEqual(problems, [], name);
      await page.close();
    }
    assert.ok(characters >= 1, `no character preset among ${names.join(', ')}`);
  });

  test('embed=1 shows the jump of a character; an element takes preset=luxo_hurdle and converges', async () => {
    const { page, problems } = await open('?preset=luxo_hurdle&embed=1', { viewport: { width: 720, height: 520 } });
    const h = await finished(page);
    assert.equal(h.embed, true);
    assert.equal(h.status, 'converged', JSON.stringify(h.results));
    assert.ok(await page.locator('#arm').isVisible());
    assert.equal(await page.locator('.panel').isVisible(), false);
    await page.click('#final');
    await setScrub(page, 500);
    await page.waitForTimeout(300);
    const [f] = await page.evaluate(() => window.__spacetime.figures);
    assert.ok(Math.min(...f.contacts.map((c) => c[1])) > 0.05, `mid-jump the lamp's lowest point is at ${Math.min(...f.contacts.map((c) => c[1]))} m`);
    await page.screenshot({ path: join(artifacts, 'character-embed.png') });
    const e = await open('', { path: 'embed-example.html', ready: false });
    await e.page.waitForFunction(() => document.getElementById('sqp')?.result?.()?.done === true, null, { timeout: 90_000 });
    const d = await e.page.evaluate(
      () =>
        new Promise((resolve) => {
          const el = document.getElementById('sqp');
          el.addEventListener('converged', (ev) => resolve(ev.detail), { once: true });
          el.setAttribute('preset', 'luxo_hurdle');
        }),
    );
    assert.equal(d.solver, 'sqp');
    assert.ok(Math.abs(d.J - h.cost) <= 1e-9, `the element's J ${d.J}, the page's ${h.cost}`);
    assert.deepEqual([...problems, ...e.problems], []);
    for (const x of [page, e.page]) await x.close();
  });

  test('a character URL carries no arm parameters and reproduces J to 1e-9; arm parameters and a bad N are refused by name', async () => {
    const { page, problems } = await open('?preset=luxo_hurdle&solver=sqp');
    const h = await finished(page);
    assert.equal(h.status, 'converged', JSON.stringify(h.results));
    // A change of solver writes the URL: T, N and the integrator, no links, angles or PD gains.
    await page.selectOption('#solver', 'ilqr');
    await page.selectOption('#solver', 'sqp');
    const a = await finished(page, h.solveId + 2);
    const href = page.url();
    assert.match(href, /preset=luxo_hurdle/);
    for (const arm of ['n', 'm', 'l', 'q0', 'qg', 'kp']) assert.doesNotMatch(href, new RegExp(`[?&]${arm}=`), `${arm} in ${href}`);
    const b = await open(href.slice(browser.base.length));
    const hb = await finished(b.page);
    assert.equal(hb.problem, a.problem, 'the URL did not reproduce the problem');
    assert.equal(hb.status, a.status);
    assert.ok(Math.abs(hb.cost - a.cost) <= 1e-9, `J ${a.cost} vs ${hb.cost}`);

    const err = (x, field) => x.locator(`[data-error-for="${field}"]`).innerText();
    const c = await open('?preset=luxo_hurdle&solver=sqp&m=2&qg=1,2');
    const hc = await finished(c.page);
    assert.match(await err(c.page, 'links'), /m: an arm's, not for the character luxo_hurdle/);
    assert.match(await err(c.page, 'goal'), /qg: an arm's/);
    assert.equal(JSON.parse(hc.problem).tree.bodies.length, JSON.parse(h.problem).tree.bodies.length);
    assert.equal(hc.status, 'converged', JSON.stringify(hc.results));
    // N that the phases do not add up to: a message at N, the problem kept.
    await c.page.fill('#steps', '57');
    await c.page.press('#steps', 'Enter');
    assert.match(await err(c.page, 'steps'), /phases add up to/);
    assert.equal(JSON.parse(await c.page.evaluate(() => window.__spacetime.problem)).steps, JSON.parse(h.problem).steps);
    assert.deepEqual([...problems, ...b.problems, ...c.problems], []);
    for (const x of [page, b.page, c.page]) await x.close();
  });
});
