// Solve timings native vs wasm (Node and headless Chromium), with ratios.
//   node tests/page/bench.mjs [repeats]      (scripts/bench.sh runs it after building)
//   BENCH_ONLY=seed,chain5/ddp node tests/page/bench.mjs 5   (a subset: task or task/solver)
// Native figures are the CLI's solve_ms (release build), wasm figures include
// constructing the Session (validation and the PD guess, well under 1 ms).
// Native and wasm take different sin/cos (glibc; crate::trig in wasm), so
// their iterates can part in the last bits, and on chain5 (the ill-
// conditioned preset) their paths: the table gives both iteration counts.
import { execFileSync } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { benchInChromium } from "./bench_chromium.mjs";
import { benchCore } from "./bench_core.mjs";

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, "../..");
const repeats = Number(process.argv[2] ?? 5);
const solvers = ["ddp", "ilqr", "adjoint", "sqp"];
const cases = [];
for (const task of ["seed", "swingup2", "chain5", "seed_limited"]) {
  for (const solver of solvers) cases.push({ task, solver });
}
for (const solver of solvers) cases.push({ task: "seed", solver, integrator: "semi-implicit" });
cases.push({ task: "chain5", solver: "ddp", steps: 100 });
cases.push({ task: "chain5", solver: "ilqr", steps: 100 });
const only = process.env.BENCH_ONLY?.split(",");
if (only) {
  const keep = cases.filter((c) => only.includes(c.task) || only.includes(`${c.task}/${c.solver}`));
  cases.splice(0, cases.length, ...keep);
}

function median(v) {
  return [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];
}

function native(c) {
  const cli = path.join(root, "target/release/spacetime");
  const args = ["solve", "--task", c.task, "--solver", c.solver, "--json"];
  if (c.integrator) args.push("--integrator", c.integrator);
  let file = null;
  if (c.steps) {
    // a custom problem: the preset with fewer steps at the same dt
    const p = JSON.parse(execFileSync(cli, ["presets", "--json"]).toString())
      .find((x) => x.name === c.task).problem;
    p.horizon = (p.horizon * c.steps) / p.steps;
    p.steps = c.steps;
    file = path.join(here, `.bench-${c.task}-${c.steps}.json`);
    fs.writeFileSync(file, JSON.stringify(p));
    args.splice(1, 2, "--problem", file);
  }
  const times = [];
  const perIter = [];
  let last;
  for (let r = 0; r < repeats; r++) {
    let out;
    try {
      out = execFileSync(cli, args).toString();
    } catch (e) {
      out = e.stdout.toString();
    }
    last = JSON.parse(out.trim().split("\n").pop());
    times.push(last.solve_ms);
    perIter.push(last.solve_ms / Math.max(1, last.iterations));
  }
  if (file) fs.unlinkSync(file);
  return { median: median(times), min: Math.min(...times), max: Math.max(...times), per_iteration: median(perIter), status: last.status, iterations: last.iterations, cost: last.cost };
}

async function inNode() {
  const wasm = await import(path.join(root, "web/pkg/spacetime.js"));
  wasm.initSync({ module: fs.readFileSync(path.join(root, "web/pkg/spacetime_bg.wasm")) });
  return benchCore(wasm, cases, repeats);
}

// Native runs before and after the wasm runs, keeping the faster median of
// the two passes per case: on this shared machine a noisy window slowed one
// native pass by up to 1.6x (seed/euler/ddp 3.39 ms, later 5.51 ms), which
// would flatter the wasm/native ratios.
const natBefore = cases.map(native);
const nodeRes = await inNode();
const chrome = await benchInChromium(root, "tests/page/bench.html", [cases, repeats]);
const natAfter = cases.map(native);
const nat = natBefore.map((a, i) => (natAfter[i].median < a.median ? natAfter[i] : a));
const f = (v) => v.toFixed(2).padStart(9);
console.log(`wasm vs native, ${repeats} runs each, median ms (min–max; native: the faster of two passes); ${new Date().toISOString()}`);
console.log("| case | status | iterations (native / wasm) | native ms | node ms | chromium ms | node/native | chromium/native | chromium ms/iteration |");
console.log("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
cases.forEach((c, i) => {
  const name = `${c.task}${c.steps ? `(N=${c.steps})` : ""}/${c.integrator ?? "euler"}/${c.solver}`;
  const n = nat[i], o = nodeRes[i], b = chrome[i];
  console.log(`| ${name} | ${b.status} | ${n.iterations} / ${b.iterations} | ${f(n.median)} (${n.min.toFixed(2)}–${n.max.toFixed(2)}) | ${f(o.median)} (${o.min.toFixed(2)}–${o.max.toFixed(2)}) | ${f(b.median)} (${b.min.toFixed(2)}–${b.max.toFixed(2)}) | ${(o.median / n.median).toFixed(2)} | ${(b.median / n.median).toFixed(2)} | ${b.per_iteration.toFixed(3)} |`);
});
