// The scaling tables (one iteration against N and against n) in instructions
// instead of time: callgrind's counts do not depend on the machine's load, so
// they show whether one iteration is linear in N even on a shared machine.
//
//   cargo build --release -p spacetime --bin spacetime
//   node scripts/scaling_instructions.mjs        (needs valgrind; ~3 min)
//
// Each cell is I(max_iterations = 1) - I(max_iterations = 0) of a CLI solve:
// the first iteration from the PD guess (direction, line search, derivatives
// at the new point), everything else (set-up, PD guess, report) cancelling.
// The problems are those of the criterion `scaling` group (benches/speed.rs):
// seed's 2 links with N steps at dt = 0.01, and n uniform links at N = 200.
import { execFileSync, spawnSync } from 'node:child_process';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const cli = path.join(root, 'target/release/spacetime');
const work = mkdtempSync(path.join(tmpdir(), 'scaling-'));
const seed = JSON.parse(execFileSync(cli, ['presets', '--json']).toString()).find((p) => p.name === 'seed').problem;

function problem(n, steps) {
  const p = structuredClone(seed);
  p.chain.links = Array.from({ length: n }, () => ({ ...seed.chain.links[0] }));
  p.start = new Array(2 * n).fill(0);
  p.goal = new Array(2 * n).fill(0);
  p.goal[0] = (3 * Math.PI) / 4;
  for (let i = 1; i < n; i++) p.goal[i] = -Math.PI / 2 / (n - 1);
  p.steps = steps;
  p.horizon = 0.01 * steps;
  return p;
}

// Instructions of `spacetime solve` stopped after k iterations.
function instructions(file, solver, k) {
  const out = path.join(work, 'callgrind.out');
  const group = solver === 'ilqr' ? 'ddp' : solver;
  const settings = JSON.stringify({ [group]: { max_iterations: k } });
  const r = spawnSync('valgrind', ['--tool=callgrind', `--callgrind-out-file=${out}`, cli, 'solve', '--problem', file, '--solver', solver, '--json', '--settings', settings]);
  if (r.error) throw new Error(`valgrind: ${r.error.message}`);
  const m = /refs:\s+([\d,]+)/.exec(r.stderr.toString());
  if (!m) throw new Error(`no instruction count for ${solver} on ${file}:\n${r.stderr}`);
  return Number(m[1].replaceAll(',', ''));
}

const solvers = ['ddp', 'ilqr', 'adjoint', 'sqp'];
function iteration(n, steps) {
  const file = path.join(work, `problem-${n}-${steps}.json`);
  writeFileSync(file, JSON.stringify(problem(n, steps)));
  return solvers.map((s) => instructions(file, s, 1) - instructions(file, s, 0));
}

try {
  console.log('| N | ' + solvers.map((s) => `${s} M (per step)`).join(' | ') + ' |');
  console.log('| --- |' + solvers.map(() => ' --- |').join(''));
  for (const steps of [100, 200, 400, 800, 1600, 3200, 6400]) {
    const cells = iteration(2, steps).map((v) => `${(v / 1e6).toFixed(3)} (${Math.round(v / steps)})`);
    console.log(`| ${steps} | ${cells.join(' | ')} |`);
  }
  console.log();
  console.log('| n | ' + solvers.map((s) => `${s} M`).join(' | ') + ' |');
  console.log('| --- |' + solvers.map(() => ' --- |').join(''));
  for (let n = 1; n <= 8; n++) {
    console.log(`| ${n} | ${iteration(n, 200).map((v) => (v / 1e6).toFixed(2)).join(' | ')} |`);
  }
} finally {
  rmSync(work, { recursive: true, force: true });
}
