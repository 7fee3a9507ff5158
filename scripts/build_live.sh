#!/usr/bin/env bash
# Builds the page's second wasm package, web/pkg-live (spacetime_live.js,
# spacetime_live_bg.wasm): the solvers plus the Rapier engine (--features
# rapier), for live mode and "play in the engine". The page's first package,
# web/pkg, stays without the engine, so that it stays within its 400 KB
# gzipped budget; the page fetches this one only when the engine is first used.
#
# Built like the page's package (wasm-pack --release, wasm-opt -O1: see
# crate/Cargo.toml, [package.metadata.wasm-pack.profile.release]).
#
# Expects scripts/env.sh to have been sourced (wasm_env).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
if ! declare -F wasm_env >/dev/null; then
    # shellcheck source=scripts/env.sh
    source "$ROOT/scripts/env.sh"
fi
wasm_env wasm-pack build crate --target web --release --weak-refs --out-dir ../web/pkg-live \
    --out-name spacetime_live -- --features rapier
for f in spacetime_live.js spacetime_live_bg.wasm spacetime_live.d.ts; do
    [ -s "web/pkg-live/$f" ] || { echo "build_live.sh: web/pkg-live/$f missing after wasm-pack build" >&2; exit 1; }
done
