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
//! (tested against central differences of J_A, also under the feedback and
//! the torque limits).
//!
//! # The variables: LQR-stabilised shooting
//!
//! Plain single shooting in u is hopeless on the swing-ups: from the PD
//! guess ∂x_N/∂u_0 is 7e5 on swingup2 (measured by the test
//! `lqr_feedback_shrinks_the_terminal_sensitivity_on_swingup2`) and beyond
//! 1e15 on chain5, so the terminal penalty's Hessian in u has a condition
//! number near or past 1/ε. The variables are therefore feed-forward torques
//! v under time-varying feedback about a centre trajectory x̄ ([`feedback`]):
//!
//! ```text
//!     u_t = v_t + K_t (x_t − x̄_t)
//! ```
//!
//! an exact change of variables (for every v one trajectory and one u, and
//! back), whose gradient is the same H_u with the closed-loop costate
//! λ_t = ℓ_x + F_xᵀλ_{t+1} + K_tᵀ g_t + ∂P/∂x_t. K_t are the LQR gains of
//! the Gauss–Newton model of J_A linearised about the current trajectory
//! (Riccati pass, [`feedback::Gains::riccati`]): under them the model's
//! Hessian in v is block diagonal, diag(H_t) with H_t = 2R + B_tᵀP_{t+1}B_t,
//! which is used as the L-BFGS initial matrix H₀ (so the first step after
//! a re-centring is the Gauss–Newton / iLQR step, Li & Todorov 2004, and
//! the pairs add the dynamics' second-order terms). With the gains,
//! ∂x_N/∂v_0 on swingup2 is 1e-6 instead of 7e5. Every `recenter_interval`
//! (10) accepted steps and at every multiplier update the centre moves to
//! the current iterate (x̄ ← x, v ← u, new gains, memory cleared); J_A and
//! the trajectory do not change there, only the coordinates. This is
//! closed-loop ("stabilised") single shooting, the forward pass of DDP
//! (Mayne 1966; Jacobson & Mayne 1970) used as a preconditioner of a
//! gradient method.
//!
//! Torque limits: at a re-centring, a torque at its limit is not fed back
//! (its row of K is zero, and the Riccati pass treats it as fixed), so it is
//! u = v and the box is a box in that v; a fed-back torque that the rollout
//! would push out of the box is clamped, with zero derivative (the sweep
//! drops its g_t,i). Such clamped torques hide their bound multipliers, so
//! the iterate only counts as converged when there are none; when the
//! measure falls below the inner tolerance with some present, the centre
//! moves, which makes them active. (`feedback = open` is the
//! projected open-loop L-BFGS, `pd` the linearised PD law of the guess.)
//!
//! # One iteration
//!
//! * `compute_direction`: the L-BFGS two-loop recursion ([`lbfgs`]; Nocedal
//!   1980, Liu & Nocedal 1989; memory m = `memory`, H₀ = diag(H_t)⁻¹ with the
//!   LQR variables, else γI with γ = sᵀy/yᵀy of the newest pair and (2R)⁻¹
//!   before any pair) applied to the *projected* gradient: components at a
//!   torque limit whose descent direction points out of the box are zeroed
//!   before and after the recursion (the active-set projected L-BFGS of e.g.
//!   Kim, Sra & Dhillon 2010). The result is a descent direction for the
//!   free variables.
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
//! ρ₀ = 1000 fixed by default. The penalty at the start decides which local
//! optimum a swing-up ends in (iterations and J from the PD guess, every
//! solve converged; `spacetime solve --solver adjoint --settings
//! '{"adjoint":{"al":{"rho0":R}}}'`, and `{"adjoint":{"rho0_relative":1}}`):
//!
//! ```text
//!     ρ₀            seed           swingup2        seed_limited    chain5
//!     100           156 / 17075.5  963 / 1909.0    225 / 11565.3    307 / 1893.1
//!     1000          150 / 17075.5  426 / 3388.4    214 / 11565.3    697 / 2087.5
//!     1e4           132 / 17075.5  380 / 3388.4    190 / 8642.4     391 / 3639.1
//!     1e5            96 / 17075.5  246 / 3404.7    164 / 8642.4     808 / 1026.0
//!     1·J(guess)     87 / 17075.5  255 / 3404.7    143 / 8642.4    1024 / 850.7
//! ```
//!
//! No ρ₀ reaches the lowest J found on every preset; which one does moves
//! with rounding on chain5 (docs/solvers.md), so the table is a snapshot of
//! local optima, not a ranking.
//!
//! # Stopping
//!
//! `measures().kkt` is max |P(g)| / max(1, max |2Ru|), g = ∂J_A/∂v the
//! gradient in the current variables (closed-loop costate, multipliers
//! ν + ρc inside J_A), P zeroing the components at a torque limit that
//! point out of the box; converged when it is ≤ `kkt_tolerance` (1e-7), no
//! fed-back torque is clamped, and the violation (max |c| plus bound
//! excess) ≤ `constraint_tolerance` (1e-8). Since v ↦ u is
//! a bijection with u = v + Kδx, g = 0 is exactly stationarity in u
//! (∂ℒ/∂u = 0 with the same multipliers), and near it the two differ by the
//! factor ∂u/∂v. Why not the open-loop ∇_uℒ: it is g_u = (∂v/∂u)ᵀ g, and
//! ∂v/∂u carries the open-loop sensitivity: at the converged chain5
//! iterate (this measure 8.0e-8, terminal error 4.0e-9) the open-loop
//! measure ([`Adjoint::open_loop_measure`]) is 2.6e13, which double
//! precision cannot resolve. The independent check `kkt::kkt`, which solves
//! for the multipliers as one banded least-squares problem rather than
//! sweeping through that sensitivity, passes the same iterate at 1.7e-8
//! (tests/solvers_agree.rs); the tests assert it ≤ 1e-6 on every preset.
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
//! From the PD guess chain5 starts with a terminal error of 28 and J = 5.8e6;
//! most iterations take steps ~1e-2 (the linearisation is far
//! from valid over a full Gauss–Newton step), and which local optimum the
//! solve ends in depends on the settings (J between 2.9e4 and 2.0e6 in the
//! scans recorded above and on [`AdjointSettings`], which were made with
//! ρ₀ = J(guess) unless stated).
//! The open-loop replay of the converged chain5 torques drifts by O(100) or
//! diverges outright (1e2 to 8e17 in our runs):
//! the solver's trajectory is its own closed-loop rollout (dynamics defect
//! 7e-14), the replay amplifies rounding by the open-loop sensitivity.

mod feedback;
mod lbfgs;
pub mod report_update;
mod settings;
mod sweep;
#[cfg(test)]
mod tests;

pub use settings::{AdjointSettings, Feedback};

use super::augmented::AugmentedLagrangian;
use super::kkt::ACTIVE_TOL;
use super::method::{Measures, Method, Status, Trajectory};
use crate::numeric::maxima::max_nan;
use crate::problem::Ocp;
use feedback::Gains;
use lbfgs::Lbfgs;
use sweep::{rollout, Jacobians};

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
    /// ∂J_A/∂u (open-loop costate), computed on demand only.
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
    /// Levenberg–Marquardt weight μ of the Riccati pass (H_t + 2μR).
    mu: f64,
    /// Fed-back torques clamped at a limit at the current iterate (their
    /// gradient in v is zero, so the measure cannot see them; see `converged`).
    saturated: usize,
    /// First trial step of the next line search.
    alpha0: f64,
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
        worst = max_nan(worst, v.abs());
        scale = max_nan(scale, (2.0 * ocp.r[i] * u).abs());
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
        let feedback = match settings.feedback {
            Feedback::Open => false,
            Feedback::Pd => ocp.umax.is_none(),
            Feedback::Lqr => true,
        };
        Adjoint {
            settings,
            gains: feedback.then(|| Gains::new(ocp)),
            traj: Trajectory::zeros(nx, nu, n),
            v: vec![0.0; len],
            grad: vec![0.0; len],
            grad_u: vec![0.0; len],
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
            mu: settings.lqr_regularization,
            alpha0: 1.0,
            saturated: 0,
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
        (j + self.al.penalty(ocp, xs), j)
    }

    /// The open-loop first-order measure max |P(∂J_A/∂u)| / max(1, max |2Ru|)
    /// at the current iterate (one extra backward sweep; diagnostics only,
    /// see the module docs for why it is not the stopping measure).
    pub fn open_loop_measure(&mut self, ocp: &Ocp) -> f64 {
        self.jac.backward(
            ocp,
            &mut self.al,
            None,
            &self.traj.xs,
            &self.traj.us,
            &mut self.grad_u,
        );
        projected_measure(ocp, &self.grad_u, &self.traj.us, None)
    }

    /// With the current iterate's Jacobians in `jac` and `grad` up to date:
    /// the measures, and a finiteness check.
    fn measure(&mut self, ocp: &Ocp) -> Result<(), Status> {
        self.cost = ocp.cost(&self.traj.xs, &self.traj.us);
        self.violation = max_nan(
            max_nan(
                ocp.constraint_violation(&self.traj.xs),
                self.al.path_residual(ocp, &self.traj.xs),
            ),
            ocp.bound_violation(&self.traj.us),
        );
        self.kkt = projected_measure(ocp, &self.grad, &self.traj.us, Some(&mut self.free_grad));
        self.saturated = self
            .gains
            .as_ref()
            .map_or(0, |g| g.count_saturated(&self.traj.us));
        if !(self.fa.is_finite() && self.kkt.is_finite() && self.violation.is_finite()) {
            return Err(Status::Diverged(format!(
                "non-finite objective or gradient (J_A = {}, kkt = {})",
                self.fa, self.kkt
            )));
        }
        Ok(())
    }

    /// Re-evaluates J_A and both gradients at the current iterate (backward
    /// sweeps only: the states and Jacobians are those in `jac`).
    fn refresh(&mut self, ocp: &Ocp) -> Result<(), Status> {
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
    fn maybe_update_multipliers(&mut self, ocp: &Ocp) -> Result<(), Status> {
        if (ocp.constraints.is_empty() && ocp.path_rows() == 0)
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
        if self.settings.feedback == Feedback::Lqr || self.settings.recenter_interval > 0 {
            self.recenter(ocp);
        }
        self.refresh(ocp)
    }

    /// Re-linearises the feedback about the current trajectory: x̄ ← x,
    /// v ← u, K_t at the new x̄. The iterate (x, u) and J_A are unchanged,
    /// only the variables are; the caller refreshes the gradient.
    fn recenter(&mut self, ocp: &Ocp) {
        if let Some(g) = &mut self.gains {
            match self.settings.feedback {
                Feedback::Lqr => {
                    let ok = g.riccati(
                        ocp,
                        self.al.rho,
                        self.settings.lqr_state_weight,
                        self.mu,
                        &self.traj.xs,
                        &self.traj.us,
                        &self.jac.fx,
                        &self.jac.fu,
                    );
                    if !ok {
                        // Open loop about x̄ = x: still an exact change of variables.
                        g.k.fill(0.0);
                        g.xref.copy_from_slice(&self.traj.xs);
                        g.has_hinv = false;
                        g.active.fill(true);
                    }
                }
                _ => g.linearise_pd(ocp, self.settings.feedback_gains, &self.traj.xs),
            }
            self.v.copy_from_slice(&self.traj.us);
            self.lbfgs.clear();
            self.since_recenter = 0;
        }
    }

    /// d = −H₀ g on the free gradient, used before any curvature pair
    /// exists: H₀ = diag(H_t)⁻¹ of the Riccati pass with LQR feedback (the
    /// Gauss–Newton step), else (2R)⁻¹, the exact inverse Hessian of the
    /// effort term alone.
    fn scaled_gradient_direction(&mut self, ocp: &Ocp) {
        let nu = ocp.nu();
        if let Some(g) = self.gains.as_ref().filter(|g| g.has_hinv) {
            g.precondition(nu, &self.free_grad, &mut self.dir);
            for d in &mut self.dir {
                *d = -*d;
            }
            return;
        }
        for k in 0..self.dir.len() {
            self.dir[k] = -self.free_grad[k] / (2.0 * ocp.r[k % nu]);
        }
    }
}

impl Method for Adjoint {
    fn name(&self) -> &'static str {
        "adjoint"
    }

    fn start(
        &mut self,
        ocp: &Ocp,
        guess: &Trajectory,
        multipliers: Option<&super::Multipliers>,
    ) -> Result<(), Status> {
        if ocp.stage_rows() > 0 {
            return Err(Status::Stalled(
                "the adjoint method does not take the contact-force rows of a character's stance"
                    .into(),
            ));
        }
        if guess.us.len() != self.v.len() {
            return Err(Status::Diverged(format!(
                "guess has {} controls, expected {}",
                guess.us.len(),
                self.v.len()
            )));
        }
        self.v.copy_from_slice(&guess.us);
        ocp.project_controls(&mut self.v);
        if let Some(gains) = &mut self.gains {
            // Start open loop (K = 0): the guess's own rollout.
            gains.k.fill(0.0);
            gains.has_hinv = false;
        }
        self.traj.us.copy_from_slice(&self.v);
        self.jac.start(ocp, &self.traj.us, &mut self.traj.xs);
        self.lbfgs.clear();
        self.al = AugmentedLagrangian::new(ocp, self.settings.al);
        if let Some(m) = multipliers {
            self.al.nu.copy_from_slice(&m.constraints);
            if m.path.len() == self.al.mu.len() {
                self.al.mu.copy_from_slice(&m.path);
            }
        }
        if self.settings.rho0_relative > 0.0 {
            let j = ocp.cost(&self.traj.xs, &self.traj.us);
            if j.is_finite() {
                self.al.rho =
                    (self.settings.rho0_relative * j.max(1.0)).min(self.settings.al.rho_max);
            }
        }
        // x̄ = the guess's rollout, so that v = u_guess reproduces it.
        self.recenter(ocp);
        self.inner_tol = self.settings.inner_tolerance0;
        self.outer = 0;
        self.alpha0 = 1.0;
        self.refresh(ocp)?;
        self.maybe_update_multipliers(ocp)
    }

    fn compute_direction(&mut self, ocp: &Ocp) -> Result<(), Status> {
        if self.lbfgs.pairs() == 0 {
            self.scaled_gradient_direction(ocp);
        } else if let Some(g) = self.gains.as_ref().filter(|g| g.has_hinv) {
            let nu = ocp.nu();
            self.lbfgs.direction_with(
                &self.free_grad,
                &mut self.dir,
                Some(|q: &[f64], d: &mut [f64]| g.precondition(nu, q, d)),
            );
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

    fn try_step(&mut self, ocp: &Ocp) -> Result<f64, Status> {
        let s = self.settings;
        let f0 = self.fa;
        // Only the Gauss–Newton scale of the LQR preconditioner makes a
        // remembered step meaningful (with H₀ = γI it hurt seed_limited).
        let adaptive = s.adaptive_initial_step && self.gains.as_ref().is_some_and(|g| g.has_hinv);
        let mut alpha = if adaptive { self.alpha0 } else { 1.0 };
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
            match &self.gains {
                Some(g) => g.project(&mut self.trial_v),
                None => ocp.project_controls(&mut self.trial_v),
            }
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
                return Err(Status::Stalled(format!(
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
        if self.saturated > 0 && self.kkt <= self.inner_tol {
            // Stationary up to the clamped torques: re-centre so that they
            // become active (u = v, box in v) and their multipliers show.
            self.recenter(ocp);
            self.refresh(ocp)?;
        }
        self.maybe_update_multipliers(ocp)?;
        self.alpha0 = (s.initial_step_growth * cand_alpha).clamp(s.min_initial_step, 1.0);
        Ok(cand_alpha)
    }

    fn converged(&self, _: &Ocp) -> bool {
        self.saturated == 0
            && self.kkt <= self.settings.kkt_tolerance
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
    fn kkt_measure(&self) -> (&'static str, f64) {
        ("feedback_variable_gradient", self.settings.kkt_tolerance)
    }
    fn multipliers(&self, ocp: &Ocp) -> Option<super::Multipliers> {
        // A fresh forward and backward sweep at the current iterate, so the
        // costates belong to it whatever the line search last evaluated.
        let nx = self.traj.nx;
        let mut jac = Jacobians::new(ocp);
        let mut al = self.al.clone();
        let mut traj = self.traj.clone();
        jac.forward(
            ocp,
            self.gains.as_ref(),
            &self.v,
            &mut traj.xs,
            &mut traj.us,
        );
        let mut grad = vec![0.0; self.v.len()];
        jac.backward(
            ocp,
            &mut al,
            self.gains.as_ref(),
            &traj.xs,
            &traj.us,
            &mut grad,
        );
        // The multipliers the penalty acts with: ν + ρ c.
        let mut constraints = Vec::with_capacity(al.nu.len());
        let mut buf = [0.0; crate::model::MAX_STATE];
        let mut row = 0;
        for c in &ocp.constraints {
            let m = c.dim();
            c.eval(
                &ocp.model,
                &traj.xs[c.step * nx..(c.step + 1) * nx],
                &mut buf[..m],
            );
            for r in 0..m {
                constraints.push(al.nu[row + r] + al.rho * buf[r]);
            }
            row += m;
        }
        Some(super::Multipliers {
            costates: jac.lam_all,
            constraints,
            path: al.path_multipliers(ocp, &traj.xs),
        })
    }
}
