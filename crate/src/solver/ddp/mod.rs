//! PLACEHOLDER — being written. DDP and iLQR (Tassa, Erez & Todorov 2012).
use super::{Failure, Measures, Method, Trajectory};
use crate::problem::Ocp;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Variant {
    Ddp,
    Ilqr,
}

#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct DdpSettings {
    pub max_iterations: usize,
}

pub struct Ddp {
    traj: Trajectory,
    settings: DdpSettings,
    variant: Variant,
}
impl Ddp {
    pub fn new(ocp: &Ocp, settings: DdpSettings, variant: Variant) -> Self {
        Ddp {
            traj: Trajectory::zeros(ocp.nx(), ocp.nu(), ocp.steps),
            settings,
            variant,
        }
    }
}
impl Method for Ddp {
    fn name(&self) -> &'static str {
        match self.variant {
            Variant::Ddp => "ddp",
            Variant::Ilqr => "ilqr",
        }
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
