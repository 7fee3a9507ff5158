// Page tests of editing a character: the contact-schedule strip (drag a
// phase boundary, toggle a contact), the friction control, the landing
// handle on the ground line, and hostile schedule, friction and landing
// parameters in the URL. Every accepted edit solves and goes into the URL,
// which reproduces J to 1e-9; a refused one shows its message next to its
// control and the last valid problem stays.

import { describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { artifacts, browser, finished, lastSolve, metric, open, setScrub } from './harness.mjs';

const problemOf = (h) => JSON.parse(h.problem);
const err = (page, field) => page.locator(`[data-error-for="${field}"]`).first().innerText();

/** Opens the page's own URL afresh: the same problem, status and J (to 1e-9). */
async function reproduces(page, a, what) {
  const b = await open(page.url().slice(browser.base.length));
  const hb = await finished(b.page);
  assert.equal(hb.problem, a.problem, `${what}: the URL did not reproduce the problem`);
  assert.equal(hb.status, a.status, what);
  assert.ok(Math.abs(hb.cost - a.cost) <= 1e-9, `${what}: J ${a.cost} vs ${hb.cost}`);
  assert.deepEqual(b.problems, []);
  await b.page.close();
}

describe('editing a character', () => {
  test('dragging a phase boundary moves steps between two phases (N stays), solves, and the URL reproduces it', async () => {
    const { page, problems } = await open('?preset=luxo_hurdle&solver=sqp');
    const h = await finished(page);
    assert.equal(h.status, 'converged', JSON.stringify(h.results));
    const p0 = problemOf(h);
    // One column per phase and one cell per contact and phase, filled where held.
    const cells = await page.locator('#timeline .timeline-cell').evaluateAll((cs) => cs.map((c) => [c.dataset.phase, c.dataset.contact, c.classList.contains('on')]));
    const want = p0.phases.flatMap((ph, k) => p0.tree.contacts.map((c) => [String(k), c.name, ph.contacts.includes(c.name)]));
    assert.deepEqual(cells, want);

    // Two steps from flight to stance: the boundary moves right by two steps' width.
    const track = await page.locator('#timeline .timeline-track').boundingBox();
    const handle = await page.locator('#timeline [data-boundary="0"]').boundingBox();
    const perStep = track.width / p0.steps;
    const x = handle.x + handle.width / 2;
    const y = handle.y + handle.height / 2;
    await page.mouse.move(x, y);
    await page.mouse.down();
    await page.mouse.move(x + perStep, y, { steps: 3 });
    await page.mouse.move(x + 2 * perStep, y, { steps: 3 });
    await page.mouse.up();
    const a = await finished(page, h.solveId + 1);
    const p1 = problemOf(a);
    assert.deepEqual(p1.phases.map((ph) => ph.steps), [p0.phases[0].steps + 2, p0.phases[1].steps - 2, p0.phases[2].steps]);
    assert.equal(p1.steps, p0.steps);
    assert.equal(p1.horizon, p0.horizon);
    assert.equal(a.status, 'converged', JSON.stringify(a.results));
    assert.ok(Math.abs(a.cost - h.cost) > 1e-6, `the new schedule kept J ${h.cost}`);
    assert.match(decodeURIComponent(page.url()), /ph=stance:42:heel,toe;flight:38:;landing:40:heel,toe/);
    await page.locator('#timeline').screenshot({ path: join(artifacts, 'character-timeline.png') });
    await reproduces(page, a, 'boundary drag');

    // A boundary cannot empty a phase: dragged past its neighbour it stops at one step.
    const far = await page.locator('#timeline [data-boundary="1"]').boundingBox();
    await page.mouse.move(far.x + far.width / 2, far.y + far.height / 2);
    await page.mouse.down();
    await page.mouse.move(far.x - 10 * track.width, far.y + far.height / 2, { steps: 4 });
    await page.mouse.up();
    await lastSolve(page, a.solveId + 1);
    const clamped = JSON.parse(await page.evaluate(() => window.__spacetime.problem));
    assert.deepEqual(clamped.phases.map((ph) => ph.steps), [42, 1, 77]);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a contact toggles by a click on its cell; a schedule the start cannot have is refused next to the strip', async () => {
    const { page, problems } = await open('?preset=luxo_hurdle&solver=sqp');
    const h = await finished(page);
    // Heel off in the first phase: a valid schedule, solved, in the URL.
    await page.click('#timeline .timeline-cell[data-phase="0"][data-contact="heel"]');
    const id = await lastSolve(page, h.solveId + 1);
    const a = await finished(page, id);
    assert.deepEqual(problemOf(a).phases[0].contacts, ['toe']);
    assert.match(decodeURIComponent(page.url()), /ph=stance:40:toe;/);
    // Toe off too: the lamp stands on the ground but the first phase would hold nothing.
    await page.click('#timeline .timeline-cell[data-phase="0"][data-contact="toe"]');
    assert.match(await err(page, 'phases'), /first phase holds no point/);
    assert.match(await page.locator('.timeline-error').innerText(), /first phase holds no point/);
    assert.deepEqual(problemOf(await finished(page, id)).phases[0].contacts, ['toe'], 'the refused schedule replaced the problem');
    assert.equal(await page.locator('#timeline .timeline-cell[data-phase="0"][data-contact="toe"]').getAttribute('aria-pressed'), 'true');
    // Heel back on: the preset's problem and its J again.
    await page.click('#timeline .timeline-cell[data-phase="0"][data-contact="heel"]');
    const c = await finished(page, await lastSolve(page, id + 1));
    assert.equal(c.problem, h.problem);
    assert.ok(Math.abs(c.cost - h.cost) <= 1e-9, `J ${h.cost} vs ${c.cost}`);
    assert.equal(await err(page, 'phases'), '');
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('the friction control re-solves with the new μ, the forces keep to its cone, and the URL carries it', async () => {
    const { page, problems } = await open('?preset=luxo_hurdle&solver=sqp');
    const h = await finished(page);
    assert.equal(await page.inputValue('#friction'), '1');
    await page.fill('#friction', '0.3');
    await page.press('#friction', 'Enter');
    const a = await finished(page, h.solveId + 1);
    assert.equal(problemOf(a).friction, 0.3);
    assert.equal(a.status, 'converged', JSON.stringify(a.results));
    // A lower μ costs more effort: the take-off must push more steeply.
    assert.ok(a.cost > h.cost, `J ${a.cost} at μ = 0.3, ${h.cost} at μ = 1`);
    assert.match(page.url(), /[?&]mu=0\.3(&|$)/);
    await page.click('#final');
    const drawn = await page.evaluate(() => window.__spacetime.forces);
    for (const d of drawn) assert.ok(Math.abs(d.force[0]) <= 0.3 * d.force[1] + 1e-8, `force ${d.force} outside μ = 0.3`);
    await reproduces(page, a, 'friction');
    // Out of range: a message at the control, μ kept.
    await page.fill('#friction', '-1');
    await page.press('#friction', 'Enter');
    assert.match(await err(page, 'friction'), /friction μ/);
    assert.equal(await page.getAttribute('#friction', 'aria-invalid'), 'true');
    assert.equal(problemOf(await finished(page, a.solveId)).friction, 0.3);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('the landing handle on the ground moves the root’s terminal x and solves; the URL reproduces it', async () => {
    const { page, problems } = await open('?preset=luxo_hurdle&solver=sqp');
    const h = await finished(page);
    const at = await page.evaluate(() => window.__spacetime.handle('landing'));
    assert.ok(at, 'no landing handle');
    const before = problemOf(h).goal[0];
    // Pixels per metre from the hurdle's handles (its corner half a height above its centre).
    const box = problemOf(h).obstacles[0];
    const centre = await page.evaluate(() => window.__spacetime.handle({ kind: 'obstacle', index: 0 }));
    const corner = await page.evaluate(() => window.__spacetime.handle({ kind: 'obstacle-size', index: 0 }));
    const ppm = (centre.y - corner.y) / box.size[1];
    assert.ok(Math.abs(centre.x + (before - box.centre[0]) * ppm - at.x) <= 1, 'the handle is not at the landing x');
    // 5 cm further, from the keyframe guess, so that the URL's fresh solve is the same solve.
    await page.selectOption('#drag-start', 'pd');
    const to = await page.evaluate((x) => window.__spacetime.clientOf(x, 0), before + 0.05);
    await page.mouse.move(at.x, at.y);
    await page.mouse.down();
    await page.mouse.move((at.x + to.x) / 2, at.y);
    await page.mouse.move(to.x, at.y);
    await page.mouse.up();
    const a = await finished(page, await lastSolve(page, h.solveId + 1));
    const land = problemOf(a).goal[0];
    assert.ok(Math.abs(land - (before + 0.05)) <= 0.002, `landing x ${land} after a 5 cm drag from ${before}`);
    assert.equal(a.status, 'converged', JSON.stringify(a.results));
    assert.deepEqual(a.warm, []);
    assert.equal(await page.inputValue('#landing'), String(land));
    assert.match(page.url(), new RegExp(`[?&]land=${String(land).replace('.', '\\.')}(&|$)`));
    await reproduces(page, a, 'landing drag');
    // Typed: the same field, a message for a bad value.
    await page.fill('#landing', 'far');
    await page.press('#landing', 'Enter');
    assert.match(await err(page, 'landing'), /landing x: “far” is not a number/);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('dragging the hurdle’s corner lowers it and the warm solve converges; the URL reproduces J; a hurdle dragged onto the lamp is refused', async () => {
    const { page, problems } = await open('?preset=luxo_hurdle&solver=sqp');
    const h = await finished(page);
    const box = problemOf(h).obstacles[0];
    const centre = await page.evaluate(() => window.__spacetime.handle({ kind: 'obstacle', index: 0 }));
    const corner = await page.evaluate(() => window.__spacetime.handle({ kind: 'obstacle-size', index: 0 }));
    // Pixels per metre from the handles: the corner sits half a height above the centre.
    const ppm = (centre.y - corner.y) / box.size[1];
    assert.ok(ppm > 50, `${ppm} px/m`);
    // Half a centimetre lower (its top at 9.5 cm), in one move.
    await page.mouse.move(corner.x, corner.y);
    await page.mouse.down();
    await page.mouse.move(corner.x, corner.y + 0.005 * ppm);
    await page.mouse.up();
    const a = await finished(page, await lastSolve(page, h.solveId + 1));
    const lowered = problemOf(a).obstacles[0];
    assert.deepEqual(lowered.centre, box.centre);
    assert.equal(lowered.size[0], box.size[0]);
    assert.ok(Math.abs(lowered.size[1] - 0.045) <= 0.0015, `half height ${lowered.size[1]}`);
    assert.equal(a.status, 'converged', JSON.stringify(a.results));
    assert.deepEqual(a.warm, ['sqp'], 'a drag solves from the last answer');
    assert.match(page.url(), new RegExp(`obs=b,0\\.3,0\\.05,0\\.02,${String(lowered.size[1]).replace('.', '\\.')}`));
    assert.match(await page.locator('#obstacle-list').innerText(), /box at \(0\.300, 0\.050\) m, 0\.040 × 0\.0\d\d m/);
    await page.locator('#arm').screenshot({ path: join(artifacts, 'character-hurdle-lowered.png') });
    await reproduces(page, a, 'hurdle drag');

    // Onto the lamp's start, in one move: refused with the crate's reason, the hurdle stays.
    const c = await page.evaluate(() => window.__spacetime.handle({ kind: 'obstacle', index: 0 }));
    const lamp = await page.evaluate(() => window.__spacetime.clientOf(0, 0.1));
    await page.mouse.move(c.x, c.y);
    await page.mouse.down();
    await page.mouse.move(lamp.x, lamp.y);
    await page.mouse.up();
    await page.waitForFunction(() => document.getElementById('notice').textContent.includes('blocks the start'), null, { timeout: 5000 });
    const kept = JSON.parse(await page.evaluate(() => window.__spacetime.problem)).obstacles[0];
    assert.deepEqual(kept, lowered, 'the blocked hurdle replaced the problem');
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('an arm’s obstacles are added, listed and removed from the form; removing them solves the problem without them again', async () => {
    const { page, problems } = await open('?preset=seed&solver=sqp');
    const h = await finished(page);
    await page.click('#obstacle-add-disc');
    const a = await finished(page, await lastSolve(page, h.solveId + 1));
    const disc = problemOf(a).obstacles;
    assert.equal(disc.length, 1);
    assert.equal(disc[0].kind, 'circle');
    assert.match(await page.locator('#obstacle-list').innerText(), /1\. disc at/);
    assert.match(page.url(), /[?&]obs=c,/);
    // Its handles are on the canvas; dragging the rim grows it.
    const centre = await page.evaluate(() => window.__spacetime.handle({ kind: 'obstacle', index: 0 }));
    const rim = await page.evaluate(() => window.__spacetime.handle({ kind: 'obstacle-size', index: 0 }));
    assert.ok(rim.x > centre.x + 5, 'the rim handle is right of the centre');
    await page.mouse.move(rim.x, rim.y);
    await page.mouse.down();
    await page.mouse.move(rim.x + 6, rim.y);
    await page.mouse.up();
    const b = await finished(page, await lastSolve(page, a.solveId + 1));
    assert.ok(problemOf(b).obstacles[0].size[0] > disc[0].size[0], `radius ${problemOf(b).obstacles[0].size[0]} after growing ${disc[0].size[0]}`);
    await page.click('button[aria-label="remove obstacle 1"]');
    const c = await finished(page, await lastSolve(page, b.solveId + 1));
    assert.deepEqual(problemOf(c).obstacles, []);
    assert.equal(c.problem, h.problem);
    assert.ok(Math.abs(c.cost - h.cost) <= 1e-9, `J ${h.cost} vs ${c.cost}`);
    assert.doesNotMatch(page.url(), /[?&]obs=/);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('a flight shows the centre of mass at each step and its ballistic arc from the take-off', async () => {
    const { page, problems } = await open('?preset=luxo_hurdle&solver=sqp');
    const h = await finished(page);
    await page.click('#final');
    const p = problemOf(h);
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#export-json')]);
    const file = JSON.parse(readFileSync(await dl.path(), 'utf8'));
    const flights = await page.evaluate(() => JSON.parse(JSON.stringify(window.__spacetime.flights)));
    // One flight, the schedule's, from its first step to the next phase's first.
    const start = p.phases[0].steps;
    assert.deepEqual(flights.map((f) => [f.from, f.to]), [[start, start + p.phases[1].steps]]);
    const [f] = flights;
    // The drawn centre of mass is the file's bodies' mass-weighted centre at each step.
    const mass = file.bodies.reduce((a, b) => a + b.mass, 0);
    f.com.forEach(([x, y], k) => {
      const coms = file.body_com[f.from + k];
      const cx = coms.reduce((a, c, i) => a + file.bodies[i].mass * c[0], 0) / mass;
      const cy = coms.reduce((a, c, i) => a + file.bodies[i].mass * c[1], 0) / mass;
      assert.ok(Math.hypot(x - cx, y - cy) <= 1e-12, `step ${f.from + k}: drawn (${x}, ${y}), file (${cx}, ${cy})`);
    });
    // The arc passes through the first two steps' centres and falls at g: second differences −g dt², none in x.
    assert.deepEqual(f.arc[0], f.com[0]);
    assert.ok(Math.hypot(f.arc[1][0] - f.com[1][0], f.arc[1][1] - f.com[1][1]) <= 1e-12, 'the arc misses the second step');
    for (let k = 1; k + 1 < f.arc.length; k++) {
      const ax = f.arc[k + 1][0] - 2 * f.arc[k][0] + f.arc[k - 1][0];
      const ay = f.arc[k + 1][1] - 2 * f.arc[k][1] + f.arc[k - 1][1];
      assert.ok(Math.abs(ax) <= 1e-12 && Math.abs(ay + file.gravity * file.dt ** 2) <= 1e-12, `arc step ${k}: ${ax}, ${ay}`);
    }
    // How far the discrete motion strays from it (reported, not bounded: the drift is the scheme's).
    const off = Math.max(...f.com.map((c, k) => Math.hypot(c[0] - f.arc[k][0], c[1] - f.arc[k][1])));
    assert.ok(Number.isFinite(off) && off > 0, `offset ${off}`);
    metric(`luxo_hurdle_flight_com_off_arc_max_m=${off.toFixed(4)}`);
    await page.locator('#arm').screenshot({ path: join(artifacts, 'character-flight-arc.png') });
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('hostile schedule, friction and landing parameters in the URL are refused by name and the page still solves', async () => {
    const cases = [
      ['ph=stance:40:heel,toe;flight:x:;landing:40:heel,toe', 'phases', /phase 2 steps/],
      ['ph=stance:40:heel,toe;flight:40:', 'phases', /add up to 80 steps, not N = 120/],
      ['ph=stance:40:heel,nose;flight:40:;landing:40:heel,toe', 'phases', /no contact “nose”/],
      ['ph=stance:40:heel;stance:40:;landing:40:heel,toe', 'phases', /name “stance” is taken/],
      ['ph=a:b', 'phases', /needs 3 parts/],
      ['ph=stance:0:heel,toe;flight:80:;landing:40:heel,toe', 'phases', /phase 1 steps/],
      ['mu=-1', 'friction', /friction μ/],
      ['mu=NaN', 'friction', /friction μ/],
      ['mu=1e400', 'friction', /friction μ/],
      ['land=abc', 'landing', /landing x/],
      ['land=1e9', 'landing', /landing x/],
    ];
    for (const [q, field, message] of cases) {
      const { page, problems } = await open(`?preset=luxo_hurdle&solver=sqp&${q}`);
      const hb = await finished(page);
      assert.match(await err(page, field), message, q);
      assert.equal(hb.status, 'converged', `${q}: ${JSON.stringify(hb.results)}`);
      assert.deepEqual(problems, [], q);
      await page.close();
    }
    // A character's parameters on an arm are refused by name.
    const { page, problems } = await open('?preset=seed&solver=sqp&mu=0.5&ph=a:1:&land=1');
    await finished(page);
    assert.match(await err(page, 'friction'), /mu: a character's, not for the arm seed/);
    assert.match(await err(page, 'phases'), /ph: a character's/);
    assert.match(await err(page, 'landing'), /land: a character's/);
    assert.deepEqual(problems, []);
    await page.close();
  });

  test('play in the engine: a character in Rapier, its landing error and its clearance of the hurdle shown', async () => {
    for (const preset of ['biped_step', 'luxo_hurdle']) {
      const { page, problems } = await open(`?preset=${preset}&solver=sqp`);
      const h = await finished(page);
      assert.equal(h.status, 'converged', JSON.stringify(h.results));
      assert.equal(await page.locator('#engine-play').isDisabled(), false);
      await page.click('#engine-play');
      await page.waitForFunction(() => ['done', 'error'].includes(window.__spacetime.engine.status), null, { timeout: 60_000 });
      const e = await page.evaluate(() => window.__spacetime.engine);
      assert.equal(e.status, 'done', e.message);
      assert.equal(e.gains, 'lqr');
      metric(`engine_play_${preset}_sqp_lqr open_loop_landing_m=${e.openLoopLanding.toFixed(4)} feedback_landing_m=${e.feedbackLanding.toFixed(4)} feedback_clearance_m=${e.feedbackClearance}`);
      const text = await page.locator('#engine-result').innerText();
      assert.match(text, /open loop: terminal error .*, lands [+−]\d+\.\d{3} m from the mark/);
      if (preset === 'biped_step') {
        // The step the plan resolves: the LQR puts the engine's biped on its mark.
        assert.ok(Math.abs(e.feedbackLanding) < 0.01 && Math.abs(e.openLoopLanding) > 0.1, JSON.stringify(e));
        assert.equal(e.feedbackClearance, null);
      } else {
        assert.match(text, /(clears the obstacles by|enters an obstacle by) \d+\.\d cm/);
        assert.equal(typeof e.feedbackClearance, 'number');
      }
      // Both engine bodies are drawn over the plan, as characters.
      await page.waitForTimeout(800);
      const figures = await page.evaluate(() => window.__spacetime.figures);
      assert.equal(figures.length, 3);
      assert.ok(figures.every((f) => f.contacts.length > 0 && f.base === null));
      await page.screenshot({ path: join(artifacts, `engine-play-${preset}.png`), fullPage: true });
      assert.deepEqual(problems, []);
      await page.close();
    }
  });

  test('the camera follows the root of a long jump, a toggle fixes it, and the URL keeps the choice', async () => {
    // 2 m: the motion is five times the lamp's size, and the solve need not end for the view to show it.
    const { page, problems } = await open('?preset=luxo_hop&solver=sqp&land=2');
    await page.waitForFunction(() => window.__spacetime.figures.length > 0, null, { timeout: 30_000 });
    const size = await page.locator('#arm').boundingBox();
    const inView = (p) => p.x >= size.x && p.x <= size.x + size.width && p.y >= size.y && p.y <= size.y + size.height;
    const rootAt = async (frac, on = page) => {
      await setScrub(on, 1000 * frac);
      await on.waitForTimeout(150);
      return on.evaluate(() => {
        const f = window.__spacetime.figures[0];
        const height = Math.max(...f.segments.flat().map((p) => p[1])) - Math.min(...f.segments.flat().map((p) => p[1]));
        const top = window.__spacetime.clientOf(0, height);
        const bottom = window.__spacetime.clientOf(0, 0);
        return { ...window.__spacetime.clientOf(f.tip[0], f.tip[1]), px: bottom.y - top.y };
      });
    };
    assert.ok(await page.locator('#camera-follow').isChecked());
    const [a, b] = [await rootAt(0), await rootAt(1)];
    assert.ok(inView(a) && inView(b), `the root left the view: ${JSON.stringify([a, b, size])}`);
    // Fixed: the whole jump shows, the lamp drawn smaller.
    await page.uncheck('#camera-follow');
    assert.match(page.url(), /cam=fixed/);
    const [c, d] = [await rootAt(0), await rootAt(1)];
    assert.ok(inView(c) && inView(d));
    assert.ok(c.px < 0.6 * a.px, `fixed ${c.px} px vs followed ${a.px} px`);
    const again = await open(page.url().slice(browser.base.length));
    assert.equal(await again.page.locator('#camera-follow').isChecked(), false);
    await again.page.close();
    // Hostile values are named and leave the default.
    const bad = await open('?preset=luxo_hop&cam=sideways');
    assert.ok(await bad.page.locator('#camera-follow').isChecked());
    assert.match(await bad.page.locator('#notice').innerText(), /cam.*follow or fixed/);
    // A preset's hop shows whole either way: the camera follows only a motion five poses across.
    await bad.page.waitForFunction(() => window.__spacetime.figures.length > 0, null, { timeout: 30_000 });
    const followed = await rootAt(0.5, bad.page);
    await bad.page.uncheck('#camera-follow');
    const fixed = await rootAt(0.5, bad.page);
    assert.ok(Math.abs(followed.px - fixed.px) < 0.5 && Math.abs(followed.x - fixed.x) < 0.5, JSON.stringify([followed, fixed]));
    await bad.page.close();
    assert.deepEqual(problems, []);
    await page.close();
  });
});

