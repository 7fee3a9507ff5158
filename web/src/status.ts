// The status line: one line per solver of the current solve (its state,
// iterations, J, terminal error, constraint violation, time and the
// solver's reason), whether the solve can be cancelled, and whether "play in
// the engine" has a converged answer to play.

import { el, span, swatch, type Root } from './dom';
import type { Page } from './state';
import { reasonOf, SOLVER_COLOUR, SOLVER_LABEL } from './types';

const fmtJ = (v: number) => (Number.isFinite(v) ? (Math.abs(v) >= 1e5 || Math.abs(v) < 1e-2 ? v.toExponential(4) : v.toPrecision(6)) : String(v));
const fmtE = (v: number) => (Number.isFinite(v) ? v.toExponential(1) : String(v));

export class StatusLine {
  private readonly out: HTMLElement;
  /** Absent where there is no engine (the <spacetime-demo> element). */
  private readonly enginePlay: HTMLButtonElement | null;
  private readonly cancel: HTMLButtonElement;

  constructor(root: Root = document) {
    this.out = el('status', root);
    this.enginePlay = root.getElementById('engine-play') as HTMLButtonElement | null;
    this.cancel = el<HTMLButtonElement>('cancel-solve', root);
  }

  render(page: Page): void {
    const runs = page.runs;
    const solvers = runs?.solvers ?? [];
    const lines: HTMLElement[] = solvers.map((s) => {
      const r = runs!.runs.get(s);
      const line = document.createElement('div');
      line.className = 'line';
      line.dataset.solver = s;
      const add = (cls: string, text: string) => line.append(span(cls, text));
      const name = span('solver', SOLVER_LABEL[s]);
      if (solvers.length > 1) name.prepend(swatch(SOLVER_COLOUR[s]));
      line.append(name);
      if (!r) {
        if (runs!.cancelled) add('state cancelled', 'cancelled');
        else add('state running', 'waiting');
      } else if (r.error) {
        add('state error', 'error');
        add('reason', r.error);
      } else {
        const res = r.result;
        const st = res ? (r.done ? res.status : 'running') : 'starting';
        add(`state ${st}`, st);
        if (res) {
          add('fig', `${res.iterations} iteration${res.iterations === 1 ? '' : 's'}`);
          add('fig', `J = ${fmtJ(res.cost)}`);
          add('fig', `terminal error ${fmtE(res.terminal_error)}`);
          add('fig', `violation ${fmtE(res.violation)}`);
          if (r.done) add('fig', `${res.solve_ms.toFixed(1)} ms`);
          if (reasonOf(res)) add('reason', reasonOf(res));
        }
      }
      return line;
    });
    if (lines.length === 0) {
      const d = document.createElement('div');
      d.textContent = 'No solve yet.';
      lines.push(d);
    }
    this.out.replaceChildren(...lines);
    this.out.dataset.status = page.status();
    if (this.enginePlay) this.enginePlay.disabled = !page.canPlayInEngine();
    this.cancel.disabled = !page.solving();
  }
}
