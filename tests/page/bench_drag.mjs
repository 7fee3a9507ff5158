// Drag latency in the page: the time from a pointer move on a goal handle to
// the converged answer for the goal it sets, in headless Chromium. A
// scripted drag of MOVES moves turns the first link's goal by STEP° each
// (the joint handle at the first link's end, circled about the base); each
// move waits for its answer, so that every move has one. The page solves
// with DDP (its default solver) and, for comparison, the SQP; each from the
// last answer (the page's default) and from the PD guess.
//
//   npm run build --prefix web && node tests/page/bench_drag.mjs [MOVES] [STEP] [PRESET,…]
//
// Prints one table row per preset × solver × start: median and 95th
// percentile of the latency, ms, the median of the solve's own time in the
// worker (`solve_ms`), the median time from the move until the page sent
// the solve (validation, the URL, the frame a drag waits for), and the
// median iterations per move.

import { launch } from './browser.mjs';

const MOVES = Number(process.argv[2] ?? 30);
const STEP = (Number(process.argv[3] ?? 2) * Math.PI) / 180;
const PRESETS = process.argv[4] ? process.argv[4].split(',') : ['seed', 'swingup2', 'chain5'];
const SOLVERS = ['ddp', 'sqp'];
const STARTS = ['answer', 'pd'];

const { base, context, close } = await launch();

const quantile = (xs, q) => {
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.max(0, Math.ceil(q * s.length) - 1))];
};

async function drag(preset, solver, start) {
  const page = await context.newPage();
  await page.goto(`${base}?preset=${preset}&solver=${solver}`);
  await page.waitForFunction(() => window.__spacetime?.ready === true && window.__spacetime.finished, null, { timeout: 120_000 });
  await page.selectOption('#drag-start', start);
  // The page-side time of each pointer move, taken in the capture phase at
  // the window, before the page's own handler on the canvas runs.
  await page.evaluate(() => {
    window.__moves = [];
    window.addEventListener('pointermove', () => window.__moves.push(performance.now()), { capture: true });
  });
  const h = await page.evaluate(() => window.__spacetime.handle(0));
  const o = await page.evaluate(() => window.__spacetime.client(0, 0));
  const r = Math.hypot(h.x - o.x, h.y - o.y);
  let phi = Math.atan2(h.y - o.y, h.x - o.x);
  await page.mouse.move(h.x, h.y);
  await page.mouse.down();
  const latency = [];
  const iterations = [];
  const solveMs = [];
  const toSend = [];
  let failed = 0;
  for (let i = 0; i < MOVES; i++) {
    const before = await page.evaluate(() => window.__spacetime.solveId);
    // Screen y points down: a counter-clockwise turn in the world is −φ here.
    phi -= STEP;
    await page.mouse.move(o.x + r * Math.cos(phi), o.y + r * Math.sin(phi));
    await page.waitForFunction((id) => window.__spacetime.solveId > id && window.__spacetime.finished, before, { timeout: 120_000 });
    const m = await page.evaluate(() => ({ at: window.__moves[window.__moves.length - 1], sent: window.__spacetime.startedAt, done: window.__spacetime.convergedAt, r: window.__spacetime.results }));
    const run = m.r[solver];
    if (m.done === null || !(run.status === 'converged' || run.status === 'converged-at-floor')) failed++;
    else {
      latency.push(m.done - m.at);
      toSend.push(m.sent - m.at);
    }
    iterations.push(run.iterations);
    solveMs.push(run.solve_ms);
  }
  await page.mouse.up();
  await page.close();
  return { latency, iterations, solveMs, toSend, failed };
}

console.log(`Drag latency, ${MOVES} moves of ${(STEP * 180) / Math.PI}° of the first link's goal, headless Chromium (ms from the pointer move to the converged answer)\n`);
console.log('| preset | solver | start | median ms | p95 ms | median solve_ms | median move → sent ms | median iterations | not converged |');
console.log('|---|---|---|---|---|---|---|---|---|');
try {
  for (const preset of PRESETS) {
    for (const solver of SOLVERS) {
      for (const start of STARTS) {
        const { latency, iterations, solveMs, toSend, failed } = await drag(preset, solver, start);
        const f = (v) => (v === undefined ? '–' : v.toFixed(1));
        console.log(`| ${preset} | ${solver} | ${start === 'answer' ? 'last answer' : 'PD guess'} | ${f(quantile(latency, 0.5))} | ${f(quantile(latency, 0.95))} | ${f(quantile(solveMs, 0.5))} | ${f(quantile(toSend, 0.5))} | ${quantile(iterations, 0.5)} | ${failed} |`);
      }
    }
  }
} finally {
  await close();
}
