// The engine worker: owns the second wasm package (web/pkg-live, the solver
// core plus the Rapier engine), loaded only when the page first needs it, so
// that the first solve never waits for the engine's larger wasm.
//
// Live mode: the page sends one 'live-frame' per animation frame with the
// frame's world time; the worker ticks the LiveSession in control-step
// pieces (so that every control tick's own time is measured) and answers
// with the world's state as transferable Float64Arrays. The page keeps at most
// one frame in flight, so a slow tick makes the world run slower instead of
// queueing frames.
//
// "Play in the engine": one call to play_in_engine, answered with both
// playbacks (with the plan's gains, or the tracking LQR's the crate makes
// when the plan has none).
//
// Bad input (a bad mass, a malformed goal) comes back from Rust as a JsError
// and is posted as 'live-error'; the session goes on. A panic is posted as
// 'fatal' with the panic hook's message, and the page replaces this worker.

import init, { LiveSession, play_in_engine } from '../pkg-live/spacetime_live.js';
import type { FromEngine, LiveField, ToEngine } from './protocol';
import { errorText, serveWasm } from './wasm_worker';

/** The controller's step (MpcSettings::control_dt's default). */
const CONTROL_DT = 0.01;

let session: LiveSession | null = null;
let sessionId = -1;

const worker = serveWasm<ToEngine, FromEngine>({
  name: 'engine',
  load: () => {
    const t0 = performance.now();
    return init({ module_or_path: new URL('./spacetime_live_bg.wasm', import.meta.url) }).then(() => ({ type: 'ready', loadMs: performance.now() - t0 }));
  },
  fatal: (message) => ({ type: 'fatal', message }),
  handle,
});

function stop(): void {
  try {
    session?.free();
  } catch {
    // after a panic the instance may be unusable; the page replaces this worker
  }
  session = null;
}

/** Posts an exception of live input: fatal if a crash, else a readable 'live-error'. */
function liveError(id: number, field: LiveField, link: number | null, e: unknown): void {
  if (!worker.reportCrash(e)) worker.post({ type: 'live-error', id, field, link, message: errorText(e) });
}

function frame(id: number, dt: number, push: { link: number; fx: number; fy: number } | null): void {
  if (!session || id !== sessionId) return;
  const s = session;
  const tickMs: number[] = [];
  let left = dt;
  // Pieces of one control step: tick() runs at most one control tick each,
  // whose time last_tick_ms() then reports.
  while (left > 1e-12) {
    const piece = Math.min(left, CONTROL_DT);
    left -= piece;
    if (push) s.push(push.link, push.fx, push.fy);
    if (s.tick(piece) > 0) tickMs.push(s.last_tick_ms());
  }
  const state = s.state();
  const plan = s.plan_states();
  const goal = s.goal();
  const torque = s.torque();
  const masses = s.world_masses();
  const ms = Float64Array.from(tickMs);
  worker.post(
    { type: 'live-state', id, time: s.time(), ticks: s.ticks(), state, plan, goal, torque, masses, goalError: s.goal_error(), tickMs: ms },
    [state.buffer, plan.buffer, goal.buffer, torque.buffer, masses.buffer, ms.buffer],
  );
}

function handle(m: ToEngine): void {
  switch (m.type) {
    case 'live-start':
      stop();
      sessionId = m.id;
      try {
        session = LiveSession.from_problem(m.problem, '');
      } catch (e) {
        liveError(m.id, 'start', null, e);
        return;
      }
      // Answer at once so the page draws the start state before the first tick.
      frame(m.id, 0, null);
      return;
    case 'live-frame':
      try {
        frame(m.id, m.dt, m.push);
      } catch (e) {
        liveError(m.id, 'frame', m.push?.link ?? null, e);
        // still answer, so that the page's next frame is not held up
        if (session && m.id === sessionId) frame(m.id, 0, null);
      }
      return;
    case 'live-goal':
      if (!session || m.id !== sessionId) return;
      try {
        session.set_goal(Float64Array.from(m.goal));
      } catch (e) {
        liveError(m.id, 'goal', null, e);
      }
      return;
    case 'live-mass':
      if (!session || m.id !== sessionId) return;
      try {
        session.set_world_mass(m.link, m.mass);
      } catch (e) {
        liveError(m.id, 'mass', m.link, e);
      }
      return;
    case 'live-stop':
      if (m.id === sessionId) stop();
      return;
    case 'play':
      try {
        const p = play_in_engine(m.problem, m.xs, m.us, m.gains);
        const openLoop = { states: p.open_loop(), terminalError: p.open_loop_terminal_error(), landingError: p.open_loop_landing_error(), clearance: p.open_loop_clearance() };
        const feedback = { states: p.feedback(), terminalError: p.feedback_terminal_error(), landingError: p.feedback_landing_error(), clearance: p.feedback_clearance() };
        const msg: FromEngine = { type: 'played', id: m.id, planGains: p.plan_gains(), openLoop, feedback };
        p.free();
        worker.post(msg, [openLoop.states.buffer, feedback.states.buffer]);
      } catch (e) {
        if (!worker.reportCrash(e)) worker.post({ type: 'play-error', id: m.id, message: errorText(e) });
      }
      return;
  }
}
