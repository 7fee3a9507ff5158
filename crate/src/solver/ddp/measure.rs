//! The first-order optimality measure of the current iterate.

use super::Ddp;
use crate::numeric::maxima::max_nan;
use crate::problem::Ocp;
use crate::solver::kkt::projected_residual;

impl Ddp {
    /// The closed-loop first-order measure: max_t,i of the stationarity
    /// residual of g_t = Q_u,t + Q_uν,t δν, the gradient of the Lagrangian
    /// with respect to u_t at the multipliers ν + δν, as the backward pass
    /// computes it (V'_x carried by the Riccati sweep with its feedback, not
    /// by the open-loop adjoint F_xᵀλ). At a KKT point k = 0, V_x = λ and
    /// g = ∇_u ℒ = 0; away from one, g ≠ 0 somewhere. Its point is numerical:
    /// on chain5 ‖∂x_N/∂u_0‖ ≈ 1e18, so the open-loop adjoint multiplies the
    /// rounding of ν by that and is noise (≈ 1e19 here, for any solver),
    /// while the Riccati sweep, stabilised by its gains, stays accurate.
    /// At a torque limit only the part of the sign that would push further
    /// out counts; divided by max(1, max |2Ru|).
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
                worst = max_nan(worst, res);
                scale = max_nan(scale, (2.0 * ocp.r[i] * u[i]).abs());
            }
        }
        worst / scale
    }
}
