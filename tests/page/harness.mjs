// What every page test file shares: the built static page (web/dist, built
// beforehand by `npm run build --prefix web`) served by web/serve.mjs on a
// free port, Debian's Chromium (/usr/bin/chromium, or $CHROMIUM) driven
// through playwright-core (never a downloaded browser), and the waits on
// the page's test hooks. Screenshots and metrics go to tests/artifacts/.

import { after, before } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { appendFileSync, existsSync, mkdirSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
export const root = join(here, '..', '..');
export const dist = join(root, 'web', 'dist');
export const artifacts = join(root, 'tests', 'artifacts');
export const SOLVE_TIMEOUT = 90_000;

/** The served page's address, and the browser, once `before` has run. */
export const browser = { base: '', context: null };
let server;
let profile;

/** Prints a measured figure and appends it to tests/artifacts/metrics.txt. */
export function metric(line) {
  console.log(`PAGE-METRIC ${line}`);
  appendFileSync(join(artifacts, 'metrics.txt'), `${line}\n`);
}

before(async () => {
  assert.ok(existsSync(join(dist, 'index.html')), 'web/dist is missing: run `npm run build --prefix web` first');
  mkdirSync(artifacts, { recursive: true });
  server = spawn(process.execPath, [join(root, 'web', 'serve.mjs')], { env: { ...process.env, PORT: '0' }, stdio: ['ignore', 'pipe', 'inherit'] });
  browser.base = await new Promise((resolve, reject) => {
    let out = '';
    server.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (m) resolve(m[0]);
    });
    server.on('exit', (code) => reject(new Error(`static server exited (${code})`)));
  });
  profile = mkdtempSync(join(tmpdir(), 'spacetime-chromium-'));
  browser.context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: [
      '--headless=new', '--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run',
    ],
    viewport: { width: 1400, height: 1000 },
    deviceScaleFactor: 1,
    acceptDownloads: true,
  });
});

after(async () => {
  await browser.context?.close();
  server?.kill();
  if (profile) rmSync(profile, { recursive: true, force: true });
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

/** The id of the newest solve once input has settled (at least `min`). */
export async function lastSolve(page, min) {
  await page.waitForFunction((m) => window.__spacetime.solveId >= m, min, { timeout: 10_000 });
  await page.waitForTimeout(150);
  return page.evaluate(() => window.__spacetime.solveId);
}
