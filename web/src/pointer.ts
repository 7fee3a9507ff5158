// The arm canvas under the pointer (mouse, pen or touch): dragging a goal
// handle moves the goal (the end effector through the wasm inverse
// kinematics, a joint handle turns one link) and solves as it goes; a click
// adds an end-effector via-point at the scrubber's time, a click on a
// via-point removes it. In live mode a press on a link pushes it until
// released.

import { inverse_kinematics } from '../pkg/spacetime.js';
import type { Actions } from './actions';
import type { ArmView, Handle } from './draw';
import type { LiveMode } from './live';
import { jointPositions, links, normalise, problemJson, reach, round, wrapAngle } from './problem';
import type { Page } from './state';

interface Press {
  x: number;
  y: number;
  handle: Handle | null;
  moved: boolean;
}

export class CanvasPointer {
  private press: Press | null = null;
  /** The newest goal of a drag, not yet solved. */

  constructor(
    private readonly canvas: HTMLCanvasElement,
    private readonly view: ArmView,
    private readonly page: Page,
    private readonly actions: Actions,
    private readonly live: Pick<LiveMode, 'active' | 'pushing' | 'linkAt' | 'startPush' | 'movePush' | 'endPush'>,
  ) {
    canvas.addEventListener('pointerdown', (e) => this.down(e));
    canvas.addEventListener('pointermove', (e) => this.move(e));
    canvas.addEventListener('pointerup', (e) => this.end(e, false));
    canvas.addEventListener('pointercancel', (e) => this.end(e, true));
    canvas.addEventListener('pointerleave', () => {
      if (!page.dragging && page.hover) {
        page.setHover(null);
        this.setCursor(null);
      }
    });
  }

  private setCursor(h: Handle | null): void {
    const dragging = this.page.dragging;
    this.canvas.classList.toggle('grab', !!h && h.kind !== 'via' && !dragging);
    this.canvas.classList.toggle('grabbing', !!dragging);
    this.canvas.classList.toggle('remove', h?.kind === 'via');
  }

  private down(e: PointerEvent): void {
    const { canvas, view, page, live } = this;
    if (page.settings.embed || (e.pointerType === 'mouse' && e.button !== 0)) return;
    canvas.focus({ preventScroll: true });
    const h = view.hit(e.clientX, e.clientY);
    if (live.active && (!h || h.kind === 'via')) {
      const link = live.linkAt((q) => view.hitLink(page.settings.problem.chain, q, e.clientX, e.clientY));
      if (link !== null) {
        live.startPush(link, view.toWorld(e.clientX, e.clientY));
        canvas.setPointerCapture(e.pointerId);
        canvas.classList.add('grabbing');
      }
      e.preventDefault();
      return;
    }
    this.press = { x: e.clientX, y: e.clientY, handle: h, moved: false };
    if (h && h.kind !== 'via') {
      view.hold();
      page.setDragging(h);
      canvas.setPointerCapture(e.pointerId);
      this.setCursor(h);
    }
    e.preventDefault();
  }

  private move(e: PointerEvent): void {
    const { view, page, live } = this;
    if (live.pushing) {
      live.movePush(view.toWorld(e.clientX, e.clientY));
      return;
    }
    const pr = this.press;
    if (pr && Math.hypot(e.clientX - pr.x, e.clientY - pr.y) > 4) pr.moved = true;
    if (page.dragging) {
      this.dragTo(page.dragging, e.clientX, e.clientY);
      return;
    }
    if (page.settings.embed) return;
    const h = view.hit(e.clientX, e.clientY);
    if (JSON.stringify(h) !== JSON.stringify(page.hover)) {
      page.setHover(h);
      this.setCursor(h);
    }
  }

  private end(e: PointerEvent, cancelled: boolean): void {
    const { canvas, page, live } = this;
    if (live.pushing) {
      live.endPush();
      canvas.classList.remove('grabbing');
      return;
    }
    const pr = this.press;
    this.press = null;
    const dragged = page.dragging;
    if (dragged) {
      page.setDragging(null);
      if (!cancelled && pr?.moved) this.dragTo(dragged, e.clientX, e.clientY);
      this.actions.endDrag();
      this.setCursor(page.hover);
      return;
    }
    if (cancelled || !pr || pr.moved || page.settings.embed || live.active) return;
    if (pr.handle?.kind === 'via') this.removeVia(pr.handle.index);
    else this.addVia(e.clientX, e.clientY);
  }

  /**
   * Sets the goal the pointer points at and solves for it at once: browsers
   * deliver pointer moves once per frame, and the worker lets a burst of
   * solves settle on the newest, so waiting for the next frame here would
   * only add to the drag's latency (7 ms of a 31 ms median on seed, measured
   * by tests/page/bench_drag.mjs).
   */
  private dragTo(h: Handle, clientX: number, clientY: number): void {
    const p = normalise(this.page.settings.problem);
    const n = links(p);
    const [x, y] = this.view.toWorld(clientX, clientY);
    if (h.kind === 'ee') {
      const R = reach(p.chain);
      const d = Math.hypot(x, y);
      const s = d > R * 0.999 ? (R * 0.999) / d : 1;
      const q = inverse_kinematics(problemJson(p), Float64Array.from(p.goal.slice(0, n)), x * s, y * s);
      for (let j = 0; j < n; j++) p.goal[j] = round(q[j], 4);
    } else if (h.kind === 'obstacle' || h.kind === 'obstacle-size') {
      const o = p.obstacles[h.index];
      if (!o) return;
      const [cx, cy] = o.centre;
      if (h.kind === 'obstacle') o.centre = [round(x, 3), round(y, 3)];
      else if (o.kind === 'circle') o.size = [Math.max(0.01, round(Math.hypot(x - cx, y - cy), 3))];
      else o.size = [Math.max(0.005, round(Math.abs(x - cx), 3)), Math.max(0.005, round(Math.abs(y - cy), 3))];
      const err = this.actions.commit(p, 'obstacles', 'follow', true);
      if (err) this.page.setNotice([err]);
      return;
    } else if (h.kind === 'landing') {
      p.goal[0] = round(x, 3);
      const err = this.actions.commit(p, 'landing', 'follow', true);
      if (err) this.page.setNotice([err]);
      return;
    } else if (h.kind === 'joint') {
      const pts = jointPositions(p.chain, p.goal);
      const i = h.link;
      let phi = 0;
      for (let j = 0; j <= i; j++) phi += p.goal[j];
      const target = Math.atan2(y - pts[i][1], x - pts[i][0]);
      p.goal[i] = round(p.goal[i] + wrapAngle(target - phi), 4);
    } else {
      return;
    }
    const err = this.actions.commit(p, 'goal', 'follow', true);
    if (err) this.page.setNotice([err]);
  }

  private removeVia(i: number): void {
    const p = normalise(this.page.settings.problem);
    p.via_points.splice(i, 1);
    this.page.setHover(null);
    const err = this.actions.commit(p, 'via');
    if (err) this.page.setNotice([err]);
  }

  /** An end-effector via-point at the scrubber's time, rounded to a step. */
  private addVia(clientX: number, clientY: number): void {
    const page = this.page;
    const p = normalise(page.settings.problem);
    const [x, y] = this.view.toWorld(clientX, clientY);
    // A character's end effector (its last body's far end) goes anywhere its floating root does.
    const R = p.tree ? Infinity : reach(p.chain);
    if (Math.hypot(x, y) > R) {
      page.setNotice([`That point is out of reach (the arm reaches ${R.toFixed(2)} m); via-point not added.`]);
      return;
    }
    const dt = p.horizon / p.steps;
    const step = Math.max(1, Math.min(p.steps - 1, Math.round(page.player.t / dt)));
    if (p.steps < 2) {
      page.setNotice(['A via-point needs N ≥ 2.']);
      return;
    }
    p.via_points.push({ time: round(step * dt, 9), kind: 'end-effector', x: round(x, 3), y: round(y, 3) });
    const err = this.actions.commit(p, 'via');
    page.setNotice(err ? [`Via-point not added: ${err}`] : []);
  }
}
