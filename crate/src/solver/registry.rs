//! The solvers by name, their settings, and the factory that builds one.

use super::driver::{drive, Driver};
use super::method::{Method, Multipliers, Observer, SolveResult, Trajectory};
use super::settings_check::Check;
use super::{adjoint, ddp, sqp};
use crate::error::{FieldError, ProblemError};
use crate::json::overlay_defaults;
use crate::problem::Ocp;
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// The solvers, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    /// Full DDP: second derivatives of the dynamics in the backward pass.
    Ddp,
    /// iLQR: DDP with the Gauss–Newton approximation (no F_xx, F_xu, F_uu).
    Ilqr,
    /// The indirect method: costate sweep, gradient, L-BFGS.
    Adjoint,
    /// Direct spacetime SQP over all x_t and u_t.
    Sqp,
}

impl SolverKind {
    pub const ALL: [SolverKind; 4] = [
        SolverKind::Ddp,
        SolverKind::Ilqr,
        SolverKind::Adjoint,
        SolverKind::Sqp,
    ];
    pub const NAMES: &'static str = "ddp, ilqr, adjoint, sqp";
    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Ddp => "ddp",
            SolverKind::Ilqr => "ilqr",
            SolverKind::Adjoint => "adjoint",
            SolverKind::Sqp => "sqp",
        }
    }
}

impl FromStr for SolverKind {
    type Err = ProblemError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        SolverKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| ProblemError::UnknownName {
                kind: "solver",
                name: s.to_string(),
                expected: Self::NAMES.to_string(),
            })
    }
}

/// Settings of every solver, each with documented defaults, and of the
/// driver loop that runs them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(default)]
pub struct Settings {
    pub ddp: ddp::DdpSettings,
    pub adjoint: adjoint::AdjointSettings,
    pub sqp: sqp::SqpSettings,
    /// Wall-clock limit of a solve, ms: no iteration is started once it is
    /// spent, and the solve ends as `time-limit` with its current iterate.
    /// Default none (null in JSON): only `max_iterations` bounds a solve.
    /// Positive when given.
    pub time_limit_ms: Option<f64>,
}

impl Settings {
    /// Settings from their JSON form, validated: any subset of the fields
    /// at any depth, the rest at their documented defaults; "" (or blanks)
    /// gives the defaults.
    pub fn from_json(text: &str) -> Result<Settings, FieldError> {
        let s: Settings = overlay_defaults(text, "settings")?;
        s.validate()?;
        Ok(s)
    }

    /// Refuses a setting outside the range its solver needs, naming it.
    pub fn validate(&self) -> Result<(), crate::error::SettingsError> {
        self.ddp.validate()?;
        self.adjoint.validate()?;
        self.sqp.validate()?;
        if let Some(ms) = self.time_limit_ms {
            Check { prefix: "" }.threshold_positive("time_limit_ms", ms)?;
        }
        Ok(())
    }
}

/// A fresh solver of kind `kind` for `ocp`.
pub fn method(kind: SolverKind, ocp: &Ocp, settings: &Settings) -> Box<dyn Method> {
    match kind {
        SolverKind::Ddp => Box::new(ddp::Ddp::new(ocp, settings.ddp, ddp::Variant::Ddp)),
        SolverKind::Ilqr => Box::new(ddp::Ddp::new(ocp, settings.ddp, ddp::Variant::Ilqr)),
        SolverKind::Adjoint => Box::new(adjoint::Adjoint::new(ocp, settings.adjoint)),
        SolverKind::Sqp => Box::new(sqp::Sqp::new(ocp, settings.sqp)),
    }
}

/// Solves `ocp` with solver `kind` from `guess`, within the settings' time
/// limit.
pub fn solve(
    kind: SolverKind,
    ocp: &Ocp,
    guess: &Trajectory,
    settings: &Settings,
    observer: &mut dyn Observer,
) -> SolveResult {
    solve_warm(kind, ocp, guess, None, settings, observer)
}

/// [`solve`] warm-started: from `guess` and, where given, the multipliers of
/// the answer it comes from (a solver that keeps multipliers starts from
/// them instead of zero).
pub fn solve_warm(
    kind: SolverKind,
    ocp: &Ocp,
    guess: &Trajectory,
    multipliers: Option<Multipliers>,
    settings: &Settings,
    observer: &mut dyn Observer,
) -> SolveResult {
    let driver = Driver::new(method(kind, ocp, settings), guess)
        .with_time_limit(settings.time_limit_ms)
        .with_multipliers(multipliers);
    drive(driver, ocp, observer)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The JSON of any settings reads back as them, though JSON writes the
    /// infinite default of `sqp.exact_hessian_kkt` as null.
    #[test]
    fn settings_round_trip_through_their_json() {
        let mut s = Settings::default();
        s.sqp.tolerance = 1e-7;
        s.ddp.max_iterations = 321;
        let text = serde_json::to_string(&s).unwrap();
        assert!(text.contains("null"), "{text}");
        assert_eq!(Settings::from_json(&text).unwrap(), s);
    }
}
