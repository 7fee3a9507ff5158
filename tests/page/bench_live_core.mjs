// Times live-mode control ticks through the wasm LiveSession (web/pkg-live).
// Shared by Node and Chromium. Mirrors crate/benches/online.rs: defaults
// (horizon 100, control step 10 ms, engine step 1 ms), the cold warm-up plan
// and 20 ticks before measuring, then one sample per tick(0.01): a control
// tick plus its 10 engine steps ("tick", the native bench's figure), and the
// controller's own time, last_tick_ms() ("controller").
export function benchLive(wasm, cases, samples) {
  const presets = wasm.presets();
  const out = [];
  const stats = (v) => {
    const s = [...v].sort((a, b) => a - b);
    return { median: s[Math.floor(s.length / 2)], min: s[0], max: s[s.length - 1] };
  };
  for (const c of cases) {
    const problem = JSON.stringify(presets.find((p) => p.name === c.task).problem);
    const settings = JSON.stringify({ mpc: { solver: c.solver } });
    const s = wasm.LiveSession.from_problem(problem, settings);
    for (let i = 0; i < 20; i++) s.tick(0.01);
    const tick = [];
    const controller = [];
    for (let i = 0; i < samples; i++) {
      const t0 = performance.now();
      s.tick(0.01);
      tick.push(performance.now() - t0);
      controller.push(s.last_tick_ms());
    }
    out.push({ ...c, tick: stats(tick), controller: stats(controller), goalError: s.goal_error(), time: s.time() });
    s.free();
  }
  return out;
}
