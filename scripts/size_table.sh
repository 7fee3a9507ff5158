#!/usr/bin/env bash
# Time per iteration against the link count n = 1 … 8, natively (release
# CLI) and in wasm (web/pkg in headless Chromium), as markdown tables.
#
#   scripts/size_table.sh [repeats]        default 5
#   SIZE_TABLE_NO_BUILD=1 scripts/size_table.sh   reuse target/release and web/pkg
#
# The problem: n links of length 2/n m and 1 kg, hanging to upright, T = 2 s,
# semi-implicit Euler, N = 200 and N = 400; SQP and DDP. Each figure is the
# minimum over the repeats of the solve's own solve_ms divided by its
# iterations, in µs. Native and Chromium runs alternate case by case.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
if [ -z "${SIZE_TABLE_NO_BUILD:-}" ]; then
    "$ROOT/scripts/setup.sh" >&2
    # shellcheck source=scripts/env.sh
    source "$ROOT/scripts/env.sh"
    cargo build --release -p spacetime --bin spacetime >&2
    wasm_env wasm-pack build crate --target web --release --weak-refs --out-dir ../web/pkg >&2
else
    # shellcheck source=scripts/env.sh
    source "$ROOT/scripts/env.sh"
fi
node "$ROOT/scripts/size_table.mjs" "$@"
