// The size table of scripts/size_table.sh (which builds what this reads):
// µs per iteration of SQP and DDP against the link count n, natively (the
// release CLI's solve_ms) and in wasm (web/pkg's Session in headless
// Chromium), minimum over the repeats, with each row's ratio t(n)/t(5).
//   node scripts/size_table.mjs [repeats]
import { execFileSync } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { openInChromium } from "../tests/page/bench_chromium.mjs";

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");
const repeats = Number(process.argv[2] ?? 5);
if (!(Number.isInteger(repeats) && repeats >= 1)) throw new Error(`repeats must be a positive integer, got ${process.argv[2]}`);
const cli = path.join(root, "target/release/spacetime");
const links = [1, 2, 3, 4, 5, 6, 7, 8];
const solvers = ["sqp", "ddp"];
const steps = [200, 400];

// n links of 2/n m and 1 kg (uniform rods, as Chain::uniform), hanging to
// upright in relative angles, T = 2 s, semi-implicit Euler.
function problem(n, N) {
  const length = 2 / n;
  const link = { mass: 1, length, com: 0.5 * length, inertia: (length * length) / 12 };
  const start = new Array(2 * n).fill(0);
  const goal = new Array(2 * n).fill(0);
  start[0] = -Math.PI / 2;
  goal[0] = Math.PI / 2;
  return {
    chain: { links: Array.from({ length: n }, () => ({ ...link })) },
    start, goal, horizon: 2, steps: N, integrator: "semi-implicit",
  };
}

const dir = fs.mkdtempSync(path.join(os.tmpdir(), "size-table-"));
function native(json, solver) {
  const file = path.join(dir, "p.json");
  fs.writeFileSync(file, json);
  let out;
  try {
    out = execFileSync(cli, ["solve", "--problem", file, "--solver", solver, "--json"], { stdio: ["ignore", "pipe", "ignore"] });
  } catch (e) {
    out = e.stdout; // a solve that ends unconverged exits 1 after printing its JSON
  }
  const r = JSON.parse(out.toString());
  return { us: (1000 * r.solve_ms) / Math.max(1, r.iterations), iterations: r.iterations, status: r.status };
}

// DDP's iterations are of two kinds: while the terminal violation is above
// the settings' newton_violation (1e-2) its pass runs on z = x, below it on
// z = [x; ν] with the 2n terminal multipliers, which costs about twice as
// much. From the CLI's iteration table (iter, J, violation, kkt, step, reg,
// cumulative ms): each iteration's time, split by the violation it reports
// (the pass that ends it ran with that violation). Returns µs/it and the
// count of each kind.
const NEWTON_VIOLATION = 1e-2;
function ddpKinds(json) {
  const file = path.join(dir, "p.json");
  fs.writeFileSync(file, json);
  let out;
  try {
    out = execFileSync(cli, ["solve", "--problem", file, "--solver", "ddp"], { stdio: ["ignore", "pipe", "ignore"] });
  } catch (e) {
    out = e.stdout;
  }
  const kinds = { plain: { ms: 0, n: 0 }, newton: { ms: 0, n: 0 } };
  let last = null;
  for (const line of out.toString().split("\n")) {
    const f = line.trim().split(/\s+/);
    if (f.length !== 7 || !/^\d+$/.test(f[0])) continue;
    const ms = Number(f[6]);
    if (last !== null) {
      const k = kinds[Number(f[2]) <= NEWTON_VIOLATION ? "newton" : "plain"];
      k.ms += ms - last;
      k.n += 1;
    }
    last = ms;
  }
  const us = (k) => (k.n > 0 ? (1000 * k.ms) / k.n : NaN);
  return { plain: us(kinds.plain), newton: us(kinds.newton), nPlain: kinds.plain.n, nNewton: kinds.newton.n };
}

const { page, close } = await openInChromium(root, "tests/page/bench.html");
async function chromium(json, solver) {
  return page.evaluate(async ([json, solver]) => {
    const wasm = await import("/web/pkg/spacetime.js");
    const s = new wasm.Session(json, solver, "");
    while (s.step()) { /* to the end */ }
    const r = s.result();
    s.free();
    return { us: (1000 * r.solve_ms) / Math.max(1, r.iterations), iterations: r.iterations, status: r.status };
  }, [json, solver]);
}

try {
  await page.evaluate(() => window.warmUp());
  const best = {}; // key -> {native, chromium, iterations}
  const cases = [];
  for (const N of steps) for (const solver of solvers) for (const n of links) cases.push({ N, solver, n });
  for (let r = 0; r < repeats; r++) {
    for (const c of cases) {
      const json = JSON.stringify(problem(c.n, c.N));
      const key = `${c.N}/${c.solver}/${c.n}`;
      const b = (best[key] ??= { native: Infinity, chromium: Infinity });
      const a = native(json, c.solver);
      const w = await chromium(json, c.solver);
      b.native = Math.min(b.native, a.us);
      b.chromium = Math.min(b.chromium, w.us);
      b.it = `${a.iterations}/${w.iterations}`;
      b.status = a.status === w.status ? a.status : `${a.status}/${w.status}`;
    }
  }
  console.log(`Minimum of ${repeats} runs, µs per iteration (native: release CLI; Chromium: web/pkg).`);
  const names = { native: "Native", chromium: "Chromium" };
  for (const where of ["native", "chromium"]) {
    for (const N of steps) {
      console.log();
      console.log(`${names[where]}, N = ${N}:`);
      console.log();
      console.log(`| n | ${links.join(" | ")} |`);
      console.log(`|---|${links.map(() => "---|").join("")}`);
      for (const solver of solvers) {
        const t = links.map((n) => best[`${N}/${solver}/${n}`][where]);
        console.log(`| ${solver.toUpperCase()} µs/it | ${t.map((v) => v.toFixed(0)).join(" | ")} |`);
        console.log(`| ${solver.toUpperCase()} t(n)/t(5) | ${t.map((v) => (v / t[4]).toFixed(2)).join(" | ")} |`);
      }
    }
  }
  console.log();
  console.log("Iterations (native/Chromium) and status:");
  console.log();
  console.log(`| N / solver | ${links.join(" | ")} |`);
  console.log(`|---|${links.map(() => "---|").join("")}`);
  for (const N of steps) for (const solver of solvers) {
    console.log(`| ${N} ${solver} | ${links.map((n) => { const b = best[`${N}/${solver}/${n}`]; return `${b.it} ${b.status}`; }).join(" | ")} |`);
  }

  // DDP's iterations by kind, natively (a separate timing pass per case).
  const kinds = {};
  for (let r = 0; r < repeats; r++) {
    for (const N of steps) for (const n of links) {
      const k = ddpKinds(JSON.stringify(problem(n, N)));
      const b = (kinds[`${N}/${n}`] ??= { plain: Infinity, newton: Infinity });
      b.plain = Math.min(b.plain, k.plain);
      b.newton = Math.min(b.newton, k.newton);
      b.count = `${k.nPlain}/${k.nNewton}`;
    }
  }
  for (const N of steps) {
    console.log();
    console.log(`Native DDP by kind of iteration, N = ${N} (minimum of ${repeats} runs; violation above/below ${NEWTON_VIOLATION}):`);
    console.log();
    console.log(`| n | ${links.join(" | ")} |`);
    console.log(`|---|${links.map(() => "---|").join("")}`);
    const row = (name, f) => console.log(`| ${name} | ${links.map((n) => f(kinds[`${N}/${n}`])).join(" | ")} |`);
    const fmt = (v) => (Number.isFinite(v) ? v.toFixed(0) : "–");
    row("iterations z = x / z = [x; ν]", (b) => b.count);
    row("z = x µs/it", (b) => fmt(b.plain));
    row("z = [x; ν] µs/it", (b) => fmt(b.newton));
  }
} finally {
  await close();
  fs.rmSync(dir, { recursive: true, force: true });
}
