// Solve timings native vs wasm (Node and headless Chromium), with ratios.
//   node tests/page/bench.mjs [repeats]      (scripts/bench.sh runs it after building)
//   BENCH_ONLY=seed,chain5/ddp node tests/page/bench.mjs 5   (a subset: task or task/solver)
// Native figures are the CLI's solve_ms (release build), wasm figures include
// constructing the Session (validation and the PD guess, well under 1 ms).
// Native and wasm give the same bits (tests/page/parity.test.mjs); the table
// still gives both iteration counts, which would show a parting.
//
// The three are alternated run by run (native, Node, Chromium, the order
// rotating each round), and the ratio columns are medians of the ratios
// within a round: this shared machine's speed moves by up to 2x within
// minutes, so passes of one kind after another would compare machine states
// rather than code.
import { execFileSync } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { openInChromium } from "./bench_chromium.mjs";
import { timeCase, warmUp } from "./bench_core.mjs";

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, "../..");
const repeats = Number(process.argv[2] ?? 5);
if (!(Number.isInteger(repeats) && repeats >= 1)) throw new Error(`repeats must be a positive integer, got ${process.argv[2]}`);
const solvers = ["ddp", "ilqr", "adjoint", "sqp"];
const cases = [];
for (const task of ["seed", "swingup2", "chain5", "seed_limited"]) {
  for (const solver of solvers) cases.push({ task, solver });
}
for (const solver of solvers) cases.push({ task: "seed", solver, integrator: "semi-implicit" });
cases.push({ task: "chain5", solver: "ddp", steps: 100 });
cases.push({ task: "chain5", solver: "ilqr", steps: 100 });
// Every character preset by the SQP, the solver that takes their contact-force rows.
const cli = path.join(root, "target/release/spacetime");
for (const p of JSON.parse(execFileSync(cli, ["presets", "--json"]).toString())) {
  if (p.problem.tree != null) cases.push({ task: p.name, solver: "sqp", integrator: p.problem.integrator });
}
const only = process.env.BENCH_ONLY?.split(",");
if (only) {
  const keep = cases.filter((c) => only.includes(c.task) || only.includes(`${c.task}/${c.solver}`));
  cases.splice(0, cases.length, ...keep);
}

function median(v) {
  return [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];
}

// The CLI's arguments for case c (and the problem file to delete after).
function nativeArgs(c) {
  const args = ["solve", "--task", c.task, "--solver", c.solver, "--json"];
  if (c.integrator) args.push("--integrator", c.integrator);
  if (!c.steps) return { args, file: null };
  // a custom problem: the preset with fewer steps at the same dt
  const p = JSON.parse(execFileSync(cli, ["presets", "--json"]).toString())
    .find((x) => x.name === c.task).problem;
  p.horizon = (p.horizon * c.steps) / p.steps;
  p.steps = c.steps;
  const file = path.join(here, `.bench-${c.task}-${c.steps}.json`);
  fs.writeFileSync(file, JSON.stringify(p));
  args.splice(1, 2, "--problem", file);
  return { args, file };
}

function nativeOnce(args) {
  let out;
  try {
    out = execFileSync(cli, args).toString();
  } catch (e) {
    out = e.stdout.toString();
  }
  const r = JSON.parse(out.trim().split("\n").pop());
  return { ms: r.solve_ms, per_iteration: r.solve_ms / Math.max(1, r.iterations), status: r.status, iterations: r.iterations, cost: r.cost };
}

const wasm = await import(path.join(root, "web/pkg/spacetime.js"));
wasm.initSync({ module: fs.readFileSync(path.join(root, "web/pkg/spacetime_bg.wasm")) });
const chrome = await openInChromium(root, "tests/page/bench.html");
const rows = [];
try {
  warmUp(wasm);
  await chrome.page.evaluate(() => window.warmUp());
  for (const c of cases) {
    const { args, file } = nativeArgs(c);
    const kinds = {
      native: async () => nativeOnce(args),
      node: async () => timeCase(wasm, c),
      chromium: () => chrome.page.evaluate((x) => window.timeCase(x), c),
    };
    const names = Object.keys(kinds);
    const runs = { native: [], node: [], chromium: [] };
    for (let r = 0; r < repeats; r++) {
      for (let j = 0; j < names.length; j++) {
        const k = names[(r + j) % names.length];
        runs[k].push(await kinds[k]());
      }
    }
    if (file) fs.unlinkSync(file);
    rows.push({ c, runs });
  }
} finally {
  await chrome.close();
}

const f = (v) => v.toFixed(2).padStart(9);
const cell = (rs) => {
  const ms = rs.map((x) => x.ms);
  return `${f(median(ms))} (${Math.min(...ms).toFixed(2)}–${Math.max(...ms).toFixed(2)})`;
};
const paired = (rs, base) => median(rs.map((x, i) => x.ms / base[i].ms)).toFixed(2);
console.log(`wasm vs native, ${repeats} rounds (native, Node, Chromium alternated), median ms (min–max); ratios: median over the rounds of the ratio within a round`);
console.log("| case | status | iterations (native / wasm) | native ms | node ms | chromium ms | node/native | chromium/native | chromium ms/iteration |");
console.log("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
for (const { c, runs } of rows) {
  const name = `${c.task}${c.steps ? `(N=${c.steps})` : ""}/${c.integrator ?? "euler"}/${c.solver}`;
  const n = runs.native, b = runs.chromium;
  const last = b[b.length - 1];
  const perIter = median(b.map((x) => x.per_iteration));
  console.log(`| ${name} | ${last.status} | ${n[n.length - 1].iterations} / ${last.iterations} | ${cell(n)} | ${cell(runs.node)} | ${cell(b)} | ${paired(runs.node, n)} | ${paired(b, n)} | ${perIter.toFixed(3)} |`);
}
