// How the workers tell a wasm crash from an ordinary error, and what they say.
// console_error_panic_hook reports a panic through console.error as
// "panicked at FILE:LINE:COL:\nMESSAGE\n\nStack:…", while the RuntimeError that
// JS then sees only says "unreachable". The hook's text (still logged) is
// kept so that the page can show what actually went wrong.

let lastPanic: string | null = null;

/** Installs the console.error hook; call once at a worker's start. */
export function watchPanics(): void {
  const consoleError = console.error.bind(console);
  console.error = (...args: unknown[]) => {
    const first = args[0];
    if (typeof first === 'string' && first.startsWith('panicked at ')) {
      lastPanic = first.split('\n\nStack:')[0].replace(/\s*\n\s*/g, ' ').trim();
    }
    consoleError(...args);
  };
}

/** The readable text of any exception. */
export function errorText(e: unknown): string {
  if (e instanceof Error) return e.message || e.name;
  return String(e);
}

/** Why the wasm code crashed, if `e` is a crash (a RuntimeError); else null. */
export function crashReason(e: unknown): string | null {
  if (!(e instanceof WebAssembly.RuntimeError)) return null;
  const why = lastPanic ?? errorText(e);
  lastPanic = null;
  return why;
}
