// Times full solves through the wasm Session API. Shared by Node and Chromium.
// Each case: {task, solver, integrator?, steps?}. Returns medians in ms.
export function benchCore(wasm, cases, repeats) {
  const presets = wasm.presets();
  const out = [];
  for (const c of cases) {
    const preset = presets.find((p) => p.name === c.task);
    const problem = structuredClone(preset.problem);
    if (c.integrator) problem.integrator = c.integrator;
    if (c.steps) {
      problem.horizon = (problem.horizon * c.steps) / problem.steps;
      problem.steps = c.steps;
    }
    const json = JSON.stringify(problem);
    const times = [];
    const perIter = [];
    let last = null;
    for (let r = 0; r < repeats; r++) {
      const t0 = performance.now();
      const s = new wasm.Session(json, c.solver, "");
      s.step(); // iteration 0: the PD guess
      const t1 = performance.now();
      while (s.step()) { /* iterate to the end */ }
      const t2 = performance.now();
      last = s.result();
      s.free();
      times.push(t2 - t0);
      perIter.push((t2 - t1) / Math.max(1, last.iterations));
    }
    const med = (v) => [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];
    out.push({
      ...c,
      median: med(times),
      min: Math.min(...times),
      max: Math.max(...times),
      per_iteration: med(perIter),
      status: last.status,
      cost: last.cost,
      iterations: last.iterations,
    });
  }
  return out;
}
