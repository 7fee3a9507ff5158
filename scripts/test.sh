#!/usr/bin/env bash
# Full check of the project: set-up, format, lint, native tests, wasm tests in
# headless Chromium, wasm package builds (web/pkg, and web/pkg-live with the
# engine), then the web build and page tests when those exist. Stops at the
# first failing step (non-zero exit) and always prints a summary.
#
#   scripts/test.sh                 all steps
#   scripts/test.sh STEP...         only these steps (set-up always runs first)
#
# Steps: fmt clippy native wasm-test wasm-build web page
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

ALL_STEPS=(fmt clippy native wasm-test wasm-build web page)
if [ $# -gt 0 ]; then
    for s in "$@"; do
        [[ " ${ALL_STEPS[*]} " == *" $s "* ]] || { echo "test.sh: unknown step '$s' (steps: ${ALL_STEPS[*]})" >&2; exit 2; }
    done
    STEPS=("$@")
else
    STEPS=("${ALL_STEPS[@]}")
fi

t0=$SECONDS
done_steps=()
current=""
summary() {
    local rc=$?
    local took=$((SECONDS - t0))
    echo
    if [ $rc -eq 0 ]; then
        echo "test.sh: PASSED: ${done_steps[*]:-nothing} (${took} s)"
    else
        echo "test.sh: FAILED at step '${current:-?}' (exit $rc) after ${took} s; passed before it: ${done_steps[*]:-none}"
    fi
}
trap summary EXIT

step() { # step NAME -- announce a step
    current="$1"
    step_t0=$SECONDS
    echo
    echo "==> test.sh: $1"
}
step_ok() { # step_ok [NOTE]
    done_steps+=("$current${1:+($1)}")
    echo "==> test.sh: $current ok ($((SECONDS - step_t0)) s)"
    current=""
}
want() { [[ " ${STEPS[*]} " == *" $1 "* ]]; }

# --- set-up (always) -------------------------------------------------------
step setup
"$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
step_ok

# --- native (default rustup toolchain; RUSTUP_TOOLCHAIN is not set here) ----
if want fmt; then
    step fmt
    cargo fmt --all -- --check
    step_ok
fi

if want clippy; then
    step clippy
    # --features rapier: the online mode's world (Rapier) and its tests.
    cargo clippy --workspace --all-targets --features spacetime/rapier -- -D warnings
    step_ok
fi

if want native; then
    step native
    # release: the solver tests are heavy
    cargo test --workspace --release --features spacetime/rapier
    step_ok
fi

# --- wasm (through wasm_env: debian-web toolchain where needed) -------------
if want wasm-test; then
    step wasm-test
    # Same as `wasm-pack test --headless --chrome --release crate -- --test wasm_bindings`,
    # but through cargo + wasm-bindgen-test-runner (CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER,
    # CHROMEDRIVER and crate/webdriver.json): wasm-pack test first runs
    # `cargo build --tests`, which would also build every native unit test for wasm32.
    wasm_env cargo test -p spacetime --target wasm32-unknown-unknown --release --test wasm_bindings
    step_ok
fi

if want wasm-build; then
    step wasm-build
    # The page imports the package from web/pkg (--out-dir is relative to crate/).
    wasm_env wasm-pack build crate --target web --release --weak-refs --out-dir ../web/pkg
    for f in spacetime.js spacetime_bg.wasm spacetime.d.ts; do
        [ -s "web/pkg/$f" ] || { echo "test.sh: web/pkg/$f missing after wasm-pack build" >&2; exit 1; }
    done
    # The second package (solvers + engine) for live mode, into web/pkg-live.
    live_t0=$SECONDS
    "$ROOT/scripts/build_live.sh"
    echo "test.sh: web/pkg-live built in $((SECONDS - live_t0)) s"
    step_ok
fi

# --- HOOK: web build (only if web/package.json exists) ----------------------
if want web; then
    step web
    if [ -f web/package.json ]; then
        # npm dependencies were installed by setup.sh; runs the "build" script if defined.
        npm run --prefix web --if-present build
        step_ok
    else
        echo "web/package.json absent: skipped"
        step_ok skipped
    fi
fi

# --- HOOK: page tests in headless Chromium (only if tests/page/package.json exists)
if want page; then
    step page
    if [ -f tests/page/package.json ]; then
        # playwright-core with executablePath /usr/bin/chromium (never `playwright install`).
        [ -f web/dist/index.html ] || npm run --prefix web build
        npm test --prefix tests/page
        step_ok
    else
        echo "tests/page/package.json absent: skipped"
        step_ok skipped
    fi
fi
