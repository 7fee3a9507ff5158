// The contact schedule as a strip under the scrubber: one column per phase,
// as wide as its steps, and one lane per contact point, filled where the
// phase holds it. Dragging the boundary between two phases moves steps
// from one to the other (N stays: the horizon and dt do not change);
// clicking a cell toggles that contact in that phase. Each edit goes
// through the form's `edit`, which validates it, shows a refusal next to
// the strip and keeps the last valid problem.

import type { Phase, Problem } from './types';

/** An edit of the problem, as `Controls.edit` applies it to the 'phases' field. */
export type PhaseEdit = (f: (p: Problem) => Problem) => void;

/** The schedule with `steps` moved across boundary k (between phases k and k + 1); null if a phase would have no step. */
export function moveBoundary(phases: Phase[], k: number, steps: number): Phase[] | null {
  const a = phases[k].steps + steps;
  const b = phases[k + 1].steps - steps;
  if (!(a >= 1 && b >= 1)) return null;
  return phases.map((ph, i) => (i === k ? { ...ph, steps: a } : i === k + 1 ? { ...ph, steps: b } : ph));
}

/** The schedule with `contact` toggled in phase k, the contacts kept in the character's order. */
export function toggleContact(phases: Phase[], k: number, contact: string, order: string[]): Phase[] {
  return phases.map((ph, i) => {
    if (i !== k) return ph;
    const held = new Set(ph.contacts ?? []);
    if (held.has(contact)) held.delete(contact);
    else held.add(contact);
    return { ...ph, contacts: order.filter((c) => held.has(c)) };
  });
}

export class Timeline {
  /** The drag under way: boundary, pointer x where it started, steps moved so far. */
  private drag: { k: number; x0: number; moved: number } | null = null;
  private problem: Problem | null = null;

  constructor(
    private readonly strip: HTMLElement,
    private readonly edit: PhaseEdit,
  ) {
    strip.addEventListener('pointerdown', (e) => this.down(e));
    strip.addEventListener('pointermove', (e) => this.move(e));
    strip.addEventListener('pointerup', (e) => this.up(e));
    strip.addEventListener('pointercancel', () => {
      this.drag = null;
      if (this.problem) this.render(this.problem);
    });
  }

  /** Builds the strip for `p` (hidden for an arm). */
  render(p: Problem, phases: Phase[] = p.phases): void {
    this.problem = p;
    const strip = this.strip;
    strip.hidden = p.tree === null;
    strip.replaceChildren();
    if (p.tree === null) return;
    const contacts = (p.tree.contacts ?? []).map((c) => c.name);
    const total = phases.reduce((s, ph) => s + ph.steps, 0);
    const labels = document.createElement('div');
    labels.className = 'timeline-labels';
    for (const name of ['phase', ...contacts]) {
      const l = document.createElement('span');
      l.textContent = name;
      labels.append(l);
    }
    const track = document.createElement('div');
    track.className = 'timeline-track';
    phases.forEach((ph, k) => {
      const col = document.createElement('div');
      col.className = 'timeline-phase';
      col.style.flexGrow = String(ph.steps);
      col.dataset.phase = String(k);
      const head = document.createElement('span');
      head.className = 'timeline-name';
      head.textContent = `${ph.name} · ${ph.steps}`;
      head.title = `${ph.name}: ${ph.steps} steps, ${(ph.contacts ?? []).length ? (ph.contacts ?? []).join(', ') : 'flight'}`;
      col.append(head);
      for (const c of contacts) {
        const cell = document.createElement('button');
        cell.type = 'button';
        const on = (ph.contacts ?? []).includes(c);
        cell.className = on ? 'timeline-cell on' : 'timeline-cell';
        cell.dataset.phase = String(k);
        cell.dataset.contact = c;
        cell.setAttribute('aria-pressed', String(on));
        cell.title = `${c} ${on ? 'on the ground' : 'off the ground'} in ${ph.name}: click to toggle`;
        cell.addEventListener('click', () => this.edit((q) => ({ ...q, phases: toggleContact(q.phases, k, c, contacts) })));
        col.append(cell);
      }
      track.append(col);
      if (k + 1 < phases.length) {
        const handle = document.createElement('div');
        handle.className = 'timeline-boundary';
        handle.dataset.boundary = String(k);
        handle.title = `Drag: move steps between ${ph.name} and ${phases[k + 1].name} (N = ${total} stays)`;
        track.append(handle);
      }
    });
    strip.append(labels, track);
  }

  /** Steps per pixel of the track. */
  private stepsPerPixel(): number {
    const track = this.strip.querySelector<HTMLElement>('.timeline-track');
    const steps = this.problem?.phases.reduce((s, ph) => s + ph.steps, 0) ?? 0;
    const w = track?.getBoundingClientRect().width ?? 0;
    return w > 0 ? steps / w : 0;
  }

  private down(e: PointerEvent): void {
    const t = e.target as HTMLElement;
    if (!t.classList.contains('timeline-boundary') || !this.problem) return;
    e.preventDefault();
    this.strip.setPointerCapture(e.pointerId);
    this.drag = { k: Number(t.dataset.boundary), x0: e.clientX, moved: 0 };
  }

  private move(e: PointerEvent): void {
    const d = this.drag;
    if (!d || !this.problem) return;
    // Each of the two phases keeps at least one step.
    const phases = this.problem.phases;
    const raw = Math.round((e.clientX - d.x0) * this.stepsPerPixel());
    const moved = Math.max(1 - phases[d.k].steps, Math.min(phases[d.k + 1].steps - 1, raw));
    if (moved === d.moved) return;
    const next = moveBoundary(phases, d.k, moved);
    if (!next) return;
    d.moved = moved;
    // A preview: the problem changes (and is solved) when the drag ends.
    const p = this.problem;
    this.render(p, next);
    this.problem = p;
  }

  private up(e: PointerEvent): void {
    const d = this.drag;
    this.drag = null;
    if (!d || !this.problem) return;
    this.strip.releasePointerCapture(e.pointerId);
    if (d.moved === 0) return;
    const p = this.problem;
    this.edit((q) => {
      const next = moveBoundary(q.phases, d.k, d.moved);
      return next ? { ...q, phases: next } : q;
    });
    // Until the form shows the new problem (or, refused, the old one stays).
    this.render(p);
  }
}
