// Times full solves through the wasm Session API. Shared by Node and Chromium.
// A case is {task, solver, integrator?, steps?}.
//
// V8 runs wasm from its baseline compiler (Liftoff) first and recompiles hot
// functions with TurboFan in the background, so timings from a cold module
// measure the tier-up: seed/euler/ddp, the first case, took 28.9 ms median
// of 5 in Chromium, against 4.6 ms for the next seed case once warm.
// `warmUp` therefore runs every solver untimed on seed (both
// Euler schemes) and on chain5 at N = 100 (the n = 5 code), round after
// round, for at least `WARMUP_MS` and until a probe solve (seed/euler/ddp)
// has not become 2 % faster for three rounds (at most `WARMUP_MAX_MS`): in
// Chromium the recompilation runs on the second of this machine's two cores,
// so a fixed warm-up time leaves some runs cold (seed/euler/ddp 4.7 ms in
// one run, 7.1 ms in the next after 3 s). The cold first answer is the page tests'
// metric (time to the first converged seed answer after load).
const WARMUP_MS = 3000;
const WARMUP_MAX_MS = 30000;

function problemJson(presets, c) {
  const preset = presets.find((p) => p.name === c.task);
  const problem = structuredClone(preset.problem);
  if (c.integrator) problem.integrator = c.integrator;
  if (c.steps) {
    problem.horizon = (problem.horizon * c.steps) / problem.steps;
    problem.steps = c.steps;
  }
  return JSON.stringify(problem);
}

function solveOnce(wasm, json, solver) {
  const s = new wasm.Session(json, solver, "");
  while (s.step()) { /* iterate to the end */ }
  s.free();
}

export function warmUp(wasm) {
  const presets = wasm.presets();
  const warm = []; // [problem JSON, solver] pairs
  for (const solver of ["ddp", "ilqr", "adjoint", "sqp"]) {
    warm.push([problemJson(presets, { task: "seed" }), solver]);
    warm.push([problemJson(presets, { task: "seed", integrator: "semi-implicit" }), solver]);
    warm.push([problemJson(presets, { task: "chain5", steps: 100 }), solver]);
  }
  const w0 = performance.now();
  let best = Infinity;
  let stale = 0;
  while (performance.now() - w0 < WARMUP_MAX_MS) {
    for (const [json, solver] of warm) solveOnce(wasm, json, solver);
    const t0 = performance.now();
    solveOnce(wasm, ...warm[0]);
    const dt = performance.now() - t0;
    if (dt < 0.98 * best) {
      best = dt;
      stale = 0;
    } else {
      stale += 1;
    }
    if (performance.now() - w0 >= WARMUP_MS && stale >= 3) break;
  }
}

// One timed solve of case `c`: ms includes constructing the Session
// (validation and the PD guess); per_iteration excludes both.
export function timeCase(wasm, c) {
  const json = problemJson(wasm.presets(), c);
  const t0 = performance.now();
  const s = new wasm.Session(json, c.solver, "");
  s.step(); // iteration 0: the PD guess
  const t1 = performance.now();
  while (s.step()) { /* iterate to the end */ }
  const t2 = performance.now();
  const r = s.result();
  s.free();
  return {
    ms: t2 - t0,
    per_iteration: (t2 - t1) / Math.max(1, r.iterations),
    status: r.status,
    cost: r.cost,
    iterations: r.iterations,
  };
}
