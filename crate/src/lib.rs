//! Spacetime optimisation of planar articulated motion.
pub mod model;

#[cfg(target_arch = "wasm32")]
pub mod wasm;
