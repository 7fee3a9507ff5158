//! Typed errors. Every bad input names its field and the offending value;
//! each variant carries the limit it was checked against, so this module
//! depends on nothing else in the crate.
//!
//! [`FieldError`] is the form in which any of them crosses to JavaScript or
//! JSON: `{field, message}`, the field as a path into the problem or
//! settings (`chain.links[1].mass`, `sqp.backtrack`), so that a caller can
//! mark the input at fault without parsing the message.

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error, serde::Serialize)]
pub enum ModelError {
    #[error("link count {got} is outside 1..={max}")]
    LinkCount { got: usize, max: usize },
    /// `link` counts from 1, as the messages do.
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

impl ModelError {
    /// The path of the offending field inside a chain.
    pub fn field(&self) -> String {
        match self {
            ModelError::LinkCount { .. } => "links".into(),
            ModelError::NonPositive { field, link, .. }
            | ModelError::Negative { field, link, .. } => {
                // "inertia (with the centre of mass on the joint)" names inertia.
                let name = field.split(' ').next().unwrap_or(field);
                format!("links[{}].{name}", link - 1)
            }
            ModelError::ComOutsideLink { link, .. } => format!("links[{}].com", link - 1),
            ModelError::Gravity(_) => "gravity".into(),
        }
    }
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
    #[error("steps N = {got} is outside 1..={max}")]
    Steps { got: usize, max: usize },
    #[error("multistart count {got} is outside 1..={max}")]
    Starts { got: usize, max: usize },
    #[error("time step T/N = {value} s is outside (0, {max}]")]
    TimeStep { value: f64, max: f64 },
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
    #[error("link index {index} is out of range: the chain has {n} links (indices 0..{n})")]
    NoSuchLink { index: usize, n: usize },
    #[error("unknown {kind} '{name}' (expected one of: {expected})")]
    UnknownName {
        kind: &'static str,
        name: String,
        expected: String,
    },
}

impl ProblemError {
    /// The path of the offending field inside a problem.
    pub fn field(&self) -> String {
        match self {
            ProblemError::Model(e) => format!("chain.{}", e.field()),
            ProblemError::Length { field, .. } | ProblemError::NonPositive { field, .. } => {
                field.clone()
            }
            ProblemError::NonFinite { field, index, .. } => format!("{field}[{index}]"),
            ProblemError::Steps { .. } => "steps".into(),
            ProblemError::Starts { .. } => "multistart".into(),
            ProblemError::TimeStep { .. } => "horizon".into(),
            ProblemError::ViaStep { index, .. } => format!("via_points[{index}].time"),
            ProblemError::Unreachable { index, .. } => format!("via_points[{index}]"),
            ProblemError::NoSuchLink { .. } => "link".into(),
            ProblemError::UnknownName { kind, .. } => (*kind).into(),
        }
    }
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

/// Any error of this crate as data: the field at fault and a readable message.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct FieldError {
    /// A path into the input (`steps`, `chain.links[0].mass`, `sqp.backtrack`),
    /// or the input's own name where the whole of it is at fault (`problem`,
    /// `settings`).
    pub field: String,
    pub message: String,
}

impl FieldError {
    pub fn new(field: impl Into<String>, message: impl std::fmt::Display) -> Self {
        FieldError {
            field: field.into(),
            message: message.to_string(),
        }
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for FieldError {}

impl From<ModelError> for FieldError {
    fn from(e: ModelError) -> Self {
        FieldError::new(format!("chain.{}", e.field()), e)
    }
}

impl From<ProblemError> for FieldError {
    fn from(e: ProblemError) -> Self {
        FieldError::new(e.field(), e)
    }
}

impl From<SettingsError> for FieldError {
    fn from(e: SettingsError) -> Self {
        FieldError::new(e.field.clone(), e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_paths_into_the_input() {
        let e = ProblemError::Model(ModelError::NonPositive {
            field: "mass",
            link: 2,
            value: -1.0,
        });
        assert_eq!(FieldError::from(e).field, "chain.links[1].mass");
        let e = ModelError::NonPositive {
            field: "inertia (with the centre of mass on the joint)",
            link: 1,
            value: 0.0,
        };
        assert_eq!(FieldError::from(e).field, "chain.links[0].inertia");
        let e = ProblemError::NonFinite {
            field: "start".into(),
            index: 3,
            value: f64::NAN,
        };
        let f = FieldError::from(e);
        assert_eq!(f.field, "start[3]");
        assert_eq!(f.message, "start[3] must be finite, got NaN");
        let e = ProblemError::Steps { got: 0, max: 10 };
        assert_eq!(e.to_string(), "steps N = 0 is outside 1..=10");
        assert_eq!(FieldError::from(e).field, "steps");
    }
}
