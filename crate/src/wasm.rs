//! JavaScript bindings: each method delegates to the Rust core in one call.
//!
//! Long-lived state (the problem and the running solver) stays in Rust in a
//! [`Session`]; JS drives it one iteration at a time with `step()` so that a
//! Web Worker stays responsive between iterations and a new problem can
//! cancel the old solve. Trajectories cross as `Float64Array`s, everything
//! else as plain objects whose TypeScript types are generated from the Rust
//! types (tsify) into the package's `.d.ts`.
//!
//! Errors are thrown as [`FieldError`] objects `{field, message}`. A Rust
//! panic is logged by `console_error_panic_hook` and surfaces in JS as a
//! thrown `RuntimeError`; the page's worker reports it and is restarted.
//!
//! String arguments arrive as `JsValue`s (typed `string` in the `.d.ts`)
//! and are checked here: wasm-bindgen's own `&str` conversion of a number
//! or `undefined` traps the instance instead of throwing.
//!
//! The packages are built with `--weak-refs`, so a `Session` that JS drops
//! without `free()` is released by the garbage collector.
//!
//! With `--features rapier`, [`online`] adds the live mode and "play in the
//! engine" (a second package: the engine would double the page's wasm).

use crate::error::{whole, FieldError};
use crate::export;
use crate::model::{kinematics, MAX_LINKS};
use crate::presets::catalogue;
use crate::problem::{Ocp, Problem, MAX_DT, MAX_OBSTACLES, MAX_STEPS};
use crate::solver::multistart::{start_guess, DEFAULT_AMPLITUDE, MAX_STARTS};
use crate::solver::{Multipliers, Session as Solve, Settings, SolverKind, Trajectory};
use serde::Serialize;
use wasm_bindgen::prelude::*;

#[cfg(feature = "rapier")]
pub mod online;

#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
}

impl From<FieldError> for JsValue {
    fn from(e: FieldError) -> JsValue {
        to_js(&e)
    }
}

/// Any error of the crate as the `{field, message}` object JS receives.
fn err(e: impl Into<FieldError>) -> FieldError {
    e.into()
}

fn to_js<T: Serialize>(v: &T) -> JsValue {
    // Plain data (numbers, strings, arrays); maps become plain objects.
    v.serialize(&serde_wasm_bindgen::Serializer::json_compatible())
        .unwrap_or(JsValue::NULL)
}

/// A string argument from JS, or a [`FieldError`] naming `field` if it is
/// anything else.
fn text(field: &str, v: &JsValue) -> Result<String, FieldError> {
    v.as_string().ok_or_else(|| {
        let got = if v.is_null() {
            "null".to_string()
        } else {
            v.js_typeof().as_string().unwrap_or_default()
        };
        FieldError::new(field, format!("{field} must be a string, got {got}"))
    })
}

fn parse_problem(json: &str) -> Result<(Problem, Ocp), FieldError> {
    let p = Problem::from_json(json)?;
    let ocp = p.discretise().map_err(err)?;
    Ok((p, ocp))
}

/// Panics with `message`. Test hook only: it exists so that the page tests can
/// prove the panic path end to end (the panic hook logs the message, the
/// worker reports it to the page as a readable error, and the page restarts
/// the worker). It touches no state.
#[wasm_bindgen]
pub fn panic_for_test(message: &str) {
    panic!("{message}");
}

/// Crate version, so the page can show what it runs.
#[wasm_bindgen]
pub fn version() -> String {
    env!("CARGO_PKG_VERSION").to_string()
}

/// The bounds that validation enforces, for the page's controls.
#[derive(Serialize, tsify::Tsify)]
pub struct Limits {
    pub max_links: usize,
    pub max_steps: usize,
    /// Largest time step T/N, s.
    pub max_dt: f64,
    pub max_starts: usize,
    pub max_obstacles: usize,
}

#[wasm_bindgen(unchecked_return_type = "Limits")]
pub fn limits() -> JsValue {
    to_js(&Limits {
        max_links: MAX_LINKS,
        max_steps: MAX_STEPS,
        max_dt: MAX_DT,
        max_starts: MAX_STARTS,
        max_obstacles: MAX_OBSTACLES,
    })
}

/// Every preset with its name, description and problem.
#[wasm_bindgen(unchecked_return_type = "PresetInfo[]")]
pub fn presets() -> JsValue {
    to_js(&catalogue())
}

/// Throws a [`FieldError`] if the problem JSON is malformed or invalid.
#[wasm_bindgen]
pub fn validate_problem(
    #[wasm_bindgen(unchecked_param_type = "string")] problem_json: JsValue,
) -> Result<(), FieldError> {
    parse_problem(&text("problem", &problem_json)?).map(|_| ())
}

/// Joint angles putting the end effector of the problem's arm at (x, y),
/// starting from `q0`; non-finite input, or angles that would not be
/// finite, throw. The problem, not the chain alone, is parsed: one parser
/// less in the page's package.
#[wasm_bindgen]
pub fn inverse_kinematics(
    #[wasm_bindgen(unchecked_param_type = "string")] problem_json: JsValue,
    q0: &[f64],
    x: f64,
    y: f64,
) -> Result<Vec<f64>, FieldError> {
    let chain = Problem::from_json(&text("problem", &problem_json)?)?.chain;
    chain.validate()?;
    kinematics::inverse_kinematics_checked(&chain, q0, [x, y])
}

/// The JSON trajectory file (docs/trajectory-file.md) of a trajectory of
/// the problem, with the multipliers (or null) a `Session` gave.
#[wasm_bindgen]
pub fn export_json(
    #[wasm_bindgen(unchecked_param_type = "string")] problem_json: JsValue,
    xs: &[f64],
    us: &[f64],
    #[wasm_bindgen(unchecked_param_type = "Multipliers | null")] multipliers: JsValue,
) -> Result<String, FieldError> {
    let (_, ocp) = parse_problem(&text("problem", &problem_json)?)?;
    let traj = Trajectory::from_flat(xs, us, ocp.nx(), ocp.nu())?;
    let multipliers = multipliers_of(&multipliers, &ocp)?;
    export::json(&ocp, &traj, multipliers.as_ref())
}

/// Multipliers from JS (null or undefined: none), checked against `ocp`.
fn multipliers_of(js: &JsValue, ocp: &Ocp) -> Result<Option<Multipliers>, FieldError> {
    if js.is_null() || js.is_undefined() {
        return Ok(None);
    }
    let m: Multipliers = serde_wasm_bindgen::from_value(js.clone())
        .map_err(|e| FieldError::new("multipliers", e))?;
    m.check(ocp, "multipliers")?;
    Ok(Some(m))
}

/// The problem, solver and settings a `Session` is made from.
fn session_inputs(
    problem_json: &JsValue,
    solver: &JsValue,
    settings_json: &JsValue,
) -> Result<(Ocp, SolverKind, Settings), FieldError> {
    let (_, ocp) = parse_problem(&text("problem", problem_json)?)?;
    let kind = text("solver", solver)?.parse().map_err(err)?;
    let settings = Settings::from_json(&text("settings", settings_json)?)?;
    Ok((ocp, kind, settings))
}

/// A problem and a running solver.
#[wasm_bindgen]
pub struct Session {
    inner: Solve,
}

#[wasm_bindgen]
impl Session {
    /// Validates the problem and prepares `solver` (ddp, ilqr, adjoint, sqp)
    /// from the PD guess; `settings_json` may be "" for defaults.
    #[wasm_bindgen(constructor)]
    pub fn new(
        #[wasm_bindgen(unchecked_param_type = "string")] problem_json: JsValue,
        #[wasm_bindgen(unchecked_param_type = "string")] solver: JsValue,
        #[wasm_bindgen(unchecked_param_type = "string")] settings_json: JsValue,
    ) -> Result<Session, FieldError> {
        let (ocp, kind, settings) = session_inputs(&problem_json, &solver, &settings_json)?;
        Ok(Session {
            inner: Solve::new(ocp, kind, &settings),
        })
    }

    /// As the constructor, but started from a trajectory (flat states and
    /// controls, as `states()` and `controls()` give them) and, for a warm
    /// start, the multipliers that `multipliers()` gave (or null).
    pub fn from_guess(
        #[wasm_bindgen(unchecked_param_type = "string")] problem_json: JsValue,
        #[wasm_bindgen(unchecked_param_type = "string")] solver: JsValue,
        #[wasm_bindgen(unchecked_param_type = "string")] settings_json: JsValue,
        xs: &[f64],
        us: &[f64],
        #[wasm_bindgen(unchecked_param_type = "Multipliers | null")] multipliers: JsValue,
    ) -> Result<Session, FieldError> {
        let (ocp, kind, settings) = session_inputs(&problem_json, &solver, &settings_json)?;
        let guess = Trajectory::from_flat(xs, us, ocp.nx(), ocp.nu())?;
        if guess.steps() != ocp.steps {
            return Err(FieldError::new(
                "us",
                format!(
                    "{} controls for {} steps of {} torques",
                    us.len(),
                    ocp.steps,
                    ocp.nu()
                ),
            ));
        }
        let multipliers = multipliers_of(&multipliers, &ocp)?;
        Ok(Session {
            inner: Solve::from_guess(ocp, kind, &settings, &guess, multipliers),
        })
    }

    /// Runs one iteration (the first call evaluates the PD guess, iteration
    /// 0). Returns false once the solve has ended.
    pub fn step(&mut self) -> bool {
        self.inner.step()
    }

    /// Stops the solve.
    pub fn cancel(&mut self) {
        self.inner.cancel()
    }

    pub fn finished(&self) -> bool {
        self.inner.finished()
    }

    /// The latest iteration report (null before the first step).
    #[wasm_bindgen(unchecked_return_type = "IterationReport | null")]
    pub fn report(&self) -> JsValue {
        to_js(&self.inner.report())
    }

    /// Status and figures of the current iterate; status is "running" until
    /// the solve ends.
    #[wasm_bindgen(unchecked_return_type = "Summary")]
    pub fn result(&self) -> JsValue {
        to_js(&self.inner.summary())
    }

    /// Each kind of constraint's violation at the current iterate, in the
    /// order of `Violations::to_array` (dynamics, terminal, torque, contact,
    /// ground, obstacles).
    pub fn violations(&self) -> Vec<f64> {
        self.inner.violations().to_array().to_vec()
    }

    /// The current iterate's ground force [f_x, f_y] on every contact point
    /// at every step, flat N · contacts · 2 (zero where a point is not held;
    /// empty for an arm).
    pub fn ground_forces(&self) -> Vec<f64> {
        self.inner.ground_forces()
    }

    /// Current states x_0 … x_N, flat ((N + 1) · nx).
    pub fn states(&self) -> Vec<f64> {
        self.inner.method().trajectory().xs.clone()
    }

    /// Current controls u_0 … u_{N−1}, flat (N · nu).
    pub fn controls(&self) -> Vec<f64> {
        self.inner.method().trajectory().us.clone()
    }

    /// Feedback gains K_t of the current trajectory, flat N · nu · nx
    /// (row-major nu × nx per step), for DDP and iLQR; empty for the
    /// solvers that keep none (adjoint, SQP).
    pub fn feedback_gains(&self) -> Vec<f64> {
        self.inner.method().feedback().unwrap_or_default().to_vec()
    }

    /// The solver's multipliers at the current iterate, for a warm start
    /// (null for a solver that keeps none).
    #[wasm_bindgen(unchecked_return_type = "Multipliers | null")]
    pub fn multipliers(&self) -> JsValue {
        to_js(&self.inner.method().multipliers(self.inner.ocp()))
    }

    pub fn nx(&self) -> usize {
        self.inner.ocp().nx()
    }
    pub fn nu(&self) -> usize {
        self.inner.ocp().nu()
    }
    pub fn steps(&self) -> usize {
        self.inner.ocp().steps
    }
    pub fn dt(&self) -> f64 {
        self.inner.ocp().dt()
    }
}

/// Start k of a multi-start (0: the PD guess), as a trajectory to hand to
/// `Session.from_guess` with null multipliers: a pool of workers runs the
/// starts of the CLI's `--multistart` one each, to the same bits, without
/// blocking the page's thread for K solves.
#[wasm_bindgen(unchecked_return_type = "Trajectory")]
pub fn multistart_guess(
    #[wasm_bindgen(unchecked_param_type = "string")] problem_json: JsValue,
    k: f64,
) -> Result<JsValue, FieldError> {
    let (_, ocp) = parse_problem(&text("problem", &problem_json)?)?;
    let k = whole("k", k, 0, MAX_STARTS - 1)?;
    Ok(to_js(&start_guess(&ocp, k, DEFAULT_AMPLITUDE)))
}
