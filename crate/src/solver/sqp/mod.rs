//! PLACEHOLDER — being written. Direct spacetime SQP (Witkin & Kass 1988).
use super::{Failure, Measures, Method, Trajectory};
use crate::problem::Ocp;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct SqpSettings {
    pub max_iterations: usize,
}

pub struct Sqp {
    traj: Trajectory,
    settings: SqpSettings,
}
impl Sqp {
    pub fn new(ocp: &Ocp, settings: SqpSettings) -> Self {
        Sqp {
            traj: Trajectory::zeros(ocp.nx(), ocp.nu(), ocp.steps),
            settings,
        }
    }
}
impl Method for Sqp {
    fn name(&self) -> &'static str {
        "sqp"
    }
    fn start(&mut self, _: &Ocp, g: &Trajectory) -> Result<(), Failure> {
        self.traj = g.clone();
        Ok(())
    }
    fn compute_direction(&mut self, _: &Ocp) -> Result<(), Failure> {
        Err(Failure::Stalled("not implemented".into()))
    }
    fn try_step(&mut self, _: &Ocp) -> Result<f64, Failure> {
        Ok(0.0)
    }
    fn converged(&self, _: &Ocp) -> bool {
        false
    }
    fn measures(&self) -> Measures {
        Measures::default()
    }
    fn trajectory(&self) -> &Trajectory {
        &self.traj
    }
    fn max_iterations(&self) -> usize {
        self.settings.max_iterations
    }
}
