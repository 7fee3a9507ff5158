// The solver and preset choices of controls="full": the two selects of the
// page's form that fit in an element; the rest of the form stays on the
// full page.

import type { Actions } from '../actions';
import { el, type Root } from '../dom';
import { SOLVER_CHOICES, SOLVER_LABEL, type Preset, type SolverChoice } from '../types';
import type { PageState } from '../url';

export class Selectors {
  private readonly solver: HTMLSelectElement;
  private readonly preset: HTMLSelectElement;

  constructor(root: Root, actions: Actions, presets: Preset[]) {
    this.solver = el<HTMLSelectElement>('solver', root);
    this.preset = el<HTMLSelectElement>('preset', root);
    const option = (value: string, text: string) => Object.assign(document.createElement('option'), { value, textContent: text });
    this.solver.append(...SOLVER_CHOICES.map((s) => option(s, s === 'all' ? 'All four, overlaid' : SOLVER_LABEL[s])));
    this.preset.append(...presets.map((p) => option(p.name, p.name)));
    this.solver.addEventListener('change', () => actions.setSolver(this.solver.value as SolverChoice));
    this.preset.addEventListener('change', () => actions.loadPreset(this.preset.value));
  }

  render(s: PageState): void {
    this.solver.value = s.solver;
    this.preset.value = s.preset;
  }
}
