// Page tests of the multi-start search: the pool of workers, the table of
// distinct optima, showing a chosen optimum, Stop, a refused count, and the
// bits of every start and answer against `spacetime solve --multistart K
// --json` (target/release/spacetime, built by the native step).

import { describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync } from 'node:fs';
import { join } from 'node:path';
import { artifacts, finished, metric, open, root, SOLVE_TIMEOUT } from './harness.mjs';

const cli = join(root, 'target', 'release', 'spacetime');

/** export::fingerprint: FNV-1a (64 bit) over the little-endian bytes of the states, then the controls. */
function fingerprint(t) {
  const bytes = new Uint8Array(Float64Array.from([...t.xs, ...t.us]).buffer);
  let h = 0xcbf29ce484222325n;
  for (const b of bytes) h = BigInt.asUintN(64, (h ^ BigInt(b)) * 0x100000001b3n);
  return h.toString(16).padStart(16, '0');
}

const searchDone = (page, id) =>
  page.waitForFunction((i) => window.__spacetime.search?.id >= i && window.__spacetime.search.finished, id, { timeout: SOLVE_TIMEOUT });

describe('search', () => {
  test('the fingerprint matches the crate\'s, and sees the last bit', () => {
    // The crate's unit test pins these: no bytes, and 1.0 alone.
    assert.equal(fingerprint({ xs: [], us: [] }), 'cbf29ce484222325');
    const a = fingerprint({ xs: [1, 2], us: [3] });
    const next = new Float64Array([3]);
    new BigUint64Array(next.buffer)[0] += 1n;
    assert.notEqual(fingerprint({ xs: [1, 2], us: [next[0]] }), a);
  });

  for (const [task, solver, k] of [['seed', 'sqp', 12], ['chain5', 'sqp', 6]]) {
    test(`${task}/${solver}: ${k} starts across the pool; every start and answer is the CLI's --multistart ${k} to the bit`, async () => {
      assert.ok(existsSync(cli), `${cli} is missing: run the native step first`);
      const native = JSON.parse(execFileSync(cli, ['solve', '--task', task, '--solver', solver, '--multistart', String(k), '--json'], { encoding: 'utf8' }));
      const { page, problems } = await open(`?preset=${task}&solver=${solver}`);
      await finished(page);
      await page.fill('#search-k', String(k));
      await page.click('#search-run');
      await searchDone(page, 1);
      const s = await page.evaluate(() => window.__spacetime.search);
      assert.equal(s.k, k);
      assert.equal(s.answers.length, k);
      assert.ok(s.workers >= 1 && s.poolSize >= s.workers, `workers ${s.workers}, pool ${s.poolSize}`);
      for (const a of s.answers) {
        const n = native.starts[a.k];
        const t = await page.evaluate((i) => window.__spacetime.searchTrajectories(i), a.k);
        assert.equal(fingerprint(t.start), n.start_fingerprint, `start ${a.k}: the guess`);
        assert.equal(fingerprint(t.answer), n.answer_fingerprint, `start ${a.k}: the answer`);
        assert.equal(a.status, n.status, `start ${a.k}: status`);
        assert.equal(a.iterations, n.iterations, `start ${a.k}: iterations`);
        assert.ok(Object.is(a.cost, n.cost), `start ${a.k}: J ${a.cost} (page) against ${n.cost} (CLI)`);
      }
      // The table: one row per distinct optimum (lowest J first, the CLI's best on top), one for the rest.
      assert.ok(s.optima.length >= 1);
      assert.ok(Object.is(s.optima[0].cost, native.starts[native.best].cost), 'the best optimum is the CLI\'s best');
      const counted = s.optima.reduce((n, o) => n + o.starts.length, 0) + s.unconverged.length;
      assert.equal(counted, k, 'every start is in one row');
      const rows = await page.locator('#search-rows tr').count();
      assert.equal(rows, s.optima.length + (s.unconverged.length > 0 ? 1 : 0));
      metric(`search_${task}_${solver}_k${k}: ${s.optima.length} distinct optima, best J ${s.optima[0].cost}, PD start J ${s.answers[0].cost}, ${s.wallMs.toFixed(0)} ms on ${s.workers} worker(s)`);
      assert.deepEqual(problems, []);
      await page.close();
    });
  }

  test('seed/sqp: the search finds a lower optimum than the PD start; choosing a row shows that optimum', async () => {
    const { page, problems } = await open('?preset=seed&solver=sqp');
    const cold = await finished(page);
    await page.fill('#search-k', '12');
    await page.click('#search-run');
    await searchDone(page, 1);
    const s = await page.evaluate(() => window.__spacetime.search);
    assert.ok(s.optima.length >= 2, `${s.optima.length} distinct optima`);
    assert.ok(s.optima[0].cost < cold.cost * (1 - 1e-3), `best ${s.optima[0].cost} against the PD start's ${cold.cost}`);
    await page.waitForTimeout(300);
    await page.screenshot({ path: join(artifacts, 'search.png'), fullPage: true });

    // Each row shows its optimum: the page's worker solves from its lowest start to that J, bit for bit.
    for (const row of [0, 1]) {
      const o = s.optima[row];
      const id = await page.evaluate(() => window.__spacetime.solveId);
      await page.locator('#search-rows tr').nth(row).click();
      const h = await finished(page, id + 1);
      assert.equal(h.status, 'converged');
      assert.ok(Object.is(h.cost, o.cost), `row ${row}: J ${h.cost} shown against ${o.cost} in the table`);
      assert.deepEqual(h.warm, o.starts[0] === 0 ? [] : ['sqp']);
      assert.equal(await page.locator('#search-rows tr').nth(row).getAttribute('aria-selected'), 'true');
      await page.click('#iter-prev').catch(() => {});
      await page.evaluate(() => document.getElementById('tour').click());
      await page.waitForTimeout(50);
      if (o.starts[0] !== 0) assert.match(await page.locator('#iter-label').innerText(), new RegExp(`start ${o.starts[0]} of the search`));
    }
    assert.equal((await page.evaluate(() => window.__spacetime.search)).shown, s.optima[1].starts[0]);
    await page.locator('#search-rows tr').first().click();
    await finished(page, (await page.evaluate(() => window.__spacetime.solveId)));
    await page.waitForTimeout(300);
    await page.screenshot({ path: join(artifacts, 'search-best.png') });
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('Stop ends a search at once; a bad count is refused at its field; a new problem stops a running search', async () => {
    const { page, problems } = await open('?preset=chain5&solver=sqp');
    await finished(page);
    for (const [text, pattern] of [['0', /starts K must be at least 1/], ['abc', /starts K/], ['65', /starts K must be at most 64/], ['2.5', /starts K/]]) {
      await page.fill('#search-k', text);
      await page.click('#search-run');
      assert.match(await page.locator('#search-error').innerText(), pattern, `K = ${text}`);
      assert.equal(await page.evaluate(() => window.__spacetime.search), null, `K = ${text} started nothing`);
    }
    await page.fill('#search-k', '16');
    await page.click('#search-run');
    assert.equal(await page.locator('#search-error').innerText(), '');
    await page.waitForFunction(() => window.__spacetime.search?.answers.length >= 1, null, { timeout: SOLVE_TIMEOUT });
    await page.click('#search-stop');
    const stopped = await page.evaluate(() => window.__spacetime.search);
    assert.ok(stopped.cancelled && stopped.finished, JSON.stringify(stopped));
    assert.ok(stopped.answers.length < 16);
    assert.match(await page.locator('#search-progress').innerText(), /Stopped after \d+ of 16 starts/);
    await page.waitForTimeout(1500);
    assert.equal((await page.evaluate(() => window.__spacetime.search)).answers.length, stopped.answers.length, 'no start ends after Stop');
    assert.equal(await page.locator('#search-stop').isDisabled(), true);

    // A new search, then a problem edit: the search stops and its table goes.
    await page.click('#search-run');
    await page.waitForFunction(() => window.__spacetime.search?.id === 2 && window.__spacetime.search.answers.length >= 1, null, { timeout: SOLVE_TIMEOUT });
    await page.fill('#horizon', '2.1');
    await page.press('#horizon', 'Enter');
    const edited = await page.evaluate(() => window.__spacetime.search);
    assert.ok(edited.cancelled && !edited.current, JSON.stringify(edited));
    assert.equal(await page.locator('#search-table').isHidden(), true);
    assert.match(await page.locator('#search-progress').innerText(), /another problem/);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a crash in a pool worker fails that start alone: the worker is replaced and the search ends', async () => {
    const native = JSON.parse(execFileSync(cli, ['solve', '--task', 'chain5', '--solver', 'sqp', '--multistart', '4', '--json'], { encoding: 'utf8' }));
    const { page, problems } = await open('?preset=chain5&solver=sqp');
    await finished(page);
    await page.evaluate(() => window.__spacetime.searchStarts(4, 1));
    await page.waitForFunction(() => window.__spacetime.search?.answers.length >= 1, null, { timeout: SOLVE_TIMEOUT });
    const why = 'deliberate pool panic 51c2';
    const hit = await page.evaluate((m) => {
      const k = window.__spacetime.search.answers.length;
      return window.__spacetime.searchPanicForTest(k, m) ? k : null;
    }, why);
    assert.notEqual(hit, null, 'no worker was running the next start');
    await searchDone(page, 1);
    const s = await page.evaluate(() => window.__spacetime.search);
    assert.equal(s.answers.length, 4);
    assert.equal(s.poolRestarts, 1);
    assert.equal(s.poolSize, 1, 'the crashed worker was replaced, not added to');
    const failed = s.answers.filter((a) => a.status === 'error');
    assert.deepEqual(failed.map((a) => a.k), [hit]);
    assert.match(failed[0].error, /deliberate pool panic 51c2/);
    assert.ok(s.unconverged.includes(hit));
    assert.match(await page.locator('#notice').innerText(), new RegExp(`Start ${hit} of the search failed: .*${why}`));
    // The starts after the crash ran on the new worker, to the CLI's bits.
    for (const a of s.answers.filter((a) => a.k !== hit)) {
      assert.ok(Object.is(a.cost, native.starts[a.k].cost), `start ${a.k}: J ${a.cost} against ${native.starts[a.k].cost}`);
      const t = await page.evaluate((i) => window.__spacetime.searchTrajectories(i), a.k);
      assert.equal(fingerprint(t.answer), native.starts[a.k].answer_fingerprint, `start ${a.k}`);
    }
    for (const p of problems) assert.match(p, new RegExp(`^console\\.error: panicked at .*${why}`, 's'), `unexpected: ${p}`);
    await page.close();
  });
});
