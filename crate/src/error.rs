//! Typed errors. Every bad input names its field and the offending value;
//! each variant carries the limit it was checked against, so this module
//! depends on nothing else in the crate.
//!
//! [`FieldError`] is the form in which any of them crosses to JavaScript or
//! JSON: `{field, message}`, the field as a path into the problem or
//! settings (`chain.links[1].mass`, `sqp.backtrack`), so that a caller can
//! mark the input at fault without parsing the message.

use thiserror::Error;

/// A number as the messages print it: plainly with up to six significant
/// digits when 1e-3 ≤ |x| < 1e6 (and 0), else in short scientific form
/// (`1e300`, `2.5e-7`), so that no message carries hundreds of digits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Short(pub f64);

impl std::fmt::Display for Short {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        if !x.is_finite() || x == 0.0 {
            return write!(f, "{x}");
        }
        if (1e-3..1e6).contains(&x.abs()) {
            let digits = (5 - x.abs().log10().floor() as i32).max(0) as usize;
            let s = format!("{x:.digits$}");
            let s = if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.')
            } else {
                &s
            };
            return f.write_str(s);
        }
        let s = format!("{x:.5e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        write!(f, "{mantissa}e{exponent}")
    }
}

#[derive(Debug, Clone, PartialEq, Error, serde::Serialize)]
pub enum ModelError {
    #[error("link count {got} is outside 1..={max}")]
    LinkCount { got: usize, max: usize },
    /// `link` counts from 1, as the messages do.
    #[error("{field} of link {link} must be finite and positive, got {}", Short(*.value))]
    NonPositive {
        field: &'static str,
        link: usize,
        value: f64,
    },
    #[error("{field} of link {link} must be finite and non-negative, got {}", Short(*.value))]
    Negative {
        field: &'static str,
        link: usize,
        value: f64,
    },
    #[error(
        "centre-of-mass offset of link {link} is {}, outside [0, length = {}]",
        Short(*.value),
        Short(*.length)
    )]
    ComOutsideLink {
        link: usize,
        value: f64,
        length: f64,
    },
    #[error("gravity must be finite, got {}", Short(*.0))]
    Gravity(f64),
    // The planar tree (`model::tree`). Bodies and contacts are numbered
    // from 0 in messages as in paths, since parents refer to bodies by
    // those indices.
    #[error("body count {got} is outside 1..={max}")]
    TreeBodyCount { got: usize, max: usize },
    /// Body 0 is the root and has no parent; every other body's parent is
    /// an earlier body, which also rules out cycles.
    #[error("{}", parent_message(*.body, *.parent))]
    TreeParent { body: usize, parent: Option<usize> },
    /// `field` is `mass`, `length`, `com`, `inertia` or `attach[k]`;
    /// `expected` the rule it broke.
    #[error("{field} of body {body} must be {expected}, got {}", Short(*.value))]
    TreeBody {
        body: usize,
        field: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("tree gravity must be finite, got {}", Short(*.0))]
    TreeGravity(f64),
    #[error("contact count {got} is above the {max} allowed")]
    ContactCount { got: usize, max: usize },
    #[error("contact {contact} is on body {body}, but the tree has {bodies} bodies (0..{bodies})")]
    ContactBody {
        contact: usize,
        body: usize,
        bodies: usize,
    },
    /// `field` is `along` or `across`.
    #[error("{field} of contact {contact} must be finite, got {}", Short(*.value))]
    ContactValue {
        contact: usize,
        field: &'static str,
        value: f64,
    },
    #[error("contact {contact} is named '{name}', as an earlier contact is")]
    ContactName { contact: usize, name: String },
}

fn parent_message(body: usize, parent: Option<usize>) -> String {
    match (body, parent) {
        (0, Some(p)) => format!("body 0 is the root and has no parent, got parent {p}"),
        (b, None) => format!("body {b} has no parent: only body 0 is the root"),
        (b, Some(p)) => format!("parent {p} of body {b} is not an earlier body (0..{b})"),
    }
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
            ModelError::Gravity(_) | ModelError::TreeGravity(_) => "gravity".into(),
            ModelError::TreeBodyCount { .. } => "bodies".into(),
            ModelError::TreeParent { body, .. } => format!("bodies[{body}].parent"),
            ModelError::TreeBody { body, field, .. } => format!("bodies[{body}].{field}"),
            ModelError::ContactCount { .. } => "contacts".into(),
            ModelError::ContactBody { contact, .. } => format!("contacts[{contact}].body"),
            ModelError::ContactValue { contact, field, .. } => {
                format!("contacts[{contact}].{field}")
            }
            ModelError::ContactName { contact, .. } => format!("contacts[{contact}].name"),
        }
    }

    /// The input the field belongs to: `chain` or `tree`.
    pub fn input(&self) -> &'static str {
        match self {
            ModelError::LinkCount { .. }
            | ModelError::NonPositive { .. }
            | ModelError::Negative { .. }
            | ModelError::ComOutsideLink { .. }
            | ModelError::Gravity(_) => "chain",
            ModelError::TreeBodyCount { .. }
            | ModelError::TreeParent { .. }
            | ModelError::TreeBody { .. }
            | ModelError::TreeGravity(_)
            | ModelError::ContactCount { .. }
            | ModelError::ContactBody { .. }
            | ModelError::ContactValue { .. }
            | ModelError::ContactName { .. } => "tree",
        }
    }

    /// [`field`](Self::field) under its input: `chain.links[1].mass`,
    /// `tree.bodies[2].parent`.
    pub fn path(&self) -> String {
        format!("{}.{}", self.input(), self.field())
    }
}

/// An obstacle that is not a shape; `field` paths are those of a problem's
/// `obstacles`.
#[derive(Debug, Clone, PartialEq, Error, serde::Serialize)]
pub enum ObstacleError {
    #[error("obstacle {obstacle}: centre[{axis}] must be finite, got {value}")]
    Centre {
        obstacle: usize,
        axis: usize,
        value: f64,
    },
    #[error("obstacle {obstacle}: a {kind} takes {want} size values, got {got}")]
    SizeCount {
        obstacle: usize,
        kind: &'static str,
        want: usize,
        got: usize,
    },
    #[error("obstacle {obstacle}: size[{index}] must be finite and positive, got {value}")]
    Size {
        obstacle: usize,
        index: usize,
        value: f64,
    },
}

impl ObstacleError {
    /// The path of the offending field: `obstacles[1].size[0]`.
    pub fn field(&self) -> String {
        match self {
            ObstacleError::Centre { obstacle, axis, .. } => {
                format!("obstacles[{obstacle}].centre[{axis}]")
            }
            ObstacleError::SizeCount { obstacle, .. } => format!("obstacles[{obstacle}].size"),
            ObstacleError::Size {
                obstacle, index, ..
            } => format!("obstacles[{obstacle}].size[{index}]"),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Error, serde::Serialize)]
pub enum ProblemError {
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A setting of the online controller (whose model problem it builds).
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error("{field} has length {got}, expected {expected}")]
    Length {
        field: String,
        got: usize,
        expected: usize,
    },
    #[error("{field}[{index}] must be finite, got {}", Short(*.value))]
    NonFinite {
        field: String,
        index: usize,
        value: f64,
    },
    #[error("{field} must be finite and positive, got {}", Short(*.value))]
    NonPositive { field: String, value: f64 },
    /// `field` is the whole path (`state_weight[2]`, `mpc.disturbance_gain`).
    #[error("{field} must be {expected}, got {}", Short(*.value))]
    Invalid {
        field: String,
        value: f64,
        expected: String,
    },
    #[error("steps N = {got} is outside 1..={max}")]
    Steps { got: usize, max: usize },
    #[error("{got} via-points are more than the {max} allowed")]
    ViaPoints { got: usize, max: usize },
    #[error("multistart count {got} is outside 1..={max}")]
    Starts { got: usize, max: usize },
    #[error("time step T/N = {} s is outside (0, {}]", Short(*.value), Short(*.max))]
    TimeStep { value: f64, max: f64 },
    #[error(
        "via-point {index} is at time {} s, outside the horizon (0, {}) s",
        Short(*.time),
        Short(*.horizon)
    )]
    ViaTime {
        index: usize,
        time: f64,
        horizon: f64,
    },
    #[error("via-point {index} is at step {step}, outside 1..{steps}")]
    ViaStep {
        index: usize,
        step: usize,
        steps: usize,
    },
    #[error(
        "via-point {index} end-effector target ({}, {}) is out of reach (arm length {})",
        Short(*.x),
        Short(*.y),
        Short(*.reach)
    )]
    Unreachable {
        index: usize,
        x: f64,
        y: f64,
        reach: f64,
    },
    #[error("link index {index} is out of range: the chain has {n} links (indices 0..{n})")]
    NoSuchLink { index: usize, n: usize },
    #[error(transparent)]
    Obstacle(#[from] ObstacleError),
    /// A contact schedule that does not fit its tree, N or the start.
    #[error(transparent)]
    Schedule(#[from] crate::model::tree::phases::ScheduleError),
    #[error("{got} obstacles are more than the {max} allowed")]
    Obstacles { got: usize, max: usize },
    /// The start or the goal pose already comes closer to an obstacle than
    /// the margin: no trajectory can keep every step clear. `link` numbers
    /// an arm's link or a character's body.
    #[error(
        "obstacle {obstacle} blocks the {pose}: link {link} is {} m from it, the margin is {} m",
        Short(*.clearance),
        Short(*.margin)
    )]
    Blocked {
        obstacle: usize,
        link: usize,
        pose: &'static str,
        clearance: f64,
        margin: f64,
    },
    /// `what` is `us[k]`, `xs[k]` or `J`.
    #[error(
        "the PD guess is not finite: {what} = {} at step {step} (lower gains pd.kp, pd.kv keep it finite)",
        Short(*.value)
    )]
    GuessNotFinite {
        what: String,
        value: f64,
        step: usize,
    },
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
            ProblemError::Model(e) => e.path(),
            ProblemError::Settings(e) => e.field.clone(),
            ProblemError::Length { field, .. }
            | ProblemError::NonPositive { field, .. }
            | ProblemError::Invalid { field, .. } => field.clone(),
            ProblemError::NonFinite { field, index, .. } => format!("{field}[{index}]"),
            ProblemError::Steps { .. } => "steps".into(),
            ProblemError::Starts { .. } => "multistart".into(),
            ProblemError::ViaPoints { .. } => "via_points".into(),
            ProblemError::TimeStep { .. } => "horizon".into(),
            ProblemError::ViaStep { index, .. } | ProblemError::ViaTime { index, .. } => {
                format!("via_points[{index}].time")
            }
            ProblemError::Unreachable { index, .. } => format!("via_points[{index}]"),
            ProblemError::NoSuchLink { .. } => "link".into(),
            ProblemError::Obstacle(e) => e.field(),
            ProblemError::Schedule(e) => e.field(),
            ProblemError::Obstacles { .. } => "obstacles".into(),
            ProblemError::Blocked { obstacle, .. } => format!("obstacles[{obstacle}]"),
            ProblemError::GuessNotFinite { .. } => "pd".into(),
            ProblemError::UnknownName { kind, .. } => (*kind).into(),
        }
    }
}

/// A solver setting outside the range its algorithm needs (a backtracking
/// factor ≥ 1 would lengthen the step forever, a growth factor ≤ 1 never
/// escape a non-convex QP): refused before the solve starts.
#[derive(Debug, Clone, PartialEq, Error, serde::Serialize)]
#[error("setting {field} = {} is invalid: it must be {expected}", Short(*.value))]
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

/// A JS number that must be a whole number in `min..=max` (a count or an
/// index): JS has no integers, and wasm-bindgen would wrap −1 to 2³² − 1 and
/// truncate 1.5.
pub fn whole(field: &str, x: f64, min: usize, max: usize) -> Result<usize, FieldError> {
    if x.fract() == 0.0 && x >= min as f64 && x <= max as f64 {
        Ok(x as usize)
    } else {
        Err(FieldError::new(
            field,
            format!(
                "{field} must be a whole number in {min}..={max}, got {}",
                Short(x)
            ),
        ))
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
        FieldError::new(e.path(), e)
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

    #[test]
    fn whole_numbers_are_counts_or_indices_in_range() {
        assert_eq!(whole("k", 3.0, 1, 64), Ok(3));
        for x in [-1.0, 1.5, 0.0, 65.0, f64::NAN, f64::INFINITY] {
            let e = whole("k", x, 1, 64).unwrap_err();
            assert_eq!(e.field, "k");
            assert!(!e.message.contains("4294967295"), "{}", e.message);
        }
    }

    #[test]
    fn numbers_print_short() {
        let cases = [
            (1e300, "1e300"),
            (2.5e-7, "2.5e-7"),
            (-1.0 / 3.0 * 1e-5, "-3.33333e-6"),
            (0.5, "0.5"),
            (20000.0, "20000"),
            (1.0 / 3.0, "0.333333"),
            (0.01, "0.01"),
            (123456.789, "123457"),
            (0.0, "0"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ];
        for (x, s) in cases {
            assert_eq!(Short(x).to_string(), s, "{x:e}");
        }
        let e = ProblemError::TimeStep {
            value: 1e300 / 3.0,
            max: 0.1,
        };
        assert_eq!(
            e.to_string(),
            "time step T/N = 3.33333e299 s is outside (0, 0.1]"
        );
    }
}
