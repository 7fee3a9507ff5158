// The skeleton both workers share: load a wasm package, answer the page's
// messages with typed ones, and tell a crash of the wasm code from an
// ordinary error. A crash is fatal (the instance may be unusable, so the page
// replaces the worker); an ordinary error (a `{field, message}` out of validation) is
// the handler's to report, and the worker goes on.
//
// console_error_panic_hook reports a panic through console.error as
// "panicked at FILE:LINE:COL:\nMESSAGE\n\nStack:…", while the RuntimeError
// that JS then sees only says "unreachable". The hook's text (still logged)
// is kept so that the page can show what actually went wrong.

import { fieldErrorOf } from './types';

declare const self: DedicatedWorkerGlobalScope;

export interface WasmWorkerSpec<In, Out> {
  /** What crashes, in messages: "the solver crashed (…)". */
  name: string;
  /** Loads the package; resolves to the message that announces it. */
  load(): Promise<Out>;
  /** Handles one message of the page, once the package is loaded. */
  handle(m: In): void | Promise<void>;
  /** The message that reports a fatal failure to the page. */
  fatal(message: string): Out;
}

export interface WasmWorker<Out> {
  post(m: Out, transfer?: Transferable[]): void;
  /** What to tell the page if `e` is a crash of the wasm code; null for an ordinary error. */
  crash(e: unknown): string | null;
  /** Posts `e` as fatal and returns true if it is a crash; returns false for an ordinary error. */
  reportCrash(e: unknown): boolean;
}

let lastPanic: string | null = null;

function watchPanics(): void {
  const consoleError = console.error.bind(console);
  console.error = (...args: unknown[]) => {
    const first = args[0];
    if (typeof first === 'string' && first.startsWith('panicked at ')) {
      lastPanic = first.split('\n\nStack:')[0].replace(/\s*\n\s*/g, ' ').trim();
    }
    consoleError(...args);
  };
}

/** The readable text of any exception, the package's `{field, message}` included. */
export function errorText(e: unknown): string {
  if (e instanceof Error) return e.message || e.name;
  return fieldErrorOf(e)?.message ?? String(e);
}

/** Why the wasm code crashed, if `e` is a crash (a RuntimeError); else null. */
function crashReason(e: unknown): string | null {
  if (!(e instanceof WebAssembly.RuntimeError)) return null;
  const why = lastPanic ?? errorText(e);
  lastPanic = null;
  return why;
}

/** Runs this worker: call once, at the top of the worker's module. */
export function serveWasm<In, Out>(spec: WasmWorkerSpec<In, Out>): WasmWorker<Out> {
  watchPanics();
  const post = (m: Out, transfer: Transferable[] = []) => self.postMessage(m, transfer);
  const crash = (e: unknown) => {
    const why = crashReason(e);
    return why === null ? null : `the ${spec.name} crashed (${why})`;
  };
  const failed = (e: unknown) => post(spec.fatal(crash(e) ?? `the ${spec.name} worker failed: ${errorText(e)}`));
  const ready = spec.load().then((m) => post(m));
  self.onmessage = (e: MessageEvent<In>) => {
    ready.then(() => spec.handle(e.data)).catch(failed);
  };
  self.addEventListener('unhandledrejection', (e) => failed(e.reason));
  return {
    post,
    crash,
    reportCrash: (e) => {
      const message = crash(e);
      if (message !== null) post(spec.fatal(message));
      return message !== null;
    },
  };
}
