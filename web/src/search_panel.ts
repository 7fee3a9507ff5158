// The "Search many starts" panel: the count K (checked against the crate's
// limit), Search and Stop, the progress line, and the table of distinct
// optima; choosing a row shows that optimum.

import { el } from './dom';
import { limits } from './problem';
import { defaultWorkers } from './search_pool';
import type { Page } from './state';
import { InputError, parseRanged } from './url';

export interface SearchHost {
  /** Searches `k` starts on `workers` workers. */
  search(k: number, workers: number): void;
  stopSearch(): void;
  /** Shows the answer of start `k` of the current search. */
  showStart(k: number): void;
}

export class SearchPanel {
  private readonly k = el<HTMLInputElement>('search-k');
  private readonly error = el('search-error');
  private readonly run = el<HTMLButtonElement>('search-run');
  private readonly stop = el<HTMLButtonElement>('search-stop');
  private readonly progress = el('search-progress');
  private readonly table = el<HTMLTableElement>('search-table');
  private readonly rows = el('search-rows');

  constructor(host: SearchHost) {
    this.run.addEventListener('click', () => {
      try {
        const k = parseRanged(this.k.value, 'starts K', { min: 1, max: limits().max_starts, integer: true });
        this.setError('');
        host.search(k, defaultWorkers());
      } catch (e) {
        if (!(e instanceof InputError)) throw e;
        this.setError(e.message);
      }
    });
    this.stop.addEventListener('click', () => host.stopSearch());
    this.rows.addEventListener('click', (e) => {
      const k = (e.target as HTMLElement).closest('tr')?.dataset.start;
      if (k !== undefined) host.showStart(Number(k));
    });
    this.rows.addEventListener('keydown', (e) => {
      const k = (e.target as HTMLElement).closest('tr')?.dataset.start;
      if (k !== undefined && (e.key === 'Enter' || e.key === ' ')) {
        e.preventDefault();
        host.showStart(Number(k));
      }
    });
  }

  render(page: Page): void {
    const s = page.currentSearch();
    this.stop.disabled = !s || s.finished();
    if (!s) {
      this.progress.textContent = page.search ? 'The last search was of another problem.' : '';
      this.table.hidden = true;
      return;
    }
    const ended = s.answers.size;
    const workers = `${s.workers} worker${s.workers === 1 ? '' : 's'}`;
    const took = s.finishedAt === null ? '' : ` in ${((s.finishedAt - s.startedAt) / 1000).toFixed(2)} s`;
    this.progress.textContent = s.cancelled
      ? `Stopped after ${ended} of ${s.k} starts (${s.solver.toUpperCase()}, ${workers}).`
      : `${ended} of ${s.k} starts ended${took} (${s.solver.toUpperCase()}, ${workers}).`;
    const rows: HTMLTableRowElement[] = s.optima().map((o, i) => {
      const tr = document.createElement('tr');
      // The row shows the optimum's lowest-J start.
      tr.dataset.start = String(o.starts[0]);
      tr.tabIndex = 0;
      if (i === 0) tr.className = 'best';
      tr.setAttribute('aria-selected', String(s.shown !== null && o.starts.includes(s.shown)));
      tr.append(cell(fmtOptimum(o.cost)), cell(String(o.starts.length)), cell(list([...o.starts].sort((a, b) => a - b))));
      return tr;
    });
    const failed = s.unconverged();
    if (failed.length > 0) {
      const tr = document.createElement('tr');
      tr.className = 'unconverged';
      tr.append(cell('not converged'), cell(String(failed.length)), cell(list(failed)));
      rows.push(tr);
    }
    this.rows.replaceChildren(...rows);
    this.table.hidden = rows.length === 0;
  }

  private setError(message: string): void {
    this.error.textContent = message;
    if (message) this.k.setAttribute('aria-invalid', 'true');
    else this.k.removeAttribute('aria-invalid');
  }
}

function cell(text: string): HTMLTableCellElement {
  const td = document.createElement('td');
  td.textContent = text;
  return td;
}

/** Start numbers, the first few of a long list. */
function list(starts: number[]): string {
  return starts.length > 6 ? `${starts.slice(0, 6).join(', ')}, …` : starts.join(', ');
}

/** J to eight digits: distinct optima differ beyond SAME_OPTIMUM_RTOL (1e-6), so the table tells them apart. */
function fmtOptimum(v: number): string {
  return Math.abs(v) >= 1e8 ? v.toExponential(7) : v.toPrecision(8);
}
