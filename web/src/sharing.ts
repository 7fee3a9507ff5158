// What leaves the page: the shown trajectory (the focused run at the shown
// iteration) as the crate's JSON file or as CSV, the arm canvas as PNG, and
// the page's link (copied, or "Open full page" from an embed).

import { export_json } from '../pkg/spacetime.js';
import type { Controls } from './controls';
import { el } from './dom';
import { iterateAt } from './runs';
import type { Page } from './state';

function download(blob: Blob, name: string): void {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}

/**
 * The CLI's CSV layout (crate/src/export.rs): header `t,q1..qm,qd1..qdm,u1..un`
 * (m = nx / 2), one row per state, the last (t = T) without torques. Numbers
 * are JavaScript's shortest round-trip form, so they read back to the bits.
 */
export function csv(xs: Float64Array, us: Float64Array, nx: number, nu: number, dt: number): string {
  const nq = nx / 2;
  const names = (k: string, n: number) => Array.from({ length: n }, (_, i) => `${k}${i + 1}`);
  const rows = [['t', ...names('q', nq), ...names('qd', nq), ...names('u', nu)].join(',')];
  const steps = us.length / nu;
  for (let t = 0; t <= steps; t++) {
    const u = t < steps ? Array.from(us.subarray(t * nu, (t + 1) * nu)) : Array<string>(nu).fill('');
    rows.push([t * dt, ...xs.subarray(t * nx, (t + 1) * nx), ...u].join(','));
  }
  return `${rows.join('\n')}\n`;
}

/** Connects the export buttons and the links; `drawArm` draws the arm canvas now. */
export function connectSharing(page: Page, canvas: HTMLCanvasElement, controls: Controls, drawArm: () => void): void {
  const exportTrajectory = (kind: 'json' | 'csv') => {
    const fr = page.focusRun();
    const it = fr ? iterateAt(fr, page.shownIteration()) : null;
    if (!fr || !it) {
      controls.showErrors([{ field: 'general', param: '', message: 'Nothing to export yet.' }]);
      return;
    }
    // The multipliers belong to the run's last iterate only.
    const last = fr.done && it === fr.iterates[fr.iterates.length - 1];
    const text =
      kind === 'json'
        ? export_json(page.runs!.problem, it.xs, it.us, last ? fr.multipliers : null)
        : csv(it.xs, it.us, fr.nx, fr.nu, fr.dt);
    download(new Blob([text], { type: kind === 'json' ? 'application/json' : 'text/csv' }), `spacetime-${fr.solver}-iteration${it.iteration}.${kind}`);
  };
  el('export-json').addEventListener('click', () => exportTrajectory('json'));
  el('export-csv').addEventListener('click', () => exportTrajectory('csv'));
  el('export-png').addEventListener('click', () => {
    drawArm();
    canvas.toBlob((b) => b && download(b, 'spacetime-arm.png'), 'image/png');
  });
  const copy = el<HTMLButtonElement>('copy-link');
  copy.addEventListener('click', async () => {
    try {
      await navigator.clipboard.writeText(location.href);
      copy.textContent = 'Link copied';
    } catch {
      window.prompt('Copy this link:', location.href);
    }
    setTimeout(() => (copy.textContent = 'Copy link'), 1500);
  });
  const full = new URL(location.href);
  full.searchParams.delete('embed');
  el<HTMLAnchorElement>('open-full').href = full.toString();
  if (page.settings.embed) el('canvas-hint').hidden = true;
}
