// The solver worker's client as a page state uses it: every reply goes to
// the state, and a crash or a stopped worker becomes a line of the notice.
// Shared by the page (main.ts) and each <spacetime-demo> element.

import type { FromSolver } from './protocol';
import { SolverClient } from './solver_client';
import type { Page } from './state';

/** A solver client feeding `page`; `heard` sees each reply after the state has taken it. */
export function pageSolver(page: Page, heard: (m: FromSolver) => void = () => {}): SolverClient {
  return new SolverClient({
    reply: (m) => {
      page.receive(m);
      heard(m);
    },
    crashed: (message) =>
      page.setNotice([`The solver failed: ${message}. The solver worker was restarted; change the problem or press ↺ to solve again.`]),
    stopped: (message) => {
      page.setNotice([`The solver worker stopped (${message}) and was restarted.`]);
      page.solveAbandoned();
    },
  });
}
