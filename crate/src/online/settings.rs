//! Settings of the receding-horizon controller, each with its default.

use crate::error::SettingsError;
use crate::model::Integrator;
use crate::problem::{Terminal, MAX_STEPS};
use crate::solver::settings_check::{Check, MAX_INNER_ITERATIONS};
use crate::solver::{Settings, SolverKind};
use serde::{Deserialize, Serialize};

/// Settings of [`super::Mpc`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(default)]
pub struct MpcSettings {
    /// Steps N of the receding horizon. Default 100 (1 s at the default
    /// control step); in 1..=20000 (`problem::MAX_STEPS`).
    pub horizon_steps: usize,
    /// Control step, s: one tick of the controller, and the step of its
    /// plan. Ticks are counted in *world* time, so a slow frame changes
    /// nothing in the physics. Default 0.01 s (100 Hz).
    pub control_dt: f64,
    /// Most solver iterations (compute_direction + try_step) per tick.
    /// Default 2: Tassa, Erez & Todorov (2012) run about one iteration per
    /// control step, warm-started, and rely on the fast rate. At most 1000
    /// (`settings_check::MAX_INNER_ITERATIONS`).
    pub iterations_per_tick: usize,
    /// Wall-clock budget per tick, ms: no further iteration is started once
    /// it is spent (the warm start and at least one iteration always run).
    /// Default 8 ms, half a 60 Hz frame.
    pub budget_ms: f64,
    /// Iterations allowed for the first plan (cold, from the PD guess, not
    /// limited by the budget) and on the tick after the goal moved (within
    /// the budget). Default 30; at most 1000, since the first plan runs
    /// unbudgeted.
    pub warmup_iterations: usize,
    /// Terminal condition of every plan. Default soft, w = 1e4: a hard
    /// x_N = x_g over a fixed 1 s horizon can be infeasible under torque
    /// limits or far from the goal, and a large weight behaves like it
    /// otherwise.
    pub terminal: Terminal,
    /// diag R of the running cost uᵀRu; empty means R = I (the project's
    /// minimum effort). Default empty.
    pub control_weight: Vec<f64>,
    /// diag Q of the running cost (x − x_g)ᵀQ(x − x_g), length 2n; empty
    /// means Q = diag(`position_weight` · 1_n, `velocity_weight` · 1_n).
    /// Default empty.
    pub state_weight: Vec<f64>,
    /// Running weight on q − q_g when `state_weight` is empty. Default 1000.
    ///
    /// Receding-horizon control with the effort cost and a terminal term
    /// only *procrastinates*: every plan postpones the motion to the end
    /// of a horizon that never arrives (measured on `seed`: the arm parks
    /// near the upright unstable equilibrium, 1.5 rad from the goal, with
    /// soft and with hard terminal conditions). A running state cost, as in
    /// Tassa, Erez & Todorov (2012), makes progress pay now.
    pub position_weight: f64,
    /// Running weight on q̇ − q̇_g when `state_weight` is empty. Default 10.
    pub velocity_weight: f64,
    /// Integral action on the goal, per tick: the plans aim at
    /// q_g + o with o ← o + γ (q_g − q), while |q_g − q|∞ <
    /// `goal_integral_radius`, |o_i| ≤ `goal_offset_max`.
    ///
    /// Why: with the effort cost uᵀRu the holding torque at a goal that is
    /// not an equilibrium itself costs effort, so every plan trades a little
    /// goal error for less torque and the closed loop settles off the goal
    /// (measured on `seed`: 0.25 rad short in q₁ with position weight 100,
    /// 0.07 rad with 1000). Shifting the
    /// planner's goal until the *world* sits on the true goal removes that
    /// offset without changing the cost. 0 turns it off. Default 0.015 per
    /// tick: 0.03–0.04 made the loop ring for seconds on `seed`.
    /// (The clean alternative, a running cost on u − u_g with u_g the
    /// holding torque at the goal, needs a reference control in [`crate::problem::Ocp`].)
    pub goal_integral_gain: f64,
    /// Error radius, rad, inside which the goal integral runs (anti-windup
    /// during large motions). Default 0.2 (0.5 wound up on the swing-up
    /// and overshot the upright goal by 0.08 rad).
    pub goal_integral_radius: f64,
    /// Largest goal shift |o_i|, rad. Default 0.5.
    pub goal_offset_max: f64,
    /// |u_i| ≤ limit_i, in the plan (box-QP DDP) and on the torque actually
    /// applied. Default none.
    pub torque_limit: Option<Vec<f64>>,
    /// The model's integrator. Default semi-implicit Euler, the same family
    /// as the engine's integrator, at the cost of one dynamics evaluation.
    pub integrator: Integrator,
    /// The solver. Default [`SolverKind::Ilqr`], the Gauss–Newton variant of
    /// the DDP solver (same backward/forward passes, no second derivatives
    /// of the dynamics): on chain5 full DDP's tensor terms Σ V'_x,i ∇²F_i
    /// cost several times iLQR's tick (`cargo bench --features rapier
    /// --bench online` measures both). The closed loop is the same:
    /// warm-started MPC sits near the optimum, where the two steps agree.
    pub solver: SolverKind,
    /// The solver's own settings. Default [`Settings::default`].
    pub solver_settings: Settings,
    /// Gain β ∈ [0, 1] of the torque-disturbance observer (offset-free MPC):
    /// each tick, d̂ ← d̂ + β M(q) (q̇_measured − q̇_predicted)/dt, and the
    /// torque sent to the world is the plan's minus d̂. It removes the
    /// steady offset left by a model error (e.g. a wrong mass), which pure
    /// receding-horizon control does not. 0 turns it off. Default 0.1.
    pub disturbance_gain: f64,
    /// Velocity prediction errors larger than this, rad/s in one tick, are
    /// not fed to the observer: they are impulses (a push, a collision),
    /// not a persistent disturbance, and the observer would otherwise keep
    /// pushing back long after them. Default 0.5 rad/s.
    pub disturbance_outlier: f64,
}

impl MpcSettings {
    /// The counts within their bounds, the observer's gain in [0, 1] and
    /// the solver's settings valid;
    /// `prefix` is the JSON key these settings sit under ("" at the top),
    /// for the field paths of the errors.
    pub fn validate(&self, prefix: &str) -> Result<(), SettingsError> {
        let c = Check { prefix: "" };
        let counts = c
            .count_in("horizon_steps", self.horizon_steps, 1, MAX_STEPS)
            .and_then(|_| c.unit("disturbance_gain", self.disturbance_gain))
            .and_then(|_| {
                c.at_most(
                    "iterations_per_tick",
                    self.iterations_per_tick,
                    MAX_INNER_ITERATIONS,
                )
            })
            .and_then(|_| {
                c.at_most(
                    "warmup_iterations",
                    self.warmup_iterations,
                    MAX_INNER_ITERATIONS,
                )
            });
        let solver = self.solver_settings.validate().map_err(|mut e| {
            e.field = format!("solver_settings.{}", e.field);
            e
        });
        counts.and(solver).map_err(|mut e| {
            if !prefix.is_empty() {
                e.field = format!("{prefix}.{}", e.field);
            }
            e
        })
    }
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
            position_weight: 1000.0,
            velocity_weight: 10.0,
            goal_integral_gain: 0.015,
            goal_integral_radius: 0.2,
            goal_offset_max: 0.5,
            torque_limit: None,
            integrator: Integrator::SemiImplicit,
            solver: SolverKind::Ilqr,
            solver_settings: Settings::default(),
            disturbance_gain: 0.1,
            disturbance_outlier: 0.5,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_solver_settings_are_checked_under_their_path() {
        MpcSettings::default().validate("mpc").unwrap();
        type Case = (&'static str, fn(&mut MpcSettings));
        let cases: [Case; 6] = [
            ("mpc.horizon_steps", |s| s.horizon_steps = 0),
            ("mpc.horizon_steps", |s| s.horizon_steps = 1 << 40),
            ("mpc.warmup_iterations", |s| s.warmup_iterations = 1 << 40),
            ("mpc.iterations_per_tick", |s| {
                s.iterations_per_tick = 1_000_000
            }),
            ("mpc.disturbance_gain", |s| s.disturbance_gain = 1.5),
            ("mpc.solver_settings.adjoint.memory", |s| {
                s.solver_settings.adjoint.memory = 100_000_000
            }),
        ];
        for (field, set) in cases {
            let mut s = MpcSettings::default();
            set(&mut s);
            assert_eq!(s.validate("mpc").unwrap_err().field, field);
        }
        let s = MpcSettings {
            horizon_steps: 0,
            ..MpcSettings::default()
        };
        assert_eq!(s.validate("").unwrap_err().field, "horizon_steps");
    }
}
