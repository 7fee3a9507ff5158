//! The indirect method, done on the discrete problem so that its gradient
//! is exact: forward state sweep, backward costate sweep, and a line-searched
//! projected L-BFGS step on the controls, inside an augmented-Lagrangian loop
//! for the terminal and via-point constraints.
//!
//! # What is computed
//!
//! With the penalties P_j = ν_jᵀc_j + ½ρ‖c_j‖² of [`crate::solver::augmented`]
//! (Hestenes 1969, Powell 1969) the inner objective is
//! J_A(u) = Σ_t ℓ(x_t, u_t) + Φ(x_N) + Σ_j P_j(x_{t_j}). One gradient costs one
//! forward sweep with AD Jacobians and one backward sweep ([`sweep`]):
//!
//! ```text
//!     λ_N = Φ_x + ∂P/∂x_N,   λ_t = ℓ_x + F_xᵀ λ_{t+1} + ∂P/∂x_t,
//!     ∂J_A/∂u_t = H_u = 2R u_t + F_uᵀ λ_{t+1}
//! ```
//!
//! (tested against central differences of J_A). The variables are by
//! default feed-forward torques v under the linearised PD feedback,
//! u_t = v_t + K_t(x_t − x̄_t) ([`feedback`]): an exact change of variables
//! whose only purpose is conditioning (from the PD guess the open-loop
//! ∂x_N/∂u_0 is ~10⁷ on swingup2). The gradient in v is the same H_u with the
//! closed-loop costate.
//!
//! # One iteration
//!
//! * `compute_direction`: the L-BFGS two-loop recursion ([`lbfgs`]; Nocedal
//!   1980, Liu & Nocedal 1989; memory m = `memory`, H₀ = γI with
//!   γ = sᵀy/yᵀy of the newest pair, H₀ = (2R)⁻¹ before any pair) applied to
//!   the *projected* gradient: components at a torque limit whose descent
//!   direction points out of the box are zeroed before and after the
//!   recursion (the active-set projected L-BFGS of e.g. Kim, Sra & Dhillon
//!   2010). The result is a descent direction for the free variables.
//! * `try_step`: a line search on the projected path v(α) = P(v + αd):
//!   Armijo on φ(α) − φ(0) ≤ c₁ gᵀ(v(α) − v), backtracking by safeguarded
//!   quadratic interpolation; once Armijo holds the gradient is evaluated and
//!   the step is doubled while the weak-Wolfe curvature test
//!   g(α)ᵀs ≥ c₂ gᵀs fails (so accepted unreduced steps have sᵀy > 0); pairs
//!   with sᵀy ≤ 1e-10‖s‖‖y‖ are skipped. Near the solution, where decreases
//!   fall under the rounding of J_A, Hager & Zhang's (2005) approximate Wolfe
//!   test decides instead. Trial points cost a plain rollout; only accepted
//!   ones a sweep with derivatives.
//! * Multiplier update, at the end of `try_step` (and of `start`): when the
//!   first-order measure is below the inner tolerance ω but the violation
//!   is above `constraint_tolerance`, ν ← ν + ρc, ρ ← growth·ρ if the
//!   violation did not fall below `shrink` times its previous value, ω ← max(
//!   kkt_tolerance, factor·ω), and the gradient is recomputed (a backward
//!   sweep only). L-BFGS memory is cleared when ρ changes.
//!
//! ρ₀ = `rho0_relative` · J(guess): a terminal error of 1 costs as much as
//! the guess's effort (a fixed ρ₀ = 10 let the first steps discard the PD
//! guess for u ≈ 0 and end in a poor local optimum).
//!
//! # Stopping
//!
//! `measures().kkt` is max |P(H_u)| / max(1, max |2Ru|) with H_u from the
//! open-loop costate sweep carrying the multipliers ν + ρc (the exact
//! ∇_uℒ of the constrained problem for those multipliers), projected at the
//! bounds; converged when it is ≤ `kkt_tolerance` and the violation (max |c|
//! plus bound excess) ≤ `constraint_tolerance` (1e-6 for this method).
//!
//! # Why the report's version diverged
//!
//! The report's Approach 1 ([`report_update`]) replaced u wholesale by
//! u = −f_uᵀλ. Against the above:
//! * its terminal costate λ_{t_f} = −(f_uᵀ)⁺u_{t_f} is made up: λ_N is the
//!   terminal constraint's multiplier, unknown until the solve is done (here
//!   ν + ρc, driven by the outer loop); the pseudo-inverse merely makes the
//!   last control a fixed point and carries no information about the goal,
//!   so nothing in the iteration pulls x_N to x_g;
//! * H_u = 2Ru + F_uᵀλ = 0 gives u = −½R⁻¹F_uᵀλ: the factor ½ is missing, and
//!   even the right formula is a fixed-point map, not a descent step: with no
//!   step size (no line search) it amplifies the costate's growth along the
//!   horizon. On seed, one iteration from the PD guess gives max|u| ≈ 1.7e3
//!   and a rollout that overflows (the test `report_update_rule_diverges_on_seed`);
//! * the costate sign differs between its §III.c (+λᵀf_x) and Appendix B
//!   (−λᵀf_x; the correct one); both diverge;
//! * its hand derivatives f_x, f_u are partly wrong (checked elsewhere); here
//!   every derivative is forward-mode AD ([`crate::diff::step`]).
//!
//! # Limits
//!
//! Single shooting with a first-order method is slow on the unstable
//! swing-ups: see the tests for the measured iteration counts.

mod feedback;
mod lbfgs;
pub mod report_update;
mod settings;
mod sweep;
#[cfg(test)]
mod tests;

pub use settings::AdjointSettings;

use super::augmented::AugmentedLagrangian;
use super::kkt::ACTIVE_TOL;
use super::{Failure, Measures, Method, Trajectory};
use crate::problem::Ocp;
use feedback::Gains;
use lbfgs::Lbfgs;
use sweep::{penalty, rollout, Jacobians};

pub struct Adjoint {
    settings: AdjointSettings,
    /// The linearised PD feedback, when the variables are feed-forward
    /// torques (see [`feedback`]).
    gains: Option<Gains>,
    /// The current iterate: states and applied torques, and the variables
    /// (v, or u itself without feedback).
    traj: Trajectory,
    v: Vec<f64>,
    /// ∂J_A/∂v at the current iterate.
    grad: Vec<f64>,
    /// ∂J_A/∂u (open-loop costate); only kept apart from `grad` with feedback.
    grad_u: Vec<f64>,
    /// `grad` with components at active bounds zeroed.
    free_grad: Vec<f64>,
    dir: Vec<f64>,
    /// Plain-rollout trial point of the line search.
    trial: Trajectory,
    trial_v: Vec<f64>,
    /// The best trial that passed the line search tests, with its gradient.
    cand: Trajectory,
    cand_v: Vec<f64>,
    cand_grad: Vec<f64>,
    jac: Jacobians,
    lbfgs: Lbfgs,
    al: AugmentedLagrangian,
    /// J_A and J at the current iterate.
    fa: f64,
    cost: f64,
    violation: f64,
    kkt: f64,
    /// Tolerance of the current inner (fixed ν, ρ) minimisation.
    inner_tol: f64,
    /// Number of multiplier updates so far.
    outer: usize,
    since_recenter: usize,
}

/// The scaled first-order measure max_i |P(g)_i| / max(1, max |2Ru|), where
/// P zeroes the components at a torque limit that point out of the box (the
/// descent direction −g would leave it; these are the bound multipliers).
/// Writes P(g) into `out` if given.
fn projected_measure(ocp: &Ocp, g: &[f64], us: &[f64], mut out: Option<&mut [f64]>) -> f64 {
    let nu = ocp.nu();
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 1.0;
    for (k, (&gk, &u)) in g.iter().zip(us).enumerate() {
        let i = k % nu;
        let mut v = gk;
        if let Some(lim) = &ocp.umax {
            let tol = ACTIVE_TOL * lim[i].max(1.0);
            if (u >= lim[i] - tol && gk < 0.0) || (u <= -lim[i] + tol && gk > 0.0) {
                v = 0.0;
            }
        }
        if let Some(o) = out.as_deref_mut() {
            o[k] = v;
        }
        worst = worst.max(v.abs());
        scale = scale.max((2.0 * ocp.r[i] * u).abs());
    }
    worst / scale
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// gᵀ(a − b).
fn dot_diff(g: &[f64], a: &[f64], b: &[f64]) -> f64 {
    g.iter()
        .zip(a.iter().zip(b))
        .map(|(g, (a, b))| g * (a - b))
        .sum()
}

impl Adjoint {
    pub fn new(ocp: &Ocp, settings: AdjointSettings) -> Self {
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
        let len = nu * n;
        let feedback = settings.feedback && ocp.umax.is_none();
        Adjoint {
            settings,
            gains: feedback.then(|| Gains::new(ocp)),
            traj: Trajectory::zeros(nx, nu, n),
            v: vec![0.0; len],
            grad: vec![0.0; len],
            grad_u: vec![0.0; if feedback { len } else { 0 }],
            free_grad: vec![0.0; len],
            dir: vec![0.0; len],
            trial: Trajectory::zeros(nx, nu, n),
            trial_v: vec![0.0; len],
            cand: Trajectory::zeros(nx, nu, n),
            cand_v: vec![0.0; len],
            cand_grad: vec![0.0; len],
            jac: Jacobians::new(ocp),
            lbfgs: Lbfgs::new(len, settings.memory),
            al: AugmentedLagrangian::new(ocp, settings.al),
            fa: f64::INFINITY,
            cost: f64::INFINITY,
            violation: f64::INFINITY,
            kkt: f64::INFINITY,
            inner_tol: settings.inner_tolerance0,
            outer: 0,
            since_recenter: 0,
        }
    }

    /// The augmented-Lagrangian multipliers ν (in the order of
    /// `ocp.constraints`) and the penalty ρ.
    pub fn multipliers(&self) -> (&[f64], f64) {
        (&self.al.nu, self.al.rho)
    }

    /// Number of multiplier updates (outer iterations) so far.
    pub fn outer_iterations(&self) -> usize {
        self.outer
    }

    /// Whether the variables are feed-forward torques under PD feedback.
    pub fn uses_feedback(&self) -> bool {
        self.gains.is_some()
    }

    fn objective(&self, ocp: &Ocp, xs: &[f64], us: &[f64]) -> (f64, f64) {
        let j = ocp.cost(xs, us);
        (j + penalty(ocp, &self.al, xs), j)
    }

    /// With the current iterate's Jacobians in `jac` and `grad` up to date:
    /// the open-loop gradient (with feedback), the measures, and a finiteness
    /// check.
    fn measure(&mut self, ocp: &Ocp) -> Result<(), Failure> {
        if self.gains.is_some() {
            self.jac.backward(
                ocp,
                &mut self.al,
                None,
                &self.traj.xs,
                &self.traj.us,
                &mut self.grad_u,
            );
        }
        self.cost = ocp.cost(&self.traj.xs, &self.traj.us);
        self.violation = ocp
            .constraint_violation(&self.traj.xs)
            .max(ocp.bound_violation(&self.traj.us));
        let measured = projected_measure(ocp, &self.grad, &self.traj.us, Some(&mut self.free_grad));
        self.kkt = if self.gains.is_some() {
            projected_measure(ocp, &self.grad_u, &self.traj.us, None)
        } else {
            measured
        };
        if !(self.fa.is_finite() && self.kkt.is_finite() && self.violation.is_finite()) {
            return Err(Failure::Diverged(format!(
                "non-finite objective or gradient (J_A = {}, kkt = {})",
                self.fa, self.kkt
            )));
        }
        Ok(())
    }

    /// Re-evaluates J_A and both gradients at the current iterate (backward
    /// sweeps only: the states and Jacobians are those in `jac`).
    fn refresh(&mut self, ocp: &Ocp) -> Result<(), Failure> {
        self.fa = self.objective(ocp, &self.traj.xs, &self.traj.us).0;
        self.jac.backward(
            ocp,
            &mut self.al,
            self.gains.as_ref(),
            &self.traj.xs,
            &self.traj.us,
            &mut self.grad,
        );
        self.measure(ocp)
    }

    /// The outer augmented-Lagrangian step: once the inner problem is solved
    /// to `inner_tol` but the constraints are not yet met, ν ← ν + ρc (and ρ
    /// grows if the violation did not shrink by `shrink`), the inner tolerance
    /// tightens, and the gradient is recomputed for the new J_A (a backward
    /// sweep only: the states and Jacobians do not change).
    fn maybe_update_multipliers(&mut self, ocp: &Ocp) -> Result<(), Failure> {
        if ocp.constraints.is_empty()
            || self.kkt > self.inner_tol
            || self.violation <= self.settings.constraint_tolerance
        {
            return Ok(());
        }
        let rho = self.al.rho;
        self.al.update(ocp, &self.traj.xs);
        self.outer += 1;
        self.inner_tol = (self.inner_tol * self.settings.inner_tolerance_factor)
            .max(self.settings.kkt_tolerance);
        if self.al.rho != rho {
            // The rank-2n penalty curvature changed by the growth factor: the
            // stored pairs describe a different Hessian.
            self.lbfgs.clear();
        }
        if self.settings.recenter_interval > 0 {
            self.recenter(ocp);
        }
        self.refresh(ocp)
    }

    /// Re-linearises the feedback about the current trajectory: x̄ ← x,
    /// v ← u, K_t at the new x̄. The iterate (x, u) and J_A are unchanged,
    /// only the variables are; the caller refreshes the gradient.
    fn recenter(&mut self, ocp: &Ocp) {
        if let Some(g) = &mut self.gains {
            g.linearise_pd(ocp, self.settings.feedback_gains, &self.traj.xs);
            self.v.copy_from_slice(&self.traj.us);
            self.lbfgs.clear();
            self.since_recenter = 0;
        }
    }

    /// H₀ = (2R)⁻¹ on the free gradient: the exact inverse Hessian of the
    /// effort term alone, used before any curvature pair exists.
    fn scaled_gradient_direction(&mut self, ocp: &Ocp) {
        let nu = ocp.nu();
        for k in 0..self.dir.len() {
            self.dir[k] = -self.free_grad[k] / (2.0 * ocp.r[k % nu]);
        }
    }
}

impl Method for Adjoint {
    fn name(&self) -> &'static str {
        "adjoint"
    }

    fn start(&mut self, ocp: &Ocp, guess: &Trajectory) -> Result<(), Failure> {
        if guess.us.len() != self.v.len() {
            return Err(Failure::Diverged(format!(
                "guess has {} controls, expected {}",
                guess.us.len(),
                self.v.len()
            )));
        }
        self.v.copy_from_slice(&guess.us);
        ocp.project_controls(&mut self.v);
        if let Some(gains) = &mut self.gains {
            // x̄ = the guess's own open-loop rollout, so that v = u_guess
            // reproduces it exactly.
            ocp.model.rollout(&ocp.x0, &self.v, &mut self.traj.xs);
            gains.linearise_pd(ocp, self.settings.feedback_gains, &self.traj.xs);
        }
        self.jac.forward(
            ocp,
            self.gains.as_ref(),
            &self.v,
            &mut self.traj.xs,
            &mut self.traj.us,
        );
        self.lbfgs.clear();
        self.al = AugmentedLagrangian::new(ocp, self.settings.al);
        if self.settings.rho0_relative > 0.0 {
            let j = ocp.cost(&self.traj.xs, &self.traj.us);
            if j.is_finite() {
                self.al.rho =
                    (self.settings.rho0_relative * j.max(1.0)).min(self.settings.al.rho_max);
            }
        }
        self.inner_tol = self.settings.inner_tolerance0;
        self.outer = 0;
        self.refresh(ocp)?;
        self.maybe_update_multipliers(ocp)
    }

    fn compute_direction(&mut self, ocp: &Ocp) -> Result<(), Failure> {
        if self.lbfgs.pairs() == 0 {
            self.scaled_gradient_direction(ocp);
        } else {
            self.lbfgs.direction(&self.free_grad, &mut self.dir);
        }
        for k in 0..self.dir.len() {
            if self.free_grad[k] == 0.0 && self.grad[k] != 0.0 {
                self.dir[k] = 0.0;
            }
        }
        let descent = dot(&self.dir, &self.free_grad) < 0.0;
        if !descent {
            // Rounding in the two-loop recursion can lose descent.
            self.lbfgs.clear();
            self.scaled_gradient_direction(ocp);
        }
        Ok(())
    }

    fn try_step(&mut self, ocp: &Ocp) -> Result<f64, Failure> {
        let s = self.settings;
        let f0 = self.fa;
        let mut alpha = 1.0;
        let mut cand_alpha = 0.0;
        let mut cand_fa = f64::INFINITY;
        let mut reduced = false;
        let mut extensions = 0;
        let mut backtracks = 0;
        let mut stale = false;
        loop {
            for k in 0..self.dir.len() {
                self.trial_v[k] = self.v[k] + alpha * self.dir[k];
            }
            ocp.project_controls(&mut self.trial_v);
            // Change predicted along the (projected) path, gᵀ(v(α) − v).
            let dec = dot_diff(&self.grad, &self.trial_v, &self.v);
            rollout(
                ocp,
                self.gains.as_ref(),
                &self.trial_v,
                &mut self.trial.xs,
                &mut self.trial.us,
            );
            let (f, _) = self.objective(ocp, &self.trial.xs, &self.trial.us);
            let armijo = f.is_finite() && dec < 0.0 && f <= f0 + s.armijo * dec;
            // Near a solution the decrease falls below the rounding of J_A:
            // then (Hager & Zhang 2005) a point whose J_A is within ε|f0| of
            // f0 is judged by its slope, the approximate Wolfe condition
            // c₂φ'(0) ≤ φ'(α) ≤ (2c₁ − 1)φ'(0).
            let near = !armijo
                && cand_alpha == 0.0
                && f.is_finite()
                && dec < 0.0
                && f <= f0 + s.rounding_slack * f0.abs();
            if armijo || near {
                self.cand_v.copy_from_slice(&self.trial_v);
                self.jac.forward(
                    ocp,
                    self.gains.as_ref(),
                    &self.cand_v,
                    &mut self.cand.xs,
                    &mut self.cand.us,
                );
                stale = true;
                let (fa, _) = self.objective(ocp, &self.cand.xs, &self.cand.us);
                self.jac.backward(
                    ocp,
                    &mut self.al,
                    self.gains.as_ref(),
                    &self.cand.xs,
                    &self.cand.us,
                    &mut self.cand_grad,
                );
                let dec_new = dot_diff(&self.cand_grad, &self.cand_v, &self.v);
                if near {
                    if dec_new >= s.curvature * dec && dec_new <= (2.0 * s.armijo - 1.0) * dec {
                        cand_fa = fa;
                        cand_alpha = alpha;
                        break;
                    }
                } else {
                    cand_fa = fa;
                    cand_alpha = alpha;
                    // Weak Wolfe: extend while the slope is still steep (the
                    // pair then has sᵀy > 0 by construction).
                    if reduced || dec_new >= s.curvature * dec || extensions >= s.max_extensions {
                        break;
                    }
                    extensions += 1;
                    alpha *= 2.0;
                    continue;
                }
            } else if cand_alpha > 0.0 {
                // An extension overshot: keep the last point that passed;
                // plain rollouts leave its Jacobians in `jac`.
                break;
            }
            if backtracks >= s.max_backtracks {
                if stale {
                    // A rejected near-point overwrote the Jacobians.
                    self.jac.forward(
                        ocp,
                        self.gains.as_ref(),
                        &self.v,
                        &mut self.cand.xs,
                        &mut self.cand.us,
                    );
                }
                if self.lbfgs.pairs() > 0 {
                    // The quasi-Newton model misled; retry from the scaled
                    // gradient at the next iteration.
                    self.lbfgs.clear();
                    return Ok(0.0);
                }
                return Err(Failure::Stalled(format!(
                    "line search failed after {backtracks} reductions along the gradient \
                     (J_A = {f0}, kkt = {:e})",
                    self.kkt
                )));
            }
            backtracks += 1;
            reduced = true;
            // Safeguarded minimiser of the quadratic through φ(0), φ'(0), φ(α).
            let next = if f.is_finite() && dec < 0.0 {
                let slope = dec / alpha;
                let denom = 2.0 * (f - f0 - slope * alpha);
                if denom > 0.0 {
                    -slope * alpha * alpha / denom
                } else {
                    0.5 * alpha
                }
            } else {
                0.1 * alpha
            };
            alpha = next.clamp(0.1 * alpha, 0.5 * alpha);
        }
        self.lbfgs
            .push(&self.cand_v, &self.v, &self.cand_grad, &self.grad);
        std::mem::swap(&mut self.traj, &mut self.cand);
        std::mem::swap(&mut self.v, &mut self.cand_v);
        std::mem::swap(&mut self.grad, &mut self.cand_grad);
        self.fa = cand_fa;
        self.measure(ocp)?;
        self.since_recenter += 1;
        if self.gains.is_some()
            && self.settings.recenter_interval > 0
            && self.since_recenter >= self.settings.recenter_interval
        {
            self.recenter(ocp);
            self.refresh(ocp)?;
        }
        self.maybe_update_multipliers(ocp)?;
        Ok(cand_alpha)
    }

    fn converged(&self, _: &Ocp) -> bool {
        self.kkt <= self.settings.kkt_tolerance
            && self.violation <= self.settings.constraint_tolerance
    }

    fn measures(&self) -> Measures {
        Measures {
            cost: self.cost,
            violation: self.violation,
            kkt: self.kkt,
            regularization: 0.0,
        }
    }

    fn trajectory(&self) -> &Trajectory {
        &self.traj
    }

    fn max_iterations(&self) -> usize {
        self.settings.max_iterations
    }
}
