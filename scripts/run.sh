#!/usr/bin/env bash
# Run the project. For now: the native CLI on the seed task.
#   scripts/run.sh                 -> spacetime simulate --task seed
#   scripts/run.sh ARGS...         -> spacetime ARGS...
# (Later this will build the wasm package and serve the page.)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
if [ $# -eq 0 ]; then
    set -- simulate --task seed
fi
exec cargo run --release -p spacetime --bin spacetime -- "$@"
