//! JavaScript bindings: conversion only, all logic lives in the Rust core.
//!
//! Long-lived state (the problem and the running solver) stays in Rust in a
//! [`Session`]; JS drives it one iteration at a time with `step()` so that a
//! Web Worker stays responsive between iterations and a new problem can
//! cancel the old solve. Trajectories cross as `Float64Array`s.
//! A Rust panic is logged by `console_error_panic_hook` and surfaces in JS as
//! a thrown `RuntimeError`; the page's worker reports it and is restarted.
//!
//! With `--features rapier`, [`online`] adds the live mode and "play in the
//! engine" (a second package: the engine would double the page's wasm).

use crate::export;
use crate::model::kinematics;
use crate::model::Chain;
use crate::presets::{preset, PRESETS};
use crate::problem::{Ocp, Problem};
use crate::solver::multistart::multistart;
use crate::solver::pd::pd_guess;
use crate::solver::{method, Driver, IterationReport, Settings, SolverKind, Status, Trajectory};
use wasm_bindgen::prelude::*;

#[cfg(feature = "rapier")]
pub mod online;

#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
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

fn err(e: impl std::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}

fn parse_problem(json: &str) -> Result<(Problem, Ocp), JsError> {
    let p: Problem =
        serde_json::from_str(json).map_err(|e| err(format!("malformed problem JSON: {e}")))?;
    let ocp = p.discretise().map_err(err)?;
    Ok((p, ocp))
}

fn to_js<T: serde::Serialize>(v: &T) -> JsValue {
    // Plain data (numbers, strings, arrays); maps become plain objects.
    v.serialize(&serde_wasm_bindgen::Serializer::json_compatible())
        .unwrap_or(JsValue::NULL)
}

/// `[{name, description, problem}]` for every preset.
#[wasm_bindgen]
pub fn presets() -> JsValue {
    let v: Vec<_> = PRESETS
        .iter()
        .map(|(name, what)| {
            serde_json::json!({"name": name, "description": what,
                               "problem": preset(name).expect("presets are valid")})
        })
        .collect();
    to_js(&v)
}

/// Throws a readable error if the problem JSON is malformed or invalid.
#[wasm_bindgen]
pub fn validate_problem(problem_json: &str) -> Result<(), JsError> {
    parse_problem(problem_json).map(|_| ())
}

/// Joint angles putting the end effector at (x, y), starting from `q0`.
#[wasm_bindgen]
pub fn inverse_kinematics(
    chain_json: &str,
    q0: &[f64],
    x: f64,
    y: f64,
) -> Result<Vec<f64>, JsError> {
    let chain: Chain =
        serde_json::from_str(chain_json).map_err(|e| err(format!("malformed chain JSON: {e}")))?;
    chain.validate().map_err(err)?;
    if q0.len() != chain.n() || !(x.is_finite() && y.is_finite()) {
        return Err(err(
            "inverse_kinematics: q0 must have one angle per link and (x, y) be finite",
        ));
    }
    Ok(kinematics::inverse_kinematics(&chain, q0, [x, y]))
}

fn traj_from(xs: &[f64], us: &[f64], nx: usize, nu: usize) -> Result<Trajectory, JsError> {
    if nx == 0
        || nu == 0
        || xs.len() % nx != 0
        || us.len() % nu != 0
        || xs.len() / nx != us.len() / nu + 1
    {
        return Err(err("trajectory arrays do not match nx, nu"));
    }
    Ok(Trajectory {
        nx,
        nu,
        xs: xs.to_vec(),
        us: us.to_vec(),
    })
}

/// CSV (t, q, q̇, u) of a trajectory.
#[wasm_bindgen]
pub fn export_csv(
    xs: &[f64],
    us: &[f64],
    nx: usize,
    nu: usize,
    dt: f64,
) -> Result<String, JsError> {
    Ok(export::csv(&traj_from(xs, us, nx, nu)?, dt))
}

/// JSON {dt, t, q, qd, u} of a trajectory.
#[wasm_bindgen]
pub fn export_json(
    xs: &[f64],
    us: &[f64],
    nx: usize,
    nu: usize,
    dt: f64,
) -> Result<String, JsError> {
    Ok(export::json(&traj_from(xs, us, nx, nu)?, dt))
}

/// A problem and a running solver.
#[wasm_bindgen]
pub struct Session {
    ocp: Ocp,
    driver: Driver,
    last: Option<IterationReport>,
}

#[wasm_bindgen]
impl Session {
    /// Validates the problem and prepares `solver` (ddp, ilqr, adjoint, sqp)
    /// from the PD guess; `settings_json` may be "" for defaults.
    #[wasm_bindgen(constructor)]
    pub fn new(problem_json: &str, solver: &str, settings_json: &str) -> Result<Session, JsError> {
        let (_, ocp) = parse_problem(problem_json)?;
        let kind: SolverKind = solver.parse().map_err(err)?;
        let settings: Settings = if settings_json.trim().is_empty() {
            Settings::default()
        } else {
            serde_json::from_str(settings_json)
                .map_err(|e| err(format!("malformed settings JSON: {e}")))?
        };
        settings.validate().map_err(err)?;
        let guess = pd_guess(&ocp, ocp.pd);
        let driver = Driver::new(method(kind, &ocp, &settings), &guess);
        Ok(Session {
            ocp,
            driver,
            last: None,
        })
    }

    /// Runs one iteration (the first call evaluates the PD guess, iteration
    /// 0). Returns false once the solve has ended.
    pub fn step(&mut self) -> bool {
        match self.driver.step(&self.ocp, false) {
            Some(r) => {
                self.last = Some(r);
                true
            }
            None => false,
        }
    }

    /// Stops the solve.
    pub fn cancel(&mut self) {
        self.driver.cancel();
    }

    pub fn finished(&self) -> bool {
        self.driver.status().is_some()
    }

    /// The latest iteration report {iteration, cost, violation, kkt, step,
    /// regularization, elapsed_ms} (null before the first step).
    pub fn report(&self) -> JsValue {
        to_js(&self.last)
    }

    /// Status and figures of the current iterate: {status, reason, solver,
    /// iterations, cost, terminal_error, violation, kkt, max_torque, solve_ms};
    /// status is "running" until the solve ends.
    pub fn result(&self) -> JsValue {
        let r = self.driver.summary(&self.ocp);
        let solver = self.driver.method().name();
        let (status, reason) = match self.driver.status() {
            None => ("running", String::new()),
            Some(Status::Stalled(s)) => ("stalled", s.clone()),
            Some(Status::Diverged(s)) => ("diverged", s.clone()),
            Some(s) => (s.name(), String::new()),
        };
        let v = serde_json::json!({
            "status": status, "reason": reason, "solver": solver,
            "iterations": r.iterations, "cost": r.cost, "terminal_error": r.terminal_error,
            "violation": r.violation, "kkt": r.kkt, "max_torque": r.max_torque,
            "solve_ms": r.solve_ms,
        });
        to_js(&v)
    }

    /// Current states x_0 … x_N, flat ((N + 1) · nx).
    pub fn states(&self) -> Vec<f64> {
        self.driver.method().trajectory().xs.clone()
    }

    /// Current controls u_0 … u_{N−1}, flat (N · nu).
    pub fn controls(&self) -> Vec<f64> {
        self.driver.method().trajectory().us.clone()
    }

    /// Feedback gains K_t of the current trajectory, flat N · nu · nx
    /// (row-major nu × nx per step), for DDP and iLQR; empty for the
    /// solvers that keep none (adjoint, SQP).
    pub fn feedback_gains(&self) -> Vec<f64> {
        self.driver
            .method()
            .feedback()
            .map(<[f64]>::to_vec)
            .unwrap_or_default()
    }

    pub fn nx(&self) -> usize {
        self.ocp.nx()
    }
    pub fn nu(&self) -> usize {
        self.ocp.nu()
    }
    pub fn steps(&self) -> usize {
        self.ocp.steps
    }
    pub fn dt(&self) -> f64 {
        self.ocp.dt()
    }
}

/// K-start solve, one start after another. Returns
/// `{best, starts: [{status, cost, iterations, terminal_error, xs, us}]}`
/// (`best` is null when no start converged).
#[wasm_bindgen]
pub fn solve_multistart(problem_json: &str, solver: &str, k: usize) -> Result<JsValue, JsError> {
    let (_, ocp) = parse_problem(problem_json)?;
    let kind: SolverKind = solver.parse().map_err(err)?;
    let ms = multistart(&ocp, kind, &Settings::default(), k).map_err(err)?;
    let starts: Vec<_> = ms
        .results
        .iter()
        .map(|r| {
            serde_json::json!({"status": r.status.name(), "cost": r.cost, "iterations": r.iterations,
                               "terminal_error": r.terminal_error, "xs": r.trajectory.xs, "us": r.trajectory.us})
        })
        .collect();
    Ok(to_js(
        &serde_json::json!({"best": ms.best, "starts": starts}),
    ))
}
