//! wasm-bindgen tests of the bindings, run in headless Chromium.
#![cfg(target_arch = "wasm32")]
use spacetime::wasm::{
    inverse_kinematics, presets, solve_multistart, validate_problem, version, Session,
};
use wasm_bindgen::JsValue;
use wasm_bindgen_test::*;
wasm_bindgen_test_configure!(run_in_browser);

fn seed_json() -> String {
    serde_json::to_string(&spacetime::presets::preset("seed").unwrap()).unwrap()
}

fn field(v: &JsValue, name: &str) -> JsValue {
    js_sys::Reflect::get(v, &JsValue::from_str(name)).unwrap()
}

#[wasm_bindgen_test]
fn version_and_presets_are_reported() {
    assert!(!version().is_empty());
    let p = presets();
    assert!(js_sys::Array::is_array(&p));
    assert_eq!(js_sys::Array::from(&p).length(), 4);
}

#[wasm_bindgen_test]
fn each_solver_converges_on_seed_in_the_browser() {
    for solver in ["ddp", "ilqr", "adjoint", "sqp"] {
        let mut s = Session::new(&seed_json(), solver, "").unwrap_or_else(|_| panic!("{solver}"));
        let mut first = true;
        while s.step() {
            if first {
                // Iteration 0 is the PD guess: N + 1 states of 2n values.
                assert_eq!(s.states().len(), 201 * 4);
                assert_eq!(s.controls().len(), 200 * 2);
                first = false;
            }
        }
        let r = s.result();
        let status = field(&r, "status").as_string().unwrap();
        let err = field(&r, "terminal_error").as_f64().unwrap();
        let tol = if solver == "adjoint" { 1e-6 } else { 1e-8 };
        assert_eq!(status, "converged", "{solver}");
        assert!(err <= tol, "{solver}: terminal error {err}");
        assert!(field(&r, "cost").as_f64().unwrap().is_finite());
    }
}

#[wasm_bindgen_test]
fn ddp_and_ilqr_hand_out_their_feedback_gains_the_others_none() {
    for (solver, len) in [("ddp", 200 * 2 * 4), ("ilqr", 200 * 2 * 4), ("sqp", 0)] {
        let mut s = Session::new(&seed_json(), solver, "").unwrap();
        while s.step() {}
        let k = s.feedback_gains();
        assert_eq!(k.len(), len, "{solver}");
        assert!(k.iter().all(|v| v.is_finite()), "{solver}");
        if len > 0 {
            assert!(k.iter().any(|v| *v != 0.0), "{solver}: all gains zero");
        }
    }
}

#[wasm_bindgen_test]
fn bad_input_is_a_readable_error_not_a_panic() {
    assert!(validate_problem("{not json").is_err());
    let mut p = spacetime::presets::preset("seed").unwrap();
    p.steps = 0;
    let bad = serde_json::to_string(&p).unwrap();
    assert!(validate_problem(&bad).is_err());
    assert!(Session::new(&bad, "ddp", "").is_err());
    assert!(Session::new(&seed_json(), "newton", "").is_err());
    // A backtracking factor above 1 used to make the line search loop forever.
    assert!(Session::new(&seed_json(), "sqp", r#"{"sqp":{"backtrack":1.5}}"#).is_err());
    assert!(Session::new(&seed_json(), "sqp", "{not json").is_err());
    // A start count of 0 or in the millions is an error, not an empty or
    // hours-long solve.
    assert!(solve_multistart(&seed_json(), "ddp", 0).is_err());
    assert!(solve_multistart(&seed_json(), "ddp", 1_000_000).is_err());
    let chain = serde_json::to_string(&spacetime::model::Chain::uniform(2, 1.0, 1.0)).unwrap();
    assert!(inverse_kinematics(&chain, &[0.0], 1.0, 0.0).is_err());
    let q = inverse_kinematics(&chain, &[0.1, 0.2], 1.0, 1.0).unwrap();
    assert_eq!(q.len(), 2);
}
