//! Settings of the spacetime SQP, with their defaults and why.

use super::merit::MeritKind;
use crate::error::SettingsError;
use crate::solver::settings_check::{Check, MAX_INNER_ITERATIONS, MAX_ITERATIONS};
use serde::{Deserialize, Serialize};

/// The default `exact_hessian_kkt` of a character's problem.
pub const CHARACTER_EXACT_KKT: f64 = 1e-2;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(default)]
pub struct SqpSettings {
    /// SQP iterations (one QP each). Default 1000: the presets take 14–86
    /// from their PD guesses, and chain5 from multi-start guesses takes
    /// several hundred (`examples/multistart_sweep.rs` counts them). At
    /// most 1e6 ([`MAX_ITERATIONS`]).
    pub max_iterations: usize,
    /// Tolerance on the first-order measure max |∇ℒ| / max(1, max |2Ru|)
    /// (in u and x, projected at active torque limits). Default 1e-6, the
    /// figure every solver in the crate is held to.
    pub tolerance: f64,
    /// Tolerance on the violation: dynamics defects, terminal and via-point
    /// residuals, bound excess (max-abs). Default 1e-8, the terminal
    /// tolerance of the crate.
    pub terminal_tolerance: f64,
    /// Use the exact Hessian of the Lagrangian (2R, 2Q, Σ λ_{t+1}ᵀ∇²F and
    /// the via-point curvature). Default true (quadratic convergence); false
    /// gives the Gauss–Newton SQP (2R, 2Q only: always convex, linear rate).
    pub exact_hessian: bool,
    /// With `exact_hessian`, use it only once the first-order measure `kkt`
    /// is at most this; above it the iteration is Gauss–Newton (like the
    /// DDP's tensor threshold). Default none (null in JSON): +∞ (always
    /// exact) for an arm, [`CHARACTER_EXACT_KKT`] for a character, whose
    /// floating root makes the exact QP non-convex far from the optimum, so
    /// that regularised exact steps crawl where Gauss–Newton's make way
    /// (luxo_hop: no convergence in 1000 iterations always exact; the four
    /// character presets take 1018 iterations in all with 1e-2, and with
    /// 1e-4 the first three take 1453 to the same optima while biped_step
    /// does not converge in 1000; docs/solvers.md).
    pub exact_hessian_kkt: Option<f64>,
    /// ρ of the augmented term ½ ρ ‖C δx + h‖² inside the QP (riccati.rs).
    /// With `exact_qp_constraints` it does not change the QP's solution,
    /// only stabilises the sweep: by Finsler's lemma, for ρ large enough the
    /// stage-wise convexity test becomes the test of the reduced Hessian on
    /// the constraints' tangent space (with via-points, 1e4 left δ = 1 at
    /// the solution and a linear rate; 1e6 converges quadratically).
    /// Without it, the step misses the linearised constraints by Δν/ρ, and
    /// ρ sets the local rate: on chain5 ρ = 1e6 leaves a linear tail, and
    /// from 1e8 on the tail is quadratic. Default 1e8; rounding, ~ρ ε
    /// relative in P_t, stays ~1e-8, below the 1e-6 tolerance.
    pub qp_penalty: f64,
    /// Meet the linearised state constraints (terminal, via-points) exactly
    /// in every QP, by m multiplier columns in the Riccati sweep and their
    /// m × m Schur complement; false: only through the augmented term at the
    /// current multipliers (the method of multipliers, one inner solve per
    /// iteration; riccati.rs). Default false: one column instead of m + 1.
    /// callgrind, whole solves from the presets' PD guesses, exact (ρ = 1e6)
    /// → default: chain5 1940 → 1680 M instructions (explicit Euler, 83 → 86
    /// iterations) and 1379 → 1189 M (semi-implicit), seed 29.0 → 25.8 M,
    /// swingup2 205 → 190 M, seed_limited 117 → 85 M; seed semi-implicit
    /// 41.6 → 43.1 M and seed_limited semi-implicit 60.2 → 70.7 M.
    pub exact_qp_constraints: bool,
    /// First regularisation δ tried when a Riccati stage is not convex.
    /// Default 1e-2. It is tried only at a non-convex stage, where small δ
    /// rarely suffice: 1e-6, 1e-4 and 1e-3 give the same iterations and
    /// optima on seed (23) and swingup2 (69), and 77 against 78 on chain5
    /// (measured with `--settings '{"sqp":{"reg_min":…}}'`).
    pub reg_min: f64,
    /// Factor by which δ grows on failure and shrinks after success.
    /// Default 10.
    pub reg_growth: f64,
    /// Largest δ. Default 1e10: by then the step is a tiny gradient step.
    pub reg_max: f64,
    /// Merit function of the line search. Default the augmented Lagrangian
    /// (see merit.rs: the ℓ1 penalty suffers the Maratos effect badly here).
    pub merit: MeritKind,
    /// Armijo constant η in φ(α) ≤ φ(0) + η α Dφ. Default 1e-4 (Nocedal &
    /// Wright, ch. 3).
    pub armijo: f64,
    /// Backtracking factor on α. Default 0.5.
    pub backtrack: f64,
    /// Smallest step length before the line search gives up. Default 1e-10.
    pub min_step: f64,
    /// When the trial z + α p is rejected, also try the QP policy closed
    /// around the nonlinear dynamics at the same α (mod.rs,
    /// `set_trial_feedback`): far from a solution it keeps the iterate on the
    /// dynamics instead of fighting the defects' curvature. Default true.
    pub feedback_trial: bool,
    /// θ_max, the largest ℓ1 violation (defects, constraint residuals) a
    /// trial may have, in units of max(1, θ₀), θ₀ that of the initial guess.
    /// Default 100. Wächter & Biegler's filter uses 10⁴; with this merit
    /// that lets the first step (λ = 0, so Gauss–Newton) from a guess that
    /// misses the goal jump to defects of ~300 rad/s, after which the
    /// multipliers blow up and the QP stays non-convex up to δ = 1e10; over
    /// the multi-start guesses of every preset (`examples/multistart_sweep.rs`)
    /// caps from 30 to 300 converge the most solves.
    pub violation_cap: f64,
    /// Nonmonotone line search (Grippo, Lampariello & Lucidi 1986; in SQP,
    /// Panier & Tits 1991): the Armijo test compares φ(α) with the largest
    /// merit value of the current and the last `nonmonotone_memory` iterates
    /// (each φ as evaluated when it was the current one) instead of φ(0),
    /// so a full step whose second-order defects raise φ a little is taken
    /// rather than cut back, and the next QP removes those defects. 0 gives
    /// the monotone search. Default 8: over the multi-start guesses of every
    /// preset with both Euler schemes (`examples/multistart_sweep.rs`) it
    /// takes about a fifth fewer iterations than the monotone search and
    /// converges at least as many solves. At most 1000.
    pub nonmonotone_memory: usize,
    /// How far above φ(0) the nonmonotone reference may be, in units of J
    /// at the current iterate. Default 0.1. Unbounded, a step of swingup2's
    /// from its PD guess, where φ is nearly flat because the multipliers
    /// move with the step, can take J up by an order of magnitude and the
    /// solve to a worse local optimum; iterations fall with the bound up to
    /// about 0.1 and stay level beyond it.
    pub nonmonotone_slack: f64,
    /// Working-set changes of the primal-dual active-set QP loop per SQP
    /// iteration. Default 50: it usually settles in 1–3 once warm-started.
    /// In 1..=1000 ([`MAX_INNER_ITERATIONS`]).
    pub max_qp_iterations: usize,
}

impl Default for SqpSettings {
    fn default() -> Self {
        SqpSettings {
            max_iterations: 1000,
            tolerance: 1e-6,
            terminal_tolerance: 1e-8,
            exact_hessian: true,
            exact_hessian_kkt: None,
            qp_penalty: 1e8,
            exact_qp_constraints: false,
            reg_min: 1e-2,
            reg_growth: 10.0,
            reg_max: 1e10,
            merit: MeritKind::AugmentedLagrangian,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-10,
            feedback_trial: true,
            max_qp_iterations: 50,
            violation_cap: 100.0,
            nonmonotone_memory: 8,
            nonmonotone_slack: 0.1,
        }
    }
}

impl SqpSettings {
    /// Every field in the range the iteration needs (see `Check`).
    pub fn validate(&self) -> Result<(), SettingsError> {
        let c = Check { prefix: "sqp" };
        c.at_most("max_iterations", self.max_iterations, MAX_ITERATIONS)?;
        c.tolerance("tolerance", self.tolerance)?;
        c.tolerance("terminal_tolerance", self.terminal_tolerance)?;
        if let Some(v) = self.exact_hessian_kkt {
            c.threshold("exact_hessian_kkt", v)?;
        }
        if self.exact_qp_constraints {
            c.non_negative("qp_penalty", self.qp_penalty)?;
        } else {
            // Without the exact columns the penalty is what meets them.
            c.positive("qp_penalty", self.qp_penalty)?;
        }
        c.positive("reg_min", self.reg_min)?;
        c.growth("reg_growth", self.reg_growth)?;
        c.positive("reg_max", self.reg_max)?;
        c.at_least("reg_max", self.reg_max, "reg_min", self.reg_min)?;
        c.fraction("armijo", self.armijo)?;
        c.fraction("backtrack", self.backtrack)?;
        c.step("min_step", self.min_step)?;
        c.positive("violation_cap", self.violation_cap)?;
        c.at_most(
            "nonmonotone_memory",
            self.nonmonotone_memory,
            MAX_INNER_ITERATIONS,
        )?;
        c.non_negative("nonmonotone_slack", self.nonmonotone_slack)?;
        c.count_in(
            "max_qp_iterations",
            self.max_qp_iterations,
            1,
            MAX_INNER_ITERATIONS,
        )
    }
}
