// Page tests of the full page (index.html) in Chromium; the browser and the
// static server come from harness.mjs.
//
//   npm test --prefix tests/page
//   CHROMIUM=/path/to/chrome npm test --prefix tests/page   (another browser binary)

import { before, describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { gzipSync } from 'node:zlib';
import { check } from '../../scripts/check_trajectory.mjs';
import { artifacts, browser, dist, finished, lastSolve, metric, open, setScrub, SOLVE_TIMEOUT } from './harness.mjs';

// This file runs first (package.json): it starts tests/artifacts/metrics.txt afresh.
before(() => writeFileSync(join(artifacts, 'metrics.txt'), ''));

const canvasPixels = (page) => page.evaluate(() => document.getElementById('arm').toDataURL('image/png'));

describe('page', () => {
  test('loads the built page with no console errors, and reports the wasm size', async () => {
    const wasm = readFileSync(join(dist, 'spacetime_bg.wasm'));
    metric(`wasm_bytes=${wasm.length}`);
    const gzipped = gzipSync(wasm, { level: 9 }).length;
    metric(`wasm_gzip_bytes=${gzipped}`);
    // The page's budget: 400 KB after wasm-opt and gzip (read as 400,000 B,
    // the stricter of KB and KiB).
    assert.ok(gzipped <= 400_000, `page wasm ${gzipped} B gzipped, over the 400 KB budget`);
    const { page, problems } = await open('');
    await finished(page);
    await page.waitForTimeout(500);
    assert.deepEqual(problems, []);
    assert.match(await page.title(), /Spacetime constraints/);
    await page.close();
  });

  test('solves the default problem: the status line reports convergence', async () => {
    const { page, problems } = await open('');
    const h = await finished(page);
    metric(`time_to_first_converged_ms=${h.firstConvergedMs === null ? 'never' : h.firstConvergedMs.toFixed(0)} (page load to the first converged seed/sqp answer)`);
    assert.equal(h.status, 'converged', `status ${h.status}: ${JSON.stringify(h.results)}`);
    assert.deepEqual(Object.keys(h.results), ['sqp']);
    assert.ok(h.results.sqp.terminal_error <= 1e-8, `terminal error ${h.results.sqp.terminal_error}`);
    assert.match(await page.locator('#status').innerText(), /SQP\s+converged/);
    // Let the tour reach the final answer, then keep a screenshot of the default view.
    await page.click('#final');
    await page.waitForTimeout(600);
    await page.screenshot({ path: join(artifacts, 'default.png'), fullPage: true });
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('the animation runs: canvas pixels differ between frames; keys play, pause and step', async () => {
    const { page, problems } = await open('');
    await page.waitForFunction(() => window.__spacetime.iterationsReceived > 0, null, { timeout: SOLVE_TIMEOUT });
    const a = await canvasPixels(page);
    await page.waitForTimeout(350);
    const b = await canvasPixels(page);
    assert.notEqual(a, b, 'the canvas did not change between frames');
    await finished(page);
    // Space pauses: the frame then stays put.
    await page.locator('#arm').focus();
    await page.keyboard.press('Space');
    await page.waitForFunction(() => document.getElementById('play').textContent === '▶', null, { timeout: 5000 });
    await page.waitForTimeout(100);
    const c = await canvasPixels(page);
    await page.waitForTimeout(300);
    assert.equal(await canvasPixels(page), c, 'paused, but the canvas kept changing');
    // Arrows step through iterations and time.
    const label = (id, re, want) =>
      page.waitForFunction(([i, r, w]) => new RegExp(r).test(document.getElementById(i).textContent) === w, [id, re, want], { timeout: 5000 });
    await page.keyboard.press('Home');
    await label('iter-label', '^iteration 0 /', true);
    await page.keyboard.press('ArrowRight');
    await label('iter-label', '^iteration 0 /', false);
    const t0 = await page.locator('#time-label').innerText();
    await page.keyboard.press('Shift+ArrowRight');
    await page.waitForFunction((t) => document.getElementById('time-label').textContent !== t, t0, { timeout: 5000 });
    await page.keyboard.press('End');
    await page.keyboard.press('Space');
    await label('play', '❚❚', true);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('dragging the goal with a synthetic pointer (mouse, then touch) starts a new solve that converges', async () => {
    const { page, problems } = await open('');
    const first = await finished(page);
    const goal0 = JSON.parse(first.problem).goal;
    const ee = await page.evaluate(() => window.__spacetime.handle('ee'));
    assert.ok(ee, 'no end-effector handle');
    await page.mouse.move(ee.x, ee.y);
    await page.mouse.down();
    for (let i = 1; i <= 8; i++) await page.mouse.move(ee.x - 6 * i, ee.y + 5 * i);
    await page.mouse.up();
    const h = await finished(page, await lastSolve(page, first.solveId + 1));
    const goal1 = JSON.parse(h.problem).goal;
    assert.notDeepEqual(goal1.slice(0, 2), goal0.slice(0, 2), 'the goal did not move');
    assert.equal(h.status, 'converged', `after the drag: ${JSON.stringify(h.results)}`);
    assert.ok(h.solveId > first.solveId);
    assert.match(page.url(), /qg=/);
    assert.ok(!page.url().includes(`qg=${goal0.slice(0, 2).join(',')}`), 'URL still has the old goal');

    // A joint handle, dragged by touch (pointerType "touch") through CDP.
    const j = await page.evaluate(() => window.__spacetime.handle(0));
    assert.ok(j, 'no joint handle');
    const cdp = await browser.context.newCDPSession(page);
    const touch = (type, x, y) => cdp.send('Input.dispatchTouchEvent', { type, touchPoints: type === 'touchEnd' ? [] : [{ x, y }] });
    await touch('touchStart', j.x, j.y);
    for (let i = 1; i <= 6; i++) await touch('touchMove', j.x + 4 * i, j.y + 6 * i);
    await touch('touchEnd');
    const h2 = await finished(page, await lastSolve(page, h.solveId + 1));
    const goal2 = JSON.parse(h2.problem).goal;
    assert.notEqual(goal2[0], goal1[0], 'the touch drag did not turn joint 1');
    assert.equal(h2.status, 'converged', `after the touch drag: ${JSON.stringify(h2.results)}`);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a drag re-solves from the last answer; "Restart from PD guess" and the PD setting start cold', async () => {
    const { page, problems } = await open('?preset=seed&solver=sqp');
    const first = await finished(page);
    assert.deepEqual(first.warm, []);
    const h = await page.evaluate(() => window.__spacetime.handle(0));
    const o = await page.evaluate(() => window.__spacetime.client(0, 0));
    const r = Math.hypot(h.x - o.x, h.y - o.y);
    let phi = Math.atan2(h.y - o.y, h.x - o.x);
    await page.mouse.move(h.x, h.y);
    const urlBefore = page.url();
    await page.mouse.down();
    const warmIterations = [];
    let last = first;
    for (let i = 0; i < 4; i++) {
      phi -= (2 * Math.PI) / 180;
      await page.mouse.move(o.x + r * Math.cos(phi), o.y + r * Math.sin(phi));
      last = await finished(page, last.solveId + 1);
      assert.deepEqual(last.warm, ['sqp'], `move ${i}: ${JSON.stringify(last.warm)}`);
      assert.equal(last.status, 'converged', JSON.stringify(last.results));
      warmIterations.push(last.results.sqp.iterations);
    }
    await page.screenshot({ path: join(artifacts, 'warm-drag.png') });
    // The address bar is written once, at the release, not at every move.
    assert.equal(page.url(), urlBefore);
    await page.mouse.up();
    const released = await finished(page, await lastSolve(page, last.solveId));
    assert.equal(released.status, 'converged');
    const qg = new URL(page.url()).searchParams.get('qg').split(',').map(Number);
    const goal = JSON.parse(released.problem).goal;
    assert.ok(qg.every((v, i) => Math.abs(v - goal[i]) < 1e-9), `URL qg ${qg} against the goal ${goal}`);
    await page.click('#final');
    assert.match(await page.locator('#iter-label').innerText(), /iteration \d+ \/ \d+/);
    await page.keyboard.press('Home');
    assert.match(await page.locator('#iter-label').innerText(), /\(warm start\)/);

    // The same problem from the PD guess takes more iterations than any warm move.
    await page.click('#restart-pd');
    const cold = await finished(page, released.solveId + 1);
    assert.deepEqual(cold.warm, []);
    assert.equal(cold.status, 'converged', JSON.stringify(cold.results));
    assert.ok(Math.max(...warmIterations) < cold.results.sqp.iterations, `warm ${warmIterations} against cold ${cold.results.sqp.iterations}`);
    metric(`drag_warm_iterations=${warmIterations.join(',')} cold=${cold.results.sqp.iterations} (seed, SQP, 2° moves of the first link's goal)`);

    // With "the PD guess" chosen, a drag starts cold.
    await page.selectOption('#drag-start', 'pd');
    const j = await page.evaluate(() => window.__spacetime.handle(0));
    await page.mouse.move(j.x, j.y);
    await page.mouse.down();
    await page.mouse.move(j.x + 8, j.y + 8);
    await page.mouse.up();
    const pd = await finished(page, await lastSolve(page, cold.solveId + 1));
    assert.deepEqual(pd.warm, []);
    assert.equal(pd.status, 'converged', JSON.stringify(pd.results));
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a URL with parameters reproduces the problem and J to 1e-9', async () => {
    // Edit through the form, then open the page's own URL in a fresh page.
    const { page, problems } = await open('');
    const first = await finished(page);
    await page.fill('#steps', '150');
    await page.press('#steps', 'Enter');
    const goalCell = page.locator('#link-rows tr:first-child td:nth-child(5) input');
    await goalCell.fill('120');
    await goalCell.press('Enter');
    await page.selectOption('#integrator', 'rk4');
    const a = await finished(page, first.solveId + 3);
    assert.equal(a.status, 'converged', JSON.stringify(a.results));
    const href = page.url();
    assert.match(href, /N=150/);
    assert.match(href, /int=rk4/);
    const b = await open(href.slice(browser.base.length));
    const hb = await finished(b.page);
    assert.equal(hb.problem, a.problem, 'the URL did not reproduce the problem');
    assert.equal(hb.status, 'converged');
    assert.ok(Math.abs(hb.cost - a.cost) <= 1e-9, `J ${a.cost} vs ${hb.cost}`);

    // A hand-written URL sets the fields and solves the same problem every time.
    const q = '?preset=seed&solver=ilqr&n=2&m=1,1.5&l=1,0.8&T=2.5&N=180&int=semi-implicit&q0=0,0&qg=2,-1.2';
    const c = await open(q);
    const hc = await finished(c.page);
    assert.equal(await c.page.inputValue('#steps'), '180');
    assert.equal(await c.page.inputValue('#horizon'), '2.5');
    assert.equal(await c.page.inputValue('#solver'), 'ilqr');
    assert.equal(await c.page.inputValue('#link-rows tr:nth-child(2) td:nth-child(2) input'), '1.5');
    const p = JSON.parse(hc.problem);
    assert.deepEqual(p.goal, [2, -1.2, 0, 0]);
    assert.equal(p.integrator, 'semi-implicit');
    const d = await open(q);
    const hd = await finished(d.page);
    assert.equal(hc.status, 'converged', JSON.stringify(hc.results));
    assert.ok(Math.abs(hc.cost - hd.cost) <= 1e-9, `J ${hc.cost} vs ${hd.cost}`);
    assert.deepEqual([...problems, ...b.problems, ...c.problems, ...d.problems], []);
    for (const x of [page, b.page, c.page, d.page]) await x.close();
  });

  test('malformed parameters show messages next to their fields; the page stays usable', async () => {
    const evil = encodeURIComponent('<img src=x onerror="window.__pwned=1">');
    const { page, problems } = await open(`?N=abc&T=-1&m=1,x&solver=nope&qg=1,2,3&preset=${evil}&bogus=1`);
    const h = await finished(page);
    const err = (field) => page.locator(`[data-error-for="${field}"]`).innerText();
    assert.match(await err('steps'), /N.*not a number/);
    assert.match(await err('horizon'), /T.*greater than 0/);
    assert.match(await err('links'), /masses/);
    assert.match(await err('solver'), /unknown solver/);
    assert.match(await err('goal'), /expected 2 values/);
    assert.match(await err('preset'), /<img src=x/); // shown as text …
    assert.equal(await page.locator('img').count(), 0); // … never as HTML
    assert.equal(await page.evaluate(() => window.__pwned), undefined);
    assert.ok(await page.locator('#notice').isVisible());
    // The last valid problem (the default) was kept and solved.
    const p = JSON.parse(h.problem);
    assert.equal(p.steps, 200);
    assert.equal(h.status, 'converged', JSON.stringify(h.results));
    // A bad field value: message next to it, problem unchanged.
    await page.fill('#horizon', '2,5x');
    await page.press('#horizon', 'Enter');
    assert.match(await err('horizon'), /not a number/);
    assert.equal(await page.getAttribute('#horizon', 'aria-invalid'), 'true');
    await page.fill('#steps', '10');
    await page.press('#steps', 'Enter');
    assert.match(await err('steps'), /above 0\.1 s/);
    assert.equal(JSON.parse(await page.evaluate(() => window.__spacetime.problem)).steps, 200);
    // Still usable: a valid edit solves and converges.
    await page.fill('#steps', '120');
    await page.press('#steps', 'Enter');
    const h2 = await finished(page, h.solveId + 1);
    assert.equal(JSON.parse(h2.problem).steps, 120);
    assert.equal(h2.status, 'converged', JSON.stringify(h2.results));
    assert.equal(await err('steps'), '');
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a URL with more via-points than a problem may have is refused at the via field; the page stays usable', async () => {
    const via = Array.from({ length: 40 }, (_, i) => `ee,${(0.04 * (i + 1)).toFixed(2)},0.5,1.2`).join(';');
    const { page, problems } = await open(`?preset=seed&via=${encodeURIComponent(via)}`);
    const h = await finished(page);
    const err = await page.locator('[data-error-for="via"]').innerText();
    assert.match(err, /40 via-points are more than the 16 allowed/);
    const p = JSON.parse(h.problem);
    assert.equal(p.via_points.length, 0);
    assert.equal(h.status, 'converged', JSON.stringify(h.results));
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('arm_obstacle: the arm reaches round the disc; the URL carries the obstacles; hostile ones leave a usable page', async () => {
    const { page, problems } = await open('?preset=arm_obstacle');
    const h = await finished(page);
    assert.equal(h.status, 'converged', JSON.stringify(h.results));
    const p = JSON.parse(h.problem);
    assert.deepEqual(p.obstacles, [{ kind: 'circle', centre: [-0.62, 1.15], size: [0.15] }]);
    assert.equal(p.obstacle_margin, 0.02);
    await page.click('#final');
    await page.waitForTimeout(600);
    await page.screenshot({ path: join(artifacts, 'arm-obstacle.png'), fullPage: true });
    // An edit writes the whole problem into the URL, obstacles included,
    // and that URL reproduces it; then a box added by hand.
    await page.fill('#steps', '180');
    await page.press('#steps', 'Enter');
    const a = await finished(page, h.solveId + 1);
    assert.equal(a.status, 'converged', JSON.stringify(a.results));
    assert.match(page.url(), /obs=c,-0\.62,1\.15,0\.15/);
    assert.match(page.url(), /margin=0\.02/);
    const b = await open(page.url().slice(browser.base.length));
    const hb = await finished(b.page);
    assert.equal(hb.problem, a.problem);
    assert.ok(Math.abs(hb.cost - a.cost) <= 1e-9, `J ${a.cost} vs ${hb.cost}`);
    const c = await open('?preset=seed&obs=c,-0.62,1.15,0.15;b,1.5,-1,0.1,0.1&margin=0.02');
    const hc = await finished(c.page);
    assert.equal(hc.status, 'converged', JSON.stringify(hc.results));
    assert.equal(JSON.parse(hc.problem).obstacles.length, 2);
    // Malformed shapes, and one that blocks the start: messages at the
    // obstacles' field, the last valid problem kept and solved.
    const err = (x) => x.locator('[data-error-for="obstacles"]').innerText();
    const d = await open('?preset=seed&obs=c,NaN,1,0.1;q,1,1&margin=-1');
    const hd = await finished(d.page);
    assert.match(await err(d.page), /obstacle 1 x/);
    assert.match(await err(d.page), /margin/);
    assert.equal(hd.status, 'converged', JSON.stringify(hd.results));
    assert.deepEqual(JSON.parse(hd.problem).obstacles, []);
    const e = await open('?preset=seed&obs=c,1,0.05,0.1');
    const he = await finished(e.page);
    assert.match(await err(e.page), /obstacle 0 blocks the start/);
    assert.deepEqual(JSON.parse(he.problem).obstacles, []);
    assert.equal(he.status, 'converged', JSON.stringify(he.results));
    assert.deepEqual([...problems, ...b.problems, ...c.problems, ...d.problems, ...e.problems], []);
    for (const x of [page, b.page, c.page, d.page, e.page]) await x.close();
  });

  test('a long solve shows its progress; Cancel (and Esc) stop it with its newest iterate, ↺ solves again', async () => {
    const { page, problems } = await open('?preset=seed&n=8&N=2000&solver=sqp');
    await page.waitForFunction(() => window.__spacetime.iterationsReceived >= 3, null, { timeout: SOLVE_TIMEOUT });
    const running = await page.evaluate(() => JSON.parse(JSON.stringify(window.__spacetime)));
    assert.equal(running.status, 'running', JSON.stringify(running.results));
    const line = await page.locator('#status').innerText();
    assert.match(line, /SQP\s+running/);
    assert.match(line, /\d+ iterations?/);
    assert.match(line, /J = [-0-9.e+]+/);
    assert.match(line, /violation \d\.\de[-+]\d+/);
    assert.equal(await page.locator('#cancel-solve').isDisabled(), false);

    await page.evaluate(() => {
      document.getElementById('cancel-solve').addEventListener('click', () => (window.__cancelAt = performance.now()), { once: true });
    });
    await page.click('#cancel-solve');
    const h = await finished(page, running.solveId);
    const latency = await page.evaluate(() => performance.now() - window.__cancelAt);
    metric(`cancel_ms=${latency.toFixed(0)} (Cancel's click to the cancelled status seen by the test, n = 8, N = 2000, SQP; ${h.results.sqp.iterations} iterations in ${h.results.sqp.solve_ms.toFixed(0)} ms)`);
    assert.equal(h.solveId, running.solveId);
    assert.equal(h.status, 'cancelled', JSON.stringify(h.results));
    const r = h.results.sqp;
    assert.ok(r.iterations >= running.results.sqp.iterations, `${r.iterations} < ${running.results.sqp.iterations}`);
    assert.ok(Number.isFinite(r.cost) && Number.isFinite(r.violation), JSON.stringify(r));
    assert.match(await page.locator('#status').innerText(), /SQP\s+cancelled/);
    assert.equal(await page.locator('#cancel-solve').isDisabled(), true);

    // A cancelled tour is not replayed: ↺ solves again, and Esc cancels that solve.
    await page.click('#tour');
    await page.waitForFunction((id) => window.__spacetime.solveId > id && window.__spacetime.iterationsReceived > 0, h.solveId, { timeout: SOLVE_TIMEOUT });
    const again = await page.evaluate(() => ({ id: window.__spacetime.solveId, status: window.__spacetime.status }));
    assert.equal(again.status, 'running');
    await page.locator('#arm').focus();
    await page.keyboard.press('Escape');
    const h2 = await finished(page, again.id);
    assert.equal(h2.solveId, again.id);
    assert.equal(h2.status, 'cancelled', JSON.stringify(h2.results));
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('via-points: a click on the canvas adds one at the scrubber time, a click on it removes it', async () => {
    const { page, problems } = await open('');
    const h = await finished(page);
    await page.click('#final');
    await setScrub(page, 500); // t = T/2
    const box = await page.locator('#arm').boundingBox();
    // 0.6 m right of and 0.9 m above the base, well inside the reach.
    const ee = await page.evaluate(() => window.__spacetime.handle('ee'));
    const x = box.x + box.width / 2 + 60;
    const y = box.y + box.height / 2 - 120;
    assert.ok(Math.hypot(x - ee.x, y - ee.y) > 30);
    await page.mouse.click(x, y);
    const h2 = await finished(page, h.solveId + 1);
    const via = JSON.parse(h2.problem).via_points;
    assert.equal(via.length, 1);
    assert.equal(via[0].kind, 'end-effector');
    assert.ok(Math.abs(via[0].time - 1) < 1e-9, `time ${via[0].time}`);
    assert.match(page.url(), /via=ee,1,/);
    assert.equal(h2.status, 'converged', JSON.stringify(h2.results));
    await page.mouse.click(x, y);
    const h3 = await finished(page, h2.solveId + 1);
    assert.equal(JSON.parse(h3.problem).via_points.length, 0);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('solver "all" runs the four solvers on one problem and overlays them', async () => {
    const { page, problems } = await open('?preset=seed&solver=all');
    const h = await finished(page);
    assert.deepEqual(Object.keys(h.results).sort(), ['adjoint', 'ddp', 'ilqr', 'sqp']);
    for (const [s, r] of Object.entries(h.results)) assert.equal(r.status, 'converged', `${s}: ${JSON.stringify(r)}`);
    assert.equal(await page.locator('#status .line').count(), 4);
    assert.ok(await page.locator('#focus-row').isVisible());
    await page.click('#final');
    await page.waitForTimeout(300);
    await page.screenshot({ path: join(artifacts, 'all-solvers.png'), fullPage: true });
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('exports the shown trajectory as JSON and CSV, and the canvas as PNG', async () => {
    const { page, problems } = await open('');
    await finished(page);
    await page.click('#final');
    const read = async (button) => {
      const [dl] = await Promise.all([page.waitForEvent('download'), page.click(button)]);
      const path = join(artifacts, dl.suggestedFilename());
      await dl.saveAs(path);
      return { name: dl.suggestedFilename(), data: readFileSync(path) };
    };
    const json = await read('#export-json');
    assert.match(json.name, /\.json$/);
    const j = JSON.parse(json.data.toString());
    assert.ok(j.dt > 0 && Array.isArray(j.t), `unexpected JSON export keys ${Object.keys(j)}`);
    // The page's file is the CLI's: the independent physics check accepts it, multipliers and all.
    assert.deepEqual(check(j).failures, []);
    assert.equal(j.bodies.length, 2);
    assert.ok(Array.isArray(j.multipliers?.costates), 'the final iterate\'s multipliers are missing');
    const csv = await read('#export-csv');
    assert.match(csv.name, /\.csv$/);
    assert.ok(csv.data.toString().trim().split('\n').length >= 201);
    const png = await read('#export-png');
    assert.deepEqual([...png.data.subarray(1, 4)], [0x50, 0x4e, 0x47]);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a panic in the wasm code shows as a readable error and the worker is restarted', async () => {
    const { page, problems } = await open('');
    const h = await finished(page);
    assert.equal(h.status, 'converged', JSON.stringify(h.results));
    const why = 'deliberate test panic 7f3a';
    await page.evaluate((m) => window.__spacetime.panicForTest(m), why);
    await page.waitForFunction(() => window.__spacetime.workerRestarts === 1, null, { timeout: 10_000 });
    // The worker's error reaches the page, with the panic's own message.
    const notice = page.locator('#notice');
    assert.ok(await notice.isVisible(), 'no notice after the panic');
    const text = await notice.innerText();
    assert.match(text, /solver crashed \(panicked at .*wasm\.rs:\d+:\d+: deliberate test panic 7f3a\)/);
    assert.match(text, /worker was restarted/);
    assert.deepEqual((await page.evaluate(() => window.__spacetime.errors)).length, 1);
    // The panic hook's text reaches the console; nothing else went wrong.
    assert.ok(problems.length > 0, 'the panic hook logged nothing');
    for (const p of problems) assert.match(p, /^console\.error: panicked at .*deliberate test panic 7f3a/s, `unexpected: ${p}`);
    // The restarted worker solves: a new solve converges.
    await page.fill('#steps', '150');
    await page.press('#steps', 'Enter');
    const h2 = await finished(page, h.solveId + 1);
    assert.equal(JSON.parse(h2.problem).steps, 150);
    assert.equal(h2.status, 'converged', JSON.stringify(h2.results));
    assert.equal(h2.workerRestarts, 1);
    assert.ok(problems.every((p) => p.includes(why)), `console errors after the restart: ${problems.join('\n')}`);
    await page.close();
  });

  test('the first solve does not fetch the engine package; its size is reported', async () => {
    const live = readFileSync(join(dist, 'spacetime_live_bg.wasm'));
    metric(`live_wasm_bytes=${live.length}`);
    metric(`live_wasm_gzip_bytes=${gzipSync(live, { level: 9 }).length}`);
    const page = await browser.context.newPage();
    const fetched = [];
    page.on('request', (r) => fetched.push(new URL(r.url()).pathname));
    await page.goto(browser.base);
    await page.waitForFunction(() => window.__spacetime?.ready === true, null, { timeout: 30_000 });
    await finished(page);
    assert.ok(fetched.includes('/spacetime_bg.wasm'), `requests: ${fetched.join(' ')}`);
    assert.ok(!fetched.some((f) => f.includes('live')), `the engine was fetched before it was needed: ${fetched.join(' ')}`);
    assert.equal(await page.evaluate(() => window.__spacetime.engineStarted()), false);
    await page.close();
  });

  test('live mode: the engine runs the arm to the goal, a push on a link moves it away, the controller brings it back', async () => {
    const { page, problems } = await open('');
    await finished(page);
    await page.click('#live-toggle');
    const live = () => page.evaluate(() => JSON.parse(JSON.stringify(window.__spacetime.live)));
    await page.waitForFunction(() => window.__spacetime.live.loaded && window.__spacetime.live.statesReceived > 0, null, { timeout: 60_000 });
    metric(`live_engine_load_ms=${(await live()).loadMs.toFixed(0)} (engine worker: fetch, compile and instantiate spacetime_live_bg.wasm)`);
    assert.ok(await page.locator('#live-panel').isVisible());
    assert.equal(await page.locator('.plots').isVisible(), false);
    // From the start pose to the goal (the default problem's start is 0, 0).
    await page.waitForFunction(() => window.__spacetime.live.goalError < 0.02, null, { timeout: 30_000 });
    const reached = await live();
    metric(`live_seed_reached_goal_world_s=${reached.time.toFixed(2)}`);
    // Several seconds of holding: the world keeps running, frames keep coming.
    await page.waitForTimeout(3000);
    const held = await live();
    assert.ok(held.time > reached.time + 1.5, `world time ${reached.time} -> ${held.time}`);
    assert.ok(held.goalError < 0.02, `drifted off the goal while holding: ${held.goalError}`);
    assert.ok(held.tickMs.length > 50, `only ${held.tickMs.length} tick times`);
    assert.ok(held.tickMs.every((t) => Number.isFinite(t) && t >= 0));
    const sorted = [...held.tickMs].sort((a, b) => a - b);
    metric(`live_seed_tick_ms_median=${sorted[Math.floor(sorted.length / 2)].toFixed(3)} max=${sorted[sorted.length - 1].toFixed(3)} (page, last ${sorted.length} ticks)`);

    // Push link 2: press on its centre of mass and pull 150 px to the side.
    const c = await page.evaluate(() => window.__spacetime.liveCom(1));
    assert.ok(c, 'no live link position');
    await page.mouse.move(c.x, c.y);
    await page.mouse.down();
    for (let i = 1; i <= 5; i++) await page.mouse.move(c.x + 30 * i, c.y + 10 * i);
    assert.equal((await live()).pushing, true, 'the press did not grab the link');
    let worst = 0;
    for (let i = 0; i < 8; i++) {
      await page.waitForTimeout(100);
      worst = Math.max(worst, (await live()).goalError);
    }
    await page.screenshot({ path: join(artifacts, 'live-push.png') });
    await page.mouse.up();
    metric(`live_push_goal_error=${worst.toFixed(3)} rad`);
    assert.ok(worst > 0.1, `the push moved the arm only ${worst} from the goal`);
    const released = (await live()).time;
    await page.waitForFunction(() => window.__spacetime.live.goalError < 0.02 && !window.__spacetime.live.pushing, null, { timeout: 20_000 });
    const back = await live();
    metric(`live_push_recovered_world_s=${(back.time - released).toFixed(2)}`);
    await page.screenshot({ path: join(artifacts, 'live.png') });

    // Leaving live mode restores the offline page.
    await page.click('#live-toggle');
    assert.ok(await page.locator('.plots').isVisible());
    assert.equal(await page.locator('#live-panel').isVisible(), false);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('live mode: a malformed mass shows a readable error, nothing panics, the session goes on', async () => {
    const { page, problems } = await open('');
    await finished(page);
    await page.click('#live-toggle');
    await page.waitForFunction(() => window.__spacetime.live.statesReceived > 5, null, { timeout: 60_000 });
    const err = () => page.locator('#live-error').innerText();
    await page.fill('#live-mass-0', 'abc');
    await page.press('#live-mass-0', 'Enter');
    assert.match(await err(), /world mass of link 1: "abc" is not a number/);
    // A number the core rejects: its typed error, word for word.
    await page.fill('#live-mass-0', '-2');
    await page.press('#live-mass-0', 'Enter');
    await page.waitForFunction(() => /must be finite and positive/.test(document.getElementById('live-error').textContent), null, { timeout: 5000 });
    assert.equal(await err(), 'world mass of link 1 must be finite and positive, got -2');
    const t0 = await page.evaluate(() => window.__spacetime.live.time);
    await page.waitForFunction((t) => window.__spacetime.live.time > t + 0.5, t0, { timeout: 10_000 });
    // A valid mass reaches the world only.
    await page.fill('#live-mass-1', '1.5');
    await page.press('#live-mass-1', 'Enter');
    await page.waitForFunction(() => window.__spacetime.live.masses[1] === 1.5, null, { timeout: 5000 });
    assert.equal(await err(), '');
    assert.equal(JSON.parse(await page.evaluate(() => window.__spacetime.problem)).chain.links[1].mass, 1);
    assert.equal(await page.evaluate(() => window.__spacetime.engineRestarts), 0);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('play in the engine: open loop drifts, DDP feedback reaches the goal; both terminal errors shown', async () => {
    const { page, problems } = await open('?solver=ddp');
    const h = await finished(page);
    assert.equal(h.status, 'converged');
    assert.equal(await page.locator('#engine-play').isDisabled(), false);
    await page.click('#engine-play');
    await page.waitForFunction(() => ['done', 'error'].includes(window.__spacetime.engine.status), null, { timeout: 60_000 });
    const e = await page.evaluate(() => window.__spacetime.engine);
    assert.equal(e.status, 'done', e.message);
    metric(`engine_play_seed_ddp open_loop_terminal_error=${e.openLoopError.toExponential(2)} feedback_terminal_error=${e.feedbackError.toExponential(2)}`);
    assert.ok(e.openLoopError > 1, `open loop did not drift: ${e.openLoopError}`);
    assert.ok(e.feedbackError < 0.05, `feedback missed the goal: ${e.feedbackError}`);
    assert.ok(e.openLoopError > 10 * e.feedbackError);
    const text = await page.locator('#engine-result').innerText();
    assert.match(text, /open loop: terminal error \d\.\d\de[+-]\d+/);
    assert.match(text, /with DDP's feedback gains: terminal error \d\.\d\de[+-]\d+/);
    await page.waitForTimeout(1200);
    await page.screenshot({ path: join(artifacts, 'engine-play.png'), fullPage: true });
    assert.equal(e.gains, 'plan');
    // SQP keeps no gains: the crate's tracking LQR about its plan, said so.
    await page.selectOption('#solver', 'sqp');
    const h2 = await finished(page, h.solveId + 1);
    assert.equal(h2.status, 'converged');
    await page.click('#engine-play');
    await page.waitForFunction(() => window.__spacetime.engine.status === 'done', null, { timeout: 60_000 });
    const e2 = await page.evaluate(() => window.__spacetime.engine);
    metric(`engine_play_seed_sqp_lqr open_loop_terminal_error=${e2.openLoopError.toExponential(2)} feedback_terminal_error=${e2.feedbackError.toExponential(2)}`);
    assert.equal(e2.gains, 'lqr');
    assert.ok(e2.feedbackError < 0.1 && e2.openLoopError > 10 * e2.feedbackError, JSON.stringify(e2));
    assert.equal(e2.feedbackLanding, null);
    assert.match(await page.locator('#engine-result').innerText(), /with an LQR about SQP's plan: terminal error/);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('embed mode shows only the canvas and a minimal control strip', async () => {
    const { page, problems } = await open('?preset=swingup2&solver=ddp&embed=1', { viewport: { width: 720, height: 520 } });
    const h = await finished(page);
    assert.equal(h.embed, true);
    assert.ok(await page.locator('#arm').isVisible());
    assert.ok(await page.locator('#play').isVisible());
    assert.ok(await page.locator('#scrub').isVisible());
    for (const hidden of ['.panel', '.plots', 'header.top', '#export-json']) assert.equal(await page.locator(hidden).isVisible(), false, `${hidden} is visible`);
    assert.match(await page.getAttribute('#open-full', 'href'), /preset=swingup2/);
    assert.doesNotMatch(await page.getAttribute('#open-full', 'href'), /embed/);
    assert.equal(h.status, 'converged', JSON.stringify(h.results));
    await page.click('#final');
    await page.waitForTimeout(500);
    await page.screenshot({ path: join(artifacts, 'embed.png') });
    assert.deepEqual(problems, []);
    await page.close();
  });
});
