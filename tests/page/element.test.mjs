// Page tests of the <spacetime-demo> element (web/dist/spacetime-demo.js)
// on its example page (embed-example.html: DDP and SQP side by side on
// seed); the browser and the static server come from harness.mjs.

import { describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { statSync } from 'node:fs';
import { join } from 'node:path';
import { artifacts, dist, metric, open, SOLVE_TIMEOUT } from './harness.mjs';

const openExample = () => open('', { path: 'embed-example.html', ready: false });

/** Waits until element `id`'s focused run has converged; returns its result (without the trajectory's arrays). */
async function convergedResult(page, id) {
  await page.waitForFunction((i) => document.getElementById(i)?.result?.()?.done === true, id, { timeout: SOLVE_TIMEOUT });
  return page.evaluate((i) => {
    const r = document.getElementById(i).result();
    return { ...r, trajectory: r.trajectory && { ...r.trajectory, xs: r.trajectory.xs.length, us: r.trajectory.us.length } };
  }, id);
}

/** Runs `change` (a function body, `e` the element) and resolves with the next `converged` event's detail and the `iteration` events seen. */
const nextConverged = (page, id, change) =>
  page.evaluate(
    ([i, body]) =>
      new Promise((resolve, reject) => {
        const e = document.getElementById(i);
        const iterations = [];
        e.addEventListener('iteration', (ev) => iterations.push(ev.detail));
        e.addEventListener('converged', (ev) => resolve({ detail: ev.detail, iterations, composed: ev.composed, bubbles: ev.bubbles }), { once: true });
        setTimeout(() => reject(new Error(`no converged event from #${i}`)), 60_000);
        new Function('e', body)(e);
      }),
    [id, change],
  );

const pixels = (page, id) => page.evaluate((i) => document.getElementById(i).shadowRoot.getElementById('arm').toDataURL('image/png'), id);
/** The screen position of element `id`'s goal end effector (draw.ts: the arm's reach fills the canvas's shorter side, with a margin). */
const goalHandle = (page, id) =>
  page.evaluate((i) => {
    const e = document.getElementById(i);
    const p = e.problem;
    const r = e.shadowRoot.getElementById('arm').getBoundingClientRect();
    const reach = p.chain.links.reduce((a, l) => a + l.length, 0);
    const scale = Math.min(r.width, r.height) / (2 * reach * 1.12);
    let [x, y, phi] = [0, 0, 0];
    p.chain.links.forEach((l, j) => {
      phi += p.goal[j];
      x += l.length * Math.cos(phi);
      y += l.length * Math.sin(phi);
    });
    return { x: r.left + r.width / 2 + x * scale, y: r.top + r.height / 2 - y * scale };
  }, id);

const drag = async (page, at) => {
  await page.mouse.move(at.x, at.y);
  await page.mouse.down();
  for (let k = 1; k <= 6; k++) await page.mouse.move(at.x - 5 * k, at.y + 4 * k);
  await page.mouse.up();
};

const notice = (page, id) => page.evaluate((i) => {
  const n = document.getElementById(i).shadowRoot.getElementById('notice');
  return n.hidden ? '' : n.textContent;
}, id);

describe('<spacetime-demo>', () => {
  test('the example page: both elements converge, each with its own solver, and the screenshot', async () => {
    metric(`element_js_bytes=${statSync(join(dist, 'spacetime-demo.js')).size}`);
    const { page, problems } = await openExample();
    const [ddp, sqp] = [await convergedResult(page, 'ddp'), await convergedResult(page, 'sqp')];
    for (const [r, solver] of [[ddp, 'ddp'], [sqp, 'sqp']]) {
      assert.equal(r.solver, solver);
      assert.match(r.status, /^converged/, JSON.stringify(r));
      assert.ok(Number.isFinite(r.J) && r.J > 0, `J = ${r.J}`);
      assert.ok(r.trajectory.xs > 0 && r.trajectory.us > 0, 'no final trajectory');
    }
    // The same problem: the two solvers agree on its optimum.
    assert.ok(Math.abs(ddp.J - sqp.J) <= 1e-3 * ddp.J, `DDP J ${ddp.J}, SQP J ${sqp.J}`);
    const status = (i) => page.evaluate((id) => document.getElementById(id).shadowRoot.getElementById('status').textContent, i);
    assert.match(await status('ddp'), /DDP\s*converged/);
    assert.match(await status('sqp'), /SQP\s*converged/);
    const href = await page.evaluate(() => document.getElementById('sqp').shadowRoot.getElementById('open-full').href);
    assert.match(href, /\/index\.html\?preset=seed&solver=sqp/);
    assert.doesNotMatch(href, /embed/);
    // Each element sizes to its container: the two columns.
    const widths = await page.evaluate(() => ['ddp', 'sqp'].map((i) => document.getElementById(i).getBoundingClientRect().width));
    assert.ok(widths.every((w) => w > 300 && w < 700), `widths ${widths}`);
    await page.evaluate(() => ['ddp', 'sqp'].forEach((i) => document.getElementById(i).shadowRoot.getElementById('final').click()));
    await page.waitForTimeout(600);
    await page.screenshot({ path: join(artifacts, 'embed-example.png'), fullPage: true });
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('an attribute change solves again, alone, and converges to another J', async () => {
    const { page, problems } = await openExample();
    const first = await convergedResult(page, 'ddp');
    const sqpBefore = await convergedResult(page, 'sqp');
    const ev = await nextConverged(page, 'ddp', "e.setAttribute('qg', '1.2,0.6')");
    assert.equal(ev.detail.solver, 'ddp');
    assert.ok(ev.bubbles && ev.composed, 'the event neither bubbles nor is composed');
    assert.ok(Number.isFinite(ev.detail.J) && Math.abs(ev.detail.J - first.J) > 1e-6 * first.J, `J ${ev.detail.J} vs ${first.J}`);
    assert.ok(ev.iterations.length > 0 && ev.iterations.every((d) => Number.isFinite(d.J) && Number.isInteger(d.iteration) && d.status), 'no iteration events');
    assert.deepEqual((await page.evaluate(() => document.getElementById('ddp').problem.goal)).slice(0, 2), [1.2, 0.6]);
    // A preset: the problem and the solve follow.
    const swing = await nextConverged(page, 'ddp', "e.setAttribute('preset', 'swingup2'); e.removeAttribute('qg')");
    assert.ok(Math.abs(swing.detail.J - ev.detail.J) > 1e-6 * ev.detail.J);
    // The other element kept its own solve.
    const sqpAfter = await convergedResult(page, 'sqp');
    assert.equal(sqpAfter.J, sqpBefore.J);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('pause() holds the frame and play() moves it again; the problem property solves what it is given', async () => {
    const { page, problems } = await openExample();
    await convergedResult(page, 'sqp');
    await page.evaluate(() => document.getElementById('sqp').pause());
    assert.equal(await page.evaluate(() => document.getElementById('sqp').playing), false);
    await page.waitForTimeout(100);
    const a = await pixels(page, 'sqp');
    await page.waitForTimeout(300);
    assert.equal(await pixels(page, 'sqp'), a, 'paused, but the canvas kept changing');
    assert.equal(await page.evaluate(() => document.getElementById('sqp').shadowRoot.getElementById('play').textContent), '▶');
    await page.evaluate(() => document.getElementById('sqp').play());
    await page.waitForTimeout(300);
    assert.notEqual(await pixels(page, 'sqp'), a, 'playing, but the canvas stayed put');

    const first = await convergedResult(page, 'sqp');
    const ev = await nextConverged(page, 'sqp', 'const p = e.problem; p.horizon = 2.5; e.problem = p;');
    assert.equal(ev.detail.solver, 'sqp');
    assert.notEqual(ev.detail.J, first.J);
    assert.equal(await page.evaluate(() => document.getElementById('sqp').problem.horizon), 2.5);
    // A problem the validator rejects is named in the notice and changes nothing.
    await page.evaluate(() => {
      const e = document.getElementById('sqp');
      const p = e.problem;
      p.steps = 0;
      e.problem = p;
    });
    assert.match(await notice(page, 'sqp'), /problem rejected: .*steps/i);
    assert.equal(await page.evaluate(() => document.getElementById('sqp').problem.horizon), 2.5);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a malformed attribute is named in the notice; the element keeps the default and works', async () => {
    const { page, problems } = await openExample();
    const base = await convergedResult(page, 'ddp');
    const ev = await nextConverged(page, 'ddp', "e.setAttribute('n', 'three'); e.setAttribute('t', '2.5')");
    assert.match(await notice(page, 'ddp'), /attribute n: link count n: “three” is not a number/);
    assert.ok(Number.isFinite(ev.detail.J));
    const p = await page.evaluate(() => document.getElementById('ddp').problem);
    assert.equal(p.chain.links.length, 2, 'the link count left its default');
    assert.equal(p.horizon, 2.5, 'the good attribute went with the bad one');
    // Garbage in a list and an unknown controls level: both named, neither breaks it.
    await page.evaluate(() => {
      const e = document.getElementById('ddp');
      e.setAttribute('qg', '1,abc');
      e.setAttribute('controls', 'some');
    });
    await page.waitForFunction(() => /qg/.test(document.getElementById('ddp').shadowRoot.getElementById('notice').textContent), null, { timeout: 5000 });
    const text = await notice(page, 'ddp');
    assert.match(text, /attribute qg: goal angles qg \[2\]: “abc” is not a number/);
    assert.match(text, /attribute controls: must be one of none, playback, full/);
    // Cleared attributes: the notice goes, and the element solves the example's problem again.
    const back = await nextConverged(page, 'ddp', "['n', 't', 'qg'].forEach((a) => e.removeAttribute(a)); e.setAttribute('controls', 'playback')");
    assert.equal(await notice(page, 'ddp'), '');
    assert.ok(Math.abs(back.detail.J - base.J) <= 1e-9 * base.J, `J ${back.detail.J} vs ${base.J}`);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('the controls levels: none is a figure, full adds the choices; a choice solves again', async () => {
    const { page, problems } = await openExample();
    await page.evaluate(() => {
      for (const [id, controls] of [['none', 'none'], ['full', 'full']]) {
        const e = document.createElement('spacetime-demo');
        e.id = id;
        e.setAttribute('controls', controls);
        e.setAttribute('preset', 'seed');
        document.body.append(e);
      }
    });
    await convergedResult(page, 'none');
    await convergedResult(page, 'full');
    const shown = (id, part) => page.locator(`#${id}`).locator(part).isVisible();
    assert.equal(await shown('none', '#play'), false);
    assert.equal(await shown('none', '#solver'), false);
    assert.ok(await shown('none', '#status'));
    assert.ok(await shown('none', '#open-full'));
    assert.ok(await shown('ddp', '#play'));
    assert.equal(await shown('ddp', '#solver'), false);
    assert.equal(await shown('ddp', '#tour'), false);
    for (const part of ['#play', '#scrub', '#solver', '#preset', '#tour', '#cancel-solve']) assert.ok(await shown('full', part), `${part} hidden in full`);
    // The goal handle drags in playback (and full); a figure ignores the pointer.
    const goal0 = (await page.evaluate(() => document.getElementById('ddp').problem.goal)).slice(0, 2);
    const dragged = page.evaluate(
      () => new Promise((resolve) => document.getElementById('ddp').addEventListener('converged', (ev) => resolve(ev.detail), { once: true })),
    );
    await drag(page, await goalHandle(page, 'ddp'));
    assert.equal((await dragged).solver, 'ddp');
    const goal1 = (await page.evaluate(() => document.getElementById('ddp').problem.goal)).slice(0, 2);
    assert.notDeepEqual(goal1, goal0, 'the drag did not move the goal');
    assert.doesNotMatch(page.url(), /qg=/, 'the element wrote the host page\'s address');
    const figure = await page.evaluate(() => document.getElementById('none').problem.goal);
    await page.locator('#none').scrollIntoViewIfNeeded();
    await drag(page, await goalHandle(page, 'none'));
    await page.waitForTimeout(300);
    assert.deepEqual(await page.evaluate(() => document.getElementById('none').problem.goal), figure, 'a figure took a drag');
    const solverChange = page.evaluate(
      () =>
        new Promise((resolve) => {
          const e = document.getElementById('full');
          e.addEventListener('converged', (ev) => resolve(ev.detail), { once: true });
        }),
    );
    await page.locator('#full').locator('#solver').selectOption('ilqr');
    const d = await solverChange;
    assert.equal(d.solver, 'ilqr');
    assert.match(await page.evaluate(() => document.getElementById('full').shadowRoot.getElementById('status').textContent), /iLQR\s*converged/);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a removed element stops its worker; put back, it solves again and converges', async () => {
    const { page, problems } = await openExample();
    await convergedResult(page, 'ddp');
    await convergedResult(page, 'sqp');
    // Each element's solver worker, and the iframe's page's (the engine never starts here).
    const workers = page.workers().length;
    assert.ok(workers >= 2, page.workers().map((w) => w.url()).join());
    // A long solve, removed while it runs.
    await page.evaluate(() => {
      const e = document.getElementById('sqp');
      e.setAttribute('n', '8');
      e.setAttribute('steps', '2000');
    });
    // Removed mid-run, after its first iteration has arrived.
    await page.waitForFunction(() => {
      const e = document.getElementById('sqp');
      return e.status === 'running' && e.result() !== null && e.result().iterations >= 1;
    }, null, { timeout: 30_000 });
    await page.evaluate(() => {
      const e = document.getElementById('sqp');
      window.__parked = e;
      e.remove();
    });
    // The worker's close reaches Playwright asynchronously: seconds later on a loaded machine.
    const deadline = Date.now() + 10_000;
    while (page.workers().length !== workers - 1 && Date.now() < deadline) await page.waitForTimeout(50);
    assert.equal(page.workers().length, workers - 1, 'the removed element\'s worker is still running');
    assert.equal(await page.evaluate(() => window.__parked.status), 'cancelled');
    // Back in the document with a quick problem: it solves and converges.
    const back = page.evaluate(
      () =>
        new Promise((resolve) => {
          const e = window.__parked;
          e.addEventListener('converged', (ev) => resolve(ev.detail), { once: true });
          e.setAttribute('n', '2');
          e.removeAttribute('steps');
          document.body.append(e);
        }),
    );
    const d = await back;
    assert.equal(d.solver, 'sqp');
    assert.ok(Number.isFinite(d.J));
    assert.equal(page.workers().length, workers);
    assert.deepEqual(problems, []);
    await page.close();
  });
});
