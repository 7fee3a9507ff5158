#!/usr/bin/env bash
# Install everything needed to build and test the project, native and wasm32.
#
# Idempotent, and quick (a few seconds) when everything is already present.
# Works on a bare Debian 12 machine with rustup's stable toolchain (x86_64
# only), as root without a TTY. The steps below are the whole recipe.
#
# Steps:
#   1. Debian packages: chromium + chromium-driver always; rustc-web, cargo-web,
#      rust-web-src, lld-19 only when the default toolchain lacks wasm32.
#   2. `rustup toolchain link debian-web /usr`            (debian-web mode only)
#   3. build the wasm32 std into the debian-web sysroot  (debian-web mode only)
#   4. wasm-bindgen-cli (exactly the version in Cargo.lock) and wasm-pack
#   5. wasm-opt from npm `binaryen` under .tools/node_modules
#   6. npm dependencies of web/ and tests/page/ (only if their package.json exists)
#
# Environment knobs:
#   WASM_PACK_VERSION=x.y.z   wasm-pack version to require (default 0.15.1, the verified
#                             one; WASM_PACK_VERSION= accepts any installed version)
#   BINARYEN_VERSION=N        npm binaryen version spec (default: latest)
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck source=scripts/env.sh
source "$ROOT/scripts/env.sh"
# Native tools (cargo install etc.) must use the default toolchain.
unset RUSTUP_TOOLCHAIN

TOOLS="$ROOT/.tools"
mkdir -p "$TOOLS"

t_start=$SECONDS
say() { printf 'setup: %s\n' "$*"; }
trap 'printf "setup: ERROR: line %s: %s (exit %s)\n" "$LINENO" "$BASH_COMMAND" "$?" >&2' ERR
die() { printf 'setup: ERROR: %s\n' "$*" >&2; exit 1; }

as_root() {
    if [ "$(id -u)" -eq 0 ]; then "$@"
    elif command -v sudo >/dev/null 2>&1; then sudo -n "$@"
    else die "need root (or sudo) for: $*"; fi
}

# ---------------------------------------------------------------------------
# 1. Debian packages
# ---------------------------------------------------------------------------
pkg_installed() {
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q 'install ok installed'
}

apt_install() {
    local missing=() p
    for p in "$@"; do pkg_installed "$p" || missing+=("$p"); done
    if [ ${#missing[@]} -eq 0 ]; then
        say "apt: all present ($*)"
        return 0
    fi
    command -v apt-get >/dev/null 2>&1 || die "missing packages ${missing[*]} and no apt-get; install them by hand"
    say "apt: installing ${missing[*]} (takes a couple of minutes)"
    local log="$TOOLS/apt.log"
    if ! { as_root apt-get update -q && as_root apt-get install -y -q --no-install-recommends "${missing[@]}"; } >"$log" 2>&1; then
        tail -n 30 "$log" >&2
        die "apt-get failed (full log: $log)"
    fi
    say "apt: done"
}

if [ -n "$SPACETIME_WASM_TOOLCHAIN" ]; then
    say "default toolchain has no wasm32 std: wasm builds use the '$SPACETIME_WASM_TOOLCHAIN' toolchain"
else
    say "default toolchain has the wasm32 target: using it for wasm builds"
fi

command -v rustup >/dev/null 2>&1 || die "rustup not found (install rustup's stable toolchain with clippy and rustfmt first)"

pkgs=(chromium chromium-driver)
command -v cc >/dev/null 2>&1 || pkgs+=(gcc libc6-dev)
command -v npm >/dev/null 2>&1 || pkgs+=(nodejs npm)
command -v pkg-config >/dev/null 2>&1 || pkgs+=(pkg-config)
if [ -n "$SPACETIME_WASM_TOOLCHAIN" ]; then
    pkgs+=(rustc-web cargo-web rust-web-src lld-19)
fi
apt_install "${pkgs[@]}"

# ---------------------------------------------------------------------------
# 2-3. debian-web toolchain with a wasm32 std (only where needed)
# ---------------------------------------------------------------------------
if [ -n "$SPACETIME_WASM_TOOLCHAIN" ]; then
    tc="$SPACETIME_WASM_TOOLCHAIN"
    if rustup toolchain list | grep -q "^$tc\b"; then
        say "rustup: toolchain $tc already linked"
    else
        rustup toolchain link "$tc" /usr
        say "rustup: linked toolchain $tc -> /usr"
    fi

    sysroot="$(RUSTUP_TOOLCHAIN=$tc rustc --print sysroot)"
    wasm_dir="$sysroot/lib/rustlib/wasm32-unknown-unknown"
    dest="$wasm_dir/lib"
    stamp="$wasm_dir/.spacetime-sysroot-stamp"
    # The stamp records the rustc and this recipe's revision; either changing rebuilds.
    want="$(RUSTUP_TOOLCHAIN=$tc rustc -vV; echo "recipe: 2 (embed-bitcode)")"
    if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] && compgen -G "$dest/libstd-*.rlib" >/dev/null; then
        say "sysroot: wasm32 std present in $dest"
    else
        say "sysroot: building wasm32 std for $tc (about a minute)"
        scratch="$(mktemp -d /tmp/spacetime-sysroot.XXXXXX)"
        log="$TOOLS/sysroot-build.log"
        if ! (
            # -Cembed-bitcode=yes: cargo builds non-LTO deps (here: std) without
            # bitcode, but the workspace's release profile uses lto = "thin", which
            # then fails with "Can't find section .llvmbc". rustup's own std
            # ships with bitcode too.
            export RUSTFLAGS="-Cembed-bitcode=yes"
            export RUSTUP_TOOLCHAIN="$tc" RUSTC_BOOTSTRAP=1 \
                CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_LINKER="$SPACETIME_DEBIAN_WASM_LINKER" \
                CARGO_TARGET_DIR="$scratch/target"
            unset CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER
            cd "$scratch"
            cargo new --quiet --lib --vcs none sysroot-build
            cd sysroot-build
            cargo test --release --no-run --target wasm32-unknown-unknown \
                -Zbuild-std=std,panic_abort,panic_unwind,test,proc_macro
        ) >"$log" 2>&1; then
            tail -n 30 "$log" >&2
            die "wasm32 std build failed (full log: $log; scratch dir: $scratch)"
        fi
        deps="$scratch/target/wasm32-unknown-unknown/release/deps"
        as_root mkdir -p "$dest"
        # Old rlibs (from another rustc) would be ambiguous candidates: replace them all.
        as_root find "$dest" -maxdepth 1 -name '*.rlib' -delete
        n=0
        for f in "$deps"/*.rlib; do
            case "$(basename "$f")" in libsysroot_build-*) continue ;; esac
            as_root install -m 644 "$f" "$dest/"
            n=$((n + 1))
        done
        compgen -G "$dest/libstd-*.rlib" >/dev/null || die "no libstd rlib was built (see $log)"
        printf '%s\n' "$want" | as_root tee "$stamp" >/dev/null
        rm -rf "$scratch"
        # Cargo does not notice a rebuilt std of the same rustc: wasm32 artifacts
        # built against the old one fail with "can't find crate". Drop them.
        rm -rf "${CARGO_TARGET_DIR:-$ROOT/target}/wasm32-unknown-unknown"
        say "sysroot: installed $n rlibs into $dest"
    fi
fi

# ---------------------------------------------------------------------------
# 4. wasm-bindgen-cli (pinned to the crate's wasm-bindgen) and wasm-pack
# ---------------------------------------------------------------------------
wasm_bindgen_version() {
    local v=""
    if [ -f "$ROOT/Cargo.lock" ]; then
        v="$(awk '$0 == "name = \"wasm-bindgen\"" { getline; gsub(/version = |"/, ""); print; exit }' "$ROOT/Cargo.lock")"
    fi
    if [ -z "$v" ]; then
        v="$(sed -n 's/^[[:space:]]*wasm-bindgen[[:space:]]*=[[:space:]]*"=\([0-9][^"]*\)".*/\1/p' "$ROOT/crate/Cargo.toml" | head -n 1)"
    fi
    [ -n "$v" ] || die "cannot find the wasm-bindgen version in Cargo.lock or crate/Cargo.toml"
    printf '%s\n' "$v"
}

# installed_version BIN -> prints the version BIN reports (second word), or nothing
installed_version() {
    command -v "$1" >/dev/null 2>&1 || return 0
    "$1" --version 2>/dev/null | awk '{ print $2; exit }'
}

cargo_install() { # cargo_install CRATE BIN WANTED_VERSION_OR_EMPTY
    local crate="$1" bin="$2" want="$3" have args=()
    have="$(installed_version "$bin")"
    if [ -n "$have" ] && { [ -z "$want" ] || [ "$have" = "$want" ]; }; then
        say "cargo: $crate $have present"
        return 0
    fi
    [ -n "$want" ] && args+=(--version "$want")
    [ -n "$have" ] && args+=(--force)
    local log="$TOOLS/cargo-install-$crate.log"
    say "cargo: installing $crate ${want:-(latest)}${have:+ (replacing $have)}; several minutes"
    # No --locked: wasm-bindgen-cli's lock file names a crate version the registry here lacks.
    if ! cargo install "$crate" "${args[@]}" >"$log" 2>&1; then
        tail -n 30 "$log" >&2
        die "cargo install $crate failed (full log: $log)"
    fi
    say "cargo: $crate $(installed_version "$bin") installed"
}

cargo_install wasm-bindgen-cli wasm-bindgen "$(wasm_bindgen_version)"
cargo_install wasm-pack wasm-pack "${WASM_PACK_VERSION-0.15.1}"

# ---------------------------------------------------------------------------
# 5. wasm-opt (npm binaryen; Debian's binaryen is too old)
# ---------------------------------------------------------------------------
if [ -x "$TOOLS/node_modules/.bin/wasm-opt" ] && "$TOOLS/node_modules/.bin/wasm-opt" --version >/dev/null 2>&1; then
    say "npm: wasm-opt present ($("$TOOLS/node_modules/.bin/wasm-opt" --version | head -n 1))"
else
    say "npm: installing binaryen (wasm-opt) into .tools/node_modules"
    log="$TOOLS/npm-binaryen.log"
    if ! npm install --prefix "$TOOLS" --no-audit --no-fund "binaryen@${BINARYEN_VERSION:-latest}" >"$log" 2>&1; then
        tail -n 30 "$log" >&2
        die "npm install binaryen failed (full log: $log)"
    fi
    say "npm: wasm-opt $("$TOOLS/node_modules/.bin/wasm-opt" --version | head -n 1) installed"
fi

# ---------------------------------------------------------------------------
# 6. HOOK: npm dependencies of web/ and tests/page/
#    Runs only for folders whose package.json exists. Uses `npm ci` when a
#    package-lock.json is present, else `npm install`. Skipped when package.json
#    and the lock file are unchanged since the last successful install.
#    playwright-core must use /usr/bin/chromium; PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1
#    is exported by env.sh so that no browser download is ever attempted.
# ---------------------------------------------------------------------------
install_npm_deps() { # install_npm_deps DIR
    local dir="$ROOT/$1" stamp sum log
    if [ ! -f "$dir/package.json" ]; then
        say "npm: $1/package.json absent, skipped"
        return 0
    fi
    stamp="$dir/node_modules/.spacetime-npm-stamp"
    npm_sum() { cat "$dir/package.json" "$(ls "$dir/package-lock.json" 2>/dev/null || echo /dev/null)" | sha256sum | cut -d' ' -f1; }
    sum="$(npm_sum)"
    if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$sum" ]; then
        say "npm: $1 dependencies up to date"
        return 0
    fi
    # node_modules installed by hand (no stamp yet) and consistent: adopt it.
    if [ ! -f "$stamp" ] && [ -d "$dir/node_modules" ] && npm ls --prefix "$dir" >/dev/null 2>&1; then
        printf '%s\n' "$sum" >"$stamp"
        say "npm: $1 dependencies present (adopted existing node_modules)"
        return 0
    fi
    log="$TOOLS/npm-$(printf '%s' "$1" | tr '/' '-').log"
    if [ -f "$dir/package-lock.json" ]; then
        say "npm: npm ci in $1"
        npm ci --prefix "$dir" --no-audit --no-fund >"$log" 2>&1 || { tail -n 30 "$log" >&2; die "npm ci in $1 failed (log: $log)"; }
    else
        say "npm: npm install in $1 (no package-lock.json)"
        npm install --prefix "$dir" --no-audit --no-fund >"$log" 2>&1 || { tail -n 30 "$log" >&2; die "npm install in $1 failed (log: $log)"; }
    fi
    mkdir -p "$dir/node_modules"
    npm_sum >"$stamp" # after the install: `npm install` may have written package-lock.json
}

install_npm_deps web
install_npm_deps tests/page

# ---------------------------------------------------------------------------
# Final check (re-source env.sh: chromedriver may have been installed just now)
# ---------------------------------------------------------------------------
if [ -z "${CHROMEDRIVER:-}" ]; then
    source "$ROOT/scripts/env.sh"
    unset RUSTUP_TOOLCHAIN
fi
for bin in wasm-bindgen wasm-bindgen-test-runner wasm-pack wasm-opt chromium; do
    command -v "$bin" >/dev/null 2>&1 || die "$bin not on PATH after setup"
done
[ -n "${CHROMEDRIVER:-}" ] && [ -x "$CHROMEDRIVER" ] || die "chromedriver not found"
say "ready in $((SECONDS - t_start)) s (wasm toolchain: ${SPACETIME_WASM_TOOLCHAIN:-default})"
