//! Settings of the spacetime SQP, with their defaults and why.

use super::merit::MeritKind;
use crate::error::SettingsError;
use crate::solver::settings_check::Check;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(default)]
pub struct SqpSettings {
    /// SQP iterations (one QP each). Default 1000: the presets take 14–83
    /// from their PD guesses, but chain5 from the 24 multi-start guesses up
    /// to 278 (explicit Euler) and 530 (semi-implicit), and with the
    /// monotone search up to 409 and 741 (BENCHMARKS.md, eighth session;
    /// 6 of the 24 once stopped at an old limit of 200).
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
    /// DDP's tensor threshold). Default +∞ (always exact).
    pub exact_hessian_kkt: f64,
    /// ρ of the augmented term ½ ρ ‖C δx + h‖² inside the QP (riccati.rs).
    /// With `exact_qp_constraints` it does not change the QP's solution,
    /// only stabilises the sweep: by Finsler's lemma, for ρ large enough the
    /// stage-wise convexity test becomes the test of the reduced Hessian on
    /// the constraints' tangent space (with via-points, 1e4 left δ = 1 at
    /// the solution and a linear rate; 1e6 converges quadratically).
    /// Without it, the step misses the linearised constraints by Δν/ρ, and
    /// ρ sets the local rate: on chain5 1e6 gave a linear tail (violation
    /// ×0.66 per iteration, 95 iterations), 1e7 88, 1e8 86 with a quadratic
    /// tail, 1e9 84; over the 96 multi-start solves (BENCHMARKS.md, ninth
    /// session) 1e6 converged 82 in 7386 iterations, 1e8 92 in 5529, 1e9 93
    /// in 6182 (exact: 92 in 6057). Default 1e8; rounding, ~ρ ε relative in
    /// P_t, stays ~1e-8, below the 1e-6 tolerance.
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
    /// that let the first step (λ = 0, so Gauss–Newton) from a guess that
    /// misses the goal jump to defects of ~300 rad/s, after which the
    /// multipliers blew up and the QP stayed non-convex up to δ = 1e10. Of
    /// the 96 solves from the 12 multi-start guesses of seed, swingup2,
    /// seed_limited and chain5 with both Euler schemes (BENCHMARKS.md; at
    /// the old limit of 200 iterations), 10⁴ converged 62, 10³ 77, 300 80,
    /// 100 84, 30 83 and 10 76 (10 also stalls seed_limited from its own PD
    /// guess).
    pub violation_cap: f64,
    /// Nonmonotone line search (Grippo, Lampariello & Lucidi 1986; in SQP,
    /// Panier & Tits 1991): the Armijo test compares φ(α) with the largest
    /// merit value of the current and the last `nonmonotone_memory` iterates
    /// (each φ as evaluated when it was the current one) instead of φ(0),
    /// so a full step whose second-order defects raise φ a little is taken
    /// rather than cut back, and the next QP removes those defects. 0 gives
    /// the monotone search. Default 8. From the 24 multi-start guesses of
    /// seed, swingup2, seed_limited and chain5 with both Euler schemes
    /// (`examples/multistart_sweep.rs`; BENCHMARKS.md, eighth session) the
    /// iterations fell from 13,905 to 11,108 in all, chain5's from 4028 to
    /// 2973 (explicit Euler; median 143 to 102) and from 4568 to 3458
    /// (semi-implicit), and one more seed_limited start converged.
    pub nonmonotone_memory: usize,
    /// How far above φ(0) the nonmonotone reference may be, in units of J
    /// at the current iterate. Default 0.1. Unbounded (memory 4), a step of
    /// swingup2's from its PD guess, where φ was nearly flat because the
    /// multipliers move with the step, took J from 2.6e4 to 2.2e5 and the
    /// solve to a local optimum of J = 1.3e4 instead of 3404.7. On 12 starts
    /// of chain5, swingup2 and seed_limited (both schemes; 7099 iterations
    /// monotone) memory 8 took 6178, 5844, 5607, 5658 and 5547 iterations
    /// with the bound 0.01, 0.05, 0.1, 0.2 and 0.5, memory 16 6022 with 0.01
    /// and 5616 with 0.05: a plateau from 0.1, which keeps swingup2's optimum.
    pub nonmonotone_slack: f64,
    /// Working-set changes of the primal-dual active-set QP loop per SQP
    /// iteration. Default 50: it usually settles in 1–3 once warm-started.
    pub max_qp_iterations: usize,
}

impl Default for SqpSettings {
    fn default() -> Self {
        SqpSettings {
            max_iterations: 1000,
            tolerance: 1e-6,
            terminal_tolerance: 1e-8,
            exact_hessian: true,
            exact_hessian_kkt: f64::INFINITY,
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
        c.positive("tolerance", self.tolerance)?;
        c.positive("terminal_tolerance", self.terminal_tolerance)?;
        c.threshold("exact_hessian_kkt", self.exact_hessian_kkt)?;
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
        c.at_most("nonmonotone_memory", self.nonmonotone_memory, 1000)?;
        c.non_negative("nonmonotone_slack", self.nonmonotone_slack)?;
        c.count("max_qp_iterations", self.max_qp_iterations)
    }
}
