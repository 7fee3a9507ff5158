//! Settings of the adjoint (costate + L-BFGS) solver.

use crate::problem::PdGains;
use crate::solver::augmented::AlSettings;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AdjointSettings {
    /// Iteration limit (one iteration = one L-BFGS direction + one line
    /// search). Default 20000: first-order methods on the ill-conditioned
    /// chain5 need thousands of iterations; each costs only one forward sweep
    /// with Jacobians and one backward sweep (plus cheap plain rollouts when
    /// the line search backtracks).
    pub max_iterations: usize,
    /// Tolerance on the first-order measure (scaled, projected ∇_u ℒ, see
    /// [`super::Adjoint`]). Default 1e-6, the project-wide stationarity target.
    pub kkt_tolerance: f64,
    /// Tolerance on max |c| (terminal and via-point residuals). Default 1e-6:
    /// a single-shooting method re-simulates its controls open loop, and on
    /// chain5 the rounding of that rollout alone is amplified to ~1e-8 at x_N,
    /// so 1e-8 is not a reliable target for this method.
    pub constraint_tolerance: f64,
    /// L-BFGS memory m (pairs kept). Default 20: the augmented-Lagrangian
    /// penalty adds a rank-2n term ρ CᵀC to the Hessian (2n = 10 on chain5), and
    /// the memory must be able to hold at least that subspace plus some of the
    /// dynamics' curvature.
    pub memory: usize,
    /// First inner tolerance ω₀ on the scaled gradient of J_A before the first
    /// multiplier update. Default 1e-2: early multiplier updates are cheap and
    /// fix most of the terminal error.
    pub inner_tolerance0: f64,
    /// Factor by which the inner tolerance shrinks at every multiplier update
    /// (never below `kkt_tolerance`). Default 0.1.
    pub inner_tolerance_factor: f64,
    /// Armijo constant c₁ of the line search. Default 1e-4 (Nocedal & Wright).
    pub armijo: f64,
    /// Curvature constant c₂ (weak Wolfe, tested after Armijo holds; the step
    /// is extended while it fails). Default 0.9, the usual quasi-Newton value.
    pub curvature: f64,
    /// Relative slack ε of the approximate-Wolfe fallback: a trial whose J_A
    /// exceeds f0 by at most ε|f0| is judged by its slope instead. Default
    /// 1e-10, a few hundred roundings of a sum of N terms.
    pub rounding_slack: f64,
    /// Largest number of step-length reductions per line search. Default 40.
    pub max_backtracks: usize,
    /// Largest number of step-length extensions per line search. Default 8.
    pub max_extensions: usize,
    /// If positive, ρ₀ = `rho0_relative` · max(1, J(guess)) replaces `al.rho0`.
    /// Default 1: a terminal error of 1 then costs as much as the guess's
    /// effort; a fixed ρ₀ = 10 let the first steps throw the PD guess away.
    pub rho0_relative: f64,
    /// Optimise feed-forward torques v under the linearised PD feedback
    /// (u_t = v_t + K_t(x_t − x̄_t), see [`super::feedback`]) instead of u
    /// itself. Default true: without it swingup2 and chain5 are too
    /// ill-conditioned to make progress from the PD guess. Ignored (open
    /// loop) under torque limits, where the box must stay a box in the
    /// variables for the projection.
    pub feedback: bool,
    /// Re-linearise the feedback about the current trajectory (x̄ ← x,
    /// v ← u) at every multiplier update and after this many accepted steps;
    /// 0 keeps x̄ = the guess. Default 0: re-centring discards the L-BFGS
    /// memory, and in our runs it did not speed up swingup2 and slowed seed.
    pub recenter_interval: usize,
    /// Gains of the PD law whose linearisation is the feedback K_t (in the
    /// problem's units). Default K_p = 25, K_v = 10, the guess's own gains.
    pub feedback_gains: PdGains,
    /// The augmented-Lagrangian outer loop: ρ₀ = 100 (unused while
    /// `rho0_relative` > 0), growth 10,
    /// ρ_max = 1e8, shrink 0.25 (see [`crate::solver::augmented`]).
    pub al: AlSettings,
}

impl Default for AdjointSettings {
    fn default() -> Self {
        AdjointSettings {
            max_iterations: 20_000,
            kkt_tolerance: 1e-6,
            constraint_tolerance: 1e-6,
            memory: 20,
            inner_tolerance0: 1e-2,
            inner_tolerance_factor: 0.1,
            armijo: 1e-4,
            curvature: 0.9,
            rounding_slack: 1e-10,
            max_backtracks: 40,
            max_extensions: 8,
            rho0_relative: 1.0,
            feedback: true,
            feedback_gains: PdGains::default(),
            recenter_interval: 0,
            al: AlSettings {
                rho0: 100.0,
                ..AlSettings::default()
            },
        }
    }
}
