// The form: solver (with "all"), preset, links (count, masses, lengths,
// start and goal angles), a character's friction, landing spot and phases
// (with the timeline strip), T, N, integrator, torque limit, via-point list.
// Every edit builds a candidate problem; a value that does not parse or is
// out of range shows a message next to its field and the last valid problem
// stays. Messages are set with textContent only.

import { el } from './dom';
import { controls, hasLanding, jointPositions, limits, isRod, links, normalise, reach, rod, round, withLinkCount } from './problem';
import type { FieldError, FieldKey, PageState } from './url';
import { InputError, parseList, parsePhases, parseRanged, phasesText } from './url';
import { Timeline } from './timeline';
import type { Obstacle, Preset, Problem, Solver, SolverChoice } from './types';
import { INTEGRATORS, SOLVER_CHOICES, SOLVERS } from './types';

export interface ControlsHost {
  /** Validates and applies a candidate problem; returns an error message or null. */
  commit(p: Problem, field: FieldKey): string | null;
  setSolver(s: SolverChoice): void;
  setFocus(s: Solver): void;
  loadPreset(name: string): void;
}

const DEG = 180 / Math.PI;

const ARM_HINT =
  "Drag the green goal handles (end effector: inverse kinematics; joints: one link). Click the canvas to add an end-effector via-point at the scrubber's time; click a via-point to remove it.";
const CHARACTER_HINT =
  "The character on the ground line: its contact points are the dots, the line its root's path, the arrows the ground forces of the shown step in their friction cones (red: on the cone's edge); its goal is its preset's. Click the canvas to add a via-point for its last body's tip at the scrubber's time; click a via-point to remove it.";

/**
 * A new obstacle where it is in the way but clear of the start: for an arm
 * a disc (or square) halfway along the straight line between the start's
 * and the goal's end effectors, raised a tenth of the reach; for a
 * character a hurdle on the ground halfway to the landing spot.
 */
function newObstacle(p: Problem, kind: 'circle' | 'box'): Obstacle {
  if (p.tree !== null) {
    const x = round(0.5 * (p.start[0] + p.goal[0]), 3);
    return kind === 'circle' ? { kind, centre: [x, 0.25], size: [0.05] } : { kind, centre: [x, 0.05], size: [0.02, 0.05] };
  }
  const n = links(p);
  const a = jointPositions(p.chain, p.start).at(-1)!;
  const b = jointPositions(p.chain, p.goal.slice(0, n)).at(-1)!;
  const r = reach(p.chain);
  const centre: [number, number] = [round(0.5 * (a[0] + b[0]), 3), round(0.5 * (a[1] + b[1]) + 0.1 * r, 3)];
  const s = round(0.08 * r, 3);
  return kind === 'circle' ? { kind, centre, size: [s] } : { kind, centre, size: [s, s] };
}

function fmtDeg(rad: number): string {
  return String(Math.round(rad * DEG * 100) / 100);
}

export class Controls {
  private host: ControlsHost;
  private presets: Preset[];
  private state: PageState | null = null;
  private errors = new Map<FieldKey, string>();
  private readonly solver = el<HTMLSelectElement>('solver');
  private readonly focus = el<HTMLSelectElement>('focus');
  private readonly preset = el<HTMLSelectElement>('preset');
  private readonly linkCount = el<HTMLInputElement>('link-count');
  private readonly rows = el<HTMLTableSectionElement>('link-rows');
  private readonly horizon = el<HTMLInputElement>('horizon');
  private readonly steps = el<HTMLInputElement>('steps');
  private readonly integrator = el<HTMLSelectElement>('integrator');
  private readonly torque = el<HTMLInputElement>('torque');
  private readonly viaList = el<HTMLUListElement>('via-list');
  private readonly friction = el<HTMLInputElement>('friction');
  private readonly landing = el<HTMLInputElement>('landing');
  private readonly phases = el<HTMLInputElement>('phases');
  private readonly timeline: Timeline;
  private readonly obstacleList = el<HTMLUListElement>('obstacle-list');
  private readonly margin = el<HTMLInputElement>('margin');

  constructor(host: ControlsHost, presets: Preset[]) {
    this.host = host;
    this.presets = presets;
    for (const p of presets) {
      const o = document.createElement('option');
      o.value = p.name;
      o.textContent = p.name;
      this.preset.append(o);
    }
    this.solver.addEventListener('change', () => {
      const v = this.solver.value;
      if ((SOLVER_CHOICES as readonly string[]).includes(v)) host.setSolver(v as SolverChoice);
    });
    this.focus.addEventListener('change', () => {
      const v = this.focus.value;
      if ((SOLVERS as readonly string[]).includes(v)) host.setFocus(v as Solver);
    });
    this.preset.addEventListener('change', () => {
      this.clearErrors();
      host.loadPreset(this.preset.value);
    });
    this.linkCount.addEventListener('change', () =>
      this.edit('links', this.linkCount, (p) => withLinkCount(p, parseRanged(this.linkCount.value, 'link count', { min: 1, max: limits().max_links, integer: true }))),
    );
    this.horizon.addEventListener('change', () =>
      this.edit('horizon', this.horizon, (p) => {
        const T = parseRanged(this.horizon.value, 'horizon T', { above: 0, max: 100 });
        if (T / p.steps > limits().max_dt) throw new InputError(`T/N = ${(T / p.steps).toPrecision(3)} s is above ${limits().max_dt} s: raise N first`);
        return { ...p, horizon: T };
      }),
    );
    this.steps.addEventListener('change', () =>
      this.edit('steps', this.steps, (p) => {
        const N = parseRanged(this.steps.value, 'steps N', { min: 1, max: limits().max_steps, integer: true });
        if (p.horizon / N > limits().max_dt) throw new InputError(`T/N = ${(p.horizon / N).toPrecision(3)} s is above ${limits().max_dt} s: N must be at least ${Math.ceil(p.horizon / limits().max_dt)}`);
        return { ...p, steps: N };
      }),
    );
    this.integrator.addEventListener('change', () =>
      this.edit('integrator', this.integrator, (p) => {
        const v = this.integrator.value;
        if (!(INTEGRATORS as readonly string[]).includes(v)) throw new InputError(`unknown integrator ${v}`);
        return { ...p, integrator: v as Problem['integrator'] };
      }),
    );
    this.torque.addEventListener('change', () =>
      this.edit('torque', this.torque, (p) => {
        const t = this.torque.value.trim();
        const lim = t === '' || t.toLowerCase() === 'none' ? null : parseList(t, 'torque limit', controls(p), { above: 0, max: 1e6 }, true);
        return { ...p, torque_limit: lim };
      }),
    );
    el<HTMLButtonElement>('via-clear').addEventListener('click', () => this.edit('via', null, (p) => ({ ...p, via_points: [] })));
    this.friction.addEventListener('change', () =>
      this.edit('friction', this.friction, (p) => ({ ...p, friction: parseRanged(this.friction.value, 'friction μ', { min: 0, max: 10 }) })),
    );
    this.landing.addEventListener('change', () =>
      this.edit('landing', this.landing, (p) => {
        const goal = [...p.goal];
        goal[0] = parseRanged(this.landing.value, 'landing x', { min: -100, max: 100 });
        return { ...p, goal };
      }),
    );
    // Typed phases set N to their sum at the same dt; the strip keeps N.
    this.phases.addEventListener('change', () =>
      this.edit('phases', this.phases, (p) => {
        const phases = parsePhases(this.phases.value.trim(), p);
        const steps = phases.reduce((a, ph) => a + ph.steps, 0);
        if (steps > limits().max_steps) throw new InputError(`the phases add up to ${steps} steps, above the ${limits().max_steps} allowed`);
        return { ...p, phases, steps, horizon: (p.horizon * steps) / p.steps };
      }),
    );
    this.timeline = new Timeline(el('timeline'), (f) => this.edit('phases', null, f));
    this.margin.addEventListener('change', () =>
      this.edit('obstacles', this.margin, (p) => ({ ...p, obstacle_margin: parseRanged(this.margin.value, 'obstacle margin', { min: 0, max: 10 }) })),
    );
    for (const kind of ['circle', 'box'] as const) {
      el<HTMLButtonElement>(kind === 'circle' ? 'obstacle-add-disc' : 'obstacle-add-box').addEventListener('click', () =>
        this.edit('obstacles', null, (p) => {
          if (p.obstacles.length >= limits().max_obstacles) throw new InputError(`at most ${limits().max_obstacles} obstacles`);
          return { ...p, obstacles: [...p.obstacles, newObstacle(p, kind)] };
        }),
      );
    }
    // Enter in a text field applies it without submitting the form.
    el<HTMLFormElement>('form').addEventListener('submit', (e) => e.preventDefault());
  }

  /** Applies `f` to the current problem; shows a parse error or the host's validation error next to `field`. */
  private edit(field: FieldKey, input: HTMLInputElement | HTMLSelectElement | null, f: (p: Problem) => Problem): void {
    if (!this.state) return;
    let candidate: Problem;
    try {
      candidate = normalise(f(normalise(this.state.problem)));
    } catch (e) {
      if (!(e instanceof InputError)) throw e;
      this.setError(field, e.message, input);
      return;
    }
    const err = this.host.commit(candidate, field);
    if (err !== null) this.setError(field, err, input);
    else this.setError(field, null, input);
  }

  private setError(field: FieldKey, msg: string | null, input: HTMLInputElement | HTMLSelectElement | null): void {
    if (msg === null) this.errors.delete(field);
    else this.errors.set(field, msg);
    if (input) {
      if (msg === null) input.removeAttribute('aria-invalid');
      else input.setAttribute('aria-invalid', 'true');
    }
    this.paintErrors();
  }

  /** Replaces the messages of `fields` (e.g. after parsing a URL). */
  showErrors(list: FieldError[]): void {
    for (const e of list) {
      const prev = this.errors.get(e.field);
      this.errors.set(e.field, prev && prev !== e.message ? `${prev}\n${e.message}` : e.message);
    }
    this.paintErrors();
  }

  clearErrors(): void {
    this.errors.clear();
    for (const i of document.querySelectorAll('[aria-invalid="true"]')) i.removeAttribute('aria-invalid');
    this.paintErrors();
  }

  errorMessages(): string[] {
    return [...this.errors.values()];
  }

  private paintErrors(): void {
    for (const p of document.querySelectorAll<HTMLElement>('.field-error')) {
      const key = p.dataset.errorFor as FieldKey | undefined;
      p.textContent = (key && this.errors.get(key)) || '';
    }
  }

  /** Shows `state` in every field. */
  render(state: PageState, focus: Solver): void {
    this.state = state;
    const p = state.problem;
    const n = links(p);
    this.solver.value = state.solver;
    this.focus.value = focus;
    el<HTMLElement>('focus-row').hidden = state.solver !== 'all';
    this.preset.value = state.preset;
    el<HTMLElement>('preset-description').textContent = this.presets.find((x) => x.name === state.preset)?.description ?? '';
    this.linkCount.value = String(n);
    this.horizon.value = String(p.horizon);
    this.steps.value = String(p.steps);
    el<HTMLElement>('dt-hint').textContent = `dt = T/N = ${(p.horizon / p.steps).toPrecision(3)} s (at most ${limits().max_dt} s)`;
    this.integrator.value = p.integrator;
    const lim = p.torque_limit;
    this.torque.value = lim === null ? '' : lim.every((v) => v === lim[0]) ? String(lim[0]) : lim.join(', ');
    for (const i of [this.linkCount, this.horizon, this.steps, this.torque]) i.removeAttribute('aria-invalid');
    // A character's bodies come from its preset; the form edits an arm's links.
    el<HTMLElement>('arm-fields').hidden = p.tree !== null;
    el<HTMLElement>('character-fields').hidden = p.tree === null;
    if (p.tree !== null) {
      this.friction.value = String(p.friction);
      el<HTMLElement>('landing-row').hidden = !hasLanding(p);
      this.landing.value = String(p.goal[0]);
      this.phases.value = phasesText(p.phases);
      for (const i of [this.friction, this.landing, this.phases]) i.removeAttribute('aria-invalid');
    }
    this.timeline.render(p);
    el<HTMLElement>('camera-row').hidden = p.tree === null;
    el<HTMLInputElement>('camera-follow').checked = state.camera === 'follow';
    this.margin.value = String(p.obstacle_margin);
    this.margin.removeAttribute('aria-invalid');
    this.renderObstacles(p);
    el<HTMLButtonElement>('live-toggle').disabled = p.tree !== null;
    el<HTMLButtonElement>('search-run').disabled = p.tree !== null;
    el<HTMLElement>('canvas-hint').textContent = p.tree === null ? ARM_HINT : CHARACTER_HINT;
    // A character starts from its keyframe guess (solver/keyframe.rs), an arm from the PD rollout.
    const restart = el<HTMLButtonElement>('restart-pd');
    restart.textContent = p.tree === null ? 'Restart from PD guess' : 'Restart from keyframe guess';
    restart.title = `Solve again from the ${p.tree === null ? 'PD' : 'keyframe'} guess (different starts can find different optima)`;
    this.renderLinks(p);
    this.renderVia(p);
    for (const d of document.querySelectorAll<HTMLDetailsElement>('details.how')) {
      const s = d.dataset.solver;
      const on = state.solver === 'all' || s === state.solver;
      d.classList.toggle('dim', !on);
      if (state.solver !== 'all') d.open = on;
    }
  }

  private renderLinks(p: Problem): void {
    const n = links(p);
    const cell = (value: string, label: string, apply: (text: string, q: Problem) => Problem, field: FieldKey) => {
      const td = document.createElement('td');
      const input = document.createElement('input');
      input.type = 'text';
      input.inputMode = 'decimal';
      input.value = value;
      input.setAttribute('aria-label', label);
      input.addEventListener('change', () => this.edit(field, input, (q) => apply(input.value, q)));
      td.append(input);
      return td;
    };
    const rows: HTMLTableRowElement[] = [];
    for (let i = 0; i < n; i++) {
      const l = p.chain.links[i];
      const tr = document.createElement('tr');
      const th = document.createElement('td');
      th.textContent = String(i + 1);
      tr.append(
        th,
        cell(String(l.mass), `mass of link ${i + 1} (kg)`, (t, q) => {
          const m = parseRanged(t, `mass of link ${i + 1}`, { above: 0, max: 1000 });
          const old = q.chain.links[i];
          q.chain.links[i] = isRod(old) ? rod(m, old.length) : { ...old, mass: m, inertia: old.inertia * (m / old.mass) };
          return q;
        }, 'links'),
        cell(String(l.length), `length of link ${i + 1} (m)`, (t, q) => {
          const len = parseRanged(t, `length of link ${i + 1}`, { above: 0, max: 100 });
          const old = q.chain.links[i];
          q.chain.links[i] = isRod(old) ? rod(old.mass, len) : { ...old, length: len, com: Math.min(old.com, len) };
          return q;
        }, 'links'),
        cell(fmtDeg(p.start[i]), `start angle of joint ${i + 1} (degrees)`, (t, q) => {
          q.start[i] = parseRanged(t, `start angle of joint ${i + 1}`, { min: -5000, max: 5000 }) / DEG;
          return q;
        }, 'start'),
        cell(fmtDeg(p.goal[i]), `goal angle of joint ${i + 1} (degrees)`, (t, q) => {
          q.goal[i] = parseRanged(t, `goal angle of joint ${i + 1}`, { min: -5000, max: 5000 }) / DEG;
          return q;
        }, 'goal'),
      );
      rows.push(tr);
    }
    this.rows.replaceChildren(...rows);
  }

  private renderObstacles(p: Problem): void {
    const items = p.obstacles.map((o, i) => {
      const li = document.createElement('li');
      const what = document.createElement('span');
      what.className = 'what';
      const [x, y] = o.centre.map((v) => v.toFixed(3));
      what.textContent =
        o.kind === 'circle'
          ? `${i + 1}. disc at (${x}, ${y}) m, radius ${o.size[0].toFixed(3)} m`
          : `${i + 1}. box at (${x}, ${y}) m, ${(2 * o.size[0]).toFixed(3)} × ${(2 * o.size[1]).toFixed(3)} m`;
      const del = removeButton(`remove obstacle ${i + 1}`, () => this.edit('obstacles', null, (q) => ({ ...q, obstacles: q.obstacles.filter((_, j) => j !== i) })));
      li.append(what, del);
      return li;
    });
    this.obstacleList.replaceChildren(...orNone(items));
  }

  private renderVia(p: Problem): void {
    const items: HTMLLIElement[] = [];
    p.via_points.forEach((v, i) => {
      const li = document.createElement('li');
      const what = document.createElement('span');
      what.className = 'what';
      what.textContent =
        v.kind === 'end-effector' ? `${i + 1}. end effector at (${v.x.toFixed(3)}, ${v.y.toFixed(3)}) m, t =` : `${i + 1}. joints (${v.q.map((x) => fmtDeg(x)).join('°, ')}°), t =`;
      const time = document.createElement('input');
      time.type = 'text';
      time.inputMode = 'decimal';
      time.value = String(v.time);
      time.setAttribute('aria-label', `time of via-point ${i + 1} (s)`);
      time.addEventListener('change', () =>
        this.edit('via', time, (q) => {
          const t = parseRanged(time.value, `time of via-point ${i + 1}`, { above: 0 });
          if (!(t < q.horizon)) throw new InputError(`time of via-point ${i + 1} must be inside (0, T = ${q.horizon}) s`);
          q.via_points[i] = { ...q.via_points[i], time: t };
          return q;
        }),
      );
      const unit = document.createElement('span');
      unit.textContent = 's';
      const del = removeButton(`remove via-point ${i + 1}`, () => this.edit('via', null, (q) => ({ ...q, via_points: q.via_points.filter((_, j) => j !== i) })));
      li.append(what, time, unit, del);
      items.push(li);
    });
    this.viaList.replaceChildren(...orNone(items));
  }
}

/** A list's items, or a single "None." item for an empty list. */
function orNone(items: HTMLLIElement[]): HTMLLIElement[] {
  if (items.length > 0) return items;
  const li = document.createElement('li');
  li.className = 'empty';
  li.textContent = 'None.';
  return [li];
}

/** A list item's small Remove button. */
function removeButton(label: string, remove: () => void): HTMLButtonElement {
  const del = document.createElement('button');
  del.type = 'button';
  del.className = 'btn small';
  del.textContent = 'Remove';
  del.setAttribute('aria-label', label);
  del.addEventListener('click', remove);
  return del;
}
