//! The instruction set the hot loops run with, chosen at run time.
//!
//! The crate is built for the portable x86-64 baseline (SSE2), so the
//! binary runs on any x86-64 machine. The SQP's Riccati solve and its
//! linearisation are also compiled a second time with AVX2 enabled
//! (`#[target_feature(enable = "avx2")]` on a wrapper into which the body is
//! inlined), and the wrapper is called when the CPU has AVX2. Rust never
//! contracts a·b + c into an FMA and AVX2 adds no other rounding, so both
//! instances compute the same bits (tested beside each dispatch); AVX2's
//! 256-bit registers and three-operand forms only take fewer instructions:
//! chain5's SQP 1015 → 807 M (callgrind), 0.79–0.84× the time
//! (BENCHMARKS.md, "Changes of the twenty-first session"). DDP, iLQR and
//! the adjoint method keep the portable instance: the SQP is the fastest
//! solver on every preset, and the one the time targets rest on.
//!
//! wasm has neither the instructions nor the detection; its instance is the
//! portable one. `SPACETIME_PORTABLE=1` in the environment keeps a native
//! run on the portable instance too, so that the two can be timed in the
//! same binary (and the wasm benchmark can compare like with like).

/// Whether the hot loops may take their AVX2 instance: the CPU has AVX2 and
/// `SPACETIME_PORTABLE` is not set. Read once; afterwards an atomic load.
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn avx2() -> bool {
    use std::sync::OnceLock;
    static AVX2: OnceLock<bool> = OnceLock::new();
    *AVX2.get_or_init(|| {
        std::arch::is_x86_feature_detected!("avx2")
            && std::env::var_os("SPACETIME_PORTABLE").is_none_or(|v| v.is_empty() || v == "0")
    })
}

/// No AVX2 instance off x86-64.
#[cfg(not(target_arch = "x86_64"))]
#[inline]
pub fn avx2() -> bool {
    false
}

/// The instance a native run takes, for reports: "avx2" or "portable".
pub fn instance() -> &'static str {
    if avx2() {
        "avx2"
    } else {
        "portable"
    }
}
