// Wiring: loads the wasm package (presets, validation, inverse kinematics,
// search starts and export on the page), reads the page state from the URL,
// and connects the state to its views, the solver and engine workers and the
// search pool to the state, and the form, the canvas, the transport and the
// keyboard to the actions. The engine worker (live mode, "play in the
// engine") and the search pool start only on first use.

import init, * as wasm from '../pkg/spacetime.js';
import { Actions } from './actions';
import { animate } from './animation';
import { Controls } from './controls';
import { el } from './dom';
import { ArmView } from './draw';
import { Engine } from './engine';
import { EnginePlay } from './engine_play';
import { LiveMode } from './live';
import { pageSolver } from './page_solver';
import { CanvasPointer } from './pointer';
import { normalise, presets as packagePresets, validateProblem } from './problem';
import { drawArm } from './scene';
import { SearchPanel } from './search_panel';
import { SearchPool } from './search_pool';
import { connectSharing } from './sharing';
import { SolvePlots } from './solve_plots';
import { Page } from './state';
import { StatusLine } from './status';
import { exposeStartupFailure, exposeTestHooks } from './test_hooks';
import { Transport } from './transport';
import { DEFAULT_SOLVER } from './types';
import { parseSearch, type PageState } from './url';

async function main(): Promise<void> {
  await init({ module_or_path: new URL('./spacetime_bg.wasm', import.meta.url) });
  const version = wasm.version();
  el('version').textContent = `spacetime ${version} (wasm)`;
  const presets = packagePresets();
  const validate = validateProblem;

  const defaults: PageState = { preset: 'seed', solver: DEFAULT_SOLVER, problem: normalise(presets.find((p) => p.name === 'seed')!.problem), embed: false, camera: 'follow' };
  const parsed = parseSearch(location.search, presets, validate, defaults);
  const page = new Page(parsed.state);
  if (page.settings.embed) document.body.classList.add('embed');

  // ---- workers ------------------------------------------------------------
  const solver = pageSolver(page);
  const engine = new Engine(
    (m) => {
      live.onMessage(m);
      if (enginePlay.onMessage(m)) page.playFinalFromStart();
      page.invalidate('arm');
    },
    (message) => {
      page.setNotice([`The engine failed: ${message}. Its worker will be restarted.`]);
      live.crashed(message);
      enginePlay.failed(message);
    },
  );
  const live = new LiveMode(engine);
  const enginePlay = new EnginePlay(engine, el('engine-result'));
  const pool = new SearchPool(
    (problem, k) => {
      const g = wasm.multistart_guess(problem, k);
      return { xs: Float64Array.from(g.xs), us: Float64Array.from(g.us), multipliers: null };
    },
    (s, a) => {
      page.setSearch(s);
      if (a.error) page.setNotice([`Start ${a.k} of the search failed: ${a.error}. Its worker was replaced; the search goes on.`]);
    },
  );
  const actions = new Actions(page, solver, live, enginePlay, presets, validate, true, pool);

  // ---- views --------------------------------------------------------------
  const canvas = el<HTMLCanvasElement>('arm');
  const view = new ArmView(canvas, () => page.invalidate('arm'));
  const controls = new Controls(actions, presets);
  const status = new StatusLine();
  const plots = new SolvePlots();
  const search = new SearchPanel(actions);
  const transport = new Transport(page, () => actions.replay());
  const notice = el('notice');
  page.show('form', () => controls.render(page.settings, page.focus));
  page.show('status', () => status.render(page));
  page.show('notice', () => {
    notice.textContent = page.notice.join('\n');
    notice.hidden = page.notice.length === 0;
  });
  page.show('arm', () => {
    drawArm(view, page, live, enginePlay);
    page.frames++;
    if (!live.active) transport.render();
  });
  page.show('plots', () => plots.render(page));
  page.show('search', () => search.render(page));
  controls.showErrors(parsed.errors);
  page.setNotice(parsed.errors.map((e) => e.message));

  // ---- input --------------------------------------------------------------
  new CanvasPointer(canvas, view, page, actions, live);
  connectSharing(page, canvas, controls, () => page.redraw('arm'));
  const liveToggle = el<HTMLButtonElement>('live-toggle');
  liveToggle.addEventListener('click', () => actions.setLive(!live.active));
  el<HTMLButtonElement>('engine-play').addEventListener('click', () => actions.playInEngine());
  el<HTMLButtonElement>('cancel-solve').addEventListener('click', () => actions.cancel());
  el<HTMLButtonElement>('restart-pd').addEventListener('click', () => actions.restartFromPd());
  const follow = el<HTMLInputElement>('camera-follow');
  follow.addEventListener('change', () => actions.setCamera(follow.checked ? 'follow' : 'fixed'));
  const dragStart = el<HTMLSelectElement>('drag-start');
  dragStart.addEventListener('change', () => actions.setDragStart(dragStart.value === 'pd' ? 'pd' : 'answer'));
  document.addEventListener('keydown', (e) => {
    if (e.key === 'Escape' && page.solving()) actions.cancel();
  });

  exposeTestHooks({ page, version, canvas, view, solver, engine, live, enginePlay, plots, actions, pool });
  page.ready = true;
  actions.solve('tour');
  page.invalidate();
  animate(page, live);
}

main().catch((e) => {
  const msg = e instanceof Error ? e.message : String(e);
  const status = document.getElementById('status');
  if (status) {
    status.textContent = `The page could not start: ${msg}`;
    status.dataset.status = 'error';
  }
  exposeStartupFailure(msg);
  console.error(e);
});
