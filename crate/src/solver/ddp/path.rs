//! The path rows g(x_t) ≥ 0 in DDP's augmented Lagrangian (as in ALTRO,
//! Howell, Jackson & Manchester 2019), in both phases: δν steps the
//! equality multipliers only, so μ stays fixed within a subproblem and
//! moves by the first-order update between them.
//!
//! Each row adds Rockafellar's (1973) term to ℒ_ρ,
//!
//! ```text
//!     ψ(g; μ, ρ) = (1/2ρ) [ max(0, μ − ρg)² − μ² ],
//!     ∇ψ = −w ∇g,   ∇²ψ = ρ ∇g ∇gᵀ − w ∇²g  where w = max(0, μ − ρg) > 0,
//! ```
//!
//! constant where w = 0; the update is μ ← w. The residual that the
//! violation counts is |min(g, μ/ρ)|: zero exactly when g ≥ 0, μ ≥ 0 and
//! μ g = 0 hold in the limit (the measure of Conn, Gould & Toint's
//! LANCELOT), so a row kept clear but still carrying a multiplier is not
//! yet converged.

use super::Ddp;
use crate::numeric::maxima::positive_part;
use crate::problem::Ocp;
use crate::solver::augmented;

impl Ddp {
    /// g, ∂g/∂x and w = max(0, μ − ρg) of step t's rows into `pval`,
    /// `pjac`, `pw`; whether any w is positive.
    fn path_rows_at(&mut self, ocp: &Ocp, x: &[f64], t: usize) -> bool {
        ocp.path_jacobian(t, x, &mut self.pval, &mut self.pjac);
        let mut any = false;
        for r in 0..self.p {
            let w = positive_part(self.pmult[t * self.p + r] - self.rho * self.pval[r]);
            self.pw[r] = w;
            any |= w > 0.0;
        }
        any
    }

    /// Adds step t's ψ terms into (qz, qzz) at the current iterate (the
    /// curvature −Σ w ∇²g only with the tensor terms, as DDP's own).
    pub(super) fn add_path(&mut self, ocp: &Ocp, t: usize) {
        let nx = self.nx;
        if self.p == 0 || t == 0 {
            return;
        }
        let mut xb = [0.0; crate::model::MAX_STATE];
        xb[..nx].copy_from_slice(&self.traj.xs[t * nx..(t + 1) * nx]);
        let x = &xb[..nx];
        if !self.path_rows_at(ocp, x, t) {
            return;
        }
        let nz = self.nz;
        let rho = self.rho;
        let qzz = self.qzz.as_mut_slice();
        for r in 0..self.p {
            let w = self.pw[r];
            if w == 0.0 {
                continue;
            }
            let g = &self.pjac[r * nx..(r + 1) * nx];
            for i in 0..nx {
                self.qz[i] -= w * g[i];
                for j in 0..nx {
                    qzz[j * nz + i] += rho * g[i] * g[j];
                }
            }
        }
        if self.tensor {
            for w in self.pw.iter_mut() {
                *w = -*w;
            }
            ocp.path_weighted_hessian(t, x, &self.pw, &mut self.chess);
            let qzz = self.qzz.as_mut_slice();
            for j in 0..nx {
                for i in 0..nx {
                    qzz[j * nz + i] += self.chess[(i, j)];
                }
            }
        }
    }

    /// Σ_r ψ(g_r) of step t at x, and (when `dx` is given) its slope
    /// −Σ w_r ∇g_r·δx.
    pub(super) fn path_merit(
        &mut self,
        ocp: &Ocp,
        t: usize,
        x: &[f64],
        dx: Option<&[f64]>,
    ) -> (f64, f64) {
        let nx = self.nx;
        if self.p == 0 || t == 0 {
            return (0.0, 0.0);
        }
        let (mut value, mut slope) = (0.0, 0.0);
        match dx {
            Some(dx) => {
                self.path_rows_at(ocp, x, t);
                for r in 0..self.p {
                    let g = &self.pjac[r * nx..(r + 1) * nx];
                    slope -= self.pw[r] * g.iter().zip(dx).map(|(a, b)| a * b).sum::<f64>();
                }
            }
            None => ocp.path_eval(t, x, &mut self.pval),
        }
        for r in 0..self.p {
            let mu = self.pmult[t * self.p + r];
            let w = positive_part(mu - self.rho * self.pval[r]);
            value += (w * w - mu * mu) / (2.0 * self.rho);
        }
        (value, slope)
    }

    /// μ ← max(0, μ − ρg) at every step's rows.
    pub(super) fn path_update(&mut self, ocp: &Ocp) {
        augmented::path_update(ocp, &self.traj.xs, self.rho, &mut self.pmult);
    }

    /// max over the rows of |min(g, μ/ρ)| at the current iterate.
    pub(super) fn path_residual(&self, ocp: &Ocp) -> f64 {
        augmented::path_residual(ocp, &self.traj.xs, &self.pmult, self.rho)
    }

    /// The multipliers the current iterate's stationarity holds with:
    /// w = max(0, μ − ρg) per row (flat (N + 1) · P).
    pub(super) fn path_multipliers(&self, ocp: &Ocp) -> Vec<f64> {
        let mut w = self.pmult.clone();
        augmented::path_update(ocp, &self.traj.xs, self.rho, &mut w);
        w
    }
}
