//! The instruction set the hot loops run with: one instance, the portable
//! x86-64 baseline (SSE2, two f64 lanes) natively and the 128-bit SIMD
//! proposal in wasm, so the native binary runs on any x86-64 machine and
//! its vector width is wasm's. An AVX2 instance chosen at run time gains
//! less than 1.2× on the SQP over n = 2 … 8 (docs/performance.md), so the
//! crate has none.

/// The instance a native run takes, for reports.
pub fn instance() -> &'static str {
    "portable"
}
