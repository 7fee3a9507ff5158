//! JavaScript bindings (conversion only; all logic lives in the Rust core).
use wasm_bindgen::prelude::*;

/// Crate version, so the page can show what it runs.
#[wasm_bindgen]
pub fn version() -> String {
    env!("CARGO_PKG_VERSION").to_string()
}
