//! Differential dynamic programming (DDP) and iLQR, after Tassa, Erez &
//! Todorov (2012), "Synthesis and Stabilization of Complex Behaviors through
//! Online Trajectory Optimization", with torque limits as in Tassa, Mansard &
//! Todorov (2014), "Control-Limited Differential Dynamic Programming".
//!
//! # Equality constraints inside the Riccati recursion
//!
//! The hard terminal condition x_N = x_g and the via-points c_j(x_{t_j}) = 0
//! are carried through the backward pass, as in constrained LQR. Their
//! multipliers ν (m rows in all) are appended to the state, z = [x; ν], with
//! trivial dynamics ν_{t+1} = ν_t, and the value function of the augmented
//! Lagrangian
//!
//! ```text
//!     ℒ_ρ = J + Σ_j [ ν_jᵀ c_j(x_{t_j}) + ½ ρ ‖c_j(x_{t_j})‖² ]
//! ```
//!
//! is expanded to second order in z. At a constraint's step, with w = ν + ρc,
//! its term adds V_x += Cᵀw, V_xx += ρCᵀC + Σ_r w_r ∇²c_r, V_xν = Cᵀ, V_ν = c.
//! The DDP step (below, with z in place of x) yields the policy
//! δu_t = k_t + K_t δx_t + Kν_t δν, and at t = 0, where δx_0 = 0, the
//! multiplier step is the stationary point of the (concave in ν) model,
//!
//! ```text
//!     δν = −V_νν⁻¹ V_ν        (V_νν ≺ 0: minus a closed-loop Gramian).
//! ```
//!
//! For a linear–quadratic model this is exactly constrained LQR: the
//! linearised constraints are met by the step and ν + δν is the QP
//! multiplier, so full DDP keeps its quadratic convergence and the terminal
//! error falls to 1e-15 without ρ → ∞. The ρ term does not move that step
//! (½ρ‖c + Cδx‖² is constant where Cδx = −c), but (i) its curvature ρCᵀC
//! gives the gains K_x a pull towards the constraint, without which
//! V_xx(N) = 0 and the forward pass is nearly open loop, and (ii) it makes
//! the fixed-ν Lagrangian convex enough in u for full DDP's stage-wise Q_uu
//! to be positive definite (with ρ = 1e3 it was not, on seed, even at the
//! solution).
//!
//! Far from feasibility (violation > `newton_violation`, e.g. the torque-
//! limited PD guess misses the goal by radians) the linearised constraint is
//! a poor model and δν is huge; there the iteration is ALTRO-like (Howell,
//! Jackson & Manchester 2019): δν = 0, steps on ℒ_ρ at fixed ν, and the
//! update ν ← ν + ρc once the fixed-ν problem is solved to `al_tolerance`.
//!
//! # Backward pass (Tassa et al. 2012, eqs. 5 and 10–11)
//!
//! ```text
//!     Q_x  = ℓ_x + F_xᵀ V'_x              Q_u  = ℓ_u + F_uᵀ V'_x
//!     Q_xx = ℓ_xx + F_xᵀ V'_xx F_x (+ V'_x·F_xx)
//!     Q_ux = ℓ_ux + F_uᵀ V'_xx F_x (+ V'_x·F_ux)
//!     Q_uu = ℓ_uu + F_uᵀ V'_xx F_u (+ V'_x·F_uu)
//!     Q_xν = F_xᵀ V'_xν   Q_uν = F_uᵀ V'_xν   Q_νν = V'_νν   Q_ν = V'_ν
//! ```
//!
//! The bracketed tensor terms (Σ_i V'_x,i ∇²F_i, from `diff::step::
//! weighted_hessian`) are full DDP; iLQR drops them. Far from feasibility
//! they describe a strongly indefinite Lagrangian with poor multipliers, so
//! [`Variant::Ddp`] takes Gauss–Newton steps in the augmented-Lagrangian
//! phase (`gauss_newton_far`) and the exact second-order model in the
//! Newton phase once the first-order measure is below `tensor_threshold`
//! (default 1, i.e. from the start: Gauss–Newton steps left chain5's
//! convergence to rounding luck, see the setting); an indefinite full
//! model falls back to Gauss–Newton for that iteration before μ is raised.
//!
//! Regularisation is on the state, Tassa et al. (2012) eq. 10: V'_xx + μI in
//! place of V'_xx, i.e. Q̃_uu = Q_uu + μ F_uᵀF_u and Q̃_ux = Q_ux + μ F_uᵀF_x,
//! a penalty on the deviation of x_{t+1} from the nominal. As μ → ∞ the
//! gains tend to the one-step deadbeat law that holds x_{t+1} on the nominal,
//! so feedback survives heavy regularisation; with μI on Q_uu instead they
//! vanish, and on unstable chains (chain5 upright: ‖∂x_N/∂u_0‖ ≈ 1e18) the
//! forward pass is then open loop and useless (measured: chain5 stalled).
//! k = −Q̃_uu⁻¹ Q_u and K_z = −Q̃_uu⁻¹ Q̃_uz by Cholesky; a non-positive-definite
//! Q̃_uu raises μ and restarts the pass. The value update uses the forms
//! that stay exact for regularised gains,
//!
//! ```text
//!     V_z  = Q_z + K_zᵀ Q_uu k + K_zᵀ Q_u + Q_uzᵀ k
//!     V_zz = Q_zz + K_zᵀ Q_uu K_z + K_zᵀ Q_uz + Q_uzᵀ K_z   (symmetrised)
//! ```
//!
//! Under torque limits k solves the box QP ½ δuᵀQ̃_uu δu + Q_uᵀδu,
//! u + δu ∈ [−u_max, u_max] (projected Newton, [`box_qp`]), and K_z is
//! computed on the free subspace only, zero rows for clamped components.
//!
//! # Forward pass and acceptance
//!
//! ```text
//!     û_t = clamp(u_t + α (k_t + Kν_t δν) + K_t (x̂_t − x_t)),  x̂_{t+1} = F(x̂_t, û_t),
//!     ν̂ = ν + α δν,    α ∈ {1, ½, ¼, …}
//! ```
//!
//! A trial is accepted when the merit φ = J + ν⁺ᵀc + ½ρ‖c‖², ν⁺ = ν + δν,
//! falls by at least c₁ of its predicted first-order decrease α·Dφ
//! (z = actual / expected > c₁), where Dφ is evaluated exactly along the
//! linearised closed-loop step and φ(α) − φ(0) is summed term by term, so
//! that rounding of φ ≈ 1e4 does not decide the last steps. With ν⁺ the QP
//! multiplier, Dφ = −dᵀHd − ρ‖c‖² < 0 whenever the step's Hessian is
//! positive definite; ρ is raised (SQP penalty rule) only if that fails, and
//! if the step still does not descend (torque limits truncate it) the
//! fixed-ν step is taken instead. μ follows Tassa's schedule
//! (μ ← max(μ_min, μΔ), Δ growing on failure, shrinking on success), and a
//! step accepted only at α < ¼ also raises μ, as a trust region would
//! shrink: on swingup2/chain5 the closed-loop forward pass of a μ = 0 step
//! otherwise diverges (Δu ≈ 120 N·m from a feedforward of 3) and every
//! iteration crawls at α ≈ 1/64.
//!
//! The trajectory reported is the accepted closed-loop forward pass, so it
//! satisfies the dynamics exactly as computed: no open-loop re-simulation,
//! whose drift explicit Euler amplifies on chain5.
//!
//! # Stopping
//!
//! Converged when max-abs of the equality residuals ≤ `terminal_tolerance`
//! and the closed-loop first-order measure ≤ `tolerance`: max_t,i of
//! |Q_u,t + Q_uν,t δν| (∇_u ℒ at the multipliers ν + δν, as the Riccati
//! sweep computes it; at a torque limit only the sign-violating part counts)
//! divided by max(1, max |2Ru|). At a KKT point it is the adjoint gradient;
//! an open-loop adjoint sweep (F_xᵀλ) would multiply rounding by
//! ‖∂x_N/∂u‖ and be noise on chain5 (`kkt::kkt`, the independent check,
//! solves for λ as one banded problem instead). The backward pass that gives the measure is the next
//! iteration's, run at the end of `try_step`, so nothing is computed twice.
//!
//! Second exit, as Ipopt's acceptable termination: when no step length
//! decreases the merit although the full step's predicted decrease is below
//! the merit's rounding (`merit_noise`·(1 + |J|)), the iterate is optimal to
//! the precision the line search can resolve, and it counts as converged if
//! the measure is at most `acceptable_tolerance` (1e-6). Raising μ there
//! instead would only spoil δν (`merit_noise` says by how much). Gauss–Newton is linear there and its measure fluctuates
//! 5e-7 … 5e-6 at constant J; multipliers fitted by least squares to
//! min Σ‖Q_u + Q_uν δν‖ give the same residual (measured), so the floor is
//! the primal iterate, not the multiplier step. `Method::multipliers` gives
//! λ_t = V_x,t + V_xν,t δν and ν + δν.

mod backward;
mod box_qp;
mod forward;
mod measure;
mod path;
mod settings;
#[cfg(test)]
mod tests;

pub use settings::DdpSettings;

use super::method::{Measures, Method, Multipliers, Status, Trajectory};
use crate::error::Short;
use crate::numeric::maxima::max_nan;
use crate::problem::Ocp;
use box_qp::BoxQp;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Full DDP, or iLQR (Gauss–Newton: no second derivatives of F).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Variant {
    Ddp,
    Ilqr,
}

/// DDP / iLQR solver state. Everything an iteration touches is allocated
/// in [`Ddp::new`].
pub struct Ddp {
    settings: DdpSettings,
    variant: Variant,
    nx: usize,
    nu: usize,
    /// Constraint rows (multipliers), m.
    m: usize,
    /// Augmented state dimension nx + m.
    nz: usize,
    steps: usize,
    /// Row offset of each of `ocp.constraints` in ν.
    offset: Vec<usize>,
    /// Current iterate: a closed-loop forward pass (or the rolled-out guess).
    traj: Trajectory,
    /// Forward-pass trial buffer, swapped with `traj` on acceptance.
    trial: Trajectory,
    /// ν, the multipliers of `ocp.constraints`.
    mult: Vec<f64>,
    /// δν from the last backward pass.
    dmult: Vec<f64>,
    /// ν⁺ = ν + δν, used in the merit.
    mult_plus: Vec<f64>,
    /// F_x, F_u at the current iterate, per step.
    fx: Vec<DMatrix<f64>>,
    fu: Vec<DMatrix<f64>>,
    /// Feedforward k_t (flat N·nu), and k_t + Kν_t δν for the forward pass.
    k: Vec<f64>,
    ff: Vec<f64>,
    /// K_z,t = [K_x  K_ν] per step, stored transposed (nz × nu): column i
    /// is the gain of u_i, contiguous for the rollout's dot products.
    gain: Vec<DMatrix<f64>>,
    /// The state part K_x of `gain`, flat (N·nu·nx), for [`Method::feedback`].
    flat_gain: Vec<f64>,
    // Backward-pass workspace.
    vz: DVector<f64>,
    vzz: DMatrix<f64>,
    qz: DVector<f64>,
    qzz: DMatrix<f64>,
    qu: DVector<f64>,
    quu: DMatrix<f64>,
    quu_reg: DMatrix<f64>,
    /// Q_zu (nz × nu), and with the state regularisation.
    qzu: DMatrix<f64>,
    qzu_reg: DMatrix<f64>,
    /// V'_{z,x} F_x (nz × nx) and V'_{z,x} F_u (nz × nu).
    vf_x: DMatrix<f64>,
    vf_u: DMatrix<f64>,
    /// K_zᵀ Q_uu + 2 Q_zu (nz × nu).
    wt: DMatrix<f64>,
    /// Σ_i V'_x,i ∇²F_i, (nx + nu)².
    hess: DMatrix<f64>,
    cjac: DMatrix<f64>,
    chess: DMatrix<f64>,
    cval: Vec<f64>,
    col: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    qp: BoxQp,
    /// −V_νν at t = 0 and its factor.
    nvv: DMatrix<f64>,
    // Forward-pass and measure workspace.
    dx: Vec<f64>,
    dx_next: Vec<f64>,
    du: Vec<f64>,
    /// Predicted first-order merit change Dφ of the full step.
    slope: f64,
    /// Whether this backward pass includes the tensor terms.
    tensor: bool,
    /// Whether the multiplier step δν is used (else fixed-ν AL steps).
    newton: bool,
    /// The last accepted step length (0 after a rejection).
    last_alpha: f64,
    /// Whether gains, δν and slope are those of the current iterate and μ.
    ready: bool,
    /// Set when the line search failed at an iterate whose predicted
    /// decrease is below the merit's rounding and whose measure is at most
    /// `acceptable_tolerance`: optimal to attainable precision.
    at_floor: bool,
    /// φ(trial) − φ(current) of the step the line search accepted last.
    accepted_change: f64,
    /// The lowest violation of any iterate so far, and the iterations since
    /// the last one that lowered it or took a step that lowered the merit
    /// (`stall_window`).
    best_violation: f64,
    idle: usize,
    /// Q_u,t (flat N·nu) and Q_uν,t (nu × m) of the last backward pass.
    qu_all: Vec<f64>,
    quv_all: Vec<DMatrix<f64>>,
    /// V_x,t (flat (N+1)·nx) and V_xν,t (nx × m) of the last backward pass:
    /// at a KKT point the costate is λ_t = V_x,t + V_xν,t δν.
    vx_all: Vec<f64>,
    vxv_all: Vec<DMatrix<f64>>,
    /// Work counters: backward passes (all, and with tensor terms) and
    /// forward-pass rollouts, for the reports and tests.
    pub(super) passes: [usize; 3],
    mu: f64,
    delta: f64,
    rho: f64,
    cost: f64,
    violation: f64,
    kkt: f64,
    /// Path rows per step P, their multipliers μ ≥ 0 (flat (N + 1) · P,
    /// step 0's unused) and one step's g, ∂g/∂x and weights (path.rs).
    p: usize,
    pmult: Vec<f64>,
    pval: Vec<f64>,
    pjac: Vec<f64>,
    pw: Vec<f64>,
    /// Stage rows per step S, their multipliers μ ≥ 0 (flat N · S), h and
    /// ∂h/∂(x, u) of the current iterate (flat N · S and N · S · (nx + nu))
    /// and one step's weights (path.rs).
    s: usize,
    smult: Vec<f64>,
    sval: Vec<f64>,
    sjac: Vec<f64>,
    sw: Vec<f64>,
}

impl Ddp {
    pub fn new(ocp: &Ocp, settings: DdpSettings, variant: Variant) -> Self {
        let (nx, nu, steps) = (ocp.nx(), ocp.nu(), ocp.steps);
        let mut offset = Vec::with_capacity(ocp.constraints.len());
        let mut m = 0;
        for c in &ocp.constraints {
            offset.push(m);
            m += c.dim();
        }
        let nz = nx + m;
        Ddp {
            settings,
            variant,
            nx,
            nu,
            m,
            nz,
            steps,
            offset,
            traj: Trajectory::zeros(nx, nu, steps),
            trial: Trajectory::zeros(nx, nu, steps),
            mult: vec![0.0; m],
            dmult: vec![0.0; m],
            mult_plus: vec![0.0; m],
            fx: vec![DMatrix::zeros(nx, nx); steps],
            fu: vec![DMatrix::zeros(nx, nu); steps],
            k: vec![0.0; steps * nu],
            ff: vec![0.0; steps * nu],
            gain: vec![DMatrix::zeros(nz, nu); steps],
            flat_gain: vec![0.0; steps * nu * nx],
            vz: DVector::zeros(nz),
            vzz: DMatrix::zeros(nz, nz),
            qz: DVector::zeros(nz),
            qzz: DMatrix::zeros(nz, nz),
            qu: DVector::zeros(nu),
            quu: DMatrix::zeros(nu, nu),
            quu_reg: DMatrix::zeros(nu, nu),
            qzu: DMatrix::zeros(nz, nu),
            qzu_reg: DMatrix::zeros(nz, nu),
            vf_x: DMatrix::zeros(nz, nx),
            vf_u: DMatrix::zeros(nz, nu),
            wt: DMatrix::zeros(nz, nu),
            hess: DMatrix::zeros(nx + nu, nx + nu),
            cjac: DMatrix::zeros(nx, nx),
            chess: DMatrix::zeros(nx, nx),
            cval: vec![0.0; nx],
            col: vec![0.0; nu.max(m)],
            lo: vec![f64::NEG_INFINITY; nu],
            hi: vec![f64::INFINITY; nu],
            qp: BoxQp::new(nu),
            nvv: DMatrix::zeros(m, m),
            dx: vec![0.0; nx],
            dx_next: vec![0.0; nx],
            du: vec![0.0; nu],
            slope: 0.0,
            tensor: false,
            newton: false,
            last_alpha: 0.0,
            ready: false,
            at_floor: false,
            accepted_change: 0.0,
            best_violation: f64::INFINITY,
            idle: 0,
            qu_all: vec![0.0; steps * nu],
            quv_all: vec![DMatrix::zeros(nu, m); steps],
            vx_all: vec![0.0; (steps + 1) * nx],
            vxv_all: vec![DMatrix::zeros(nx, m); steps + 1],
            passes: [0; 3],
            mu: settings.mu_init,
            delta: 1.0,
            rho: settings.penalty,
            cost: f64::NAN,
            violation: f64::NAN,
            kkt: f64::NAN,
            p: ocp.path_rows(),
            pmult: vec![0.0; (steps + 1) * ocp.path_rows()],
            pval: vec![0.0; ocp.path_rows()],
            pjac: vec![0.0; ocp.path_rows() * nx],
            pw: vec![0.0; ocp.path_rows()],
            s: ocp.stage_rows(),
            smult: vec![0.0; steps * ocp.stage_rows()],
            sval: vec![0.0; steps * ocp.stage_rows()],
            sjac: vec![0.0; steps * ocp.stage_rows() * (nx + nu)],
            sw: vec![0.0; ocp.stage_rows()],
        }
    }

    /// The multipliers ν of `ocp.constraints` (in their order).
    pub fn multipliers(&self) -> &[f64] {
        &self.mult
    }

    /// Tassa et al. (2012) μ schedule, failure branch.
    fn increase_mu(&mut self) {
        let f = self.settings.mu_factor;
        self.delta = (self.delta * f).max(f);
        self.mu = (self.mu * self.delta).max(self.settings.mu_min);
    }

    /// Success branch: μ shrinks geometrically and snaps to 0 below μ_min.
    fn decrease_mu(&mut self) {
        let f = self.settings.mu_factor;
        self.delta = (self.delta / f).min(1.0 / f);
        let next = self.mu * self.delta;
        self.mu = if next > self.settings.mu_min {
            next
        } else {
            0.0
        };
    }

    /// The backward pass at the current iterate, with the regularisation
    /// retries, then the slope of the step and the stopping measure.
    fn prepare(&mut self, ocp: &Ocp) -> Result<(), Status> {
        self.direction(ocp)?;
        // The path multipliers are updated in either phase: δν covers ν only.
        let equalities = !self.newton && self.m > 0;
        let path = (self.p > 0 || self.s > 0)
            && self.path_residual(ocp).max(self.stage_residual())
                > self.settings.terminal_tolerance;
        if (equalities || path) && self.kkt <= self.settings.al_tolerance {
            // The fixed-multiplier subproblem is solved: first-order
            // multiplier update (Hestenes–Powell, Rockafellar for the path
            // rows), then the direction anew (once: the new multipliers
            // change the measure, and the next step does the rest).
            if equalities {
                self.multiplier_update(ocp);
            }
            self.path_update(ocp);
            self.stage_update();
            self.evaluate_violation(ocp);
            self.direction(ocp)?;
        }
        self.ready = true;
        Ok(())
    }

    /// Backward pass with regularisation retries, slope and measure.
    fn direction(&mut self, ocp: &Ocp) -> Result<(), Status> {
        self.newton = self.violation <= self.settings.newton_violation;
        self.tensor = self.variant == Variant::Ddp
            && (self.newton || !self.settings.gauss_newton_far)
            && self.kkt <= self.settings.tensor_threshold;
        loop {
            match self.backward(ocp) {
                Ok(()) => break,
                // An indefinite full-DDP model: fall back to Gauss–Newton at
                // the same μ before regularising.
                Err(_) if self.tensor => self.tensor = false,
                Err(reason) => {
                    self.increase_mu();
                    if self.mu > self.settings.mu_max {
                        return Err(Status::Stalled(format!(
                            "backward pass failed with μ = {:e}: {reason}",
                            self.mu
                        )));
                    }
                }
            }
        }
        self.predict(ocp);
        let (nx, nu, nz) = (self.nx, self.nu, self.nz);
        for (t, g) in self.gain.iter().enumerate() {
            for i in 0..nu {
                self.flat_gain[(t * nu + i) * nx..(t * nu + i + 1) * nx]
                    .copy_from_slice(&g.as_slice()[i * nz..i * nz + nx]);
            }
        }
        self.kkt = self.closed_loop_stationarity(ocp);
        if !(self.kkt.is_finite() && self.slope.is_finite()) {
            return Err(Status::Diverged(format!(
                "non-finite direction (slope {}, measure {})",
                self.slope, self.kkt
            )));
        }
        Ok(())
    }

    /// Counts the iterations without progress: none took a step that
    /// lowered the merit (at the multipliers and penalty of that step), and
    /// none lowered the violation below its lowest so far. After
    /// `stall_window` of them the solve has stalled: steps accepted with no
    /// change at all (every torque clamped at an infeasible limit) would
    /// otherwise run to `max_iterations`.
    fn watch_progress(&mut self, alpha: f64) -> Result<(), Status> {
        let lower_merit = alpha > 0.0 && self.accepted_change < 0.0;
        let lower_violation = self.violation < self.best_violation;
        self.best_violation = self.best_violation.min(self.violation);
        if lower_merit || lower_violation {
            self.idle = 0;
            return Ok(());
        }
        self.idle += 1;
        if self.idle >= self.settings.stall_window {
            return Err(Status::Stalled(format!(
                "neither the merit nor the violation (lowest {}) decreased in {} iterations",
                Short(self.best_violation),
                self.idle
            )));
        }
        Ok(())
    }

    /// ν ← ν + ρ c(x) for every constraint row.
    fn multiplier_update(&mut self, ocp: &Ocp) {
        let nx = self.nx;
        let plant = &ocp.model;
        for (k, c) in ocp.constraints.iter().enumerate() {
            let (o, d, t) = (self.offset[k], c.dim(), c.step);
            c.eval(
                plant,
                &self.traj.xs[t * nx..(t + 1) * nx],
                &mut self.cval[..d],
            );
            for r in 0..d {
                self.mult[o + r] += self.rho * self.cval[r];
            }
        }
    }

    /// The violation of the current iterate: equality residuals, bound
    /// excess and the path and stage rows' residuals (path.rs).
    fn evaluate_violation(&mut self, ocp: &Ocp) {
        self.violation = max_nan(
            max_nan(
                ocp.constraint_violation(&self.traj.xs),
                ocp.bound_violation(&self.traj.us),
            ),
            max_nan(self.path_residual(ocp), self.stage_residual()),
        );
    }

    /// F_x, F_u along the current iterate, then J and the violation there.
    fn evaluate(&mut self, ocp: &Ocp) -> Result<(), Status> {
        let (nx, nu) = (self.nx, self.nu);
        // Both variants linearise by the closed form: the derivatives of the
        // F they step, 1.5-2.2x cheaper per call natively than the
        // automatic-differentiation Jacobian and more in wasm.
        for t in 0..self.steps {
            let x = &self.traj.xs[t * nx..(t + 1) * nx];
            let u = &self.traj.us[t * nu..(t + 1) * nu];
            crate::diff::plant::jacobian(
                &ocp.model,
                t,
                x,
                u,
                &mut self.dx_next,
                &mut self.fx[t],
                &mut self.fu[t],
            );
        }
        self.stage_linearise(ocp);
        self.cost = ocp.cost(&self.traj.xs, &self.traj.us);
        self.evaluate_violation(ocp);
        if !(self.cost.is_finite() && self.violation.is_finite()) {
            return Err(Status::Diverged(format!(
                "non-finite iterate (J = {}, violation = {})",
                self.cost, self.violation
            )));
        }
        Ok(())
    }
}

impl Method for Ddp {
    fn name(&self) -> &'static str {
        match self.variant {
            Variant::Ddp => "ddp",
            Variant::Ilqr => "ilqr",
        }
    }

    fn start(
        &mut self,
        ocp: &Ocp,
        guess: &Trajectory,
        multipliers: Option<&Multipliers>,
    ) -> Result<(), Status> {
        if guess.us.len() != self.traj.us.len() {
            return Err(Status::Diverged(format!(
                "guess has {} controls, expected {}",
                guess.us.len(),
                self.traj.us.len()
            )));
        }
        self.traj.us.copy_from_slice(&guess.us);
        ocp.project_controls(&mut self.traj.us);
        // The iterate must satisfy the dynamics exactly: roll the guess out.
        if ocp.stage_rows() > 0 {
            self.check_feasible_start(ocp, guess)?;
        }
        ocp.model.rollout(&ocp.x0, &self.traj.us, &mut self.traj.xs);
        match multipliers {
            Some(m) => self.mult.copy_from_slice(&m.constraints),
            None => self.mult.fill(0.0),
        }
        // Multipliers.path: the path rows' (N + 1)·P, then the stage rows' N·S.
        self.pmult.fill(0.0);
        self.smult.fill(0.0);
        let p = self.pmult.len();
        if let Some(m) = multipliers.filter(|m| m.path.len() == p + self.smult.len()) {
            self.pmult.copy_from_slice(&m.path[..p]);
            self.smult.copy_from_slice(&m.path[p..]);
        }
        for v in self.k.iter_mut() {
            *v = 0.0;
        }
        self.mu = self.settings.mu_init;
        self.delta = 1.0;
        self.rho = self.settings.penalty;
        self.last_alpha = 0.0;
        self.at_floor = false;
        self.evaluate(ocp)?;
        self.best_violation = self.violation;
        self.idle = 0;
        self.prepare(ocp)
    }

    fn compute_direction(&mut self, ocp: &Ocp) -> Result<(), Status> {
        if !self.ready {
            self.prepare(ocp)?;
        }
        Ok(())
    }

    fn try_step(&mut self, ocp: &Ocp) -> Result<f64, Status> {
        self.ready = false;
        let alpha = self.line_search(ocp);
        self.last_alpha = alpha;
        if alpha > 0.0 {
            std::mem::swap(&mut self.traj, &mut self.trial);
            for i in 0..self.m {
                self.mult[i] += alpha * self.dmult[i];
            }
            // A short step means the model was trusted too far: regularise
            // more, as a trust region would shrink.
            if alpha >= 0.5 {
                self.decrease_mu();
            } else if alpha < 0.25 {
                self.increase_mu();
            }
            self.evaluate(ocp)?;
            // The next direction, computed now because its backward pass
            // also yields the stopping measure at the new iterate.
            self.prepare(ocp)?;
        } else {
            let noise = self.settings.merit_noise * (1.0 + self.cost.abs());
            // A positive slope predicts ascent: the direction, not the
            // merit's rounding, is at fault, and μ is raised below.
            if self.slope <= 0.0
                && -self.slope <= noise
                && self.kkt <= self.settings.acceptable_tolerance
                && self.violation <= self.settings.terminal_tolerance
            {
                // Optimal to the precision the merit resolves: raising μ
                // would only degrade δν and the measure.
                self.at_floor = true;
                self.ready = true;
                return Ok(0.0);
            }
            self.increase_mu();
            if self.mu > self.settings.mu_max {
                return Err(Status::Stalled(format!(
                    "no step length down to {} decreased the merit, μ = {:e}",
                    self.settings.min_step, self.mu
                )));
            }
        }
        self.watch_progress(alpha)?;
        Ok(alpha)
    }

    fn converged(&self, _: &Ocp) -> bool {
        self.violation <= self.settings.terminal_tolerance
            && (self.kkt <= self.settings.tolerance || self.at_floor)
    }

    fn converged_status(&self) -> Status {
        if self.kkt <= self.settings.tolerance {
            Status::Converged
        } else {
            Status::ConvergedAtFloor(self.kkt)
        }
    }

    fn measures(&self) -> Measures {
        Measures {
            cost: self.cost,
            violation: self.violation,
            kkt: self.kkt,
            regularization: self.mu,
        }
    }

    fn feedback(&self) -> Option<&[f64]> {
        Some(&self.flat_gain)
    }

    fn trajectory(&self) -> &Trajectory {
        &self.traj
    }

    fn max_iterations(&self) -> usize {
        self.settings.max_iterations
    }
    fn kkt_measure(&self) -> (&'static str, f64) {
        ("closed_loop_control_gradient", self.settings.tolerance)
    }
    fn multipliers(&self, ocp: &Ocp) -> Option<super::Multipliers> {
        // try_step ends with the backward pass at the current iterate, so V
        // is expanded at the current ν and the pending step δν completes the
        // multipliers: λ_t = V_x,t + V_xν,t δν, ν + δν (first order in δν).
        let (nx, m) = (self.nx, self.m);
        let mut costates = vec![0.0; self.steps * nx];
        for t in 1..=self.steps {
            for i in 0..nx {
                let mut v = self.vx_all[t * nx + i];
                for a in 0..m {
                    v += self.vxv_all[t][(i, a)] * self.dmult[a];
                }
                costates[(t - 1) * nx + i] = v;
            }
        }
        Some(super::Multipliers {
            costates,
            constraints: self
                .mult
                .iter()
                .zip(&self.dmult)
                .map(|(a, b)| a + b)
                .collect(),
            path: {
                let mut path = self.path_multipliers(ocp);
                path.extend(self.stage_multipliers());
                path
            },
        })
    }
}
