//! The first-order optimality measure of the current iterate.

use super::Ddp;
use crate::problem::Ocp;
use crate::solver::kkt::projected_residual;

impl Ddp {
    /// max_t,i of the stationarity residual of ∂ℒ/∂u_t,i = 2R u_t + F_uᵀ λ_{t+1},
    /// where λ is the adjoint of ℒ = J + νᵀc with the solver's own ν:
    /// λ_N = ∇(terminal cost) + Σ_{j at N} C_jᵀν_j,
    /// λ_t = 2Q(x_t − x_g) + F_xᵀ λ_{t+1} + Σ_{j at t} C_jᵀν_j. At a torque
    /// limit only the part of the sign that would push further out counts
    /// (u at +u_max needs ∂ℒ/∂u ≤ 0). Divided by max(1, max |2Ru|), the
    /// scaling of `kkt::kkt`, so the two are comparable.
    pub(super) fn stationarity(&mut self, ocp: &Ocp) -> f64 {
        let (nx, nu, n_steps) = (self.nx, self.nu, self.steps);
        self.lam.fill(0.0);
        if let Some(w) = ocp.terminal_weight {
            let xn = &self.traj.xs[n_steps * nx..];
            for i in 0..nx {
                self.lam[i] = 2.0 * w * (xn[i] - ocp.goal[i]);
            }
        }
        self.add_multiplier_terms(ocp, n_steps);
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 1.0;
        for t in (0..n_steps).rev() {
            let u = &self.traj.us[t * nu..(t + 1) * nu];
            let x = &self.traj.xs[t * nx..(t + 1) * nx];
            let (fx, fu) = (&self.fx[t], &self.fu[t]);
            for i in 0..nu {
                let mut g = 2.0 * ocp.r[i] * u[i];
                for k in 0..nx {
                    g += fu[(k, i)] * self.lam[k];
                }
                let res = projected_residual(ocp, u[i], i, g);
                worst = worst.max(res);
                scale = scale.max((2.0 * ocp.r[i] * u[i]).abs());
            }
            for j in 0..nx {
                let mut s = 2.0 * ocp.q[j] * (x[j] - ocp.goal[j]);
                for k in 0..nx {
                    s += fx[(k, j)] * self.lam[k];
                }
                self.lam_next[j] = s;
            }
            std::mem::swap(&mut self.lam, &mut self.lam_next);
            self.add_multiplier_terms(ocp, t);
        }
        worst / scale
    }

    /// λ += Σ_{j at t} C_jᵀ ν_j.
    fn add_multiplier_terms(&mut self, ocp: &Ocp, t: usize) {
        let nx = self.nx;
        let chain = &ocp.model.chain;
        for (k, c) in ocp.constraints.iter().enumerate() {
            if c.step != t {
                continue;
            }
            let (o, d) = (self.offset[k], c.dim());
            c.jacobian(chain, &self.traj.xs[t * nx..(t + 1) * nx], &mut self.cjac);
            for i in 0..nx {
                for r in 0..d {
                    self.lam[i] += self.cjac[(r, i)] * self.mult[o + r];
                }
            }
        }
    }

    /// The closed-loop first-order measure: max_t,i of the stationarity
    /// residual of g_t = Q_u,t + Q_uν,t δν, the gradient of the Lagrangian
    /// with respect to u_t at the multipliers ν + δν, as the backward pass
    /// computes it (V'_x carried by the Riccati sweep with its feedback, not
    /// by the open-loop adjoint F_xᵀλ). At a KKT point k = 0, V_x = λ and
    /// g = ∇_u ℒ = 0; away from one, g ≠ 0 somewhere. Its point is numerical:
    /// on chain5 ‖∂x_N/∂u_0‖ ≈ 1e18, so the open-loop adjoint multiplies the
    /// rounding of ν by that and is noise (≈ 1e19 here, for any solver),
    /// while the Riccati sweep, stabilised by its gains, stays accurate.
    /// Same torque-limit rule and scaling as [`Ddp::stationarity`].
    pub(super) fn closed_loop_stationarity(&self, ocp: &Ocp) -> f64 {
        let (nu, m) = (self.nu, self.m);
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 1.0;
        for t in 0..self.steps {
            let u = &self.traj.us[t * nu..(t + 1) * nu];
            for i in 0..nu {
                let mut g = self.qu_all[t * nu + i];
                for a in 0..m {
                    g += self.quv_all[t][(i, a)] * self.dmult[a];
                }
                let res = projected_residual(ocp, u[i], i, g);
                worst = worst.max(res);
                scale = scale.max((2.0 * ocp.r[i] * u[i]).abs());
            }
        }
        worst / scale
    }
}
