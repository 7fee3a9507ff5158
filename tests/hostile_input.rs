//! Property tests over hostile input: a preset's problem JSON with one field
//! replaced by a hostile value (NaN-like strings, ±huge, zero, negative, tiny,
//! fractional, wrong types, null) or one array's length changed, and settings
//! JSON the same way. For every case:
//!
//! - nothing panics (proptest reports a panic as a failure);
//! - a rejection names a field: a path into the input whose first part is
//!   the mutated top-level key or one it is checked against (the chain's link
//!   count sets the lengths of start, goal and torque_limit; horizon and steps
//!   make dt; the start and goal poses must clear the obstacles), never the
//!   input as a whole;
//! - an accepted problem's solve ends within its iteration limit, with a
//!   status that matches its measures, and nothing non-finite is reported as
//!   converged.

use proptest::prelude::*;
use serde_json::{json, Value};
use spacetime::error::FieldError;
use spacetime::presets::preset;
use spacetime::problem::{Ocp, Problem};
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{solve, Settings, Silent, SolverKind, Status};

/// Leaf paths of a JSON value, as (path, pointer) pairs: `chain.links[1].mass`
/// and `/chain/links/1/mass`.
fn leaves(v: &Value, path: &str, pointer: &str, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                leaves(x, &p, &format!("{pointer}/{k}"), out);
            }
        }
        Value::Array(a) => {
            out.push((path.to_string(), pointer.to_string()));
            for (i, x) in a.iter().enumerate() {
                leaves(x, &format!("{path}[{i}]"), &format!("{pointer}/{i}"), out);
            }
        }
        _ => out.push((path.to_string(), pointer.to_string())),
    }
}

fn hostile() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(json!(0)),
        Just(json!(-1)),
        Just(json!(-0.0)),
        Just(json!(1.5)),
        Just(json!(1e-300)),
        Just(json!(1e300)),
        Just(json!(-1e300)),
        Just(json!(1e18)),
        Just(json!(4294967296u64)),
        Just(json!("NaN")),
        Just(json!("inf")),
        Just(json!(null)),
        Just(json!(true)),
        Just(json!([])),
        Just(json!({})),
        (-1e6f64..1e6).prop_map(|x| json!(x)),
    ]
}

/// Top-level keys a rejection of a mutation of `top` may name.
fn related(top: &str) -> &'static [&'static str] {
    match top {
        // The plant (an arm's chain, a character's tree) sets every size,
        // and a tree's contacts are its phases' names.
        "chain" | "tree" => &[
            "chain",
            "tree",
            "phases",
            "start",
            "goal",
            "torque_limit",
            "via_points",
            "control_weight",
            "state_weight",
            "free_terminal",
            "obstacles",
        ],
        // A character's phases must add up to N.
        "horizon" | "steps" => &["horizon", "steps", "via_points", "phases"],
        "via_points" => &["via_points"],
        // The goal pose is checked against the obstacles only where the
        // terminal condition fixes it, and a soft terminal frees nothing.
        "terminal" => &["terminal", "obstacles", "free_terminal"],
        // A character's start must fit its first phase.
        "start" => &["start", "obstacles", "phases"],
        "goal" => &["goal", "obstacles"],
        "obstacles" => &["obstacles"],
        "obstacle_margin" => &["obstacle_margin", "obstacles"],
        "torque_limit" => &["torque_limit"],
        "pd" => &["pd"],
        "integrator" => &["integrator"],
        "control_weight" => &["control_weight"],
        "state_weight" => &["state_weight"],
        "free_terminal" => &["free_terminal", "obstacles"],
        "phases" => &["phases"],
        "friction" => &["friction"],
        // A block under the start's feet leaves them off its surface.
        "ground" => &["ground", "phases"],
        _ => &[],
    }
}

fn first_part(field: &str) -> &str {
    field.split(['.', '[']).next().unwrap_or("")
}

fn problem_json(task: &str) -> Value {
    serde_json::to_value(preset(task).unwrap()).unwrap()
}

/// A short solve of every solver on `ocp`: ends within the limit, and its
/// status agrees with its measures.
fn check_solves(ocp: &Ocp) -> Result<(), TestCaseError> {
    // Bounded work per case: long horizons are valid but slow to fuzz.
    if ocp.steps > 2000 {
        return Ok(());
    }
    let settings = Settings::from_json(
        r#"{"ddp":{"max_iterations":25},"adjoint":{"max_iterations":25},"sqp":{"max_iterations":25}}"#,
    )
    .unwrap();
    let guess = pd_guess(ocp, ocp.pd);
    for kind in SolverKind::ALL {
        let r = solve(kind, ocp, &guess, &settings, &mut Silent);
        prop_assert!(r.iterations <= 25, "{kind:?}: {} iterations", r.iterations);
        if r.status.is_converged() {
            prop_assert!(
                r.cost.is_finite() && r.violation.is_finite() && r.kkt.is_finite(),
                "{kind:?} converged with non-finite measures: {:?}",
                r.summary
            );
            prop_assert!(r.trajectory.is_finite(), "{kind:?}: non-finite trajectory");
        }
        if r.status == Status::Converged {
            prop_assert!(r.kkt <= r.kkt_tolerance, "{kind:?}: {:?}", r.summary);
        }
        prop_assert!(r.status != Status::Running);
    }
    Ok(())
}

/// The problem `v` (with `what` done to `path`): refused naming a field
/// related to `path`, or accepted and solved as [`check_solves`] asks.
fn check_problem(v: &Value, path: &str, what: &str) -> Result<(), TestCaseError> {
    let ocp =
        Problem::from_json(&v.to_string()).and_then(|p| p.discretise().map_err(FieldError::from));
    match ocp {
        Err(e) => {
            prop_assert!(
                related(first_part(path)).contains(&first_part(&e.field)),
                "{what} {path}: the error names {:?} ({})",
                e.field,
                e.message
            );
            Ok(())
        }
        Ok(ocp) => check_solves(&ocp),
    }
}

proptest! {
    // A fixed seed: the same cases on every run, so that CI is repeatable;
    // PROPTEST_CASES raises the count for a longer search.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(256),
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED),
        ..ProptestConfig::default()
    })]

    #[test]
    fn a_problem_with_one_hostile_field(
        task in prop::sample::select(vec!["seed", "swingup2", "seed_limited", "arm_obstacle", "luxo_hop", "luxo_hurdle"]),
        pick in any::<prop::sample::Index>(),
        value in hostile(),
    ) {
        let mut v = problem_json(task);
        let mut paths = Vec::new();
        leaves(&v, "", "", &mut paths);
        let (path, pointer) = &paths[pick.index(paths.len())];
        *v.pointer_mut(pointer).unwrap() = value;
        check_problem(&v, path, "mutated")?;
    }

    #[test]
    fn a_problem_with_one_array_resized(
        task in prop::sample::select(vec!["seed", "swingup2", "seed_limited", "arm_obstacle", "luxo_hop", "luxo_hurdle"]),
        pick in any::<prop::sample::Index>(),
        len in 0usize..12,
    ) {
        let mut v = problem_json(task);
        let mut paths = Vec::new();
        leaves(&v, "", "", &mut paths);
        let arrays: Vec<_> = paths
            .iter()
            .filter(|(_, ptr)| v.pointer(ptr).is_some_and(Value::is_array))
            .cloned()
            .collect();
        let (path, pointer) = &arrays[pick.index(arrays.len())];
        let a = v.pointer_mut(pointer).unwrap().as_array_mut().unwrap();
        let fill = a.first().cloned().unwrap_or(json!(1.0));
        a.resize(len, fill);
        check_problem(&v, path, "resized")?;
    }

    #[test]
    fn settings_with_one_hostile_field(
        pick in any::<prop::sample::Index>(),
        value in hostile(),
    ) {
        let mut v = serde_json::to_value(Settings::default()).unwrap();
        let mut paths = Vec::new();
        leaves(&v, "", "", &mut paths);
        let (path, pointer) = &paths[pick.index(paths.len())];
        *v.pointer_mut(pointer).unwrap() = value;
        if let Err(e) = Settings::from_json(&v.to_string()) {
            // The solver's section at least: a value may be refused against
            // a sibling it bounds (`sqp.reg_max` ≥ `sqp.reg_min`).
            prop_assert!(
                first_part(&e.field) == first_part(path) && e.field != "settings",
                "mutated {path}: the error names {:?} ({})", e.field, e.message
            );
            if e.field != *path {
                let parent = path.rsplit_once('.').map_or("", |p| p.0);
                prop_assert!(
                    e.field.starts_with(parent) && e.message.contains(path.as_str()),
                    "mutated {path}: the error names {:?} ({})", e.field, e.message
                );
            }
        }
    }
}
