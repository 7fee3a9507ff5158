// The element's attributes are the page's URL parameters, read by the
// page's parser (url.ts), plus `controls`. HTML folds attribute names to
// lower case, which would merge `n` (links) with `N` (steps), so steps is
// the attribute `steps`; I, T, R and Q are written i, t, r, q (any case
// works in HTML). `embed` is not one: `controls` says what shows.

import { KNOWN } from '../url';

export type ControlsLevel = 'none' | 'playback' | 'full';
export const CONTROLS_LEVELS: readonly ControlsLevel[] = ['none', 'playback', 'full'];

const PARAMS = [...KNOWN].filter((p) => p !== 'embed');
const attributeOf = (param: string) => (param === 'N' ? 'steps' : param.toLowerCase());

/** Every attribute the element watches. */
export const OBSERVED: readonly string[] = [...PARAMS.map(attributeOf), 'controls'];

/** The query string the page would have for the element's attributes. */
export function searchOf(host: Element): string {
  const q = new URLSearchParams();
  for (const p of PARAMS) {
    const v = host.getAttribute(attributeOf(p));
    if (v !== null) q.set(p, v);
  }
  return q.toString();
}

/** A parser message about URL parameter `param`, reworded for the attribute it came from. */
export function attributeMessage(param: string, message: string): string {
  const prefix = `URL parameter ${param}:`;
  if (param && message.startsWith(prefix)) return `attribute ${attributeOf(param)}:${message.slice(prefix.length)}`;
  return message.replace(/^URL problem rejected/, 'problem rejected');
}

/** The controls level, and a message if the attribute names none. */
export function controlsOf(host: Element): { level: ControlsLevel; error: string | null } {
  const v = host.getAttribute('controls');
  if (v === null || (CONTROLS_LEVELS as readonly string[]).includes(v)) return { level: (v as ControlsLevel | null) ?? 'playback', error: null };
  return { level: 'playback', error: `attribute controls: must be one of ${CONTROLS_LEVELS.join(', ')}, got “${v.slice(0, 40)}”` };
}
