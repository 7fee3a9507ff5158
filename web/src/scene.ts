// What the arm canvas shows, built from the page state: the shown iterate of
// every run at the player's time (one arm, or one per solver overlaid), a
// fading trail of earlier iterations, every answer of a search of this
// problem (faint, its best optimum highlighted), the engine's playbacks of
// the focused run, and a banner when the focused run failed. Live mode shows the world
// instead.

import type { ArmView, GroundForces, Scene, TrailEntry } from './draw';
import { modelOf } from './figure';
import { contactNames, forceAt, heldSteps, weight } from './ground_forces';
import type { EnginePlay } from './engine_play';
import type { LiveMode } from './live';
import { flights, type Flight } from './flight';
import { dof, hasLanding } from './problem';
import { iterateAt, type Iterate } from './runs';
import type { Page } from './state';
import { isConverged, reasonOf, SEARCH_BEST, SEARCH_FAINT, SOLVER_COLOUR, SOLVER_LABEL, type Problem } from './types';

export function drawArm(view: ArmView, page: Page, live: Pick<LiveMode, 'active' | 'scene'>, enginePlay: Pick<EnginePlay, 'arms'>): void {
  const p = page.settings.problem;
  const pointer = { hover: page.hover, active: page.dragging };
  if (live.active) {
    view.draw(live.scene({ model: modelOf(p), start: p.start, goal: p.goal, dt: 0, editable: true, ...pointer }));
    return;
  }
  const runs = page.runs;
  const t = page.player.t;
  const k = page.shownIteration();
  const arms: Scene['arms'] = [];
  const trail: TrailEntry[] = [];
  const multi = (runs?.solvers.length ?? 1) > 1;
  const fr = page.focusRun();
  let forces: GroundForces | undefined;
  let flown: Flight[] | undefined;
  for (const r of runs?.list() ?? []) {
    if (r.error && r.iterates.length === 0) continue;
    const it = iterateAt(r, k);
    if (!it) continue;
    if (r === fr) {
      forces = groundForces(p, it, Math.floor(t / r.dt + 1e-9), arms.length);
      flown = flights(p, it.xs, r.nx);
    }
    arms.push({ xs: it.xs, nx: r.nx, at: t / r.dt, colour: multi ? SOLVER_COLOUR[r.solver] : '#1e293b', label: r.solver });
    if (!multi) {
      const earlier = r.iterates.filter((x) => x.iteration < it.iteration).slice(-6);
      earlier.forEach((x, i) => trail.push({ xs: x.xs, nx: r.nx, alpha: 0.12 + (0.45 * (i + 1)) / earlier.length, colour: '#64748b' }));
    }
  }
  trail.unshift(...searchPaths(page));
  if (fr && runs) arms.push(...enginePlay.arms(`${runs.id}/${fr.solver}`, t / fr.dt));
  let banner: string | null = null;
  if (fr?.error) banner = `${SOLVER_LABEL[fr.solver]}: ${fr.error}`;
  else if (fr?.done && fr.result && !isConverged(fr.result.status) && k >= (runs?.maxIteration() ?? 0)) {
    banner = `${SOLVER_LABEL[fr.solver]} ${fr.result.status}${reasonOf(fr.result) ? `: ${reasonOf(fr.result)}` : ''} (showing its last iterate)`;
  }
  view.draw({
    model: modelOf(p),
    start: p.start,
    goal: p.goal,
    via: p.via_points,
    ground: p.ground,
    obstacles: p.obstacles,
    margin: p.obstacle_margin,
    dt: p.horizon / p.steps,
    arms,
    trail,
    editable: !page.settings.embed && p.tree === null,
    landing: !page.settings.embed && hasLanding(p) ? p.goal[0] : undefined,
    obstaclesEditable: !page.settings.embed,
    banner,
    forces,
    flights: flown,
    follow: page.settings.camera === 'follow',
    ...pointer,
  });
}

/** Each ended start of the current search, faint, and the starts that reached its best optimum, bold. */
function searchPaths(page: Page): TrailEntry[] {
  const s = page.currentSearch();
  if (!s) return [];
  const best = new Set(s.optima()[0]?.starts ?? []);
  const nx = 2 * dof(page.settings.problem);
  const out: TrailEntry[] = [];
  for (const a of s.answers.values()) {
    if (a.xs.length === 0) continue;
    if (best.has(a.k)) out.push({ xs: a.xs, nx, alpha: 0.85, colour: SEARCH_BEST, width: 3 });
    else out.unshift({ xs: a.xs, nx, alpha: 0.2, colour: SEARCH_FAINT, width: 1.25 });
  }
  return out;
}

/** A character's held contact points at `step` of `it`, and their forces; undefined for an arm. */
function groundForces(p: Problem, it: Iterate, step: number, arm: number): GroundForces | undefined {
  const w = weight(p);
  if (it.forces.length === 0 || !(w > 0)) return undefined;
  const t = Math.max(0, Math.min(p.steps - 1, step));
  const nc = contactNames(p).length;
  const held = (heldSteps(p)[t] ?? []).map((contact) => ({ contact, force: forceAt(it, nc, t, contact) }));
  return { arm, weight: w, friction: p.friction, held };
}
