// Element look-ups and the small element builders the page's views share.
// Text goes in through textContent only, never as HTML.

/** Where `el` looks: the page, or the shadow root of a <spacetime-demo>. */
export type Root = Document | ShadowRoot;

/** The element with `id`; a missing one is a bug in index.html, so it throws. */
export function el<T extends HTMLElement = HTMLElement>(id: string, root: Root = document): T {
  const e = root.getElementById(id);
  if (!e) throw new Error(`missing #${id}`);
  return e as T;
}

/** A span with a class and a text. */
export function span(className: string, text: string): HTMLSpanElement {
  const s = document.createElement('span');
  s.className = className;
  s.textContent = text;
  return s;
}

/** A colour sample, as in a legend. */
export function swatch(colour: string): HTMLSpanElement {
  const s = document.createElement('span');
  s.className = 'swatch';
  s.style.background = colour;
  return s;
}
