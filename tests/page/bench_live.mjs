// Live mode's time per control tick in wasm (Node and headless Chromium)
// against the native criterion figures, with ratios.
//   node tests/page/bench_live.mjs [samples]     (after scripts/build_live.sh and
//   cargo bench -p spacetime --features rapier --bench online; scripts/bench.sh live runs all three)
// Native figures are criterion's medians from
// $CARGO_TARGET_DIR/criterion/online_tick_h100/<task>_tick_<solver>/new/estimates.json
// (target/ by default); "–" where that bench has not been run.
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { benchInChromium } from "./bench_chromium.mjs";
import { benchLive } from "./bench_live_core.mjs";

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, "../..");
const samples = Number(process.argv[2] ?? 300);
const cases = [];
for (const task of ["seed", "chain5"]) for (const solver of ["ilqr", "ddp"]) cases.push({ task, solver });

function native(c) {
  const target = process.env.CARGO_TARGET_DIR ?? path.join(root, "target");
  const f = path.join(target, "criterion", "online_tick_h100", `${c.task}_tick_${c.solver}`, "new", "estimates.json");
  if (!fs.existsSync(f)) return null;
  const e = JSON.parse(fs.readFileSync(f, "utf8"));
  return e.median.point_estimate / 1e6; // ns -> ms
}

async function inNode() {
  const wasm = await import(path.join(root, "web/pkg-live/spacetime_live.js"));
  wasm.initSync({ module: fs.readFileSync(path.join(root, "web/pkg-live/spacetime_live_bg.wasm")) });
  return benchLive(wasm, cases, samples);
}

const nodeRes = await inNode();
const chrome = await benchInChromium(root, "tests/page/bench_live.html", [cases, samples]);
const f = (s) => `${s.median.toFixed(3)} (${s.min.toFixed(3)}–${s.max.toFixed(3)})`;
console.log(`live-mode tick, horizon 100, ${samples} ticks each after 20 warm-up ticks, median ms (min–max); ${new Date().toISOString()}`);
console.log("| task/solver | native tick (criterion median) | node tick | chromium tick | chromium controller only | chromium/native | goal error after |");
console.log("| --- | --- | --- | --- | --- | --- | --- |");
cases.forEach((c, i) => {
  const n = native(c);
  const o = nodeRes[i];
  const b = chrome[i];
  console.log(`| ${c.task}/${c.solver} | ${n === null ? "–" : n.toFixed(3)} | ${f(o.tick)} | ${f(b.tick)} | ${f(b.controller)} | ${n === null ? "–" : (b.tick.median / n).toFixed(2)} | ${b.goalError.toExponential(1)} |`);
});
