// The solver worker: owns the wasm Session. The page's solver worker and
// every worker of the multi-start search pool run this module.
//
// For each 'solve' it runs the requested solvers one after another, each
// from its warm start if the page sent one (else from the PD guess), one
// iteration at a time, and posts every iteration's report with its states
// and controls as transferable Float64Arrays. Between iterations it yields
// to the event loop (a MessageChannel round trip), so a newer 'solve' or a
// 'cancel' arriving mid-solve stops the old one at the next iteration
// boundary, which replies 'cancelled' with the figures of its newest
// iterate. A 'search' runs one start to its end and posts only its answer,
// yielding now and then so that a 'cancel' still stops it. A panic is posted
// as a fatal error carrying the panic message; 'panic-for-test' panics on
// purpose, so that the page tests can prove that path.

import init, { panic_for_test, Session, version } from '../pkg/spacetime.js';
import type { FromSolver, ToSolver, WarmStart } from './protocol';
import type { Solver } from './types';
import { errorText, serveWasm } from './wasm_worker';

/** The id of the solve that should be running; older loops stop themselves. */
let active = -1;

const worker = serveWasm<ToSolver, FromSolver>({
  name: 'solver',
  load: () => init({ module_or_path: new URL('./spacetime_bg.wasm', import.meta.url) }).then(() => ({ type: 'ready', version: version() })),
  fatal: (message) => ({ type: 'error', id: active, solver: null, message, fatal: true }),
  handle: (m) => {
    switch (m.type) {
      case 'solve':
        active = m.id;
        return solve(m.id, m.problem, m.solvers, m.starts);
      case 'search':
        active = m.id;
        return search(m);
      case 'cancel':
        if (active === m.id) active = -1;
        return;
      case 'panic-for-test':
        // Ends any running solve: the panic is reported against it.
        panic_for_test(m.message);
        return;
    }
  },
});

const channel = new MessageChannel();
const waiting: (() => void)[] = [];
channel.port1.onmessage = () => waiting.shift()?.();
function yieldToEvents(): Promise<void> {
  return new Promise((resolve) => {
    waiting.push(resolve);
    channel.port2.postMessage(0);
  });
}

type Outcome = 'ok' | 'cancelled' | 'error' | 'fatal';

/** Frees `session`; after a panic the instance may be unusable, and the page or the pool replaces this worker. */
function release(session: Session): void {
  try {
    session.free();
  } catch {
    // nothing to free in a poisoned instance
  }
}

/** Posts an exception of `solver`'s run: readable if it is a JsError, fatal if a crash. */
function fail(id: number, solver: Solver, e: unknown): Outcome {
  const crash = worker.crash(e);
  worker.post({ type: 'error', id, solver, message: crash ?? errorText(e), fatal: crash !== null });
  return crash === null ? 'error' : 'fatal';
}

async function runOne(id: number, problem: string, solver: Solver, start: WarmStart | undefined): Promise<Outcome> {
  let session: Session;
  try {
    session = start
      ? Session.from_guess(problem, solver, '', start.xs, start.us, start.multipliers)
      : new Session(problem, solver, '');
  } catch (e) {
    return fail(id, solver, e);
  }
  try {
    worker.post({ type: 'start', id, solver, nx: session.nx(), nu: session.nu(), steps: session.steps(), dt: session.dt() });
    for (;;) {
      if (active !== id) {
        session.cancel();
        worker.post({ type: 'cancelled', id, solver, result: session.result(), multipliers: session.multipliers() });
        return 'cancelled';
      }
      if (!session.step()) break;
      const xs = session.states();
      const us = session.controls();
      const violations = session.violations();
      const forces = session.ground_forces();
      // step() returned true: an iteration ran, so there is a report.
      worker.post({ type: 'iteration', id, solver, report: session.report()!, result: session.result(), xs, us, violations, forces }, [xs.buffer, us.buffer, violations.buffer, forces.buffer]);
      await yieldToEvents();
    }
    const gains = session.feedback_gains();
    worker.post({ type: 'done', id, solver, result: session.result(), gains, multipliers: session.multipliers() }, [gains.buffer]);
    return 'ok';
  } catch (e) {
    return fail(id, solver, e);
  } finally {
    release(session);
  }
}

async function solve(id: number, problem: string, solvers: Solver[], starts: Partial<Record<Solver, WarmStart>>): Promise<void> {
  // Let a burst of messages (a drag) settle on the newest one.
  await yieldToEvents();
  for (const s of solvers) {
    if (active !== id) {
      worker.post({ type: 'cancelled', id, solver: null, result: null, multipliers: null });
      return;
    }
    const outcome = await runOne(id, problem, s, starts[s]);
    if (outcome === 'cancelled' || outcome === 'fatal') return;
  }
  if (active === id) worker.post({ type: 'finished', id });
}

/** Longest a search start runs between yields to the event loop, ms: a 'cancel' waits at most this. */
const SEARCH_SLICE_MS = 25;

async function search(m: Extract<ToSolver, { type: 'search' }>): Promise<void> {
  let session: Session;
  try {
    session = Session.from_guess(m.problem, m.solver, '', m.start.xs, m.start.us, null);
  } catch (e) {
    fail(m.id, m.solver, e);
    return;
  }
  try {
    let slice = performance.now();
    while (session.step()) {
      if (performance.now() - slice < SEARCH_SLICE_MS) continue;
      await yieldToEvents();
      if (active !== m.id) return;
      slice = performance.now();
    }
    const xs = session.states();
    const us = session.controls();
    worker.post({ type: 'searched', id: m.id, k: m.k, result: session.result(), xs, us }, [xs.buffer, us.buffer]);
  } catch (e) {
    fail(m.id, m.solver, e);
  } finally {
    release(session);
  }
}
