// Wall time of the page's multi-start search in headless Chromium: K starts
// of a preset by a solver, on 1 worker and on 2, from the request to the last
// start's answer (the page's own timestamps, performance.now()). The pool's
// workers are started (their wasm compiled) by an untimed search first, and
// the two pool sizes alternate over ROUNDS rounds, so that both see the same
// machine.
//
//   npm run build --prefix web && node tests/page/bench_search.mjs [K] [ROUNDS] [PRESET/SOLVER,…]
//   PAUSED=1 node tests/page/bench_search.mjs …   (playback paused: the page draws nothing meanwhile)
//
// Prints one table row per preset and solver: the median wall time on 1 and
// on 2 workers, s, their ratio (the speedup), and the distinct optima found.

import { launch } from './browser.mjs';

const K = Number(process.argv[2] ?? 16);
const ROUNDS = Number(process.argv[3] ?? 3);
const CASES = (process.argv[4] ?? 'seed/sqp,seed/ddp,chain5/sqp,chain5/ddp').split(',').map((c) => c.split('/'));

const { base, context, close } = await launch();
const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
};

async function search(page, k, workers) {
  const id = await page.evaluate(([k, w]) => {
    window.__spacetime.searchStarts(k, w);
    return window.__spacetime.search.id;
  }, [k, workers]);
  await page.waitForFunction((i) => window.__spacetime.search?.id === i && window.__spacetime.search.finished, id, { timeout: 600_000 });
  return page.evaluate(() => window.__spacetime.search);
}

try {
  console.log(`K = ${K} starts, ${ROUNDS} rounds, navigator.hardwareConcurrency = ${await (async () => {
    const p = await context.newPage();
    const n = await p.evaluate(() => navigator.hardwareConcurrency);
    await p.close();
    return n;
  })()}`);
  console.log('| preset | solver | 1 worker, s | 2 workers, s | speedup | distinct optima | best J |');
  console.log('|---|---|---|---|---|---|---|');
  for (const [preset, solver] of CASES) {
    const page = await context.newPage();
    await page.goto(`${base}?preset=${preset}&solver=${solver}`);
    await page.waitForFunction(() => window.__spacetime?.ready === true && window.__spacetime.finished, null, { timeout: 120_000 });
    await search(page, 2, 2);
    // ❚❚ on the button: playing.
    if (process.env.PAUSED) await page.evaluate(() => document.getElementById('play').textContent.includes('❚') && document.getElementById('play').click());
    const wall = { 1: [], 2: [] };
    let last;
    for (let r = 0; r < ROUNDS; r++) {
      for (const w of r % 2 ? [2, 1] : [1, 2]) {
        last = await search(page, K, w);
        if (last.answers.length !== K) throw new Error(`${preset}/${solver}: ${last.answers.length} of ${K} starts ended`);
        wall[w].push(last.wallMs / 1000);
      }
    }
    const [a, b] = [median(wall[1]), median(wall[2])];
    console.log(`| ${preset} | ${solver} | ${a.toFixed(2)} | ${b.toFixed(2)} | ${(a / b).toFixed(2)}× | ${last.optima.length} | ${last.optima[0]?.cost.toFixed(2) ?? '–'} |`);
    await page.close();
  }
} finally {
  await close();
}
