// The built static page (web/dist) served by web/serve.mjs on a free port,
// and Debian's Chromium (/usr/bin/chromium, or $CHROMIUM) driven through
// playwright-core, never a downloaded browser: what the page tests
// (harness.mjs) and the page benchmarks (bench_drag.mjs, bench_search.mjs)
// open the page in.

import { spawn } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
export const root = join(here, '..', '..');
export const dist = join(root, 'web', 'dist');

/** Serves web/dist and starts Chromium; `close` stops both. */
export async function launch() {
  if (!existsSync(join(dist, 'index.html'))) throw new Error('web/dist is missing: run `npm run build --prefix web` first');
  const server = spawn(process.execPath, [join(root, 'web', 'serve.mjs')], { env: { ...process.env, PORT: '0' }, stdio: ['ignore', 'pipe', 'inherit'] });
  const base = await new Promise((resolve, reject) => {
    let out = '';
    server.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (m) resolve(m[0]);
    });
    server.on('exit', (code) => reject(new Error(`static server exited (${code})`)));
  });
  const profile = mkdtempSync(join(tmpdir(), 'spacetime-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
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
  const close = async () => {
    await context.close();
    server.kill();
    rmSync(profile, { recursive: true, force: true });
  };
  return { base, context, close };
}
