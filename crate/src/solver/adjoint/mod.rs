//! PLACEHOLDER — being written. The indirect (costate) method.
use super::{Failure, Measures, Method, Trajectory};
use crate::problem::Ocp;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct AdjointSettings {
    pub max_iterations: usize,
}

pub struct Adjoint {
    traj: Trajectory,
    settings: AdjointSettings,
}
impl Adjoint {
    pub fn new(ocp: &Ocp, settings: AdjointSettings) -> Self {
        Adjoint {
            traj: Trajectory::zeros(ocp.nx(), ocp.nu(), ocp.steps),
            settings,
        }
    }
}
impl Method for Adjoint {
    fn name(&self) -> &'static str {
        "adjoint"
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
