// The element's shadow tree: the status line with Cancel and the link to the
// full page, the notice, the solver and preset choices, the arm canvas and
// the playback strip. The ids are those of index.html, so the page's
// components find their parts in the shadow root as they do in the page;
// the classes full-only and the strip are shown by the controls level
// (spacetime_demo.css). Built element by element: no markup is parsed.

type Attrs = Record<string, string>;

function h<K extends keyof HTMLElementTagNameMap>(tag: K, attrs: Attrs = {}, ...children: (Node | string)[]): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  e.append(...children);
  return e;
}

const button = (id: string, text: string, title: string, cls = 'btn') => h('button', { type: 'button', id, class: cls, title, 'aria-label': title }, text);

export function demoTree(): HTMLElement {
  return h(
    'div',
    { class: 'demo', part: 'demo' },
    h(
      'div',
      { class: 'status-row' },
      h('div', { id: 'status', class: 'status', 'aria-live': 'polite' }, 'Loading the solvers…'),
      h('button', { type: 'button', id: 'cancel-solve', class: 'btn small full-only', title: 'Stop the solve at its next iteration (Esc)', disabled: '' }, 'Cancel'),
      h('a', { id: 'open-full', class: 'btn ghost small', target: '_blank', rel: 'noopener', title: 'This problem on the full page: the form, the plots, live mode' }, 'Open full page ↗'),
    ),
    h('div', { id: 'notice', class: 'notice', role: 'alert', hidden: '' }),
    h(
      'div',
      { class: 'choices full-only' },
      h('label', {}, 'Solver', h('select', { id: 'solver' })),
      h('label', {}, 'Preset', h('select', { id: 'preset' })),
    ),
    h(
      'div',
      { class: 'canvas-wrap' },
      h('canvas', { id: 'arm', tabindex: '0', 'aria-label': 'The arm: start and goal ghosts, the end-effector path and the animated motion of each iteration' }),
    ),
    h(
      'div',
      { class: 'transport', role: 'group', 'aria-label': 'Playback' },
      button('play', '❚❚', 'Play or pause (space)', 'btn icon'),
      button('tour', '↺', 'Replay the iterations from their start', 'btn icon full-only'),
      button('iter-prev', '◀', 'Previous iteration (←)', 'btn icon'),
      h('span', { id: 'iter-label', class: 'iter-label' }, 'iteration –'),
      button('iter-next', '▶', 'Next iteration (→)', 'btn icon'),
      button('final', 'Final', 'Jump to the final answer (End)'),
      h('label', { class: 'scrub' }, h('input', { type: 'range', id: 'scrub', min: '0', max: '1000', step: '1', value: '0', 'aria-label': 'Time within the trajectory' })),
      h('span', { id: 'time-label', class: 'time-label' }, 't = 0.00 s'),
      h(
        'select',
        { id: 'speed', class: 'full-only', 'aria-label': 'Playback speed' },
        ...[
          ['0.25', '¼×'],
          ['0.5', '½×'],
          ['1', '1×'],
          ['2', '2×'],
        ].map(([value, text]) => h('option', value === '1' ? { value, selected: '' } : { value }, text)),
      ),
    ),
  );
}
