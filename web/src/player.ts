// The playback position within a solve: which iteration is shown (k) and
// the time t within that iteration's trajectory.
//
// Playback modes:
//   tour    the report's video: the PD guess (iteration 0) at real speed, then
//           successive iterations quickly (a dozen at most are shown), then
//           the final answer, looping; earlier iterations fade as a trail.
//   follow  always the newest iteration (used while dragging, and after a tour).
//   manual  the iteration the user stepped to.

import type { RunSet } from './runs';

export type Mode = 'tour' | 'follow' | 'manual';

export class Player {
  mode: Mode = 'tour';
  /** Shown iteration number. */
  k = 0;
  /** Time within the trajectory, s. */
  t = 0;
  playing = true;
  speed = 1;

  reset(mode: Mode): void {
    this.mode = mode;
    this.k = mode === 'follow' ? Number.MAX_SAFE_INTEGER : 0;
    if (mode === 'tour') this.t = 0;
    this.playing = true;
  }

  /** Advances by `wall` seconds; returns true if the frame changed. */
  tick(wall: number, set: RunSet | null, horizon: number): boolean {
    if (!set) return false;
    const maxK = set.maxIteration();
    if (this.mode === 'follow') this.k = maxK;
    if (!this.playing) return false;
    const stored = set.storedIterations();
    const isFinal = this.k >= maxK && set.allDone();
    let rate = this.speed;
    if (this.mode === 'tour' && this.k > 0 && !isFinal) rate = Math.max(this.speed, horizon / 0.7);
    this.t += wall * rate;
    if (this.t >= horizon) {
      if (this.mode === 'tour') {
        const later = stored.filter((k) => k > this.k);
        if (later.length > 0) {
          const stride = Math.max(1, Math.ceil(stored.length / 12));
          this.k = later[Math.min(later.length - 1, stride - 1)];
        } else if (set.allDone()) {
          this.mode = 'follow';
        }
        this.t = 0;
      } else {
        this.t %= horizon;
      }
    }
    return true;
  }

  /** The shown iteration, clamped to what exists. */
  shown(set: RunSet | null): number {
    if (!set) return 0;
    return Math.min(this.k, set.maxIteration());
  }

  step(set: RunSet | null, dir: 1 | -1): void {
    if (!set) return;
    const stored = set.storedIterations();
    const k = this.shown(set);
    const next = dir > 0 ? stored.find((x) => x > k) : [...stored].reverse().find((x) => x < k);
    if (next !== undefined) this.k = next;
    this.mode = 'manual';
  }
}
