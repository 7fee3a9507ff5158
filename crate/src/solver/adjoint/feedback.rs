//! Stabilised (closed-loop) shooting: the optimisation variables are
//! feed-forward torques v_t, and the applied torque is
//!
//! ```text
//!     u_t = v_t + K_t (x_t − x̄_t)
//! ```
//!
//! with x̄ the PD guess's states and K_t = ∂u_PD/∂x at x̄_t the linearisation
//! of the computed-torque PD law (report §III.b) that produced the guess.
//! Along x̄ the linearised closed loop is δq̈ = −K_p δq − K_v δq̇ (the law
//! cancels the dynamics to first order), so perturbations of v_s decay like
//! e^{−ω(t−s)} instead of growing like e^{+λ(t−s)} through the unstable
//! upright equilibrium. That matters: from the PD guess the open-loop
//! sensitivity ∂x_N/∂u_0 on swingup2 is ~10⁷ and on chain5 beyond 10¹⁵, so
//! the Hessian of any penalty on x_N has a condition number past 1/ε and
//! no line search can make progress in u; in v it is moderate. For every v
//! there is exactly one trajectory and one u, and back, so the problem is
//! unchanged: this is a change of variables (a nonlinear preconditioner), in
//! the spirit of the closed-loop forward pass of DDP (Mayne 1966) and of
//! stabilised multiple shooting.
//!
//! The costate sweep for x_{t+1} = F(x_t, v_t + K_t(x_t − x̄_t)) with running
//! cost uᵀRu picks up the feedback through ℓ̃_x = 2K_tᵀRu_t and
//! F̃_x = F_x + F_u K_t:
//!
//! ```text
//!     g_t = ∂J_A/∂v_t = 2R u_t + F_uᵀ λ_{t+1}            (the same H_u)
//!     λ_t = ℓ_x + F_xᵀ λ_{t+1} + K_tᵀ g_t + ∂P/∂x_t
//! ```
//!
//! so where g = 0 the closed-loop costate equals the open-loop one and the
//! KKT conditions in u and in v coincide.

use crate::diff::Dual;
use crate::model::dynamics::inverse_dynamics;
use crate::model::{MAX_LINKS, MAX_STATE};
use crate::problem::{Ocp, PdGains};

/// Time-varying gains K_t (n × 2n, row-major per step) about x̄.
pub struct Gains {
    pub k: Vec<f64>,
    pub xref: Vec<f64>,
}

impl Gains {
    pub fn new(ocp: &Ocp) -> Self {
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
        Gains {
            k: vec![0.0; n * nu * nx],
            xref: vec![0.0; (n + 1) * nx],
        }
    }

    /// K_t = ∂/∂x [ID(q, q̇, K_p(q_g − q) + K_v(q̇_g − q̇))] at every x̄_t, by
    /// forward-mode AD through the inverse dynamics.
    pub fn linearise_pd(&mut self, ocp: &Ocp, gains: PdGains, xref: &[f64]) {
        type D = Dual<f64, MAX_STATE>;
        let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.model.n());
        let chain = &ocp.model.chain;
        self.xref.copy_from_slice(xref);
        for t in 0..ocp.steps {
            let x = &xref[t * nx..(t + 1) * nx];
            let mut q = [D::constant(0.0); MAX_LINKS];
            let mut qd = [D::constant(0.0); MAX_LINKS];
            let mut qdd = [D::constant(0.0); MAX_LINKS];
            let mut u = [D::constant(0.0); MAX_LINKS];
            for i in 0..n {
                q[i] = D::var(x[i], i);
                qd[i] = D::var(x[n + i], n + i);
            }
            for i in 0..n {
                qdd[i] = (D::constant(ocp.goal[i]) - q[i]) * gains.kp
                    + (D::constant(ocp.goal[n + i]) - qd[i]) * gains.kv;
            }
            inverse_dynamics(
                chain,
                &q[..n],
                &qd[..n],
                &qdd[..n],
                chain.gravity,
                &mut u[..n],
            );
            let kt = &mut self.k[t * nu * nx..(t + 1) * nu * nx];
            for i in 0..nu {
                for j in 0..nx {
                    kt[i * nx + j] = u[i].eps[j];
                }
            }
        }
    }

    /// u_t = v_t + K_t (x_t − x̄_t).
    #[inline]
    pub fn control(&self, t: usize, nx: usize, x: &[f64], v: &[f64], u: &mut [f64]) {
        let nu = v.len();
        let kt = &self.k[t * nu * nx..(t + 1) * nu * nx];
        let xr = &self.xref[t * nx..(t + 1) * nx];
        for i in 0..nu {
            let mut s = v[i];
            for j in 0..nx {
                s += kt[i * nx + j] * (x[j] - xr[j]);
            }
            u[i] = s;
        }
    }

    /// λ += K_tᵀ g_t.
    #[inline]
    pub fn add_transpose(&self, t: usize, nx: usize, g: &[f64], lam: &mut [f64]) {
        let nu = g.len();
        let kt = &self.k[t * nu * nx..(t + 1) * nu * nx];
        for i in 0..nu {
            for j in 0..nx {
                lam[j] += kt[i * nx + j] * g[i];
            }
        }
    }
}
