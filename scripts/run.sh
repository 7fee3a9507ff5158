#!/usr/bin/env bash
# Run the project.
#   scripts/run.sh            set up, build the wasm package and the page, serve it
#                             on http://127.0.0.1:8080/ (PORT=... to change)
#   scripts/run.sh ARGS...    the command-line tool: spacetime ARGS...
#                             (e.g. scripts/run.sh solve --task seed --solver ddp)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
"$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
if [ $# -gt 0 ]; then
    exec cargo run --release -q -p spacetime --bin spacetime -- "$@"
fi
wasm_env wasm-pack build crate --target web --release --weak-refs --out-dir ../web/pkg
"$ROOT/scripts/build_live.sh"
npm run build --prefix web
exec npm run serve --prefix web
