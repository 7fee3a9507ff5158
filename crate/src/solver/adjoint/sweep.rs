//! The forward state sweep and the backward costate sweep of the discrete
//! problem, which together give the exact gradient of the (augmented)
//! objective with respect to every control.
//!
//! For J_A(u) = Σ_t ℓ(x_t, u_t) + Φ_A(x_N) + Σ_j P_j(x_{t_j}), with
//! x_{t+1} = F(x_t, u_t), ℓ = uᵀRu + (x − x_g)ᵀQ(x − x_g), Φ_A the soft terminal
//! cost and P_j = ν_jᵀc_j + ½ρ‖c_j‖² the augmented-Lagrangian penalties
//! (terminal constraint and via-points), the discrete adjoint (e.g. Bryson &
//! Ho 1975, §2.2; Poulsen 2012, ch. 2 in its discrete-time form) is
//!
//! ```text
//!     λ_N = ∂Φ_A/∂x_N + ∂P/∂x_N
//!     λ_t = ℓ_x(x_t) + F_xᵀ λ_{t+1} + ∂P/∂x_t        (t = N−1 … 1)
//!     ∂J_A/∂u_t = H_u = 2R u_t + F_uᵀ λ_{t+1}        (t = N−1 … 0)
//! ```
//!
//! where H_t = ℓ(x_t, u_t) + λ_{t+1}ᵀ F(x_t, u_t) is the discrete Hamiltonian.
//! F_x and F_u come from forward-mode automatic differentiation of the step
//! ([`crate::diff::step::jacobian`]), not from hand derivatives.

use super::feedback::Gains;
use crate::diff::plant::jacobian;
use crate::model::MAX_STATE;
use crate::problem::Ocp;
use crate::solver::augmented::AugmentedLagrangian;
use nalgebra::DMatrix;

/// Per-step Jacobians of the last forward sweep with derivatives.
pub struct Jacobians {
    pub fx: Vec<DMatrix<f64>>,
    pub fu: Vec<DMatrix<f64>>,
    /// λ_{t+1} at row t (flat N·nx) from the last backward sweep: in the
    /// closed loop, where g = 0, these equal the open-loop costates, so they
    /// serve as the multipliers of a KKT certificate.
    pub lam_all: Vec<f64>,
    /// Scratch for the AL helper's Hessian output, which this method ignores.
    lxx: DMatrix<f64>,
}

impl Jacobians {
    pub fn new(ocp: &Ocp) -> Self {
        let (nx, nu) = (ocp.nx(), ocp.nu());
        Jacobians {
            fx: vec![DMatrix::zeros(nx, nx); ocp.steps],
            fu: vec![DMatrix::zeros(nx, nu); ocp.steps],
            lam_all: vec![0.0; ocp.steps * nx],
            lxx: DMatrix::zeros(nx, nx),
        }
    }

    /// The guess's open-loop rollout under the model's step (the F the
    /// guesses were simulated with: on chain5 an open-loop rollout under any
    /// other F drifts from the guess's own states), with F_x, F_u along it;
    /// later rollouts are closed around it.
    pub fn start(&mut self, ocp: &Ocp, us: &[f64], xs: &mut [f64]) {
        let nx = ocp.nx();
        ocp.model.rollout(&ocp.x0, us, xs);
        let mut next = [0.0; MAX_STATE];
        for t in 0..ocp.steps {
            let u = &us[t * ocp.nu()..(t + 1) * ocp.nu()];
            let x = &xs[t * nx..(t + 1) * nx];
            jacobian(
                &ocp.model,
                t,
                x,
                u,
                &mut next[..nx],
                &mut self.fx[t],
                &mut self.fu[t],
            );
        }
    }

    /// x_0 … x_N and u_0 … u_{N−1} from the variables `v` (u = v without
    /// feedback, else u_t = v_t + K_t(x_t − x̄_t)), storing F_x, F_u at every
    /// step. The states are the ones the Jacobian's evaluation produced (the
    /// model's `Discrete::step`, to the bit), so the trajectory is
    /// exactly the one the derivatives belong to.
    pub fn forward(
        &mut self,
        ocp: &Ocp,
        gains: Option<&Gains>,
        v: &[f64],
        xs: &mut [f64],
        us: &mut [f64],
    ) {
        let (nx, nu) = (ocp.nx(), ocp.nu());
        xs[..nx].copy_from_slice(&ocp.x0);
        for t in 0..ocp.steps {
            let (done, rest) = xs.split_at_mut((t + 1) * nx);
            let x = &done[t * nx..];
            let u = &mut us[t * nu..(t + 1) * nu];
            match gains {
                Some(k) => k.control(t, nx, x, &v[t * nu..(t + 1) * nu], u),
                None => u.copy_from_slice(&v[t * nu..(t + 1) * nu]),
            }
            jacobian(
                &ocp.model,
                t,
                x,
                u,
                &mut rest[..nx],
                &mut self.fx[t],
                &mut self.fu[t],
            );
        }
    }

    /// The backward costate sweep: writes ∂J_A/∂u_t into `grad` (N·n) for
    /// the Jacobians of the last [`forward`](Self::forward) at (`xs`, `us`).
    /// With `gains`, the sweep is that of the closed loop and `grad` is
    /// ∂J_A/∂v (see [`super::feedback`]); without, it is ∂J_A/∂u. Both are
    /// H_u = 2Ru_t + F_uᵀλ_{t+1}, with their own λ.
    pub fn backward(
        &mut self,
        ocp: &Ocp,
        al: &mut AugmentedLagrangian,
        gains: Option<&Gains>,
        xs: &[f64],
        us: &[f64],
        grad: &mut [f64],
    ) {
        let (nx, nu, n_steps) = (ocp.nx(), ocp.nu(), ocp.steps);
        let mut lam = [0.0; MAX_STATE];
        let mut next = [0.0; MAX_STATE];
        let x_n = &xs[n_steps * nx..(n_steps + 1) * nx];
        if let Some(w) = ocp.terminal_weight {
            for i in 0..nx {
                lam[i] = 2.0 * w * (x_n[i] - ocp.goal[i]);
            }
        }
        if al.active_at(ocp, n_steps) {
            al.add_derivatives(ocp, n_steps, x_n, &mut lam[..nx], &mut self.lxx);
        }
        let has_q = ocp.has_state_cost();
        for t in (0..n_steps).rev() {
            self.lam_all[t * nx..(t + 1) * nx].copy_from_slice(&lam[..nx]);
            // H_u = 2R u_t + F_uᵀ λ_{t+1}; DMatrix is column-major, so column k
            // of F is contiguous and (Fᵀλ)_k = F[:, k] · λ.
            let fu = self.fu[t].as_slice();
            for k in 0..nu {
                let col = &fu[k * nx..(k + 1) * nx];
                let mut s = 2.0 * ocp.r[k] * us[t * nu + k];
                for i in 0..nx {
                    s += col[i] * lam[i];
                }
                // A clamped torque does not move with v or x.
                if gains.is_some_and(|g| g.saturated(t * nu + k, us[t * nu + k])) {
                    s = 0.0;
                }
                grad[t * nu + k] = s;
            }
            if t == 0 {
                break;
            }
            let fx = self.fx[t].as_slice();
            let x = &xs[t * nx..(t + 1) * nx];
            for k in 0..nx {
                let col = &fx[k * nx..(k + 1) * nx];
                let mut s = 0.0;
                for i in 0..nx {
                    s += col[i] * lam[i];
                }
                if has_q {
                    s += 2.0 * ocp.q[k] * (x[k] - ocp.goal[k]);
                }
                next[k] = s;
            }
            if let Some(k) = gains {
                k.add_transpose(t, nx, &grad[t * nu..(t + 1) * nu], &mut next[..nx]);
            }
            if al.active_at(ocp, t) {
                al.add_derivatives(ocp, t, x, &mut next[..nx], &mut self.lxx);
            }
            lam[..nx].copy_from_slice(&next[..nx]);
        }
    }
}

/// Plain (no derivatives) rollout of the variables `v`, as in
/// [`Jacobians::forward`].
pub fn rollout(ocp: &Ocp, gains: Option<&Gains>, v: &[f64], xs: &mut [f64], us: &mut [f64]) {
    let (nx, nu) = (ocp.nx(), ocp.nu());
    xs[..nx].copy_from_slice(&ocp.x0);
    for t in 0..ocp.steps {
        let (done, rest) = xs.split_at_mut((t + 1) * nx);
        let x = &done[t * nx..];
        let u = &mut us[t * nu..(t + 1) * nu];
        match gains {
            Some(k) => k.control(t, nx, x, &v[t * nu..(t + 1) * nu], u),
            None => u.copy_from_slice(&v[t * nu..(t + 1) * nu]),
        }
        ocp.model.step(t, x, u, &mut rest[..nx]);
    }
}
