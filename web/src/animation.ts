// The animation loop: once per animation frame it advances the player (or,
// in live mode, the world's clock) and redraws the invalid canvases. While
// the player runs, the plots follow its time marker at about 30 Hz.

import type { LiveMode } from './live';
import type { Page } from './state';

/** Longest wall time one frame may advance the player, s. */
const MAX_WALL = 0.1;
const PLOT_INTERVAL_MS = 33;

/** Runs the loop until the returned function is called. */
export function animate(page: Page, live: Pick<LiveMode, 'active' | 'frame'>): () => void {
  let running = true;
  let last = performance.now();
  let lastPlot = 0;
  const loop = (now: number) => {
    const wall = Math.min(MAX_WALL, (now - last) / 1000);
    last = now;
    if (live.active) {
      live.frame(now);
      page.invalidate('arm');
      page.drawCanvases(['arm']);
    } else {
      page.tick(wall);
      if (page.player.playing && now - lastPlot > PLOT_INTERVAL_MS) page.invalidate('plots');
      if (page.drawCanvases().includes('plots')) lastPlot = now;
    }
    if (running) requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
  return () => {
    running = false;
  };
}
