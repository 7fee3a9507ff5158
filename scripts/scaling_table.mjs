// Prints the scaling tables from criterion's estimates of the
// `scaling` group (run `cargo bench -p spacetime --bench speed -- scaling`
// first): median time of one iteration per solver, against N and against n,
// with time / N (µs per step) to show linearity.
import { readFileSync, existsSync } from 'node:fs';

const root = new URL('../target/criterion/scaling/', import.meta.url);
const solvers = ['ddp', 'ilqr', 'adjoint', 'sqp'];
function median(solver, id) {
  const f = new URL(`${solver}/${id}/new/estimates.json`, root);
  if (!existsSync(f)) return null;
  return JSON.parse(readFileSync(f, 'utf8')).median.point_estimate / 1e6; // ms
}
const fmt = (v) => (v === null ? '–' : v < 1 ? v.toFixed(3) : v.toFixed(2));

console.log('| N | ' + solvers.map((s) => `${s} ms (µs/step)`).join(' | ') + ' |');
console.log('| --- |' + solvers.map(() => ' --- |').join(''));
for (const n of [100, 200, 400, 800, 1600, 3200, 6400]) {
  const cells = solvers.map((s) => {
    const v = median(s, `N_${n}`);
    return v === null ? '–' : `${fmt(v)} (${((v * 1000) / n).toFixed(2)})`;
  });
  console.log(`| ${n} | ${cells.join(' | ')} |`);
}
console.log();
console.log('| n | ' + solvers.map((s) => `${s} ms`).join(' | ') + ' |');
console.log('| --- |' + solvers.map(() => ' --- |').join(''));
for (let n = 1; n <= 8; n++) {
  console.log(`| ${n} | ${solvers.map((s) => fmt(median(s, `n_${n}`))).join(' | ')} |`);
}
