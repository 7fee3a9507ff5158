//! wasm-bindgen tests of the bindings, run in headless Chromium.
#![cfg(target_arch = "wasm32")]
use wasm_bindgen_test::*;
wasm_bindgen_test_configure!(run_in_browser);

#[wasm_bindgen_test]
fn version_is_reported() {
    assert!(!spacetime::wasm::version().is_empty());
}
