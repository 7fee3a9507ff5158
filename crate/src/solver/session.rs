//! A problem and the solve running on it, stepped by its caller: what the
//! page's worker and the wasm `Session` hold between iterations.

use super::driver::Driver;
use super::method::{IterationReport, Method, Multipliers, Summary, Trajectory};
use super::pd::pd_guess;
use super::registry::{method, Settings, SolverKind};
use crate::problem::violations::Violations;
use crate::problem::Ocp;

pub struct Session {
    ocp: Ocp,
    driver: Driver,
    last: Option<IterationReport>,
}

impl Session {
    /// Solver `kind` on `ocp`, started from the problem's PD guess.
    pub fn new(ocp: Ocp, kind: SolverKind, settings: &Settings) -> Self {
        let guess = pd_guess(&ocp, ocp.pd);
        Self::from_guess(ocp, kind, settings, &guess, None)
    }

    /// Solver `kind` on `ocp`, started from `guess` and, for a warm start,
    /// the multipliers of the answer it comes from.
    pub fn from_guess(
        ocp: Ocp,
        kind: SolverKind,
        settings: &Settings,
        guess: &Trajectory,
        multipliers: Option<Multipliers>,
    ) -> Self {
        let driver = Driver::new(method(kind, &ocp, settings), guess)
            .with_time_limit(settings.time_limit_ms)
            .with_multipliers(multipliers);
        Session {
            ocp,
            driver,
            last: None,
        }
    }

    /// Runs one iteration (the first evaluates the guess, iteration 0) and
    /// keeps its report; false, with nothing run, once the solve has ended.
    pub fn step(&mut self) -> bool {
        match self.driver.step(&self.ocp, false) {
            Some(r) => {
                self.last = Some(r);
                true
            }
            None => false,
        }
    }

    pub fn cancel(&mut self) {
        self.driver.cancel();
    }

    pub fn finished(&self) -> bool {
        self.driver.status().is_some()
    }

    /// The newest iteration report (`None` before the first step).
    pub fn report(&self) -> Option<&IterationReport> {
        self.last.as_ref()
    }

    /// Status and figures of the current iterate.
    pub fn summary(&self) -> Summary {
        self.driver.summary(&self.ocp)
    }

    /// The current iterate's ground forces ([`Ocp::ground_forces`]).
    pub fn ground_forces(&self) -> Vec<f64> {
        let traj = self.method().trajectory();
        self.ocp.ground_forces(&traj.xs, &traj.us)
    }

    /// Each kind of constraint's violation at the current iterate.
    pub fn violations(&self) -> Violations {
        let traj = self.method().trajectory();
        self.ocp.violations(&traj.xs, &traj.us)
    }

    pub fn method(&self) -> &dyn Method {
        self.driver.method()
    }

    pub fn ocp(&self) -> &Ocp {
        &self.ocp
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::preset;
    use crate::solver::Status;

    #[test]
    fn a_session_steps_to_the_status_its_summary_reports() {
        let ocp = preset("seed").unwrap().discretise().unwrap();
        let mut s = Session::new(ocp, SolverKind::Sqp, &Settings::default());
        assert!(s.report().is_none());
        assert_eq!(s.summary().status, Status::Running);
        let mut steps = 0;
        while s.step() {
            steps += 1;
            assert!(steps < 1000, "the SQP does not end on seed");
        }
        let sum = s.summary();
        assert!(s.finished());
        assert_eq!(sum.status, Status::Converged);
        assert_eq!(s.report().unwrap().iteration, sum.iterations);
        assert_eq!(sum.solver, "sqp");
    }
}
