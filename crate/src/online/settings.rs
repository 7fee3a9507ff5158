//! Settings of the receding-horizon controller, each with its default.

use crate::model::Integrator;
use crate::problem::Terminal;
use crate::solver::{Settings, SolverKind};
use serde::{Deserialize, Serialize};

/// Settings of [`super::Mpc`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MpcSettings {
    /// Steps N of the receding horizon. Default 100 (1 s at the default
    /// control step).
    pub horizon_steps: usize,
    /// Control step, s: one tick of the controller, and the step of its
    /// plan. Ticks are counted in *world* time, so a slow frame changes
    /// nothing in the physics. Default 0.01 s (100 Hz).
    pub control_dt: f64,
    /// Most solver iterations (compute_direction + try_step) per tick.
    /// Default 2: Tassa, Erez & Todorov (2012) run about one iteration per
    /// control step, warm-started, and rely on the fast rate.
    pub iterations_per_tick: usize,
    /// Wall-clock budget per tick, ms: no further iteration is started once
    /// it is spent (the warm start and at least one iteration always run).
    /// Default 8 ms, half a 60 Hz frame.
    pub budget_ms: f64,
    /// Iterations allowed for the first plan and after the goal changes,
    /// where there is no good warm start. Default 30.
    pub warmup_iterations: usize,
    /// Terminal condition of every plan. Default soft, w = 1e4: a hard
    /// x_N = x_g over a fixed 1 s horizon can be infeasible under torque
    /// limits or far from the goal, and a large weight behaves like it
    /// otherwise.
    pub terminal: Terminal,
    /// diag R of the running cost uᵀRu; empty means R = I (the project's
    /// minimum effort). Default empty.
    pub control_weight: Vec<f64>,
    /// diag Q of the running cost (x − x_g)ᵀQ(x − x_g); empty means Q = 0.
    /// Default empty.
    pub state_weight: Vec<f64>,
    /// |u_i| ≤ limit_i, in the plan (box-QP DDP) and on the torque actually
    /// applied. Default none.
    pub torque_limit: Option<Vec<f64>>,
    /// The model's integrator. Default semi-implicit Euler, the same family
    /// as the engine's integrator, at the cost of one dynamics evaluation.
    pub integrator: Integrator,
    /// The solver. Default DDP.
    pub solver: SolverKind,
    /// The solver's own settings. Default [`Settings::default`].
    pub solver_settings: Settings,
    /// Gain β ∈ [0, 1] of the torque-disturbance observer (offset-free MPC):
    /// each tick, d̂ ← d̂ + β M(q) (q̇_measured − q̇_predicted)/dt, and the
    /// torque sent to the world is the plan's minus d̂. It removes the
    /// steady offset left by a model error (e.g. a wrong mass), which pure
    /// receding-horizon control does not. 0 turns it off. Default 0.1.
    pub disturbance_gain: f64,
}

impl Default for MpcSettings {
    fn default() -> Self {
        MpcSettings {
            horizon_steps: 100,
            control_dt: 0.01,
            iterations_per_tick: 2,
            budget_ms: 8.0,
            warmup_iterations: 30,
            terminal: Terminal::Soft { weight: 1e4 },
            control_weight: vec![],
            state_weight: vec![],
            torque_limit: None,
            integrator: Integrator::SemiImplicit,
            solver: SolverKind::Ddp,
            solver_settings: Settings::default(),
            disturbance_gain: 0.1,
        }
    }
}
