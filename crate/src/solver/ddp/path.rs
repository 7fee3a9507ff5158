//! The path rows g(x_t) ≥ 0, and a character's stage rows h_t(x_t, u_t) ≥ 0
//! (below), in DDP's augmented Lagrangian (as in ALTRO,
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
use crate::error::Short;
use crate::numeric::maxima::{max_nan, positive_part};
use crate::problem::contact_force::MAX_STAGE_ROWS;
use crate::problem::Ocp;
use crate::solver::augmented;
use crate::solver::method::{Status, Trajectory};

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

/// The stage rows h_t(x_t, u_t) ≥ 0 of a character's stance (the contact
/// forces' normal and friction-cone rows, `problem/contact_force.rs`), with
/// the same ψ as the path rows but over (x, u): ∇ψ = −w ∇h, ∇²ψ ≈ ρ ∇h ∇hᵀ
/// (Gauss–Newton in DDP too: the −w∇²h of the contact dynamics, by
/// hyper-duals, costs several passes' time, and from an answer DDP converges
/// in fewer iterations without it), w = max(0, μ − ρh), μ ← w between
/// subproblems. h and ∂h/∂(x, u) are evaluated once per iterate
/// ([`Ddp::stage_linearise`]) and shared by the backward pass and the
/// slope; the weights follow μ and ρ when used.
impl Ddp {
    /// h_t and ∂h_t/∂(x, u) at every live step of the current iterate.
    pub(super) fn stage_linearise(&mut self, ocp: &Ocp) {
        let (nx, nu, s) = (self.nx, self.nu, self.s);
        if s == 0 {
            return;
        }
        let nzu = nx + nu;
        for t in 0..self.steps {
            let (x, u) = (
                &self.traj.xs[t * nx..(t + 1) * nx],
                &self.traj.us[t * nu..(t + 1) * nu],
            );
            ocp.stage_jacobian(
                t,
                x,
                u,
                &mut self.sval[t * s..(t + 1) * s],
                &mut self.sjac[t * s * nzu..(t + 1) * s * nzu],
            );
        }
    }

    /// w = max(0, μ − ρh) of step t's stage rows at the current iterate
    /// (`sw`); whether any is positive.
    fn stage_weights(&mut self, t: usize) -> bool {
        let mut any = false;
        for r in 0..self.s {
            let i = t * self.s + r;
            let w = positive_part(self.smult[i] - self.rho * self.sval[i]);
            self.sw[r] = w;
            any |= w > 0.0;
        }
        any
    }

    /// Adds step t's stage ψ terms into (qz, qu, qzz, qzu, quu).
    pub(super) fn add_stage(&mut self, ocp: &Ocp, t: usize) {
        let (nx, nu, nz, s) = (self.nx, self.nu, self.nz, self.s);
        if s == 0 || !ocp.stage_live(t) {
            return;
        }
        if !self.stage_weights(t) {
            return;
        }
        let nzu = nx + nu;
        let rho = self.rho;
        let (qz, qu) = (self.qz.as_mut_slice(), self.qu.as_mut_slice());
        let (qzz, qzu, quu) = (
            self.qzz.as_mut_slice(),
            self.qzu.as_mut_slice(),
            self.quu.as_mut_slice(),
        );
        for r in 0..s {
            let w = self.sw[r];
            if w == 0.0 {
                continue;
            }
            let row = &self.sjac[(t * s + r) * nzu..(t * s + r + 1) * nzu];
            let (hx, hu) = row.split_at(nx);
            for i in 0..nx {
                qz[i] -= w * hx[i];
                for j in 0..nx {
                    qzz[j * nz + i] += rho * hx[i] * hx[j];
                }
                for j in 0..nu {
                    qzu[j * nz + i] += rho * hx[i] * hu[j];
                }
            }
            for i in 0..nu {
                qu[i] -= w * hu[i];
                for j in 0..nu {
                    quu[j * nu + i] += rho * hu[i] * hu[j];
                }
            }
        }
    }

    /// The slope −Σ_r w_r (∂h/∂x δx + ∂h/∂u δu) of step t's stage ψ at the
    /// current iterate.
    pub(super) fn stage_slope(&mut self, ocp: &Ocp, t: usize, dx: &[f64], du: &[f64]) -> f64 {
        let (nx, nu, s) = (self.nx, self.nu, self.s);
        if s == 0 || !ocp.stage_live(t) {
            return 0.0;
        }
        if !self.stage_weights(t) {
            return 0.0;
        }
        let nzu = nx + nu;
        let mut slope = 0.0;
        for r in 0..s {
            let row = &self.sjac[(t * s + r) * nzu..(t * s + r + 1) * nzu];
            let d: f64 = row[..nx].iter().zip(dx).map(|(a, b)| a * b).sum::<f64>()
                + row[nx..].iter().zip(du).map(|(a, b)| a * b).sum::<f64>();
            slope -= self.sw[r] * d;
        }
        slope
    }

    /// Σ_t Σ_r ψ(h_r) of the trial minus that of the current iterate.
    pub(super) fn stage_merit_change(&self, ocp: &Ocp) -> f64 {
        let (nx, nu, s) = (self.nx, self.nu, self.s);
        if s == 0 {
            return 0.0;
        }
        let mut h = [0.0; MAX_STAGE_ROWS];
        let mut d = 0.0;
        for t in (0..self.steps).filter(|&t| ocp.stage_live(t)) {
            ocp.stage_eval(
                t,
                &self.trial.xs[t * nx..(t + 1) * nx],
                &self.trial.us[t * nu..(t + 1) * nu],
                &mut h[..s],
            );
            for r in 0..s {
                let mu = self.smult[t * s + r];
                let a = positive_part(mu - self.rho * h[r]);
                let b = positive_part(mu - self.rho * self.sval[t * s + r]);
                d += (a - b) * (a + b) / (2.0 * self.rho);
            }
        }
        d
    }

    /// μ ← max(0, μ − ρh) at every live step's stage rows (h of the current
    /// iterate, which `stage_linearise` holds).
    pub(super) fn stage_update(&mut self) {
        for (m, &h) in self.smult.iter_mut().zip(&self.sval) {
            *m = positive_part(*m - self.rho * h);
        }
    }

    /// The stage multipliers the current iterate's stationarity holds
    /// with: w = max(0, μ − ρh) per row (flat N · S).
    pub(super) fn stage_multipliers(&self) -> impl Iterator<Item = f64> + '_ {
        (self.smult.iter().zip(&self.sval)).map(|(&m, &h)| positive_part(m - self.rho * h))
    }

    /// A character's DDP starts from a guess that meets the dynamics (an
    /// answer, e.g. the SQP's): single shooting keeps only the controls of
    /// the keyframed sketch, whose rollout falls over (a lamp not pushed
    /// off in stance drops through the ground in flight), and from there
    /// the iterations crawl. The test is the guess's own one-step defects
    /// |F(x_t, u_t) − x_{t+1}| ≤ 1e-6 (1 + max |x|), not its rollout, which
    /// multiplies an answer's 1e-9 defects by the flight's sensitivity.
    pub(super) fn check_feasible_start(&self, ocp: &Ocp, guess: &Trajectory) -> Result<(), Status> {
        let xs = &guess.xs;
        if xs.len() != self.traj.xs.len() {
            return Ok(());
        }
        let scale = xs.iter().fold(1.0f64, |a, v| max_nan(a, v.abs()));
        let off = ocp.violations(xs, &guess.us).dynamics;
        if off <= 1e-6 * scale {
            return Ok(());
        }
        Err(Status::Stalled(format!(
            "a character's DDP needs a guess that meets the dynamics (e.g. the SQP's answer): \
             this one's defects reach {}",
            Short(off)
        )))
    }

    /// max over the stage rows of |min(h, μ/ρ)| at the current iterate.
    pub(super) fn stage_residual(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for (&m, &h) in self.smult.iter().zip(&self.sval) {
            worst = max_nan(worst, h.min(m / self.rho).abs());
        }
        worst
    }
}
