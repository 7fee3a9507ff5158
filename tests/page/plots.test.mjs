// Page tests of the plots under the canvas (web/src/plots.ts): the read-out
// under the pointer, the legend's show/hide toggles and the J plot's zoom.
// The browser and the static server come from harness.mjs.
//
//   cd tests/page && node --test --test-concurrency=1 plots.test.mjs

import { describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { artifacts, finished, open, SOLVE_TIMEOUT } from './harness.mjs';

const hooks = (page) => page.evaluate(() => JSON.parse(JSON.stringify(window.__spacetime)));
const plots = (page) => page.evaluate(() => JSON.parse(JSON.stringify(window.__spacetime.plots)));
/** Client coordinates on plot `name` (scrolled into view, since a pointer only reaches what is on screen). */
async function at(page, name, where) {
  await page.locator(`#plot-${name}`).scrollIntoViewIfNeeded();
  return page.evaluate(([n, w]) => window.__spacetime.plotClient(n, w), [name, where]);
}
const pixels = (page, id) => page.evaluate((i) => document.getElementById(i).toDataURL('image/png'), id);

/** Moves the mouse over data x of plot `name` and waits for a read-out at that x. */
async function hover(page, name, x) {
  const p = await at(page, name, { x });
  assert.ok(p, `plot ${name} has no frame`);
  await page.mouse.move(p.x, p.y);
  await page.waitForFunction(([n, want]) => window.__spacetime.plots[n].readout?.x === want, [name, x], { timeout: 5000 });
  return (await plots(page))[name].readout;
}

/** Shows the final iterate and stops the player, so that only the test's input changes the plots. */
async function settle(page) {
  await page.click('#final');
  if ((await page.locator('#play').textContent()) !== '▶') await page.click('#play');
  await page.waitForFunction(() => document.getElementById('play').textContent === '▶', null, { timeout: 5000 });
  await page.mouse.move(0, 0);
  await page.waitForTimeout(150);
}

describe('plots', () => {
  test('hovering the J plot reads out J at the iteration under the pointer; leaving clears it', async () => {
    const { page, problems } = await open('?solver=ddp');
    const h = await finished(page);
    await settle(page);
    const last = h.results.ddp.iterations;
    assert.equal((await plots(page)).cost.fullXRange[1], last);

    const r = await hover(page, 'cost', last);
    assert.equal(r.heading, `iteration ${last}`);
    assert.deepEqual(r.values.map((v) => v.label), ['DDP']);
    assert.equal(r.values[0].y, h.cost, 'the read-out J differs from the page J of the last iterate');
    const status = (await page.locator('#status').innerText()).match(/J = (\S+)/);
    assert.ok(status, 'no J on the status line');
    assert.equal(r.values[0].text, status[1], 'the read-out prints J unlike the status line');
    await page.locator('#plot-cost').screenshot({ path: join(artifacts, 'plots-hover.png') });

    // DDP's line search only accepts steps that lower J.
    const first = await hover(page, 'cost', 1);
    assert.equal(first.heading, 'iteration 1');
    assert.ok(first.values[0].y >= h.cost, `J at iteration 1 (${first.values[0].y}) below the final J (${h.cost})`);

    // The violation plot reads out too, and the time plots read out every joint at a time sample.
    const v = await hover(page, 'violation', last);
    assert.equal(v.values[0].y, h.results.ddp.violation);
    const T = (await plots(page)).u.fullXRange[1];
    const p = await at(page, 'u', { x: T / 2 });
    await page.mouse.move(p.x, p.y);
    await page.waitForFunction(() => window.__spacetime.plots.u.readout !== null, null, { timeout: 5000 });
    const u = (await plots(page)).u.readout;
    assert.match(u.heading, /^t = \d+\.\d{3} s$/);
    assert.ok(Math.abs(u.x - T / 2) < T / 20, `read-out at t = ${u.x}, pointer at ${T / 2}`);
    assert.deepEqual(u.values.map((x) => x.label), ['joint 1', 'joint 2']);
    assert.equal((await plots(page)).cost.readout, null, 'the J read-out outlived the pointer');

    await page.mouse.move(5, 5);
    await page.waitForFunction(() => window.__spacetime.plots.u.readout === null, null, { timeout: 5000 });
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a click on a legend entry hides its series, survives new frames, and a second click shows it', async () => {
    const { page, problems } = await open('?preset=seed&solver=all');
    const h = await finished(page);
    await settle(page);
    const last = Math.min(...Object.values(h.results).map((r) => r.iterations));
    const labels = (await hover(page, 'cost', last)).values.map((v) => v.label).sort();
    assert.deepEqual(labels, ['Adjoint', 'DDP', 'SQP', 'iLQR']);
    await page.mouse.move(0, 0);
    await page.waitForFunction(() => window.__spacetime.plots.cost.readout === null, null, { timeout: 5000 });
    const shown = await pixels(page, 'plot-cost');

    const entry = await at(page, 'cost', { legend: 'iLQR' });
    assert.ok(entry, 'no legend entry iLQR');
    await page.mouse.click(entry.x, entry.y);
    assert.deepEqual((await plots(page)).cost.hidden, ['iLQR']);
    assert.notEqual(await pixels(page, 'plot-cost'), shown, 'hiding iLQR left the canvas unchanged');
    assert.deepEqual((await plots(page)).violation.hidden, [], 'the toggle leaked into another plot');

    // The keys still step through iterations (each step redraws the plots), and iLQR stays hidden.
    const label = await page.locator('#iter-label').textContent();
    await page.keyboard.press('ArrowLeft');
    await page.waitForFunction((b) => document.getElementById('iter-label').textContent !== b, label, { timeout: 5000 });
    const r = await hover(page, 'cost', last);
    assert.ok(!r.values.some((v) => v.label === 'iLQR'), `hidden iLQR in the read-out: ${JSON.stringify(r.values)}`);
    assert.equal(r.values.length, 3);
    assert.deepEqual((await plots(page)).cost.hidden, ['iLQR']);

    await page.mouse.click(entry.x, entry.y);
    assert.deepEqual((await plots(page)).cost.hidden, []);
    const again = (await hover(page, 'cost', last)).values.map((v) => v.label).sort();
    assert.deepEqual(again, labels);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('hiding a joint in q(t) drops it (and its goal line) from the read-out and the y range', async () => {
    const { page, problems } = await open('');
    await finished(page);
    await settle(page);
    const entry = await at(page, 'q', { legend: 'joint 2' });
    const both = await plots(page);
    const drawn = await pixels(page, 'plot-q');
    await page.mouse.click(entry.x, entry.y);
    const one = await plots(page);
    assert.deepEqual(one.q.hidden, ['joint 2']);
    assert.deepEqual(one.u.hidden, [], 'the toggle leaked into u(t)');
    assert.notEqual(await pixels(page, 'plot-q'), drawn);
    // Joint 2 swings well below joint 1's angles (and below its goal), so the y range shrinks to joint 1's.
    assert.ok(one.q.yRange[0] > both.q.yRange[0] + 0.5, `y range ${both.q.yRange} → ${one.q.yRange}`);
    const T = one.q.fullXRange[1];
    const p = await at(page, 'q', { x: T / 3 });
    await page.mouse.move(p.x, p.y);
    await page.waitForFunction(() => window.__spacetime.plots.q.readout !== null, null, { timeout: 5000 });
    assert.deepEqual((await plots(page)).q.readout.values.map((v) => v.label), ['joint 1']);
    await page.mouse.move(0, 0);
    await page.mouse.click(entry.x, entry.y);
    assert.deepEqual((await plots(page)).q.yRange, both.q.yRange);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('wheel zooms the J plot about the pointer, drag selects a range, double-click restores the full range', async () => {
    const { page, problems } = await open('');
    const h = await finished(page);
    await settle(page);
    const z0 = (await plots(page)).cost;
    const full = z0.fullXRange;
    assert.deepEqual((await plots(page)).cost.xRange, full);
    const mid = Math.round((full[0] + full[1]) / 2);
    const p = await at(page, 'cost', { x: mid });
    const scrollY = await page.evaluate(() => window.scrollY);
    await page.mouse.move(p.x, p.y);
    await page.mouse.wheel(0, -300);
    await page.waitForFunction(() => window.__spacetime.plots.cost.zoomed, null, { timeout: 5000 });
    const z = (await plots(page)).cost;
    assert.ok(z.xRange[1] - z.xRange[0] < full[1] - full[0], `wheel left the range at ${z.xRange}`);
    assert.ok(z.xRange[0] >= full[0] && z.xRange[1] <= full[1], `zoomed range ${z.xRange} outside ${full}`);
    assert.ok(z.xRange[0] < mid && mid < z.xRange[1], `zoom ${z.xRange} not about the pointer at ${mid}`);
    // The page did not scroll under the wheel.
    assert.equal(await page.evaluate(() => window.scrollY), scrollY);

    await page.mouse.dblclick(p.x, p.y);
    await page.waitForFunction(() => !window.__spacetime.plots.cost.zoomed, null, { timeout: 5000 });
    assert.deepEqual((await plots(page)).cost.xRange, full);

    // A drag from iteration 1 to 3 selects that range, and the y range fits the J of those iterations.
    const a = await at(page, 'cost', { x: 1 });
    const b = await at(page, 'cost', { x: 3 });
    await page.mouse.move(0, 0);
    const wide = await pixels(page, 'plot-cost');
    await page.mouse.move(a.x, a.y);
    await page.mouse.down();
    await page.mouse.move((a.x + b.x) / 2, a.y);
    await page.mouse.move(b.x, b.y);
    await page.mouse.up();
    const d = (await plots(page)).cost;
    assert.ok(d.zoomed);
    assert.ok(Math.abs(d.xRange[0] - 1) < 0.05 && Math.abs(d.xRange[1] - 3) < 0.05, `drag selected ${d.xRange}`);
    await page.mouse.move(0, 0);
    assert.notEqual(await pixels(page, 'plot-cost'), wide);
    assert.ok(d.yRange[1] - d.yRange[0] <= z0.yRange[1] - z0.yRange[0], `y range ${z0.yRange} → ${d.yRange}`);
    assert.equal(h.status, 'converged');
    await page.mouse.dblclick(a.x, a.y);
    await page.waitForFunction(() => !window.__spacetime.plots.cost.zoomed, null, { timeout: 5000 });
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('the zoom holds while a running solve adds iterations', async () => {
    const { page, problems } = await open('?preset=seed&n=8&N=2000&solver=sqp');
    await page.waitForFunction(() => window.__spacetime.iterationsReceived >= 4, null, { timeout: SOLVE_TIMEOUT });
    const a = await at(page, 'cost', { x: 0 });
    const b = await at(page, 'cost', { x: 2 });
    await page.mouse.move(a.x, a.y);
    await page.mouse.down();
    await page.mouse.move(b.x, b.y);
    await page.mouse.up();
    const z = (await plots(page)).cost;
    assert.ok(z.zoomed, JSON.stringify(z));
    const grown = z.fullXRange[1] + 2;
    await page.waitForFunction((g) => window.__spacetime.plots.cost.fullXRange[1] >= g, grown, { timeout: SOLVE_TIMEOUT });
    const later = (await plots(page)).cost;
    assert.ok(later.zoomed);
    assert.deepEqual(later.xRange, z.xRange, 'new iterations moved the zoomed range');
    assert.equal((await hooks(page)).status, 'running');
    await page.click('#cancel-solve');
    await finished(page);
    assert.deepEqual(problems, []);
    await page.close();
  });
});
