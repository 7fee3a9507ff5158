# shellcheck shell=bash
# Source me (do not execute):   source scripts/env.sh
#
# Environment for building and testing this project, native and wasm32.
#
# Native commands (cargo build/test/clippy/fmt) keep using rustup's *default*
# toolchain. The wasm32 toolchain is applied ONLY to wasm commands, through
#
#     wasm_env wasm-pack build crate --target web ...
#     wasm_env cargo build -p spacetime --target wasm32-unknown-unknown
#     env $WASM_ENV wasm-pack test ...          # same thing, as a variable
#
# Where rustup's default toolchain has no wasm32-unknown-unknown std (this
# project's CI machines), wasm commands use the `debian-web` toolchain
# (Debian's rustc-web 1.96 linked into rustup; its wasm32 std is built once by
# scripts/setup.sh) with wasm-ld-19 as the linker. Where the default toolchain
# already has the target (a normal rustup laptop), WASM_ENV is empty and
# nothing is overridden.
#
# Exported here:
#   SPACETIME_ROOT                repo root
#   PATH                          ~/.cargo/bin and .tools/node_modules/.bin first
#   CHROMEDRIVER                  /usr/bin/chromedriver (unless already set)
#   CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner
#   CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_LINKER=wasm-ld-19   (debian-web mode only;
#                                 it affects wasm32 builds only)
#   SPACETIME_WASM_TOOLCHAIN      "debian-web", or "" when the default toolchain is used
#   WASM_ENV                      "RUSTUP_TOOLCHAIN=debian-web ..." or ""
#   PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 (never download browsers; use /usr/bin/chromium)
# Defined here:
#   wasm_env CMD...               run CMD with $WASM_ENV applied

SPACETIME_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export SPACETIME_ROOT

# Name of the rustup toolchain made from Debian's rustc-web (see setup.sh).
SPACETIME_DEBIAN_TOOLCHAIN=debian-web
SPACETIME_DEBIAN_WASM_LINKER=wasm-ld-19

_spacetime_path_prepend() {
    local p=":$PATH:"
    while [[ "$p" == *":$1:"* ]]; do p="${p//:$1:/:}"; done
    p="${p#:}"; p="${p%:}"
    PATH="$1${p:+:$p}"
}
# ~/.cargo/bin must come before /usr/bin: Debian's cargo-web/rustc-web install
# /usr/bin/cargo and /usr/bin/rustc, which must not shadow rustup's proxies.
_spacetime_path_prepend "$SPACETIME_ROOT/.tools/node_modules/.bin"
_spacetime_path_prepend "${CARGO_HOME:-$HOME/.cargo}/bin"
export PATH
unset -f _spacetime_path_prepend

# 0 (true) if rustup's default toolchain (ignoring any RUSTUP_TOOLCHAIN already
# in the environment) has a wasm32-unknown-unknown standard library.
spacetime_default_has_wasm32() {
    local libdir
    command -v rustc >/dev/null 2>&1 || return 1
    libdir="$(cd "$SPACETIME_ROOT" && env -u RUSTUP_TOOLCHAIN rustc --print target-libdir \
        --target wasm32-unknown-unknown 2>/dev/null)" || return 1
    compgen -G "$libdir/libstd-*.rlib" >/dev/null
}

if spacetime_default_has_wasm32; then
    SPACETIME_WASM_TOOLCHAIN=""
    WASM_ENV=""
else
    SPACETIME_WASM_TOOLCHAIN="$SPACETIME_DEBIAN_TOOLCHAIN"
    export CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_LINKER="$SPACETIME_DEBIAN_WASM_LINKER"
    WASM_ENV="RUSTUP_TOOLCHAIN=$SPACETIME_DEBIAN_TOOLCHAIN CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_LINKER=$SPACETIME_DEBIAN_WASM_LINKER"
fi
export SPACETIME_WASM_TOOLCHAIN WASM_ENV

export CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner
if [ -z "${CHROMEDRIVER:-}" ]; then
    if [ -x /usr/bin/chromedriver ]; then
        CHROMEDRIVER=/usr/bin/chromedriver
    elif command -v chromedriver >/dev/null 2>&1; then
        CHROMEDRIVER="$(command -v chromedriver)"
    fi
    if [ -n "${CHROMEDRIVER:-}" ]; then export CHROMEDRIVER; fi
fi
export PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1

# Run a wasm command with the wasm toolchain environment.
wasm_env() {
    # shellcheck disable=SC2086  # WASM_ENV is a list of NAME=value words
    env $WASM_ENV "$@"
}
