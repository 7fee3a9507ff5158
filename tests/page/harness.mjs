// What every page test file shares: the page and the browser (browser.mjs),
// opened before the file's tests and closed after them, and the waits on the
// page's test hooks. Screenshots and metrics go to tests/artifacts/.

import { after, before } from 'node:test';
import { appendFileSync, mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { dist, launch, root } from './browser.mjs';

export { dist, root };
export const artifacts = join(root, 'tests', 'artifacts');
export const SOLVE_TIMEOUT = 90_000;

/** The served page's address, and the browser, once `before` has run. */
export const browser = { base: '', context: null };
let close = null;

/** Prints a measured figure and appends it to tests/artifacts/metrics.txt. */
export function metric(line) {
  console.log(`PAGE-METRIC ${line}`);
  appendFileSync(join(artifacts, 'metrics.txt'), `${line}\n`);
}

before(async () => {
  mkdirSync(artifacts, { recursive: true });
  ({ base: browser.base, context: browser.context, close } = await launch());
});

after(async () => {
  await close?.();
});

/** Opens `path` (default: the page) at `query`, collecting console and page errors; `ready` waits for the page's hooks. */
export async function open(query = '', opts = {}) {
  const page = await browser.context.newPage();
  if (opts.viewport) await page.setViewportSize(opts.viewport);
  const problems = [];
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console.error: ${m.text()}`);
  });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  await page.goto(browser.base + (opts.path ?? '') + query);
  if (opts.ready !== false) await page.waitForFunction(() => window.__spacetime?.ready === true, null, { timeout: 30_000 });
  return { page, problems };
}

/** Waits until the solve with id ≥ `minId` has finished; returns the hooks. */
export async function finished(page, minId = 1) {
  await page.waitForFunction((id) => window.__spacetime.solveId >= id && window.__spacetime.finished, minId, { timeout: SOLVE_TIMEOUT });
  return page.evaluate(() => JSON.parse(JSON.stringify(window.__spacetime)));
}

/** Moves the time scrubber to `value` (0 … 1000) as a user's drag would. */
export const setScrub = (page, value) =>
  page.evaluate((v) => {
    const s = document.getElementById('scrub');
    s.value = String(v);
    s.dispatchEvent(new Event('input', { bubbles: true }));
  }, value);

/** The id of the newest solve once input has settled (at least `min`). */
export async function lastSolve(page, min) {
  await page.waitForFunction((m) => window.__spacetime.solveId >= m, min, { timeout: 10_000 });
  await page.waitForTimeout(150);
  return page.evaluate(() => window.__spacetime.solveId);
}
