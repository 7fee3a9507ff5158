//! The planner interface and the data it exchanges.
//!
//! A solver implements [`Method`]: it is started from an initial guess, then
//! alternates `compute_direction` and `try_step` until its stopping
//! criterion, a first-order optimality (KKT) measure, holds. The loop that
//! drives it lives in [`super::driver`]; the solvers by name in
//! [`super::registry`].

use crate::error::FieldError;
use crate::numeric::maxima::max_abs;
use crate::problem::Ocp;
use serde::{Deserialize, Serialize};

/// States x_0 … x_N and controls u_0 … u_{N−1}, flat, one row per step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Trajectory {
    pub nx: usize,
    pub nu: usize,
    /// (N + 1) · nx values.
    pub xs: Vec<f64>,
    /// N · nu values.
    pub us: Vec<f64>,
}

impl Trajectory {
    pub fn zeros(nx: usize, nu: usize, steps: usize) -> Self {
        Trajectory {
            nx,
            nu,
            xs: vec![0.0; (steps + 1) * nx],
            us: vec![0.0; steps * nu],
        }
    }
    /// A trajectory from flat states and controls, checked against nx and nu.
    pub fn from_flat(xs: &[f64], us: &[f64], nx: usize, nu: usize) -> Result<Self, FieldError> {
        if nx == 0
            || nu == 0
            || !xs.len().is_multiple_of(nx)
            || !us.len().is_multiple_of(nu)
            || xs.len() / nx != us.len() / nu + 1
        {
            return Err(FieldError::new(
                "trajectory",
                format!(
                    "{} states and {} controls do not make N + 1 rows of nx = {nx} and N rows of nu = {nu}",
                    xs.len(),
                    us.len()
                ),
            ));
        }
        Ok(Trajectory {
            nx,
            nu,
            xs: xs.to_vec(),
            us: us.to_vec(),
        })
    }
    pub fn steps(&self) -> usize {
        self.us.len() / self.nu.max(1)
    }
    pub fn x(&self, t: usize) -> &[f64] {
        &self.xs[t * self.nx..(t + 1) * self.nx]
    }
    pub fn u(&self, t: usize) -> &[f64] {
        &self.us[t * self.nu..(t + 1) * self.nu]
    }
    /// Re-simulates xs from x₀ under the stored controls (open loop).
    pub fn rollout(&mut self, ocp: &Ocp) {
        let x0 = ocp.x0.clone();
        ocp.model.rollout(&x0, &self.us, &mut self.xs);
    }
    pub fn max_torque(&self) -> f64 {
        max_abs(&self.us)
    }
    pub fn is_finite(&self) -> bool {
        self.xs.iter().chain(&self.us).all(|v| v.is_finite())
    }
}

/// Where a solve stands: running, or how it ended. Serialised as
/// `{"status": "stalled", "reason": "…"}`; the reason is present for
/// `stalled` and `diverged` (a sentence) and for `converged-at-floor` (the
/// first-order measure, a number) only. A [`Method`] that cannot go on
/// returns `Stalled` or `Diverged` as its error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(tag = "status", content = "reason", rename_all = "kebab-case")]
pub enum Status {
    /// Not finished yet.
    Running,
    /// The KKT measure and the constraint violation are within tolerance.
    Converged,
    /// Optimal to the precision the solver's merit resolves: no step length
    /// decreases it, the violation is within tolerance, and the first-order
    /// measure (carried) is above the solver's tolerance but within its
    /// acceptable one (DDP and iLQR's second exit, docs/solvers.md). A
    /// success, like `Converged`.
    ConvergedAtFloor(f64),
    /// `max_iterations` reached first.
    IterationLimit,
    /// The settings' `time_limit_ms` was spent first.
    TimeLimit,
    /// No step could make progress.
    Stalled(String),
    /// The iterate became non-finite or blew up.
    Diverged(String),
    /// The observer asked to stop.
    Cancelled,
}

impl Status {
    pub fn name(&self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Converged => "converged",
            Status::ConvergedAtFloor(_) => "converged-at-floor",
            Status::IterationLimit => "iteration-limit",
            Status::TimeLimit => "time-limit",
            Status::Stalled(_) => "stalled",
            Status::Diverged(_) => "diverged",
            Status::Cancelled => "cancelled",
        }
    }

    /// Whether the solve ended with an answer: `converged` or
    /// `converged-at-floor`.
    pub fn is_converged(&self) -> bool {
        matches!(self, Status::Converged | Status::ConvergedAtFloor(_))
    }
}

/// What a solver reports after every iteration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct IterationReport {
    /// 0 is the initial guess.
    pub iteration: usize,
    /// J.
    pub cost: f64,
    /// max-abs equality-constraint residual (terminal, via-points, and for
    /// SQP the dynamics defects), plus torque-bound excess.
    pub violation: f64,
    /// The solver's first-order optimality measure.
    pub kkt: f64,
    /// Accepted step length α (0 if rejected).
    pub step: f64,
    /// Regularisation (μ for DDP, 0 where unused).
    pub regularization: f64,
    pub elapsed_ms: f64,
    /// The whole iterate, when the observer asked for it.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub trajectory: Option<Trajectory>,
}

/// The scalar figures of an iterate and where its solve stands: what a
/// caller polling every iteration needs, without the trajectory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Summary {
    pub solver: String,
    // tsify writes a flattened named type as `interface … extends Status`,
    // which TypeScript refuses for a union; named as an override it becomes
    // the intersection `{…} & Status`.
    #[serde(flatten)]
    #[cfg_attr(target_arch = "wasm32", tsify(type = "Status"))]
    pub status: Status,
    pub iterations: usize,
    /// J of the solver's own trajectory.
    pub cost: f64,
    /// max-abs of x_N − goal on the solver's own trajectory (for DDP its
    /// closed-loop forward pass).
    pub terminal_error: f64,
    pub violation: f64,
    /// The solver's first-order optimality measure: which one is
    /// `kkt_measure`, and `converged` asks kkt ≤ `kkt_tolerance`.
    pub kkt: f64,
    /// The name of the measure in `kkt` (docs/solvers.md defines each).
    pub kkt_measure: String,
    /// The tolerance the solver's `converged` holds `kkt` to.
    pub kkt_tolerance: f64,
    pub max_torque: f64,
    pub solve_ms: f64,
}

/// The result of a solve: its [`Summary`] (reached through `Deref`, as
/// `result.cost`), the trajectory, the iteration history and, where the
/// solver keeps them, its multipliers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveResult {
    #[serde(flatten)]
    pub summary: Summary,
    pub trajectory: Trajectory,
    pub history: Vec<IterationReport>,
    #[serde(skip)]
    pub multipliers: Option<Multipliers>,
}

impl std::ops::Deref for SolveResult {
    type Target = Summary;
    fn deref(&self) -> &Summary {
        &self.summary
    }
}

impl std::ops::DerefMut for SolveResult {
    fn deref_mut(&mut self) -> &mut Summary {
        &mut self.summary
    }
}

/// Receives every iteration; returning `false` cancels the solve.
pub trait Observer {
    /// Whether reports should carry whole trajectories (costly for large N).
    fn wants_trajectories(&self) -> bool {
        false
    }
    fn on_iteration(&mut self, report: &IterationReport) -> bool;
}

/// An observer that keeps nothing and never cancels.
pub struct Silent;
impl Observer for Silent {
    fn on_iteration(&mut self, _: &IterationReport) -> bool {
        true
    }
}

impl<F: FnMut(&IterationReport) -> bool> Observer for F {
    fn on_iteration(&mut self, r: &IterationReport) -> bool {
        self(r)
    }
}

/// Scalar measures of the current iterate.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Measures {
    pub cost: f64,
    pub violation: f64,
    pub kkt: f64,
    pub regularization: f64,
}

/// Lagrange multipliers of a solution: a solver's own, or the least-squares
/// ones of the independent check (`kkt::kkt`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Multipliers {
    /// λ_{t+1} at row t (flat N · nx): multipliers of x_{t+1} = F(x_t, u_t)
    /// in ℒ = J + Σ_t λ_{t+1}ᵀ (F(x_t, u_t) − x_{t+1}) + Σ_j ν_jᵀ c_j.
    pub costates: Vec<f64>,
    /// ν, in the order of `ocp.constraints`.
    pub constraints: Vec<f64>,
    /// μ ≥ 0 of the path rows g(x_t) ≥ 0 (ℒ's term −Σ_t μ_tᵀ g(x_t)), flat
    /// (N + 1) · P with step 0's rows zero, then those of the stage rows
    /// h(x_t, u_t) ≥ 0 (a character's contact forces), N · S; empty for a
    /// problem without either, or from a solver that keeps none.
    #[serde(default)]
    #[cfg_attr(target_arch = "wasm32", tsify(optional))]
    pub path: Vec<f64>,
}

impl Multipliers {
    /// Whether these fit `ocp` (N · nx costates, one ν per constraint row)
    /// and are finite; the error names the field under `field`.
    pub fn check(&self, ocp: &Ocp, field: &str) -> Result<(), FieldError> {
        for (name, v, want) in [
            ("costates", &self.costates, ocp.steps * ocp.nx()),
            ("constraints", &self.constraints, ocp.constraint_rows()),
            (
                "path",
                &self.path,
                (ocp.steps + 1) * ocp.path_rows() + ocp.steps * ocp.stage_rows(),
            ),
        ] {
            if v.len() != want && !(name == "path" && v.is_empty()) {
                return Err(FieldError::new(
                    format!("{field}.{name}"),
                    format!("expected {want} values, got {}", v.len()),
                ));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(FieldError::new(
                    format!("{field}.{name}[{i}]"),
                    format!("expected a finite number, got {}", v[i]),
                ));
            }
        }
        Ok(())
    }
}

/// The small interface the driver loop ([`super::driver::Driver`]) needs
/// from a solver. Errors are [`Status::Stalled`] or [`Status::Diverged`].
pub trait Method {
    fn name(&self) -> &'static str;
    /// Evaluates the initial guess (x₀ and u are given; xs may be ignored).
    /// `multipliers`, a warm start's (those of the answer the guess comes
    /// from, of the lengths the driver has checked), replace the solver's
    /// initial ones where it keeps any; without them it starts from zero.
    fn start(
        &mut self,
        ocp: &Ocp,
        guess: &Trajectory,
        multipliers: Option<&Multipliers>,
    ) -> Result<(), Status>;
    /// Computes a search direction at the current iterate.
    fn compute_direction(&mut self, ocp: &Ocp) -> Result<(), Status>;
    /// Tries a step along it; returns the accepted step length (0 if the
    /// step was rejected and e.g. regularisation increased).
    fn try_step(&mut self, ocp: &Ocp) -> Result<f64, Status>;
    /// The stopping criterion.
    fn converged(&self, ocp: &Ocp) -> bool;
    /// How a solve that [`converged`](Self::converged) ended: `Converged`,
    /// or `ConvergedAtFloor` for a method whose second exit decided it.
    fn converged_status(&self) -> Status {
        Status::Converged
    }
    fn measures(&self) -> Measures;
    /// The solver's own current trajectory.
    fn trajectory(&self) -> &Trajectory;
    /// Iteration limit from the solver's settings.
    fn max_iterations(&self) -> usize;
    /// The name of the first-order measure in [`Measures::kkt`] and the
    /// tolerance `converged` holds it to.
    fn kkt_measure(&self) -> (&'static str, f64);
    /// Feedback gains K_t of the current trajectory, flat N·nu·nx (row-major
    /// nu × nx per step), for solvers that compute them (DDP, iLQR): the
    /// online controller applies u = ū_t + K_t (x − x̄_t).
    fn feedback(&self) -> Option<&[f64]> {
        None
    }
    /// The solver's multiplier estimates at the current iterate, if it keeps them.
    fn multipliers(&self, _ocp: &Ocp) -> Option<Multipliers> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every status serialises as its name, with the reason beside it where
    /// it has one: the form the CLI's JSON and the page read.
    #[test]
    fn statuses_serialise_as_their_names() {
        let cases = [
            (
                Status::Converged,
                serde_json::json!({"status": "converged"}),
            ),
            (
                Status::ConvergedAtFloor(2.5e-7),
                serde_json::json!({"status": "converged-at-floor", "reason": 2.5e-7}),
            ),
            (
                Status::TimeLimit,
                serde_json::json!({"status": "time-limit"}),
            ),
            (
                Status::IterationLimit,
                serde_json::json!({"status": "iteration-limit"}),
            ),
            (
                Status::Stalled("why".into()),
                serde_json::json!({"status": "stalled", "reason": "why"}),
            ),
        ];
        for (status, json) in cases {
            assert_eq!(serde_json::to_value(&status).unwrap(), json);
            assert_eq!(json["status"], status.name());
            let back: Status = serde_json::from_value(json).unwrap();
            assert_eq!(back, status);
        }
        assert!(Status::ConvergedAtFloor(1e-7).is_converged());
        assert!(Status::Converged.is_converged());
        assert!(!Status::TimeLimit.is_converged());
        assert!(!Status::Stalled(String::new()).is_converged());
    }
}
