// The playback strip and its keys: play/pause, replay, iteration steps,
// "Final", the time scrubber and the speed; and its labels, redrawn with the
// arm (the scrubber's position, the time, the shown iteration).

import { el, type Root } from './dom';
import type { Page } from './state';

export class Transport {
  private readonly scrub: HTMLInputElement;
  private readonly timeLabel: HTMLElement;
  private readonly iterLabel: HTMLElement;
  private readonly play: HTMLButtonElement;
  private readonly page: Page;

  /** `replay`: ↺, which shows the finished tour again or solves again; `root` holds the strip and hears its keys. */
  constructor(page: Page, replay: () => void, root: Root = document) {
    this.scrub = el<HTMLInputElement>('scrub', root);
    this.timeLabel = el('time-label', root);
    this.iterLabel = el('iter-label', root);
    this.play = el<HTMLButtonElement>('play', root);
    this.page = page;
    this.play.addEventListener('click', () => page.togglePlay());
    el('tour', root).addEventListener('click', replay);
    el('iter-prev', root).addEventListener('click', () => page.stepIteration(-1));
    el('iter-next', root).addEventListener('click', () => page.stepIteration(1));
    el('final', root).addEventListener('click', () => page.toFinal());
    this.scrub.addEventListener('input', () => page.seek((Number(this.scrub.value) / 1000) * page.settings.problem.horizon));
    el<HTMLSelectElement>('speed', root).addEventListener('change', (e) => page.setSpeed(Number((e.target as HTMLSelectElement).value) || 1));
    root.addEventListener('keydown', (e) => this.key(e as KeyboardEvent));
  }

  private key(e: KeyboardEvent): void {
    const t = e.target as HTMLElement | null;
    if (t && (t.tagName === 'INPUT' || t.tagName === 'SELECT' || t.tagName === 'TEXTAREA') && t.id !== 'scrub') return;
    if (e.altKey || e.ctrlKey || e.metaKey) return;
    const page = this.page;
    if (e.key === ' ' || e.code === 'Space') {
      if (t && t.tagName === 'BUTTON') return; // the button's own click
      e.preventDefault();
      page.togglePlay();
    } else if (e.key === 'ArrowRight' || e.key === 'ArrowLeft') {
      e.preventDefault();
      const dir = e.key === 'ArrowRight' ? 1 : -1;
      if (e.shiftKey) page.stepTime(dir);
      else page.stepIteration(dir);
    } else if (e.key === 'End') {
      e.preventDefault();
      page.toFinal();
    } else if (e.key === 'Home') {
      e.preventDefault();
      page.toStart();
    }
  }

  render(): void {
    const page = this.page;
    const runs = page.runs;
    const T = page.settings.problem.horizon;
    const t = page.player.t;
    const k = page.shownIteration();
    this.scrub.value = String(Math.round((t / T) * 1000));
    this.timeLabel.textContent = `t = ${t.toFixed(2)} s`;
    const maxK = runs?.maxIteration() ?? 0;
    const start = runs && runs.warm.has(page.focus) ? runs.startName : 'PD guess';
    this.iterLabel.textContent = runs && runs.list().some((r) => r.iterates.length) ? `iteration ${k} / ${maxK}${k === 0 ? ` (${start})` : ''}` : 'iteration –';
    this.play.textContent = page.player.playing ? '❚❚' : '▶';
  }
}
