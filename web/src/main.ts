// Wiring: loads the wasm package (for presets, validation, inverse
// kinematics and export on the page), reads the problem from the URL, starts
// the solver worker, and connects the form, the canvas, the plots, the
// transport controls and the keyboard. Test hooks live in window.__spacetime.
// The engine worker (live mode, "play in the engine") starts only on first use.

import init, * as wasm from '../pkg/spacetime.js';
import { Controls } from './controls';
import { ArmView, type Handle, type Scene, type TrailEntry } from './draw';
import { Engine } from './engine';
import { EnginePlay, type EngineHooks } from './engine_play';
import { LiveMode, type LiveHooks } from './live';
import { JOINT_COLOURS, Plot, type Series } from './plots';
import { jointPositions, links, normalise, problemJson, reach, round, wrapAngle } from './problem';
import { iterateAt, Player, RunSet, type Mode, type Run } from './runs';
import type { FromWorker, Preset, Problem, Solver, SolverChoice, ToWorker } from './types';
import { SOLVER_COLOUR, SOLVER_LABEL, SOLVERS } from './types';
import { parseSearch, toSearch, type FieldError, type FieldKey, type PageState } from './url';

interface TestHooks {
  ready: boolean;
  version: string;
  solveId: number;
  solveCount: number;
  problem: string;
  solver: SolverChoice;
  /** Status of the focused run ("running" … "converged"); "idle" before any solve. */
  status: string;
  /** J of the focused run's latest iterate. */
  cost: number | null;
  results: Record<string, unknown>;
  finished: boolean;
  firstConvergedMs: number | null;
  frames: number;
  errors: string[];
  workerRestarts: number;
  iterationsReceived: number;
  embed: boolean;
  /** Client coordinates of a goal handle ('ee' or joint link index), for pointer tests. */
  handle: (which: 'ee' | number) => { x: number; y: number } | null;
  /**
   * Makes the solver worker's wasm code panic with `message`, so that tests
   * can check the panic path: the message shows in #notice (and
   * `errors`), and the worker is restarted (`workerRestarts`).
   */
  panicForTest: (message: string) => void;
  /** Live mode's state (world time, goal error, tick times, errors). */
  live: LiveHooks | null;
  /** "Play in the engine": status and both terminal errors. */
  engine: EngineHooks | null;
  /** Whether the engine worker (and its wasm) was ever started. */
  engineStarted: () => boolean;
  engineRestarts: number;
  /** Client coordinates of link `i`'s centre of mass in live mode, for pointer tests. */
  liveCom: (link: number) => { x: number; y: number } | null;
}

declare global {
  interface Window {
    __spacetime: TestHooks;
  }
}

const hooks: TestHooks = {
  ready: false,
  version: '',
  solveId: 0,
  solveCount: 0,
  problem: '',
  solver: 'ddp',
  status: 'idle',
  cost: null,
  results: {},
  finished: false,
  firstConvergedMs: null,
  frames: 0,
  errors: [],
  workerRestarts: 0,
  iterationsReceived: 0,
  embed: false,
  handle: () => null,
  panicForTest: () => {},
  live: null,
  engine: null,
  engineStarted: () => false,
  engineRestarts: 0,
  liveCom: () => null,
};
window.__spacetime = hooks;

function el<T extends HTMLElement>(id: string): T {
  const e = document.getElementById(id);
  if (!e) throw new Error(`missing #${id}`);
  return e as T;
}

const fmtJ = (v: number) => (Number.isFinite(v) ? (Math.abs(v) >= 1e5 || Math.abs(v) < 1e-2 ? v.toExponential(4) : v.toPrecision(6)) : String(v));
const fmtE = (v: number) => (Number.isFinite(v) ? v.toExponential(1) : String(v));

async function main(): Promise<void> {
  await init({ module_or_path: new URL('./spacetime_bg.wasm', import.meta.url) });
  hooks.version = wasm.version();
  el('version').textContent = `spacetime ${hooks.version} (wasm)`;
  const presets = wasm.presets() as Preset[];
  const validate = (p: Problem): string | null => {
    try {
      wasm.validate_problem(problemJson(p));
      return null;
    } catch (e) {
      return e instanceof Error ? e.message : String(e);
    }
  };

  const defaultState: PageState = { preset: 'seed', solver: 'ddp', problem: normalise(presets.find((p) => p.name === 'seed')!.problem), embed: false };
  const parsed = parseSearch(location.search, presets, validate, defaultState);
  const state: PageState = parsed.state;
  let focus: Solver = state.solver === 'all' ? 'ddp' : state.solver;
  hooks.embed = state.embed;
  if (state.embed) document.body.classList.add('embed');

  // ---- notices ----------------------------------------------------------
  const notice = el('notice');
  const showNotice = (lines: string[]) => {
    notice.textContent = lines.join('\n');
    notice.hidden = lines.length === 0;
    hooks.errors = lines;
  };

  // ---- views ------------------------------------------------------------
  const canvas = el<HTMLCanvasElement>('arm');
  let dirty = true;
  const view = new ArmView(canvas, () => (dirty = true));
  const plotCost = new Plot(el('plot-cost'), { title: 'Cost J (log scale)', log: true, xLabel: 'iteration' });
  const plotViol = new Plot(el('plot-violation'), { title: 'Constraint violation (log)', log: true, xLabel: 'iteration' });
  const plotU = new Plot(el('plot-u'), { title: 'Torques u(t)', xLabel: 't (s)' });
  const plotQ = new Plot(el('plot-q'), { title: 'Joint angles q(t)', xLabel: 't (s)' });

  const player = new Player();
  let runs: RunSet | null = null;

  // ---- engine worker: live mode and "play in the engine" ----------------------
  const engine = new Engine(
    (m) => {
      live.onMessage(m);
      if (enginePlay.onMessage(m)) {
        toFinal();
        player.t = 0;
        player.playing = true;
      }
      dirty = true;
    },
    (message) => {
      hooks.engineRestarts = engine.restarts;
      showNotice([`The engine failed: ${message}. Its worker will be restarted.`]);
      live.crashed(message);
      enginePlay.failed(message);
    },
  );
  const live = new LiveMode(engine);
  const enginePlay = new EnginePlay(engine, el('engine-result'));
  hooks.live = live.hooks;
  hooks.engine = enginePlay.hooks;
  hooks.engineStarted = () => engine.started;
  let worker: Worker;
  let nextId = 0;

  // ---- worker -------------------------------------------------------------
  const onWorker = (e: MessageEvent<FromWorker>) => {
    const m = e.data;
    if (m.type === 'ready') return;
    if (m.type === 'error' && m.fatal) {
      hooks.workerRestarts++;
      worker.terminate();
      startWorker();
      showNotice([`The solver failed: ${m.message}. The solver worker was restarted; change the problem or press ↺ to solve again.`]);
    }
    if (!runs || !runs.apply(m)) return;
    if (m.type === 'iteration') hooks.iterationsReceived++;
    if (m.type === 'done' && m.result.status === 'converged' && hooks.firstConvergedMs === null) hooks.firstConvergedMs = performance.now();
    if (player.mode === 'follow') player.k = runs.maxIteration();
    dirty = true;
    plotsDirty = true;
    renderStatus();
  };
  const startWorker = () => {
    worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
    worker.onmessage = onWorker;
    worker.onerror = (e) => {
      e.preventDefault();
      hooks.workerRestarts++;
      worker.terminate();
      showNotice([`The solver worker stopped (${e.message || 'error'}) and was restarted.`]);
      if (runs) runs.finished = true;
      renderStatus();
      startWorker();
    };
  };
  startWorker();

  const solve = (mode: Mode) => {
    const id = ++nextId;
    const solvers: Solver[] = state.solver === 'all' ? [...SOLVERS] : [state.solver];
    const json = problemJson(state.problem);
    runs = new RunSet(id, solvers, json);
    enginePlay.clear();
    player.reset(mode);
    hooks.solveId = id;
    hooks.solveCount++;
    hooks.problem = json;
    hooks.solver = state.solver;
    hooks.finished = false;
    hooks.status = 'running';
    hooks.cost = null;
    hooks.results = {};
    const msg: ToWorker = { type: 'solve', id, problem: json, solvers };
    worker.postMessage(msg);
    dirty = true;
    plotsDirty = true;
    renderStatus();
  };

  // ---- state changes --------------------------------------------------------
  const writeUrl = () => {
    if (state.embed) return;
    const url = `${location.pathname}?${toSearch(state)}${location.hash}`;
    history.replaceState(null, '', url);
  };

  const host = {
    commit: (p: Problem, _field: FieldKey, mode: Mode = 'tour'): string | null => {
      const err = validate(p);
      if (err !== null) return err;
      state.problem = normalise(p);
      writeUrl();
      controls.render(state, focus);
      // Live mode steers the engine instead; leaving it solves what changed.
      if (live.active) live.update(state.problem);
      else solve(mode);
      return null;
    },
    setSolver: (s: SolverChoice) => {
      state.solver = s;
      if (s !== 'all') focus = s;
      writeUrl();
      controls.render(state, focus);
      if (!live.active) solve('tour');
    },
    setFocus: (s: Solver) => {
      focus = s;
      dirty = true;
      plotsDirty = true;
      renderStatus();
    },
    loadPreset: (name: string) => {
      const p = presets.find((x) => x.name === name);
      if (!p) return;
      state.preset = name;
      controls.clearErrors();
      showNotice([]);
      host.commit(p.problem, 'preset');
    },
  };
  const controls = new Controls(host, presets);
  controls.render(state, focus);
  const urlErrors: FieldError[] = parsed.errors;
  controls.showErrors(urlErrors);
  showNotice(urlErrors.map((e) => e.message));

  // ---- status line ------------------------------------------------------------
  const statusEl = el('status');
  const enginePlayBtn = el<HTMLButtonElement>('engine-play');
  const focusRun = (): Run | null => runs?.runs.get(focus) ?? runs?.list()[0] ?? null;
  const renderStatus = () => {
    const lines: HTMLElement[] = [];
    const solvers: Solver[] = runs ? runs.solvers : [];
    for (const s of solvers) {
      const r = runs!.runs.get(s);
      const line = document.createElement('div');
      line.className = 'line';
      line.dataset.solver = s;
      const add = (cls: string, text: string) => {
        const span = document.createElement('span');
        span.className = cls;
        span.textContent = text;
        line.append(span);
        return span;
      };
      const name = add('solver', SOLVER_LABEL[s]);
      if (solvers.length > 1) {
        const sw = document.createElement('span');
        sw.className = 'swatch';
        sw.style.background = SOLVER_COLOUR[s];
        name.prepend(sw);
      }
      if (!r) {
        add('state running', 'waiting');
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
          if (r.done) add('fig', `${res.solve_ms.toFixed(1)} ms`);
          if (res.reason) add('reason', res.reason);
        }
      }
      lines.push(line);
    }
    if (lines.length === 0) {
      const d = document.createElement('div');
      d.textContent = 'No solve yet.';
      lines.push(d);
    }
    statusEl.replaceChildren(...lines);

    // Test hooks.
    const fr = focusRun();
    hooks.results = {};
    for (const r of runs?.list() ?? []) {
      hooks.results[r.solver] = { ...(r.result ?? {}), status: r.error ? 'error' : r.done ? r.result?.status : 'running', error: r.error, done: r.done };
    }
    hooks.status = !fr ? 'running' : fr.error ? 'error' : fr.done ? (fr.result?.status ?? 'error') : 'running';
    hooks.cost = fr?.result?.cost ?? null;
    hooks.finished = runs?.allDone() ?? false;
    statusEl.dataset.status = hooks.status;
    enginePlayBtn.disabled = !(fr && fr.done && !fr.error && fr.result?.status === 'converged' && fr.iterates.length > 0);
  };

  // ---- drawing --------------------------------------------------------------
  let plotsDirty = true;
  let hover: Handle | null = null;
  let dragging: Handle | null = null;
  const scrub = el<HTMLInputElement>('scrub');
  const timeLabel = el('time-label');
  const iterLabel = el('iter-label');
  const playBtn = el<HTMLButtonElement>('play');

  const frame = () => {
    const p = state.problem;
    if (live.active) {
      view.draw(live.scene({ chain: p.chain, start: p.start, goal: p.goal, dt: 0, editable: true, hover, active: dragging }));
      hooks.frames++;
      return;
    }
    const T = p.horizon;
    const dt = T / p.steps;
    const k = player.shown(runs);
    const arms: Scene['arms'] = [];
    const trail: TrailEntry[] = [];
    let banner: string | null = null;
    const list = runs?.list() ?? [];
    const multi = (runs?.solvers.length ?? 1) > 1;
    for (const r of list) {
      if (r.error && r.iterates.length === 0) continue;
      const it = iterateAt(r, k);
      if (!it) continue;
      arms.push({ xs: it.xs, nx: r.nx, at: player.t / r.dt, colour: multi ? SOLVER_COLOUR[r.solver] : '#1e293b', label: r.solver });
      if (!multi) {
        const earlier = r.iterates.filter((x) => x.iteration < it.iteration).slice(-6);
        earlier.forEach((x, i) => trail.push({ xs: x.xs, nx: r.nx, alpha: 0.12 + (0.45 * (i + 1)) / earlier.length, colour: '#64748b' }));
      }
    }
    const fr = focusRun();
    if (fr && runs) arms.push(...enginePlay.arms(`${runs.id}/${fr.solver}`, player.t / fr.dt));
    if (fr?.error) banner = `${SOLVER_LABEL[fr.solver]}: ${fr.error}`;
    else if (fr?.done && fr.result && fr.result.status !== 'converged' && k >= (runs?.maxIteration() ?? 0)) {
      banner = `${SOLVER_LABEL[fr.solver]} ${fr.result.status}${fr.result.reason ? `: ${fr.result.reason}` : ''} (showing its last iterate)`;
    }
    view.draw({
      chain: p.chain,
      start: p.start,
      goal: p.goal,
      via: p.via_points,
      dt,
      arms,
      trail,
      editable: !state.embed,
      hover,
      active: dragging,
      banner,
    });
    scrub.value = String(Math.round((player.t / T) * 1000));
    timeLabel.textContent = `t = ${player.t.toFixed(2)} s`;
    const maxK = runs?.maxIteration() ?? 0;
    iterLabel.textContent = runs && list.some((r) => r.iterates.length) ? `iteration ${k} / ${maxK}${k === 0 ? ' (PD guess)' : ''}` : 'iteration –';
    playBtn.textContent = player.playing ? '❚❚' : '▶';
    hooks.frames++;
  };

  const drawPlots = () => {
    const multi = (runs?.solvers.length ?? 1) > 1;
    const list = runs?.list() ?? [];
    const k = player.shown(runs);
    const conv = (pick: (r: Run) => number[]): Series[] =>
      list.map((r) => ({ x: r.history.iteration, y: pick(r), colour: multi ? SOLVER_COLOUR[r.solver] : '#2563eb', width: 1.75 }));
    const legend = multi ? list.map((r) => ({ label: SOLVER_LABEL[r.solver], colour: SOLVER_COLOUR[r.solver] })) : undefined;
    plotCost.draw({ series: conv((r) => r.history.cost), marker: k, legend });
    plotViol.draw({ series: conv((r) => r.history.violation), marker: k, legend });
    const fr = focusRun();
    const it = fr ? iterateAt(fr, k) : null;
    const p = state.problem;
    const n = links(p);
    const T = p.horizon;
    const jl = Array.from({ length: n }, (_, j) => ({ label: `${n > 4 ? '' : 'joint '}${j + 1}`, colour: JOINT_COLOURS[j] }));
    const suffix = multi && fr ? ` (${SOLVER_LABEL[fr.solver]})` : '';
    plotU.setTitle(`Torques u(t)${suffix}`);
    plotQ.setTitle(`Joint angles q(t)${suffix}`);
    if (!fr || !it) {
      plotU.draw({ series: [], xRange: [0, T] });
      plotQ.draw({ series: [], xRange: [0, T] });
      return;
    }
    const N = Math.floor(it.us.length / fr.nu);
    const tU = Float64Array.from({ length: N }, (_, i) => i * fr.dt);
    const tQ = Float64Array.from({ length: N + 1 }, (_, i) => i * fr.dt);
    const us: Series[] = [];
    const qs: Series[] = [];
    for (let j = 0; j < n; j++) {
      us.push({ x: tU, y: Float64Array.from({ length: N }, (_, i) => it.us[i * fr.nu + j]), colour: JOINT_COLOURS[j] });
      qs.push({ x: tQ, y: Float64Array.from({ length: N + 1 }, (_, i) => it.xs[i * fr.nx + j]), colour: JOINT_COLOURS[j] });
    }
    const hl = p.torque_limit ? [...new Set(p.torque_limit)].flatMap((u) => [{ y: u, colour: '#ef4444' }, { y: -u, colour: '#ef4444' }]) : [];
    plotU.draw({ series: us, hlines: hl, marker: player.t, xRange: [0, T], legend: jl });
    plotQ.draw({ series: qs, hlines: p.goal.slice(0, n).map((g, j) => ({ y: g, colour: JOINT_COLOURS[j], dash: [2, 4] })), marker: player.t, xRange: [0, T], legend: jl });
  };

  let lastTime = performance.now();
  let lastPlot = 0;
  const loop = (now: number) => {
    const wall = Math.min(0.1, (now - lastTime) / 1000);
    lastTime = now;
    if (live.active) {
      live.frame(now);
      frame();
      requestAnimationFrame(loop);
      return;
    }
    const kBefore = player.shown(runs);
    if (player.tick(wall, runs, state.problem.horizon)) dirty = true;
    if (player.shown(runs) !== kBefore) plotsDirty = true;
    if (dirty) {
      frame();
      dirty = false;
    }
    if (plotsDirty || (player.playing && now - lastPlot > 33)) {
      drawPlots();
      plotsDirty = false;
      lastPlot = now;
    }
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);

  // ---- transport ------------------------------------------------------------
  const togglePlay = () => {
    player.playing = !player.playing;
    dirty = true;
  };
  const stepIter = (dir: 1 | -1) => {
    player.step(runs, dir);
    dirty = true;
    plotsDirty = true;
  };
  const stepTime = (dir: 1 | -1) => {
    const dt = state.problem.horizon / state.problem.steps;
    player.playing = false;
    player.t = Math.max(0, Math.min(state.problem.horizon, (Math.round(player.t / dt) + dir) * dt));
    dirty = true;
    plotsDirty = true;
  };
  const toFinal = () => {
    player.mode = 'follow';
    player.k = runs?.maxIteration() ?? 0;
    dirty = true;
    plotsDirty = true;
  };
  const toStart = () => {
    player.mode = 'manual';
    player.k = 0;
    dirty = true;
    plotsDirty = true;
  };
  playBtn.addEventListener('click', togglePlay);
  el('tour').addEventListener('click', () => {
    if (runs && runs.allDone() && runs.list().every((r) => !r.error)) {
      player.reset('tour');
      dirty = true;
      plotsDirty = true;
    } else {
      solve('tour');
    }
  });
  el('iter-prev').addEventListener('click', () => stepIter(-1));
  el('iter-next').addEventListener('click', () => stepIter(1));
  el('final').addEventListener('click', toFinal);
  scrub.addEventListener('input', () => {
    player.playing = false;
    player.t = (Number(scrub.value) / 1000) * state.problem.horizon;
    dirty = true;
    plotsDirty = true;
  });
  el<HTMLSelectElement>('speed').addEventListener('change', (e) => {
    player.speed = Number((e.target as HTMLSelectElement).value) || 1;
  });
  document.addEventListener('keydown', (e) => {
    const t = e.target as HTMLElement | null;
    if (t && (t.tagName === 'INPUT' || t.tagName === 'SELECT' || t.tagName === 'TEXTAREA') && t.id !== 'scrub') return;
    if (e.altKey || e.ctrlKey || e.metaKey) return;
    if (e.key === ' ' || e.code === 'Space') {
      if (t && t.tagName === 'BUTTON') return; // the button's own click
      e.preventDefault();
      togglePlay();
    } else if (e.key === 'ArrowRight' || e.key === 'ArrowLeft') {
      e.preventDefault();
      const dir = e.key === 'ArrowRight' ? 1 : -1;
      if (e.shiftKey) stepTime(dir);
      else stepIter(dir);
    } else if (e.key === 'End') {
      e.preventDefault();
      toFinal();
    } else if (e.key === 'Home') {
      e.preventDefault();
      toStart();
    }
  });

  // ---- canvas pointer: drag goal, add/remove via-points -------------------------
  let press: { x: number; y: number; handle: Handle | null; moved: boolean } | null = null;
  let pendingGoal: Problem | null = null;
  let dragFrame = 0;
  const setCursor = (h: Handle | null) => {
    canvas.classList.toggle('grab', !!h && h.kind !== 'via' && !dragging);
    canvas.classList.toggle('grabbing', !!dragging);
    canvas.classList.toggle('remove', h?.kind === 'via');
  };
  const dragTo = (h: Handle, clientX: number, clientY: number, immediate = false) => {
    const p = normalise(state.problem);
    const n = links(p);
    const [x, y] = view.toWorld(clientX, clientY);
    if (h.kind === 'ee') {
      const R = reach(p.chain);
      const d = Math.hypot(x, y);
      const s = d > R * 0.999 ? (R * 0.999) / d : 1;
      const q = wasm.inverse_kinematics(JSON.stringify(p.chain), Float64Array.from(p.goal.slice(0, n)), x * s, y * s);
      for (let j = 0; j < n; j++) p.goal[j] = round(q[j], 4);
    } else if (h.kind === 'joint') {
      const pts = jointPositions(p.chain, p.goal);
      const i = h.link;
      let phi = 0;
      for (let j = 0; j <= i; j++) phi += p.goal[j];
      const target = Math.atan2(y - pts[i][1], x - pts[i][0]);
      p.goal[i] = round(p.goal[i] + wrapAngle(target - phi), 4);
    } else {
      return;
    }
    pendingGoal = p;
    // While dragging, one new solve per animation frame at most (the worker
    // cancels the previous one); on release, at once.
    if (immediate) {
      flushGoal();
    } else if (!dragFrame) {
      dragFrame = requestAnimationFrame(flushGoal);
    }
  };
  const flushGoal = () => {
    if (dragFrame) cancelAnimationFrame(dragFrame);
    dragFrame = 0;
    if (pendingGoal) {
      const err = host.commit(pendingGoal, 'goal', 'follow');
      if (err) showNotice([err]);
      pendingGoal = null;
    }
  };
  canvas.addEventListener('pointerdown', (e) => {
    if (state.embed || (e.pointerType === 'mouse' && e.button !== 0)) return;
    canvas.focus({ preventScroll: true });
    const h = view.hit(e.clientX, e.clientY);
    if (live.active && (!h || h.kind === 'via')) {
      // Live: a press on a link pushes it until released.
      const link = live.linkAt((q) => view.hitLink(state.problem.chain, q, e.clientX, e.clientY));
      if (link !== null) {
        live.startPush(link, view.toWorld(e.clientX, e.clientY));
        canvas.setPointerCapture(e.pointerId);
        canvas.classList.add('grabbing');
      }
      e.preventDefault();
      return;
    }
    press = { x: e.clientX, y: e.clientY, handle: h, moved: false };
    if (h && h.kind !== 'via') {
      dragging = h;
      canvas.setPointerCapture(e.pointerId);
      setCursor(h);
      dirty = true;
    }
    e.preventDefault();
  });
  canvas.addEventListener('pointermove', (e) => {
    if (live.pushing) {
      live.movePush(view.toWorld(e.clientX, e.clientY));
      return;
    }
    if (press && Math.hypot(e.clientX - press.x, e.clientY - press.y) > 4) press.moved = true;
    if (dragging) {
      dragTo(dragging, e.clientX, e.clientY);
      return;
    }
    if (state.embed) return;
    const h = view.hit(e.clientX, e.clientY);
    const same = JSON.stringify(h) === JSON.stringify(hover);
    if (!same) {
      hover = h;
      setCursor(h);
      dirty = true;
    }
  });
  const endPress = (e: PointerEvent, cancelled: boolean) => {
    if (live.pushing) {
      live.endPush();
      canvas.classList.remove('grabbing');
      return;
    }
    const pr = press;
    press = null;
    if (dragging) {
      const h = dragging;
      dragging = null;
      if (!cancelled && pr?.moved) dragTo(h, e.clientX, e.clientY, true);
      else flushGoal();
      setCursor(hover);
      dirty = true;
      return;
    }
    if (cancelled || !pr || pr.moved || state.embed || live.active) return;
    if (pr.handle?.kind === 'via') {
      const i = pr.handle.index;
      const p = normalise(state.problem);
      p.via_points.splice(i, 1);
      hover = null;
      const err = host.commit(p, 'via');
      if (err) showNotice([err]);
      return;
    }
    // Add an end-effector via-point at the scrubber's time (rounded to a step).
    const p = normalise(state.problem);
    const [x, y] = view.toWorld(e.clientX, e.clientY);
    const R = reach(p.chain);
    if (Math.hypot(x, y) > R) {
      showNotice([`That point is out of reach (the arm reaches ${R.toFixed(2)} m); via-point not added.`]);
      return;
    }
    const dt = p.horizon / p.steps;
    const step = Math.max(1, Math.min(p.steps - 1, Math.round(player.t / dt)));
    if (p.steps < 2) {
      showNotice(['A via-point needs N ≥ 2.']);
      return;
    }
    p.via_points.push({ time: round(step * dt, 9), kind: 'end-effector', x: round(x, 3), y: round(y, 3) });
    const err = host.commit(p, 'via');
    if (err) showNotice([`Via-point not added: ${err}`]);
    else showNotice([]);
  };
  canvas.addEventListener('pointerup', (e) => endPress(e, false));
  canvas.addEventListener('pointercancel', (e) => endPress(e, true));
  canvas.addEventListener('pointerleave', () => {
    if (!dragging && hover) {
      hover = null;
      setCursor(null);
      dirty = true;
    }
  });

  // ---- export -------------------------------------------------------------------
  const download = (blob: Blob, name: string) => {
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = name;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
  };
  const shown = () => {
    const fr = focusRun();
    const it = fr ? iterateAt(fr, player.shown(runs)) : null;
    return fr && it ? { fr, it } : null;
  };
  const exportTraj = (kind: 'json' | 'csv') => {
    const s = shown();
    if (!s) {
      controls.showErrors([{ field: 'general', param: '', message: 'Nothing to export yet.' }]);
      return;
    }
    const f = kind === 'json' ? wasm.export_json : wasm.export_csv;
    const text = f(s.it.xs, s.it.us, s.fr.nx, s.fr.nu, s.fr.dt);
    download(new Blob([text], { type: kind === 'json' ? 'application/json' : 'text/csv' }), `spacetime-${s.fr.solver}-iteration${s.it.iteration}.${kind}`);
  };
  el('export-json').addEventListener('click', () => exportTraj('json'));
  el('export-csv').addEventListener('click', () => exportTraj('csv'));
  el('export-png').addEventListener('click', () => {
    frame();
    canvas.toBlob((b) => b && download(b, 'spacetime-arm.png'), 'image/png');
  });
  const copyBtn = el<HTMLButtonElement>('copy-link');
  copyBtn.addEventListener('click', async () => {
    try {
      await navigator.clipboard.writeText(location.href);
      copyBtn.textContent = 'Link copied';
    } catch {
      window.prompt('Copy this link:', location.href);
    }
    setTimeout(() => (copyBtn.textContent = 'Copy link'), 1500);
  });
  const full = new URL(location.href);
  full.searchParams.delete('embed');
  el<HTMLAnchorElement>('open-full').href = full.toString();
  if (state.embed) el('canvas-hint').hidden = true;

  // ---- go -----------------------------------------------------------------------
  hooks.handle = (which) => {
    const r = canvas.getBoundingClientRect();
    const h = view
      .handlePositions()
      .find((x) => (which === 'ee' ? x.handle.kind === 'ee' : x.handle.kind === 'joint' && x.handle.link === which));
    return h ? { x: r.left + h.at[0], y: r.top + h.at[1] } : null;
  };
  const liveBtn = el<HTMLButtonElement>('live-toggle');
  const setLive = (on: boolean) => {
    if (on === live.active) return;
    if (on) {
      // The solver worker would take the other core from the controller.
      if (runs && !runs.allDone()) {
        const msg: ToWorker = { type: 'cancel', id: runs.id };
        worker.postMessage(msg);
      }
      live.enter(normalise(state.problem));
    } else {
      live.exit();
      const wanted = state.solver === 'all' ? [...SOLVERS] : [state.solver];
      if (!runs || runs.problem !== problemJson(state.problem) || runs.solvers.join() !== wanted.join() || !runs.allDone()) solve('tour');
    }
    liveBtn.textContent = on ? 'Leave live mode' : 'Live mode';
    liveBtn.setAttribute('aria-pressed', String(on));
    dirty = true;
    plotsDirty = true;
  };
  liveBtn.addEventListener('click', () => setLive(!live.active));
  enginePlayBtn.addEventListener('click', () => {
    const fr = focusRun();
    if (!fr || !runs || enginePlayBtn.disabled) return;
    enginePlay.play(fr, runs.problem, `${runs.id}/${fr.solver}`);
  });
  hooks.liveCom = (link) => {
    const c = live.comOf(link);
    if (!c) return null;
    const r = canvas.getBoundingClientRect();
    const s = view.toScreen(c);
    return { x: r.left + s[0], y: r.top + s[1] };
  };
  hooks.panicForTest = (message) => {
    const msg: ToWorker = { type: 'panic-for-test', message };
    worker.postMessage(msg);
  };
  hooks.ready = true;
  solve('tour');
}

main().catch((e) => {
  const msg = e instanceof Error ? e.message : String(e);
  const status = document.getElementById('status');
  if (status) {
    status.textContent = `The page could not start: ${msg}`;
    status.dataset.status = 'error';
  }
  window.__spacetime.errors = [msg];
  console.error(e);
});

