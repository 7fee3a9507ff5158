//! The driver loop, written once for every solver: timing, iteration and
//! time limits, NaN guards and the per-iteration callback.

use super::method::{
    IterationReport, Method, Multipliers, Observer, SolveResult, Status, Summary, Trajectory,
};
use crate::clock::now_ms;
use crate::problem::Ocp;

/// Drives a [`Method`] one iteration at a time, so that a caller (the page's
/// worker, the online controller) can interleave iterations with other work.
pub struct Driver {
    method: Box<dyn Method>,
    guess: Option<Trajectory>,
    /// A warm start's multipliers, handed to the method with the guess.
    multipliers: Option<Multipliers>,
    t0: f64,
    iterations: usize,
    status: Option<Status>,
    history: Vec<IterationReport>,
    pending_step: f64,
    /// No iteration starts once this many ms have passed since the guess
    /// was evaluated (+∞: no limit).
    time_limit_ms: f64,
}

impl Driver {
    pub fn new(method: Box<dyn Method>, guess: &Trajectory) -> Self {
        Driver {
            method,
            guess: Some(guess.clone()),
            multipliers: None,
            t0: now_ms(),
            iterations: 0,
            status: None,
            history: Vec::new(),
            pending_step: 0.0,
            time_limit_ms: f64::INFINITY,
        }
    }

    /// The same driver with a wall-clock limit (`None`: none). Checked
    /// between iterations, so a solve overruns it by at most one iteration;
    /// the guess is always evaluated.
    pub fn with_time_limit(mut self, time_limit_ms: Option<f64>) -> Self {
        self.time_limit_ms = time_limit_ms.unwrap_or(f64::INFINITY);
        self
    }

    /// The same driver warm-started with the multipliers of the answer its
    /// guess comes from (`None`: the method's own initial ones). They are
    /// checked against the problem when the guess is evaluated.
    pub fn with_multipliers(mut self, multipliers: Option<Multipliers>) -> Self {
        self.multipliers = multipliers;
        self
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
            // Every method starts from the controls; a non-finite one would
            // surface later under another name (or, where a method replaces
            // it, not at all).
            if let Some(t) = guess.us.iter().position(|v| !v.is_finite()) {
                self.status = Some(Status::Diverged(format!(
                    "the initial guess's control us[{t}] = {} is not finite",
                    guess.us[t]
                )));
                return None;
            }
            let multipliers = self.multipliers.take();
            if let Some(Err(e)) = multipliers.as_ref().map(|m| m.check(ocp, "multipliers")) {
                self.status = Some(Status::Diverged(format!("{}: {}", e.field, e.message)));
                return None;
            }
            if let Err(s) = self.method.start(ocp, &guess, multipliers.as_ref()) {
                self.status = Some(s);
                return None;
            }
        } else {
            if self.iterations >= self.method.max_iterations() {
                self.status = Some(Status::IterationLimit);
                return None;
            }
            // Anything but "less": a NaN clock reading stops too.
            let elapsed = now_ms() - self.t0;
            if elapsed.partial_cmp(&self.time_limit_ms) != Some(std::cmp::Ordering::Less) {
                self.status = Some(Status::TimeLimit);
                return None;
            }
            self.iterations += 1;
            let outcome = self
                .method
                .compute_direction(ocp)
                .and_then(|_| self.method.try_step(ocp));
            match outcome {
                Err(s) => {
                    self.status = Some(s);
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
            self.status = Some(self.method.converged_status());
        }
        Some(report)
    }

    /// The scalar figures of the current iterate and the solve's status
    /// (`Running` until it ends), without copying the trajectory or the
    /// history.
    pub fn summary(&self, ocp: &Ocp) -> Summary {
        let traj = self.method.trajectory();
        let m = self.method.measures();
        let (kkt_measure, kkt_tolerance) = self.method.kkt_measure();
        Summary {
            solver: self.method.name().to_string(),
            status: self.status.clone().unwrap_or(Status::Running),
            iterations: self.iterations,
            cost: ocp.cost(&traj.xs, &traj.us),
            terminal_error: ocp.terminal_error(&traj.xs),
            violation: m.violation,
            kkt: m.kkt,
            kkt_measure: kkt_measure.to_string(),
            kkt_tolerance,
            max_torque: traj.max_torque(),
            solve_ms: self.history.last().map_or(0.0, |r| r.elapsed_ms),
        }
    }

    /// The result so far (final once [`status`](Self::status) is set), with
    /// the solver's multipliers.
    pub fn result(&self, ocp: &Ocp) -> SolveResult {
        SolveResult {
            summary: self.summary(ocp),
            trajectory: self.method.trajectory().clone(),
            history: self.history.clone(),
            multipliers: self.method.multipliers(ocp),
        }
    }
}

/// Runs a [`Method`] from `guess` to a [`SolveResult`].
pub fn run(
    method: Box<dyn Method>,
    ocp: &Ocp,
    guess: &Trajectory,
    observer: &mut dyn Observer,
) -> SolveResult {
    drive(Driver::new(method, guess), ocp, observer)
}

/// Runs `driver` to its end, reporting every iteration to `observer`.
pub fn drive(mut driver: Driver, ocp: &Ocp, observer: &mut dyn Observer) -> SolveResult {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::preset;
    use crate::solver::pd::pd_guess;
    use crate::solver::{method, solve, Session, Settings, Silent, SolverKind};

    #[test]
    fn a_non_finite_guess_is_diverged_for_every_solver_naming_the_entry() {
        let ocp = preset("seed").unwrap().discretise().unwrap();
        let mut guess = pd_guess(&ocp, ocp.pd);
        guess.us[7] = f64::NAN;
        for kind in SolverKind::ALL {
            let mut d = Driver::new(method(kind, &ocp, &Settings::default()), &guess);
            assert!(d.step(&ocp, false).is_none(), "{kind:?}");
            match d.status() {
                Some(Status::Diverged(why)) => assert!(why.contains("us[7]"), "{kind:?}: {why}"),
                s => panic!("{kind:?}: {s:?}"),
            }
        }
    }

    /// A solve past its time limit ends as `time-limit` with its current
    /// iterate, finite, after fewer iterations than it needs unlimited.
    /// (1 µs is spent by evaluating the guess alone; no timing is asserted.)
    #[test]
    fn a_time_limit_ends_the_solve_with_its_current_iterate() {
        let ocp = preset("seed").unwrap().discretise().unwrap();
        let guess = pd_guess(&ocp, ocp.pd);
        let limited = Settings::from_json(r#"{"time_limit_ms": 0.001}"#).unwrap();
        for kind in SolverKind::ALL {
            let full = solve(kind, &ocp, &guess, &Settings::default(), &mut Silent);
            assert!(full.status.is_converged(), "{kind:?}");
            let r = solve(kind, &ocp, &guess, &limited, &mut Silent);
            assert_eq!(r.status, Status::TimeLimit, "{kind:?}");
            assert!(r.iterations < full.iterations, "{kind:?}: {}", r.iterations);
            assert_eq!(r.history.len(), r.iterations + 1);
            assert!(
                r.cost.is_finite() && r.violation.is_finite() && r.kkt.is_finite(),
                "{kind:?}: {:?}",
                r.summary
            );
            assert!(r.trajectory.is_finite());
            // The same through a session, as the page's worker steps it.
            let mut s = Session::new(ocp.clone(), kind, &limited);
            let mut steps = 0;
            while s.step() {
                steps += 1;
            }
            assert_eq!(s.summary().status, Status::TimeLimit, "{kind:?}");
            assert!(steps < full.iterations + 1, "{kind:?}: {steps}");
        }
    }
}
