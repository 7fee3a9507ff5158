//! One planner interface for every solver.
//!
//! A solver implements [`Method`]: it is started from an initial guess, then
//! alternates `compute_direction` and `try_step` until its stopping
//! criterion, a first-order optimality (KKT) measure, holds. The loop itself,
//! with timing, iteration limits, NaN guards and the per-iteration callback,
//! is written once in [`run`].
//!
//! Solvers: [`pd`] (the initial guess), [`ddp`] (DDP and iLQR), [`adjoint`]
//! (the indirect costate method), [`sqp`] (direct spacetime SQP), and the
//! solver-independent optimality check [`kkt`].

pub mod adjoint;
pub mod augmented;
pub mod ddp;
pub mod kkt;
pub(crate) mod linalg;
pub mod multistart;
pub mod pd;
pub mod settings_check;
pub mod sqp;

use crate::error::ProblemError;
use crate::problem::Ocp;
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// The solvers, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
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

/// Settings of every solver, each with documented defaults.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub ddp: ddp::DdpSettings,
    pub adjoint: adjoint::AdjointSettings,
    pub sqp: sqp::SqpSettings,
}

impl Settings {
    /// Refuses a setting outside the range its solver needs, naming it.
    pub fn validate(&self) -> Result<(), crate::error::SettingsError> {
        self.ddp.validate()?;
        self.adjoint.validate()?;
        self.sqp.validate()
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

/// Solves `ocp` with solver `kind` from `guess`.
pub fn solve(
    kind: SolverKind,
    ocp: &Ocp,
    guess: &Trajectory,
    settings: &Settings,
    observer: &mut dyn Observer,
) -> SolveResult {
    run(method(kind, ocp, settings), ocp, guess, observer)
}

/// States x_0 … x_N and controls u_0 … u_{N−1}, flat, one row per step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
        self.us.iter().fold(0.0, |a, b| a.max(b.abs()))
    }
    pub fn is_finite(&self) -> bool {
        self.xs.iter().chain(&self.us).all(|v| v.is_finite())
    }
}

/// How a solve ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", content = "reason", rename_all = "kebab-case")]
pub enum Status {
    /// The KKT measure and the constraint violation are within tolerance.
    Converged,
    /// `max_iterations` reached first.
    IterationLimit,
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
            Status::Converged => "converged",
            Status::IterationLimit => "iteration-limit",
            Status::Stalled(_) => "stalled",
            Status::Diverged(_) => "diverged",
            Status::Cancelled => "cancelled",
        }
    }
}

/// What a solver reports after every iteration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

/// The result of a solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveResult {
    pub solver: String,
    pub status: Status,
    pub iterations: usize,
    pub cost: f64,
    /// max-abs of x_N − goal on the solver's own trajectory (for DDP its
    /// closed-loop forward pass).
    pub terminal_error: f64,
    pub violation: f64,
    pub kkt: f64,
    pub max_torque: f64,
    pub solve_ms: f64,
    pub trajectory: Trajectory,
    pub history: Vec<IterationReport>,
    /// The solver's multipliers at the end, when it keeps them.
    #[serde(skip)]
    pub multipliers: Option<Multipliers>,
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

/// Why an iteration could not proceed.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    Stalled(String),
    Diverged(String),
}

/// Scalar measures of the current iterate.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Measures {
    pub cost: f64,
    pub violation: f64,
    pub kkt: f64,
    pub regularization: f64,
}

/// Lagrange multipliers of a solution: a certificate that
/// [`kkt::certificate`] checks stage by stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Multipliers {
    /// λ_{t+1} at row t (flat N · nx): multipliers of x_{t+1} = F(x_t, u_t)
    /// in ℒ = J + Σ_t λ_{t+1}ᵀ (F(x_t, u_t) − x_{t+1}) + Σ_j ν_jᵀ c_j.
    pub costates: Vec<f64>,
    /// ν, in the order of `ocp.constraints`.
    pub constraints: Vec<f64>,
}

/// The small interface the driver loop [`run`] needs from a solver.
pub trait Method {
    fn name(&self) -> &'static str;
    /// Evaluates the initial guess (x₀ and u are given; xs may be ignored).
    fn start(&mut self, ocp: &Ocp, guess: &Trajectory) -> Result<(), Failure>;
    /// Computes a search direction at the current iterate.
    fn compute_direction(&mut self, ocp: &Ocp) -> Result<(), Failure>;
    /// Tries a step along it; returns the accepted step length (0 if the
    /// step was rejected and e.g. regularisation increased).
    fn try_step(&mut self, ocp: &Ocp) -> Result<f64, Failure>;
    /// The stopping criterion.
    fn converged(&self, ocp: &Ocp) -> bool;
    fn measures(&self) -> Measures;
    /// The solver's own current trajectory.
    fn trajectory(&self) -> &Trajectory;
    /// Iteration limit from the solver's settings.
    fn max_iterations(&self) -> usize;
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

fn now_ms() -> f64 {
    #[cfg(target_arch = "wasm32")]
    {
        js_sys::Date::now()
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        use std::sync::OnceLock;
        use std::time::Instant;
        static T0: OnceLock<Instant> = OnceLock::new();
        T0.get_or_init(Instant::now).elapsed().as_secs_f64() * 1e3
    }
}

/// Drives a [`Method`] one iteration at a time, so that a caller (the page's
/// worker, the online controller) can interleave iterations with other work.
pub struct Driver {
    method: Box<dyn Method>,
    guess: Option<Trajectory>,
    t0: f64,
    iterations: usize,
    status: Option<Status>,
    history: Vec<IterationReport>,
    pending_step: f64,
}

impl Driver {
    pub fn new(method: Box<dyn Method>, guess: &Trajectory) -> Self {
        Driver {
            method,
            guess: Some(guess.clone()),
            t0: now_ms(),
            iterations: 0,
            status: None,
            history: Vec::new(),
            pending_step: 0.0,
        }
    }

    /// `None` while running.
    pub fn status(&self) -> Option<&Status> {
        self.status.as_ref()
    }

    pub fn method(&self) -> &dyn Method {
        self.method.as_ref()
    }

    pub fn history(&self) -> &[IterationReport] {
        &self.history
    }

    /// Marks the solve as cancelled by the caller.
    pub fn cancel(&mut self) {
        self.status.get_or_insert(Status::Cancelled);
    }

    /// Runs one iteration (the first call evaluates the guess, iteration 0)
    /// and returns its report, or `None` once the solve has ended.
    pub fn step(&mut self, ocp: &Ocp, with_trajectory: bool) -> Option<IterationReport> {
        if self.status.is_some() {
            return None;
        }
        if let Some(guess) = self.guess.take() {
            self.t0 = now_ms();
            if let Err(f) = self.method.start(ocp, &guess) {
                self.status = Some(failure_status(f));
                return None;
            }
        } else {
            if self.iterations >= self.method.max_iterations() {
                self.status = Some(Status::IterationLimit);
                return None;
            }
            self.iterations += 1;
            let outcome = self
                .method
                .compute_direction(ocp)
                .and_then(|_| self.method.try_step(ocp));
            match outcome {
                Err(f) => {
                    self.status = Some(failure_status(f));
                    return None;
                }
                Ok(alpha) => self.pending_step = alpha,
            }
        }
        let m = self.method.measures();
        if !(m.cost.is_finite()
            && m.violation.is_finite()
            && m.kkt.is_finite()
            && self.method.trajectory().is_finite())
        {
            self.status = Some(Status::Diverged(format!(
                "non-finite iterate at iteration {} (J = {}, violation = {})",
                self.iterations, m.cost, m.violation
            )));
            return None;
        }
        let report = IterationReport {
            iteration: self.iterations,
            cost: m.cost,
            violation: m.violation,
            kkt: m.kkt,
            step: self.pending_step,
            regularization: m.regularization,
            elapsed_ms: now_ms() - self.t0,
            trajectory: with_trajectory.then(|| self.method.trajectory().clone()),
        };
        self.history.push(IterationReport {
            trajectory: None,
            ..report.clone()
        });
        if self.method.converged(ocp) {
            self.status = Some(Status::Converged);
        }
        Some(report)
    }

    /// The scalar figures of the current iterate, without copying the
    /// trajectory or the history (what a caller polling every iteration needs).
    pub fn summary(&self, ocp: &Ocp) -> Summary {
        let traj = self.method.trajectory();
        let m = self.method.measures();
        Summary {
            iterations: self.iterations,
            cost: ocp.cost(&traj.xs, &traj.us),
            terminal_error: ocp.terminal_error(&traj.xs),
            violation: m.violation,
            kkt: m.kkt,
            max_torque: traj.max_torque(),
            solve_ms: self.history.last().map_or(0.0, |r| r.elapsed_ms),
        }
    }

    /// The result so far (final once [`status`](Self::status) is set), with
    /// the solver's multipliers.
    pub fn result(&self, ocp: &Ocp) -> SolveResult {
        let s = self.summary(ocp);
        SolveResult {
            solver: self.method.name().to_string(),
            status: self.status.clone().unwrap_or(Status::IterationLimit),
            iterations: s.iterations,
            cost: s.cost,
            terminal_error: s.terminal_error,
            violation: s.violation,
            kkt: s.kkt,
            max_torque: s.max_torque,
            solve_ms: s.solve_ms,
            trajectory: self.method.trajectory().clone(),
            history: self.history.clone(),
            multipliers: self.method.multipliers(ocp),
        }
    }
}

/// Scalar figures of an iterate; see [`Driver::summary`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub iterations: usize,
    pub cost: f64,
    pub terminal_error: f64,
    pub violation: f64,
    pub kkt: f64,
    pub max_torque: f64,
    pub solve_ms: f64,
}

/// Runs a [`Method`] from `guess` to a [`SolveResult`].
pub fn run(
    method: Box<dyn Method>,
    ocp: &Ocp,
    guess: &Trajectory,
    observer: &mut dyn Observer,
) -> SolveResult {
    let mut driver = Driver::new(method, guess);
    let want = observer.wants_trajectories();
    while let Some(report) = driver.step(ocp, want) {
        if !observer.on_iteration(&report) {
            driver.cancel();
        }
    }
    let mut result = driver.result(ocp);
    result.solve_ms = now_ms() - driver.t0;
    result
}

fn failure_status(f: Failure) -> Status {
    match f {
        Failure::Stalled(s) => Status::Stalled(s),
        Failure::Diverged(s) => Status::Diverged(s),
    }
}
