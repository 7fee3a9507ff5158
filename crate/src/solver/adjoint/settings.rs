//! Settings of the adjoint (costate + L-BFGS) solver.

use crate::error::SettingsError;
use crate::problem::PdGains;
use crate::solver::augmented::AlSettings;
use crate::solver::settings_check::{
    Check, MAX_INNER_ITERATIONS, MAX_ITERATIONS, MAX_LBFGS_MEMORY,
};
use serde::{Deserialize, Serialize};

/// What the optimisation variables are (see [`super::feedback`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(rename_all = "kebab-case")]
pub enum Feedback {
    /// The torques u themselves (plain single shooting).
    Open,
    /// Feed-forward v under the PD law linearised about the guess,
    /// u_t = v_t + K_t^PD (x_t − x̄_t), x̄ fixed unless re-centred.
    Pd,
    /// Feed-forward v under time-varying LQR gains of the current
    /// linearisation, re-centred at every multiplier update and every
    /// `recenter_interval` steps, with the Riccati pass's block-diagonal
    /// Hessian as the L-BFGS initial matrix.
    #[default]
    Lqr,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(default)]
pub struct AdjointSettings {
    /// Iteration limit (one iteration = one L-BFGS direction + one line
    /// search). Default 20000: chain5 takes ~2400 iterations from the PD
    /// guess (most of them a globalisation phase with steps ~1e-2), and
    /// settings that land in another local optimum took up to ~6000; each
    /// costs one forward sweep with Jacobians and one backward sweep (plus
    /// plain rollouts when the line search backtracks). At most 1e6
    /// ([`MAX_ITERATIONS`]).
    pub max_iterations: usize,
    /// Tolerance on the first-order measure (the scaled, projected gradient
    /// in the current variables, see [`super::Adjoint`]). Default 1e-7, ten
    /// times below the project-wide 1e-6: the measure is taken in v, and
    /// the solver-independent one in u differs from it by the factor ∂u/∂v;
    /// the extra decade costs 2–4 % more iterations (seed 77 → 80,
    /// swingup2 226 → 235, chain5 1540 → 1561; measured with ρ₀ = J(guess)).
    pub kkt_tolerance: f64,
    /// Tolerance on max |c| (terminal and via-point residuals). Default 1e-8,
    /// the project-wide terminal target: the iterate is the closed-loop
    /// rollout, whose terminal state is not amplified rounding (the
    /// open-loop replay of chain5's torques is, by 1e2 to 8e17), and 1e-8 costs
    /// 2–7 % more iterations than 1e-6 (seed 81 → 86, swingup2 236 → 250,
    /// seed_limited 133 → 136, chain5 1562 → 1678, with ρ₀ = J(guess)) while making J accurate
    /// to ~1e-9 relative instead of ~1e-6 (J ≈ J_A − νᵀc).
    pub constraint_tolerance: f64,
    /// L-BFGS memory m (pairs kept). Default 20. With `lqr` the memory is
    /// cleared at every re-centring, so at most `recenter_interval` pairs are
    /// ever held (the penalty's ρCᵀC is in H₀ already); open loop, the pairs
    /// must hold the rank-2n penalty term plus some of the dynamics'
    /// curvature (seed_limited open loop: 11211 iterations at m = 20, 9201 at 40).
    /// In 1..=100 ([`MAX_LBFGS_MEMORY`]): the pairs are allocated up front.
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
    /// With LQR feedback, start each line search at
    /// clamp(growth · α_prev, `min_initial_step`, 1) (α_prev the step accepted
    /// last) instead of at 1. Default false: far from the solution the
    /// accepted steps on chain5 are ~1e-2 for hundreds of iterations, but
    /// starting there did not lower the iteration counts (seed 77 → 77,
    /// swingup2 235 → 235, chain5 1561 → 2974 iterations into another local
    /// optimum, growth 4; open loop it made seed_limited fail to converge).
    pub adaptive_initial_step: bool,
    /// The growth factor above. Default 4.
    pub initial_step_growth: f64,
    /// Smallest first trial step. Default 1e-4.
    pub min_initial_step: f64,
    /// Largest number of step-length reductions per line search. Default 40;
    /// in 1..=1000 ([`MAX_INNER_ITERATIONS`]).
    pub max_backtracks: usize,
    /// Largest number of step-length extensions per line search. Default 8;
    /// at most 1000.
    pub max_extensions: usize,
    /// If positive, ρ₀ = `rho0_relative` · max(1, J(guess)) replaces `al.rho0`.
    /// Default 0 (off, ρ₀ = `al.rho0`). With 1, chain5 starts at ρ₀ = 5.8e6,
    /// because its PD guess costs J = 5.8e6 (the optima each ρ₀ reaches are
    /// in the module docs).
    pub rho0_relative: f64,
    /// The variables: torques (`open`), feed-forward under linearised PD
    /// (`pd`) or under LQR gains (`lqr`). Default `lqr`: open loop and PD
    /// do not converge on swingup2 and chain5 from the PD guess, and take
    /// 1475 and 11211 iterations on seed and seed_limited (`lqr`: 149, 213;
    /// see the module docs). `pd` falls back to open loop under torque
    /// limits; `lqr` handles them (see [`super::feedback::Gains::control`]).
    pub feedback: Feedback,
    /// Re-linearise the feedback about the current trajectory (x̄ ← x,
    /// v ← u, new gains, L-BFGS memory cleared) after this many accepted
    /// steps; 0 only at multiplier updates (`lqr` always re-centres there,
    /// `pd` only if this is positive). Default 10, measured with ρ₀ = J(guess) (iterations for
    /// seed / swingup2 / chain5, "–" = not converged in 5000–6000): 1: 62 /
    /// 927 / –; 3: 67 / 257 / –; 5: – / – / 5041; 8: – / – / 5776;
    /// 10: 77 / 226 / 1540; 15: – / – / 2548; 20: – / – / –; 30: 91 / 300 / –.
    /// Chain5 ends in a different local optimum for nearly every value
    /// (J from 2.9e4 to 5.3e5): from the PD guess (terminal error 28) the
    /// first thousand steps are a global search.
    pub recenter_interval: usize,
    /// State weight q of the LQR design, added as q·I to the Gauss–Newton
    /// state Hessian (which is zero between constrained steps for the presets).
    /// Default 0: any q > 0 breaks the exact block-diagonal Hessian in v
    /// (see [`super::feedback::Gains::riccati`]), and q = 10 slowed chain5
    /// (2834 iterations at re-centring 10, into J = 2.0e6).
    pub lqr_state_weight: f64,
    /// Levenberg–Marquardt weight μ: the Riccati pass uses H_t + 2μR (softer
    /// gains, shorter Gauss–Newton steps). Default 0: μ = 1, 10, 100 made
    /// chain5 slower (2683, > 4000, 3164 iterations).
    pub lqr_regularization: f64,
    /// Gains of the PD law whose linearisation is the `pd` feedback (in the
    /// problem's units). Default K_p = 25, K_v = 10, the guess's own gains.
    pub feedback_gains: PdGains,
    /// The augmented-Lagrangian outer loop: ρ₀ = 1000 (unused while
    /// `rho0_relative` > 0), growth 10,
    /// ρ_max = 1e8, shrink 0.25 (see [`crate::solver::augmented`]).
    pub al: AlSettings,
}

impl Default for AdjointSettings {
    fn default() -> Self {
        AdjointSettings {
            max_iterations: 20_000,
            kkt_tolerance: 1e-7,
            constraint_tolerance: 1e-8,
            memory: 20,
            inner_tolerance0: 1e-2,
            inner_tolerance_factor: 0.1,
            armijo: 1e-4,
            curvature: 0.9,
            rounding_slack: 1e-10,
            adaptive_initial_step: false,
            initial_step_growth: 4.0,
            min_initial_step: 1e-4,
            max_backtracks: 40,
            max_extensions: 8,
            rho0_relative: 0.0,
            feedback: Feedback::Lqr,
            feedback_gains: PdGains::default(),
            recenter_interval: 10,
            lqr_state_weight: 0.0,
            lqr_regularization: 0.0,
            al: AlSettings {
                rho0: 1000.0,
                ..AlSettings::default()
            },
        }
    }
}

impl AdjointSettings {
    /// Every field in the range the iteration needs (see `Check`).
    pub fn validate(&self) -> Result<(), SettingsError> {
        let c = Check { prefix: "adjoint" };
        c.at_most("max_iterations", self.max_iterations, MAX_ITERATIONS)?;
        c.tolerance("kkt_tolerance", self.kkt_tolerance)?;
        c.tolerance("constraint_tolerance", self.constraint_tolerance)?;
        c.count_in("memory", self.memory, 1, MAX_LBFGS_MEMORY)?;
        c.positive("inner_tolerance0", self.inner_tolerance0)?;
        c.step("inner_tolerance_factor", self.inner_tolerance_factor)?;
        c.fraction("armijo", self.armijo)?;
        c.fraction("curvature", self.curvature)?;
        // Wolfe's conditions need c₁ < c₂.
        c.at_least("curvature", self.curvature, "armijo", self.armijo)?;
        c.non_negative("rounding_slack", self.rounding_slack)?;
        c.growth("initial_step_growth", self.initial_step_growth)?;
        c.step("min_initial_step", self.min_initial_step)?;
        c.count_in(
            "max_backtracks",
            self.max_backtracks,
            1,
            MAX_INNER_ITERATIONS,
        )?;
        c.at_most("max_extensions", self.max_extensions, MAX_INNER_ITERATIONS)?;
        c.non_negative("rho0_relative", self.rho0_relative)?;
        c.non_negative("lqr_state_weight", self.lqr_state_weight)?;
        c.non_negative("lqr_regularization", self.lqr_regularization)?;
        c.non_negative("feedback_gains.kp", self.feedback_gains.kp)?;
        c.non_negative("feedback_gains.kv", self.feedback_gains.kv)?;
        let al = Check {
            prefix: "adjoint.al",
        };
        al.positive("rho0", self.al.rho0)?;
        al.growth("growth", self.al.growth)?;
        al.positive("rho_max", self.al.rho_max)?;
        al.at_least("rho_max", self.al.rho_max, "rho0", self.al.rho0)?;
        al.fraction("shrink", self.al.shrink)
    }
}
