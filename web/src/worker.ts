// The solver worker: owns the wasm Session. For each 'solve' message it runs
// the requested solvers one after another, one iteration at a time, and
// posts every iteration's report with its states and controls as
// transferable Float64Arrays. Between iterations it yields to the event loop
// (a MessageChannel round trip), so a newer 'solve' or a 'cancel' arriving
// mid-solve stops the old one at the next iteration. A panic in the wasm code
// (console_error_panic_hook logs it; JS sees a RuntimeError) is posted as a
// fatal error carrying the panic message; the page then replaces this worker.
// A 'panic-for-test' message panics on purpose (the page tests' proof of
// that path).

import init, { panic_for_test, Session, version } from '../pkg/spacetime.js';
import type { FromWorker, Solver, ToWorker } from './types';
import { crashReason, errorText, watchPanics } from './wasm_failure';

declare const self: DedicatedWorkerGlobalScope;

const post = (m: FromWorker, transfer: Transferable[] = []) => self.postMessage(m, transfer);

const ready = init({ module_or_path: new URL('./spacetime_bg.wasm', import.meta.url) }).then(() => {
  post({ type: 'ready', version: version() });
});

/** The id of the solve that should be running; older loops stop themselves. */
let active = -1;

const channel = new MessageChannel();
const waiting: (() => void)[] = [];
channel.port1.onmessage = () => waiting.shift()?.();
function yieldToEvents(): Promise<void> {
  return new Promise((resolve) => {
    waiting.push(resolve);
    channel.port2.postMessage(0);
  });
}

watchPanics();

/** The message and fatality of an exception out of the wasm code. */
function failure(e: unknown): { message: string; fatal: boolean } {
  const why = crashReason(e);
  if (why === null) return { message: errorText(e), fatal: false };
  return { message: `the solver crashed (${why})`, fatal: true };
}

type Outcome = 'ok' | 'cancelled' | 'error' | 'fatal';

async function runOne(id: number, problem: string, solver: Solver): Promise<Outcome> {
  let session: Session;
  try {
    session = new Session(problem, solver, '');
  } catch (e) {
    // A JsError from validation: readable, not fatal (a panic is fatal).
    const f = failure(e);
    post({ type: 'error', id, solver, ...f });
    return f.fatal ? 'fatal' : 'error';
  }
  try {
    post({ type: 'start', id, solver, nx: session.nx(), nu: session.nu(), steps: session.steps(), dt: session.dt() });
    for (;;) {
      if (active !== id) {
        session.cancel();
        return 'cancelled';
      }
      if (!session.step()) break;
      const xs = session.states();
      const us = session.controls();
      post({ type: 'iteration', id, solver, report: session.report(), result: session.result(), xs, us }, [xs.buffer, us.buffer]);
      await yieldToEvents();
    }
    const gains = session.feedback_gains();
    post({ type: 'done', id, solver, result: session.result(), gains }, [gains.buffer]);
    return 'ok';
  } catch (e) {
    const f = failure(e);
    post({ type: 'error', id, solver, ...f });
    return f.fatal ? 'fatal' : 'error';
  } finally {
    try {
      session.free();
    } catch {
      // after a panic the instance may be unusable; the page restarts us
    }
  }
}

async function solve(id: number, problem: string, solvers: Solver[]): Promise<void> {
  await ready;
  // Let a burst of messages (a drag) settle on the newest one.
  await yieldToEvents();
  for (const s of solvers) {
    if (active !== id) return;
    const outcome = await runOne(id, problem, s);
    if (outcome === 'cancelled' || outcome === 'fatal') return;
  }
  if (active === id) post({ type: 'finished', id });
}

self.onmessage = (e: MessageEvent<ToWorker>) => {
  const m = e.data;
  if (m.type === 'solve') {
    active = m.id;
    solve(m.id, m.problem, m.solvers).catch((err) => {
      post({ type: 'error', id: m.id, solver: null, message: errorText(err), fatal: true });
    });
  } else if (m.type === 'cancel') {
    if (active === m.id) active = -1;
  } else if (m.type === 'panic-for-test') {
    // Ends any running solve: the panic is reported against it.
    ready
      .then(() => panic_for_test(m.message))
      .catch((err) => {
        post({ type: 'error', id: active, solver: null, ...failure(err), fatal: true });
      });
  }
};

self.addEventListener('unhandledrejection', (e) => {
  post({ type: 'error', id: active, solver: null, message: errorText(e.reason), fatal: true });
});
