//! Typed errors. Every bad input names the field and the offending value.

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error, serde::Serialize)]
pub enum ModelError {
    #[error("link count {0} is outside 1..={max}", max = crate::model::MAX_LINKS)]
    LinkCount(usize),
    #[error("{field} of link {link} must be finite and positive, got {value}")]
    NonPositive {
        field: &'static str,
        link: usize,
        value: f64,
    },
    #[error("{field} of link {link} must be finite and non-negative, got {value}")]
    Negative {
        field: &'static str,
        link: usize,
        value: f64,
    },
    #[error("centre-of-mass offset of link {link} is {value}, outside [0, length = {length}]")]
    ComOutsideLink {
        link: usize,
        value: f64,
        length: f64,
    },
    #[error("gravity must be finite, got {0}")]
    Gravity(f64),
}

#[derive(Debug, Clone, PartialEq, Error, serde::Serialize)]
pub enum ProblemError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("{field} has length {got}, expected {expected}")]
    Length {
        field: String,
        got: usize,
        expected: usize,
    },
    #[error("{field}[{index}] must be finite, got {value}")]
    NonFinite {
        field: String,
        index: usize,
        value: f64,
    },
    #[error("{field} must be finite and positive, got {value}")]
    NonPositive { field: String, value: f64 },
    #[error("steps N = {0} is outside 1..={max}", max = crate::problem::MAX_STEPS)]
    Steps(usize),
    #[error("multistart count {0} is outside 1..={max}", max = crate::solver::multistart::MAX_STARTS)]
    Starts(usize),
    #[error("time step T/N = {0} s is outside (0, 0.1]")]
    TimeStep(f64),
    #[error("via-point {index} is at step {step}, outside 1..{steps}")]
    ViaStep {
        index: usize,
        step: usize,
        steps: usize,
    },
    #[error(
        "via-point {index} end-effector target ({x}, {y}) is out of reach (arm length {reach})"
    )]
    Unreachable {
        index: usize,
        x: f64,
        y: f64,
        reach: f64,
    },
    #[error("start state violates the torque-free constraint: {0}")]
    Start(String),
    #[error("link index {index} is out of range: the chain has {n} links (indices 0..{n})")]
    NoSuchLink { index: usize, n: usize },
    #[error("unknown {kind} '{name}' (expected one of: {expected})")]
    UnknownName {
        kind: &'static str,
        name: String,
        expected: String,
    },
}

/// A solver setting outside the range its algorithm needs (a backtracking
/// factor ≥ 1 would lengthen the step forever, a growth factor ≤ 1 never
/// escape a non-convex QP): refused before the solve starts.
#[derive(Debug, Clone, PartialEq, Error, serde::Serialize)]
#[error("setting {field} = {value} is invalid: it must be {expected}")]
pub struct SettingsError {
    /// The JSON path, e.g. `sqp.backtrack`.
    pub field: String,
    pub value: f64,
    pub expected: String,
}
