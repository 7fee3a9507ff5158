//! wasm-bindgen tests of the bindings, run in headless Chromium.
#![cfg(target_arch = "wasm32")]
use spacetime::wasm::{
    export_json, inverse_kinematics, limits, multistart_guess, presets, validate_problem, version,
    Session,
};
use wasm_bindgen::JsValue;
use wasm_bindgen_test::*;
wasm_bindgen_test_configure!(run_in_browser);

fn seed_json() -> JsValue {
    js(&serde_json::to_string(&spacetime::presets::preset("seed").unwrap()).unwrap())
}

/// A string as JS passes it.
fn js(s: &str) -> JsValue {
    JsValue::from_str(s)
}

fn field(v: &JsValue, name: &str) -> JsValue {
    js_sys::Reflect::get(v, &JsValue::from_str(name)).unwrap()
}

#[wasm_bindgen_test]
fn version_and_presets_are_reported() {
    assert!(!version().is_empty());
    let p = presets();
    assert!(js_sys::Array::is_array(&p));
    assert_eq!(
        js_sys::Array::from(&p).length() as usize,
        spacetime::presets::PRESETS.len()
    );
    let first = js_sys::Array::from(&p).get(0);
    assert_eq!(field(&first, "name").as_string().unwrap(), "seed");
    assert!(field(&field(&first, "problem"), "chain").is_object());
    let l = limits();
    assert_eq!(
        field(&l, "max_links").as_f64(),
        Some(spacetime::model::MAX_LINKS as f64)
    );
    assert_eq!(
        field(&l, "max_obstacles").as_f64(),
        Some(spacetime::problem::MAX_OBSTACLES as f64)
    );
    assert_eq!(
        field(&l, "max_steps").as_f64(),
        Some(spacetime::problem::MAX_STEPS as f64)
    );
}

#[wasm_bindgen_test]
fn each_solver_converges_on_seed_in_the_browser() {
    for solver in ["ddp", "ilqr", "adjoint", "sqp"] {
        let mut s =
            Session::new(seed_json(), js(solver), js("")).unwrap_or_else(|_| panic!("{solver}"));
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
        let mut s = Session::new(seed_json(), js(solver), js("")).unwrap();
        while s.step() {}
        let k = s.feedback_gains();
        assert_eq!(k.len(), len, "{solver}");
        assert!(k.iter().all(|v| v.is_finite()), "{solver}");
        if len > 0 {
            assert!(k.iter().any(|v| *v != 0.0), "{solver}: all gains zero");
        }
    }
}

/// The field a binding's error names.
fn field_of<T>(r: Result<T, spacetime::error::FieldError>) -> String {
    match r {
        Ok(_) => panic!("accepted"),
        Err(e) => e.field,
    }
}

/// A character's session hands out its iterate's violations by kind (whose
/// largest is the reported violation) and its ground forces, one [f_x, f_y]
/// per contact point and step, upward where held.
#[wasm_bindgen_test]
fn a_characters_violations_by_kind_and_ground_forces() {
    let hop = js(&serde_json::to_string(&spacetime::presets::preset("luxo_hop").unwrap()).unwrap());
    let mut s = Session::new(hop, js("sqp"), js("")).unwrap();
    for _ in 0..3 {
        s.step();
    }
    let v = s.violations();
    assert_eq!(v.len(), 6);
    let reported = field(&s.result(), "violation").as_f64().unwrap();
    let worst = v.iter().copied().fold(0.0, f64::max);
    assert!(
        (worst - reported).abs() <= 1e-12 * (1.0 + reported),
        "{v:?} {reported}"
    );
    let f = s.ground_forces();
    assert_eq!(f.len(), s.steps() * 2 * 2);
    // Step 0 holds both heel and toe; together they carry the lamp.
    assert!(f[1] + f[3] > 0.0, "{:?}", &f[..4]);
}

#[wasm_bindgen_test]
fn bad_input_is_an_error_naming_its_field_not_a_panic() {
    assert_eq!(field_of(validate_problem(js("{not json"))), "problem");
    let mut p = spacetime::presets::preset("seed").unwrap();
    p.steps = 0;
    let bad = serde_json::to_string(&p).unwrap();
    assert_eq!(field_of(validate_problem(js(&bad))), "steps");
    assert_eq!(field_of(Session::new(js(&bad), js("ddp"), js(""))), "steps");
    p.steps = 200;
    p.chain.links[1].mass = -1.0;
    let bad = serde_json::to_string(&p).unwrap();
    assert_eq!(field_of(validate_problem(js(&bad))), "chain.links[1].mass");
    assert_eq!(
        field_of(Session::new(seed_json(), js("newton"), js(""))),
        "solver"
    );
    // A backtracking factor above 1 would lengthen the line search's step forever.
    let backtrack = r#"{"sqp":{"backtrack":1.5}}"#;
    assert_eq!(
        field_of(Session::new(seed_json(), js("sqp"), js(backtrack))),
        "sqp.backtrack"
    );
    assert_eq!(
        field_of(Session::new(seed_json(), js("sqp"), js("{not json"))),
        "settings"
    );
    // A start index in the millions, negative or not whole is an error.
    for k in [1e6, -1.0, 1.5, f64::NAN] {
        assert_eq!(field_of(multistart_guess(seed_json(), k)), "k", "{k}");
    }
    let (xs, us) = (vec![0.0; 3 * 4], vec![0.0; 2 * 2]);
    assert_eq!(
        field_of(export_json(seed_json(), &xs, &us, JsValue::NULL)),
        "trajectory"
    );
    assert_eq!(
        field_of(export_json(js("{"), &xs, &us, JsValue::NULL)),
        "problem"
    );
    let mut p = spacetime::presets::preset("seed").unwrap();
    p.chain = spacetime::model::Chain::uniform(2, 1.0, 1.0);
    let chain = serde_json::to_string(&p).unwrap();
    assert_eq!(
        field_of(inverse_kinematics(js(&chain), &[0.0], 1.0, 0.0)),
        "q0"
    );
    assert_eq!(
        field_of(inverse_kinematics(js(&chain), &[0.0, 0.0], f64::NAN, 0.0)),
        "target"
    );
    let q = inverse_kinematics(js(&chain), &[0.1, 0.2], 1.0, 1.0).unwrap();
    assert_eq!(q.len(), 2);
    assert_eq!(
        field_of(inverse_kinematics(js(&chain), &[f64::NAN, 0.0], 1.0, 0.0)),
        "q0"
    );
    // Far beyond reach, at the edge of f64's range: the arm stretches
    // toward it, with finite angles.
    let q = inverse_kinematics(js(&chain), &[0.1, 0.2], 1e308, 0.0).unwrap();
    assert!(q.iter().all(|v| v.is_finite()), "{q:?}");
}

/// A number, null or undefined where JS should pass a string is a
/// `{field, message}` error, and the instance goes on working.
#[wasm_bindgen_test]
fn non_string_arguments_are_errors_and_the_instance_survives() {
    assert_eq!(
        field_of(validate_problem(JsValue::from_f64(123.0))),
        "problem"
    );
    assert_eq!(field_of(validate_problem(JsValue::UNDEFINED)), "problem");
    assert_eq!(
        field_of(Session::new(seed_json(), JsValue::NULL, js(""))),
        "solver"
    );
    assert_eq!(
        field_of(Session::new(seed_json(), js("sqp"), JsValue::from_f64(1.0))),
        "settings"
    );
    assert_eq!(
        field_of(inverse_kinematics(JsValue::TRUE, &[0.0, 0.0], 1.0, 0.0)),
        "problem"
    );
    match validate_problem(JsValue::from_f64(123.0)) {
        Err(e) => assert_eq!(e.message, "problem must be a string, got number"),
        Ok(_) => panic!("accepted"),
    }
    validate_problem(seed_json()).unwrap();
}

/// A time limit from the settings JSON ends the session's solve as
/// `time-limit` with finite figures, long before it would converge (DDP
/// needs 187 iterations on chain5; 1 µs is spent by evaluating the guess).
#[wasm_bindgen_test]
fn a_time_limit_ends_the_session_as_time_limit() {
    let chain5 = serde_json::to_string(&spacetime::presets::preset("chain5").unwrap()).unwrap();
    let mut s = Session::new(js(&chain5), js("ddp"), js(r#"{"time_limit_ms": 0.001}"#)).unwrap();
    while s.step() {}
    let r = s.result();
    assert_eq!(field(&r, "status").as_string().unwrap(), "time-limit");
    assert!(field(&r, "iterations").as_f64().unwrap() < 187.0);
    assert!(field(&r, "cost").as_f64().unwrap().is_finite());
}

#[wasm_bindgen_test]
fn errors_cross_to_js_as_field_and_message() {
    let e = match Session::new(seed_json(), js("newton"), js("")) {
        Ok(_) => panic!("accepted"),
        Err(e) => JsValue::from(e),
    };
    assert_eq!(field(&e, "field").as_string().unwrap(), "solver");
    assert!(field(&e, "message").as_string().unwrap().contains("newton"));
}

/// A fixed set of hostile problems (one field of seed's replaced each), the
/// cases the native property tests (tests/hostile_input.rs) draw from,
/// through the wasm `Session`: each is refused with a `{field, message}`
/// object naming a field, or solved to a status whose measures are finite
/// when it says converged; none traps the instance.
#[wasm_bindgen_test]
fn hostile_problems_through_the_session_are_refused_or_solved() {
    let base: serde_json::Value =
        serde_json::to_value(spacetime::presets::preset("seed").unwrap()).unwrap();
    let values = [
        serde_json::json!(0),
        serde_json::json!(-1),
        serde_json::json!(1.5),
        serde_json::json!(1e300),
        serde_json::json!(-1e300),
        serde_json::json!(1e-300),
        serde_json::json!("NaN"),
        serde_json::json!(null),
        serde_json::json!([]),
        serde_json::json!({}),
    ];
    let pointers = [
        "/steps",
        "/horizon",
        "/chain/links/0/mass",
        "/chain/links/1/length",
        "/chain/gravity",
        "/start/0",
        "/goal/3",
        "/pd/kp",
        "/integrator",
        "/terminal",
    ];
    let settings = js(
        r#"{"ddp":{"max_iterations":20},"adjoint":{"max_iterations":20},"sqp":{"max_iterations":20}}"#,
    );
    for pointer in pointers {
        for value in &values {
            let mut v = base.clone();
            *v.pointer_mut(pointer).unwrap() = value.clone();
            let text = js(&v.to_string());
            match Session::new(text, js("ddp"), settings.clone()) {
                Err(e) => assert!(
                    !e.field.is_empty() && e.field != "problem",
                    "{pointer} = {value}: {} ({})",
                    e.field,
                    e.message
                ),
                Ok(mut s) => {
                    while s.step() {}
                    let r = s.result();
                    let status = field(&r, "status").as_string().unwrap();
                    if status == "converged" {
                        for m in ["cost", "violation", "kkt", "terminal_error"] {
                            let x = field(&r, m).as_f64().unwrap_or(f64::NAN);
                            assert!(x.is_finite(), "{pointer} = {value}: {m} = {x}");
                        }
                    }
                    assert!(field(&r, "iterations").as_f64().unwrap() <= 20.0);
                }
            }
        }
    }
}

/// A Session started from another's answer and multipliers stops within two
/// iterations at the same J; multipliers of the wrong size, or controls for
/// another step count, are refused naming the field.
#[wasm_bindgen_test]
fn a_session_from_an_answer_warm_starts() {
    for solver in ["ddp", "ilqr", "adjoint", "sqp"] {
        let mut cold = Session::new(seed_json(), js(solver), js("")).unwrap();
        while cold.step() {}
        let (xs, us, m) = (cold.states(), cold.controls(), cold.multipliers());
        assert!(!m.is_null(), "{solver} keeps multipliers");
        let mut warm = Session::from_guess(seed_json(), js(solver), js(""), &xs, &us, m).unwrap();
        while warm.step() {}
        let (rc, rw) = (cold.result(), warm.result());
        let its = field(&rw, "iterations").as_f64().unwrap();
        assert!(its <= 2.0, "{solver}: {its} iterations from its own answer");
        let (jc, jw) = (
            field(&rc, "cost").as_f64().unwrap(),
            field(&rw, "cost").as_f64().unwrap(),
        );
        assert!((jc - jw).abs() <= 1e-8 * jc, "{solver}: J {jw} from {jc}");
    }
    let mut cold = Session::new(seed_json(), js("sqp"), js("")).unwrap();
    while cold.step() {}
    let (xs, us, m) = (cold.states(), cold.controls(), cold.multipliers());
    // Array.from copies: the shortened copy replaces the field.
    let costates = js_sys::Array::from(&field(&m, "costates"));
    costates.pop();
    js_sys::Reflect::set(&m, &js("costates"), &costates).unwrap();
    assert_eq!(
        field_of(Session::from_guess(
            seed_json(),
            js("sqp"),
            js(""),
            &xs,
            &us,
            m
        )),
        "multipliers.costates"
    );
    assert_eq!(
        field_of(Session::from_guess(
            seed_json(),
            js("sqp"),
            js(""),
            &xs,
            &us,
            js("x")
        )),
        "multipliers"
    );
    assert_eq!(
        field_of(Session::from_guess(
            seed_json(),
            js("ddp"),
            js(""),
            &xs[..101 * 4],
            &us[..100 * 2],
            JsValue::NULL
        )),
        "us"
    );
}

/// Start k of a multi-start, solved by a Session of its own (as one worker
/// of a pool would), gives the bits the crate's `multistart` (the CLI's
/// `--multistart`) gives for it.
#[wasm_bindgen_test]
fn a_session_from_a_multistart_guess_is_that_start_to_the_bit() {
    let ocp = spacetime::presets::preset("seed")
        .unwrap()
        .discretise()
        .unwrap();
    let ms = spacetime::solver::multistart::multistart(
        &ocp,
        spacetime::solver::SolverKind::Ddp,
        &spacetime::solver::Settings::default(),
        4,
    )
    .unwrap();
    let floats = |v: JsValue| js_sys::Float64Array::new(&v).to_vec();
    for k in 0..4 {
        let g = multistart_guess(seed_json(), k as f64).unwrap();
        let (xs, us) = (floats(field(&g, "xs")), floats(field(&g, "us")));
        let mut s =
            Session::from_guess(seed_json(), js("ddp"), js(""), &xs, &us, JsValue::NULL).unwrap();
        while s.step() {}
        let want = &ms.results[k];
        let cost = field(&s.result(), "cost").as_f64().unwrap();
        assert_eq!(cost.to_bits(), want.cost.to_bits(), "start {k}");
        assert_eq!(s.controls(), want.trajectory.us, "start {k}: controls");
    }
    assert_eq!(field_of(multistart_guess(seed_json(), 64.0)), "k");
    assert_eq!(field_of(multistart_guess(seed_json(), 1.5)), "k");
}
