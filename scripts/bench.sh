#!/usr/bin/env bash
# Benchmarks: criterion (native, release) and the same solves in wasm, in Node
# and in headless Chromium, with wasm/native ratios.
#   scripts/bench.sh            criterion + wasm table
#   scripts/bench.sh wasm       only the wasm table (after building)
#   scripts/bench.sh live       live mode's tick: criterion (--features rapier)
#                               and the same ticks in wasm (web/pkg-live)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
"$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
if [ "${1:-all}" = live ]; then
    cargo bench -p spacetime --features rapier --bench online
    "$ROOT/scripts/build_live.sh"
    exec node tests/page/bench_live.mjs "${SAMPLES:-300}"
fi
if [ "${1:-all}" != wasm ]; then
    cargo bench -p spacetime --bench speed
fi
cargo build --release -p spacetime --bin spacetime
wasm_env wasm-pack build crate --target web --release --weak-refs --out-dir ../web/pkg
node tests/page/bench.mjs "${REPEATS:-5}"
