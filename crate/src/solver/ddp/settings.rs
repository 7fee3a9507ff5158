//! Settings of DDP / iLQR, each with its default and the reason for it.

use crate::error::SettingsError;
use crate::solver::settings_check::{Check, MAX_INNER_ITERATIONS, MAX_ITERATIONS};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(default)]
pub struct DdpSettings {
    /// Iteration limit (one iteration = one backward pass with its
    /// regularisation retries plus one forward line search). Default
    /// 10000: full DDP needs 16–449 on the presets; iLQR (Gauss–Newton,
    /// linear rate) ≈ 500 on swingup2 and 1446–9597 on chain5, depending
    /// on which basin rounding-level changes of the guess send it to
    /// (measured with K_p perturbed by 1e-12 and 1e-10 relative). At most
    /// 1e6 ([`MAX_ITERATIONS`]).
    pub max_iterations: usize,
    /// First-order tolerance on the closed-loop measure max |Q_u + Q_uν δν|
    /// (∇_u ℒ from the Riccati sweep, free components and sign-violating
    /// parts at limits) divided by max(1, max |2 R u|). Default 1e-8: one quadratic step past 1e-4, near the
    /// rounding floor of the measure (≈ 1e-9 on seed), and well below the
    /// 1e-6 that the independent KKT check is held to.
    pub tolerance: f64,
    /// Largest accepted equality violation (terminal and via-points, max-abs).
    /// Default 1e-8, the project's terminal tolerance.
    pub terminal_tolerance: f64,
    /// Initial state regularisation μ (V'_xx + μI, Tassa et al. 2012).
    /// Default 0: from the PD guess Q_uu ≈ 2R is positive definite, and μ > 0
    /// only slows the first steps.
    pub mu_init: f64,
    /// μ_min of Tassa, Erez & Todorov (2012): below it μ snaps to 0, and on a
    /// failure μ jumps to at least this. Default 1e-3: μ enters Q_uu as
    /// μ F_uᵀF_u ≈ μ dt² M⁻², so this is ≈ 1e-7 of 2R at dt = 0.01.
    pub mu_min: f64,
    /// μ beyond which the solve stalls. Default 1e14 (≈ 1e10 of 2R).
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
    /// V_xx(N) = 0 and the forward pass is nearly open loop; and it makes the
    /// fixed-ν Lagrangian convex enough in u for full DDP's stage-wise Q_uu
    /// to be positive definite. Default 1e5: with 1e3, full DDP's Q_uu was
    /// indefinite on seed even at the solution; ρ dt² M⁻² ≈ 10 against
    /// 2R = 2 keeps Q_uu well scaled. It only grows, when needed to make
    /// the step a descent direction of the merit.
    pub penalty: f64,
    /// Largest penalty ρ. Default 1e8: beyond, Q_uu ≈ ρ F_uᵀF_u swamps 2R.
    pub max_penalty: f64,
    /// The multiplier step δν of the constrained Riccati recursion is used
    /// once the equality violation is at most this; above it (e.g. a PD
    /// guess that saturates and misses the goal by radians) the linearised
    /// constraint is a poor model, and steps are augmented-Lagrangian ones
    /// at fixed ν (ALTRO style) with the update ν ← ν + ρc whenever the
    /// fixed-ν problem is solved to `al_tolerance`. Default 1e-2.
    pub newton_violation: f64,
    /// First-order tolerance of the fixed-ν subproblem before ν ← ν + ρc.
    /// Default 1e-1 (loose: the point is only to move ν while far). With
    /// 1e-3, seed spent 8 of its 25 iterations polishing a subproblem at
    /// violation 4.5e-2; on seed, seed_limited and 16 random goals of each
    /// (measured), 1e-1 reaches the same optima in 310 DDP iterations in all
    /// instead of 531, and 1116 iLQR iterations instead of 1317, never more
    /// on any one problem for DDP.
    pub al_tolerance: f64,
    /// Whether full DDP takes Gauss–Newton steps in the augmented-Lagrangian
    /// phase (violation above `newton_violation`). Default true: the
    /// multipliers are poor there and the exact model is costly and
    /// indefinite (measured: same iterations on the presets either way).
    pub gauss_newton_far: bool,
    /// In the Newton phase full DDP adds the second-order dynamics terms
    /// once the first-order measure is at most this; before, it takes
    /// Gauss–Newton steps. Default 1 (the measure is ≈ 0.5–1 at the PD
    /// guess, so in practice from the start). A small threshold spares the
    /// tensor contraction, but a long Gauss–Newton phase leaves convergence
    /// to rounding: on chain5 with 1e-2, starts whose PD gain K_p differs by
    /// 1e-12 relative take from about 300 iterations to the limit, and with
    /// 1 they all converge in a few hundred.
    pub tensor_threshold: f64,
    /// Relative rounding level of the merit φ in the closed-loop rollout.
    /// When no step length decreases φ although the predicted decrease of
    /// the full step is at most this times 1 + |J|, the iterate is optimal
    /// to the precision the merit can resolve, and the solve ends (converged
    /// if the measure is at most `acceptable_tolerance`, else μ is raised as
    /// usual). Default 1e-12: measured on chain5 near the optimum, the
    /// rollout at α = 1e-4 moves φ ≈ 4.2e3 by up to ≈ 1e-9 (2.5e-13
    /// relative) even with the term-wise difference, so a predicted decrease
    /// below ≈ 4e-9 cannot be confirmed; raising μ there instead (up to
    /// 1e14) would only spoil δν and the measure (1e-7 → 1e-2).
    pub merit_noise: f64,
    /// The first-order measure at which an iterate that is optimal to the
    /// merit's rounding (see `merit_noise`) counts as converged, as Ipopt's
    /// `acceptable_tol`. Default 1e-6, the project's KKT requirement: iLQR
    /// on chain5 converges only linearly (Gauss–Newton drops ν·∇²F) and its
    /// measure fluctuates 5e-7 … 5e-6 once J is constant to 1e-12 (least-
    /// squares multipliers in place of ν + δν give the same residual, so
    /// this is the primal iterate, not the multiplier estimate); `tolerance`
    /// (1e-8) is out of reach there. Presets where the line search never
    /// fails at the rounding level still stop at `tolerance`.
    pub acceptable_tolerance: f64,
    /// Iteration limit of the projected-Newton box QP (Tassa, Mansard &
    /// Todorov 2014) for torque limits. Default 100 (it needs a handful);
    /// at most 1000 ([`MAX_INNER_ITERATIONS`]).
    pub box_qp_iterations: usize,
    /// The solve ends as `stalled` after this many consecutive iterations
    /// in which no accepted step lowered the merit and the violation did
    /// not fall below its lowest so far. Default 50: a run of rejected
    /// steps reaches `mu_max` after about 13 (μ's schedule grows
    /// super-geometrically), and on the presets, with every integrator,
    /// the longest run without progress is 8 (rejected steps while μ
    /// grows, on seed_limited). With every torque clamped at an infeasible
    /// limit (1e-9) the steps are accepted with no change at all, and
    /// would otherwise run to `max_iterations`. In 1..=1e6
    /// ([`MAX_ITERATIONS`]).
    pub stall_window: usize,
}

impl Default for DdpSettings {
    fn default() -> Self {
        DdpSettings {
            max_iterations: 10000,
            tolerance: 1e-8,
            terminal_tolerance: 1e-8,
            mu_init: 0.0,
            mu_min: 1e-3,
            mu_max: 1e14,
            mu_factor: 1.6,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-4,
            penalty: 1e5,
            tensor_threshold: 1.0,
            gauss_newton_far: true,
            max_penalty: 1e8,
            newton_violation: 1e-2,
            al_tolerance: 1e-1,
            box_qp_iterations: 100,
            merit_noise: 1e-12,
            acceptable_tolerance: 1e-6,
            stall_window: 50,
        }
    }
}

impl DdpSettings {
    /// Every field in the range the iteration needs (see `Check`).
    pub fn validate(&self) -> Result<(), SettingsError> {
        let c = Check { prefix: "ddp" };
        c.at_most("max_iterations", self.max_iterations, MAX_ITERATIONS)?;
        c.tolerance("tolerance", self.tolerance)?;
        c.tolerance("terminal_tolerance", self.terminal_tolerance)?;
        c.non_negative("mu_init", self.mu_init)?;
        c.positive("mu_min", self.mu_min)?;
        c.positive("mu_max", self.mu_max)?;
        c.at_least("mu_max", self.mu_max, "mu_min", self.mu_min)?;
        c.growth("mu_factor", self.mu_factor)?;
        c.fraction("armijo", self.armijo)?;
        c.fraction("backtrack", self.backtrack)?;
        c.step("min_step", self.min_step)?;
        c.positive("penalty", self.penalty)?;
        c.positive("max_penalty", self.max_penalty)?;
        c.at_least("max_penalty", self.max_penalty, "penalty", self.penalty)?;
        c.threshold("newton_violation", self.newton_violation)?;
        c.positive("al_tolerance", self.al_tolerance)?;
        c.threshold("tensor_threshold", self.tensor_threshold)?;
        c.non_negative("merit_noise", self.merit_noise)?;
        c.tolerance("acceptable_tolerance", self.acceptable_tolerance)?;
        c.count_in(
            "box_qp_iterations",
            self.box_qp_iterations,
            1,
            MAX_INNER_ITERATIONS,
        )?;
        c.count_in("stall_window", self.stall_window, 1, MAX_ITERATIONS)
    }
}
