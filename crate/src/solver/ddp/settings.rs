//! Settings of DDP / iLQR, each with its default and the reason for it.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DdpSettings {
    /// Iteration limit (one iteration = one backward pass with its
    /// regularisation retries plus one forward line search). Default 300:
    /// full DDP converges quadratically in tens of iterations; iLQR
    /// (Gauss–Newton, linear rate) may need a few hundred on chain5.
    pub max_iterations: usize,
    /// First-order tolerance: max |∇_u ℒ| over free components, with the
    /// solver's own multipliers, divided by max(1, max |2 R u|) (the same
    /// scaling as `kkt::kkt`). Default 1e-9: one quadratic step past 1e-5,
    /// and safely below the 1e-6 that the independent KKT check is held to.
    pub tolerance: f64,
    /// Largest accepted equality violation (terminal and via-points, max-abs).
    /// Default 1e-8, the project's terminal tolerance.
    pub terminal_tolerance: f64,
    /// Initial Levenberg–Marquardt regularisation μ added to Q_uu. Default 0:
    /// from the PD guess Q_uu ≈ 2R is positive definite, and μ > 0 only slows
    /// the first steps.
    pub mu_init: f64,
    /// μ_min of Tassa, Erez & Todorov (2012): below it μ snaps to 0, and on a
    /// failure μ jumps to at least this. Default 1e-6 (relative to 2R = 2).
    pub mu_min: f64,
    /// μ beyond which the solve stalls. Default 1e10.
    pub mu_max: f64,
    /// Δ₀, the factor of the μ schedule (μ ← μ·Δ, Δ ← Δ·Δ₀ on failure,
    /// Δ ← Δ/Δ₀ on success). Default 1.6, as in Tassa's iLQG code.
    pub mu_factor: f64,
    /// Armijo constant c₁ on the ratio z = actual / expected merit decrease.
    /// Default 1e-4 (Nocedal & Wright's customary value).
    pub armijo: f64,
    /// Backtracking factor of the line search α ∈ {1, β, β², …}. Default 0.5.
    pub backtrack: f64,
    /// Smallest α tried before the step is rejected and μ raised.
    /// Default 1e-4 (14 halvings).
    pub min_step: f64,
    /// Penalty ρ of the augmented Lagrangian J + νᵀc + ½ρ‖c‖², used both in
    /// the backward pass and as the line-search merit (with ν = ν + δν).
    /// It does not move the solution or the Newton step of the linearised
    /// problem (½ρ‖c + Cδx‖² is constant where Cδx = −c), but its curvature
    /// ρCᵀC gives the feedback gains K_x a pull towards the constraint, so
    /// that the nonlinear forward pass stays near feasibility; without it
    /// V_xx(N) = 0 and the forward pass is nearly open loop. Default 1e3
    /// (J is O(1e3–1e5) here; ρ·dt²·M⁻¹ ≪ 2R keeps Q_uu well scaled). It only
    /// grows, when needed to make the step a descent direction of the merit.
    pub penalty: f64,
    /// Iteration limit of the projected-Newton box QP (Tassa, Mansard &
    /// Todorov 2014) for torque limits. Default 100 (it needs a handful).
    pub box_qp_iterations: usize,
}

impl Default for DdpSettings {
    fn default() -> Self {
        DdpSettings {
            max_iterations: 300,
            tolerance: 1e-9,
            terminal_tolerance: 1e-8,
            mu_init: 0.0,
            mu_min: 1e-6,
            mu_max: 1e10,
            mu_factor: 1.6,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-4,
            penalty: 1e3,
            box_qp_iterations: 100,
        }
    }
}
