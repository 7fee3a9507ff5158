// The plots under the canvas: J and the constraint violation per
// iteration (every run, with the shown iteration marked; one run's also
// split by kind of constraint, problem/violations.rs), and the torques
// u(t) and joint angles q(t) of the focused run's shown iterate (with the
// torque limits, the goal angles and the player's time marked). The two
// iteration plots zoom, since a long solve's tail is flat at full width.
// A character adds its ground forces (each contact point's normal and
// tangential force with the friction bounds ±μ f_n) and, on a floating
// root, the root's position; its time plots but q(t) shade its contact
// phases.

import { el } from './dom';
import { contactNames, forceAt, heldSteps } from './ground_forces';
import { JOINT_COLOURS, Plot, type Band, type PlotReport, type Series } from './plots';
import { controls, dof } from './problem';
import { iterateAt, type Run } from './runs';
import type { Page } from './state';
import { SOLVER_COLOUR, SOLVER_LABEL, VIOLATION_COLOUR, VIOLATION_KINDS, type Problem } from './types';

export type PlotName = 'cost' | 'violation' | 'u' | 'q' | 'force' | 'root';

const FORCE_TITLE = 'Ground forces (N): solid f_n, dashed f_t, dotted ±μ f_n';
const atTime = (t: number) => `t = ${t.toFixed(3)} s`;
// Two iterations is the narrowest range in which a line still has a slope.
const ITERATION_ZOOM = { minSpan: 2 };

export class SolvePlots {
  private readonly cost = new Plot(el('plot-cost'), { title: 'Cost J (log scale)', log: true, xLabel: 'iteration', zoom: ITERATION_ZOOM });
  private readonly violation = new Plot(el('plot-violation'), { title: 'Constraint violation (log)', log: true, xLabel: 'iteration', zoom: ITERATION_ZOOM });
  private readonly u = new Plot(el('plot-u'), { title: 'Torques u(t)', xLabel: 't (s)', xText: atTime });
  private readonly q = new Plot(el('plot-q'), { title: 'Joint angles q(t)', xLabel: 't (s)', xText: atTime });
  private readonly force = new Plot(el('plot-force'), { title: FORCE_TITLE, xLabel: 't (s)', xText: atTime });
  private readonly forceBox = el('plot-force-box');
  private readonly root = new Plot(el('plot-root'), { title: "Root position (m): solid height y, dashed x", xLabel: 't (s)', xText: atTime });
  private readonly rootBox = el('plot-root-box');

  plot(name: PlotName): Plot {
    return this[name];
  }

  report(): Record<PlotName, PlotReport> {
    return { cost: this.cost.report(), violation: this.violation.report(), u: this.u.report(), q: this.q.report(), force: this.force.report(), root: this.root.report() };
  }

  render(page: Page): void {
    const runs = page.runs;
    const multi = (runs?.solvers.length ?? 1) > 1;
    const list = runs?.list() ?? [];
    const k = page.shownIteration();
    const t = page.player.t;
    const conv = (pick: (r: Run) => number[]): Series[] =>
      list.map((r) => ({ x: r.history.iteration, y: pick(r), colour: multi ? SOLVER_COLOUR[r.solver] : '#2563eb', width: 1.75, label: SOLVER_LABEL[r.solver] }));
    const legend = multi ? list.map((r) => ({ label: SOLVER_LABEL[r.solver], colour: SOLVER_COLOUR[r.solver] })) : undefined;
    this.cost.draw({ series: conv((r) => r.history.cost), marker: k, legend });
    // One run: its violation, then each kind that any iteration breaks (the
    // solver's figure is their largest: problem/violations.rs).
    const kinds: Series[] = [];
    const kindLegend: { label: string; colour: string }[] = [];
    const only = multi ? undefined : list[0];
    VIOLATION_KINDS.forEach((kind, i) => {
      const y = only?.history.kinds[i];
      if (!y || !y.some((v) => v > 0)) return;
      kinds.push({ x: only.history.iteration, y, colour: VIOLATION_COLOUR[kind], width: 1.25, dash: [4, 2], label: kind });
      kindLegend.push({ label: kind, colour: VIOLATION_COLOUR[kind] });
    });
    // The kinds' legend needs the title row's room.
    this.violation.setTitle(kinds.length > 0 ? 'Violation (log)' : 'Constraint violation (log)');
    this.violation.draw({ series: [...conv((r) => r.history.violation), ...kinds], marker: k, legend: multi ? legend : kindLegend });
    const fr = page.focusRun();
    const it = fr ? iterateAt(fr, k) : null;
    const p = page.settings.problem;
    // The actuated joints: every joint of an arm, the last nu coordinates of a character.
    const n = controls(p);
    const first = dof(p) - n;
    const T = p.horizon;
    const jl = Array.from({ length: n }, (_, j) => ({ label: `${n > 4 ? '' : 'joint '}${j + 1}`, colour: JOINT_COLOURS[j] }));
    const suffix = multi && fr ? ` (${SOLVER_LABEL[fr.solver]})` : '';
    this.u.setTitle(`Torques u(t)${suffix}`);
    this.q.setTitle(`Joint angles q(t)${suffix}`);
    this.force.setTitle(`${FORCE_TITLE}${suffix}`);
    this.forceBox.hidden = p.tree === null;
    this.rootBox.hidden = p.tree === null || p.tree.root !== 'floating';
    const bands = phaseBands(p);
    if (!fr || !it) {
      this.u.draw({ series: [], xRange: [0, T], bands });
      this.q.draw({ series: [], xRange: [0, T] });
      this.force.draw({ series: [], xRange: [0, T], bands });
      this.root.draw({ series: [], xRange: [0, T], bands });
      return;
    }
    const N = Math.floor(it.us.length / fr.nu);
    const tU = Float64Array.from({ length: N }, (_, i) => i * fr.dt);
    const tQ = Float64Array.from({ length: N + 1 }, (_, i) => i * fr.dt);
    const us: Series[] = [];
    const qs: Series[] = [];
    for (let j = 0; j < n; j++) {
      const label = jl[j].label;
      us.push({ x: tU, y: Float64Array.from({ length: N }, (_, i) => it.us[i * fr.nu + j]), colour: JOINT_COLOURS[j], label });
      qs.push({ x: tQ, y: Float64Array.from({ length: N + 1 }, (_, i) => it.xs[i * fr.nx + first + j]), colour: JOINT_COLOURS[j], label });
    }
    const limits = p.torque_limit ? [...new Set(p.torque_limit)].flatMap((u) => [{ y: u, colour: '#ef4444' }, { y: -u, colour: '#ef4444' }]) : [];
    this.u.draw({ series: us, hlines: limits, marker: t, xRange: [0, T], legend: jl, bands });
    this.q.draw({ series: qs, hlines: p.goal.slice(first, first + n).map((g, j) => ({ y: g, colour: JOINT_COLOURS[j], dash: [2, 4], label: jl[j].label })), marker: t, xRange: [0, T], legend: jl });
    const names = contactNames(p);
    const series: Series[] = [];
    if (it.forces.length > 0) {
      const steps = heldSteps(p);
      names.forEach((name, c) => {
        const colour = JOINT_COLOURS[c % JOINT_COLOURS.length];
        // NaN where the point is not held, so that each line breaks between stances.
        const held = Float64Array.from({ length: N }, (_, i) => (steps[i]?.includes(c) ? 1 : NaN));
        const fn = Float64Array.from({ length: N }, (_, i) => held[i] * forceAt(it, names.length, i, c)[1]);
        const ft = Float64Array.from({ length: N }, (_, i) => held[i] * forceAt(it, names.length, i, c)[0]);
        const bound = `${name} ±μ f_n`;
        series.push({ x: tU, y: fn, colour, width: 1.75, label: `${name} f_n` });
        series.push({ x: tU, y: ft, colour, dash: [5, 3], label: `${name} f_t` });
        series.push({ x: tU, y: fn.map((v) => p.friction * v), colour, width: 0.75, dash: [1, 3], label: bound });
        series.push({ x: tU, y: fn.map((v) => -p.friction * v), colour, width: 0.75, dash: [1, 3], label: bound });
      });
    }
    // No legend: the title says which line is which, the read-out names each contact.
    this.force.draw({ series, marker: t, xRange: [0, T], bands });
    // A floating root's first two coordinates are its joint's x and y.
    const rootAt = (k: number) => Float64Array.from({ length: N + 1 }, (_, i) => it.xs[i * fr.nx + k]);
    this.root.draw({
      series: p.tree?.root === 'floating' ? [{ x: tQ, y: rootAt(1), colour: '#0f766e', width: 1.75, label: 'y' }, { x: tQ, y: rootAt(0), colour: '#64748b', dash: [5, 3], label: 'x' }] : [],
      hlines: [{ y: 0, colour: '#475569', dash: [1, 0] }],
      marker: t,
      xRange: [0, T],
      bands,
    });
  }
}

/** A character's contact phases as bands over t (none for an arm), each labelled with its name: flight light blue, stance grey. */
function phaseBands(p: Problem): Band[] {
  if (p.tree === null) return [];
  const dt = p.horizon / p.steps;
  let start = 0;
  return p.phases.map((ph) => {
    const b = { x0: start * dt, x1: (start + ph.steps) * dt, colour: (ph.contacts ?? []).length === 0 ? '#e0f2fe' : '#f1f5f9', label: ph.name };
    start += ph.steps;
    return b;
  });
}
