//! The augmented-Lagrangian treatment of equality constraints on states (the
//! hard terminal condition and via-points), shared by DDP and the adjoint
//! method (Hestenes 1969, Powell 1969; as used in ALTRO, Howell, Jackson &
//! Manchester 2019).
//!
//! The inner solver minimises
//!
//! ```text
//!     J_A = J + Σ_j [ ν_jᵀ c_j(x_{t_j}) + ½ ρ ‖c_j(x_{t_j})‖² ]
//! ```
//!
//! and the outer loop updates ν_j ← ν_j + ρ c_j, raising ρ by `growth` when
//! the violation did not fall below `shrink` times its previous value. At a
//! converged inner solve, ∇J + Σ Cᵀ(ν + ρc) = 0, so ν + ρc are the KKT
//! multipliers of the constrained problem.
//!
//! The path rows g(x_t) ≥ 0 (t = 1 … N) add Rockafellar's (1973) term
//! ψ = (1/2ρ)[max(0, μ − ρg)² − μ²] each, with ∇ψ = −w∇g and
//! ∇²ψ = ρ∇g∇gᵀ − w∇²g where w = max(0, μ − ρg) > 0 (constant elsewhere),
//! and the update μ ← w. Their share of the violation is |min(g, μ/ρ)|,
//! zero exactly at g ≥ 0, μ ≥ 0, μg = 0 (LANCELOT's measure).

use crate::model::MAX_STATE;
use crate::numeric::maxima::{max_nan, positive_part};
use crate::problem::path::MAX_PATH_ROWS;
use crate::problem::Ocp;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(default)]
pub struct AlSettings {
    /// Initial penalty ρ₀. Default 10.
    pub rho0: f64,
    /// Factor by which ρ grows when the violation stalls. Default 10.
    pub growth: f64,
    /// Largest ρ. Default 1e8: beyond, the inner problem is too ill-conditioned.
    pub rho_max: f64,
    /// Required ratio of successive violations to keep ρ. Default 0.25.
    pub shrink: f64,
}

impl Default for AlSettings {
    fn default() -> Self {
        AlSettings {
            rho0: 10.0,
            growth: 10.0,
            rho_max: 1e8,
            shrink: 0.25,
        }
    }
}

#[derive(Clone, Debug)]
pub struct AugmentedLagrangian {
    pub settings: AlSettings,
    /// ν, one entry per constraint row in the order of `ocp.constraints`.
    pub nu: Vec<f64>,
    pub rho: f64,
    /// μ ≥ 0 of the path rows, flat (N + 1) · P (step 0's unused).
    pub mu: Vec<f64>,
    /// Path rows per step P.
    p: usize,
    /// Row offset of each constraint in `nu`.
    offset: Vec<usize>,
    last_violation: f64,
    jac: DMatrix<f64>,
    hess: DMatrix<f64>,
}

impl AugmentedLagrangian {
    pub fn new(ocp: &Ocp, settings: AlSettings) -> Self {
        let mut offset = Vec::with_capacity(ocp.constraints.len());
        let mut o = 0;
        for c in &ocp.constraints {
            offset.push(o);
            o += c.dim();
        }
        let nx = ocp.nx();
        AugmentedLagrangian {
            settings,
            nu: vec![0.0; o],
            mu: vec![0.0; (ocp.steps + 1) * ocp.path_rows()],
            p: ocp.path_rows(),
            rho: settings.rho0,
            offset,
            last_violation: f64::INFINITY,
            jac: DMatrix::zeros(nx, nx),
            hess: DMatrix::zeros(nx, nx),
        }
    }

    /// Whether any constraint or path row sits at step `t`.
    pub fn active_at(&self, ocp: &Ocp, t: usize) -> bool {
        (self.p > 0 && t >= 1) || ocp.constraints.iter().any(|c| c.step == t)
    }

    /// w = max(0, μ − ρg) of step t's path rows at g.
    fn path_weight(&self, t: usize, r: usize, g: f64) -> f64 {
        positive_part(self.mu[t * self.p + r] - self.rho * g)
    }

    /// Σ_j [ν_jᵀ c_j + ½ ρ ‖c_j‖²] over constraints at step `t`, state `x`.
    pub fn stage_penalty(&self, ocp: &Ocp, t: usize, x: &[f64]) -> f64 {
        let mut buf = [0.0; MAX_STATE];
        let mut s = 0.0;
        for (k, c) in ocp.constraints.iter().enumerate() {
            if c.step != t {
                continue;
            }
            let m = c.dim();
            c.eval(&ocp.model, x, &mut buf[..m]);
            for r in 0..m {
                s += self.nu[self.offset[k] + r] * buf[r] + 0.5 * self.rho * buf[r] * buf[r];
            }
        }
        if self.p > 0 && t >= 1 {
            let mut g = [0.0; MAX_PATH_ROWS];
            ocp.path_eval(t, x, &mut g);
            for (r, &g) in g[..self.p].iter().enumerate() {
                let (w, mu) = (self.path_weight(t, r, g), self.mu[t * self.p + r]);
                s += (w * w - mu * mu) / (2.0 * self.rho);
            }
        }
        s
    }

    /// Σ over all steps with constraints or path rows, in step order.
    pub fn penalty(&self, ocp: &Ocp, xs: &[f64]) -> f64 {
        let nx = ocp.nx();
        let mut s = 0.0;
        for t in 0..=ocp.steps {
            if self.active_at(ocp, t) {
                s += self.stage_penalty(ocp, t, &xs[t * nx..(t + 1) * nx]);
            }
        }
        s
    }

    /// max over the path rows of |min(g, μ/ρ)| at the states `xs`.
    pub fn path_residual(&self, ocp: &Ocp, xs: &[f64]) -> f64 {
        path_residual(ocp, xs, &self.mu, self.rho)
    }

    /// The path multipliers the penalty acts with at `xs`: w per row.
    pub fn path_multipliers(&self, ocp: &Ocp, xs: &[f64]) -> Vec<f64> {
        let mut w = self.mu.clone();
        path_update(ocp, xs, self.rho, &mut w);
        w
    }

    /// Adds the gradient Cᵀ(ν + ρc) and Hessian ρ CᵀC + Σ_r (ν + ρc)_r ∇²c_r
    /// of the step-`t` penalty at `x` into `lx` and `lxx`.
    pub fn add_derivatives(
        &mut self,
        ocp: &Ocp,
        t: usize,
        x: &[f64],
        lx: &mut [f64],
        lxx: &mut DMatrix<f64>,
    ) {
        let nx = ocp.nx();
        let plant = &ocp.model;
        let mut c_val = [0.0; MAX_STATE];
        let mut w = [0.0; MAX_STATE];
        for (k, c) in ocp.constraints.iter().enumerate() {
            if c.step != t {
                continue;
            }
            let m = c.dim();
            c.eval(plant, x, &mut c_val[..m]);
            c.jacobian(plant, x, &mut self.jac);
            for r in 0..m {
                w[r] = self.nu[self.offset[k] + r] + self.rho * c_val[r];
            }
            for a in 0..nx {
                let mut g = 0.0;
                for r in 0..m {
                    g += self.jac[(r, a)] * w[r];
                }
                lx[a] += g;
                for b in 0..nx {
                    let mut h = 0.0;
                    for r in 0..m {
                        h += self.jac[(r, a)] * self.jac[(r, b)];
                    }
                    lxx[(a, b)] += self.rho * h;
                }
            }
            c.weighted_hessian(plant, x, &w[..m], &mut self.hess);
            for a in 0..nx {
                for b in 0..nx {
                    lxx[(a, b)] += self.hess[(a, b)];
                }
            }
        }
        if self.p == 0 || t == 0 {
            return;
        }
        let (mut g, mut gj) = ([0.0; MAX_PATH_ROWS], [0.0; MAX_PATH_ROWS * MAX_STATE]);
        ocp.path_jacobian(t, x, &mut g, &mut gj);
        let mut w = [0.0; MAX_PATH_ROWS];
        for r in 0..self.p {
            w[r] = self.path_weight(t, r, g[r]);
            if w[r] == 0.0 {
                continue;
            }
            let gr = &gj[r * nx..(r + 1) * nx];
            for a in 0..nx {
                lx[a] -= w[r] * gr[a];
                for b in 0..nx {
                    lxx[(a, b)] += self.rho * gr[a] * gr[b];
                }
            }
        }
        if w[..self.p].iter().any(|&v| v > 0.0) {
            for v in &mut w[..self.p] {
                *v = -*v;
            }
            ocp.path_weighted_hessian(t, x, &w[..self.p], &mut self.hess);
            for a in 0..nx {
                for b in 0..nx {
                    lxx[(a, b)] += self.hess[(a, b)];
                }
            }
        }
    }

    /// Outer update after an inner solve ending at states `xs`:
    /// ν ← ν + ρ c, and ρ ← min(growth·ρ, ρ_max) if the violation did not
    /// shrink enough. Returns the violation max |c|.
    pub fn update(&mut self, ocp: &Ocp, xs: &[f64]) -> f64 {
        let nx = ocp.nx();
        let mut buf = [0.0; MAX_STATE];
        let mut viol: f64 = 0.0;
        for (k, c) in ocp.constraints.iter().enumerate() {
            let m = c.dim();
            c.eval(
                &ocp.model,
                &xs[c.step * nx..(c.step + 1) * nx],
                &mut buf[..m],
            );
            for r in 0..m {
                self.nu[self.offset[k] + r] += self.rho * buf[r];
                viol = viol.max(buf[r].abs());
            }
        }
        viol = viol.max(self.path_residual(ocp, xs));
        path_update(ocp, xs, self.rho, &mut self.mu);
        if viol > self.settings.shrink * self.last_violation {
            self.rho = (self.rho * self.settings.growth).min(self.settings.rho_max);
        }
        self.last_violation = viol;
        viol
    }
}

/// max over the path rows of |min(g, μ/ρ)| at the states `xs`, μ flat
/// (N + 1) · P: the rows' share of an augmented-Lagrangian violation (module
/// doc). NaN if any g is.
pub fn path_residual(ocp: &Ocp, xs: &[f64], mu: &[f64], rho: f64) -> f64 {
    let p = ocp.path_rows();
    let mut worst: f64 = 0.0;
    ocp.each_path_step(xs, |t, g| {
        for (r, &g) in g.iter().enumerate() {
            let v = if g.is_nan() {
                g
            } else {
                g.min(mu[t * p + r] / rho)
            };
            worst = max_nan(worst, v.abs());
        }
    });
    worst
}

/// μ ← max(0, μ − ρg) at every path row of the states `xs`.
pub fn path_update(ocp: &Ocp, xs: &[f64], rho: f64, mu: &mut [f64]) {
    let p = ocp.path_rows();
    ocp.each_path_step(xs, |t, g| {
        for (m, &g) in mu[t * p..(t + 1) * p].iter_mut().zip(g) {
            *m = positive_part(*m - rho * g);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::preset;

    #[test]
    fn derivatives_match_differences_of_the_penalty() {
        let mut p = preset("seed").unwrap();
        p.via_points.push(crate::problem::ViaPoint {
            time: 1.0,
            target: crate::problem::ViaTarget::EndEffector { x: 0.5, y: 1.2 },
        });
        let ocp = p.discretise().unwrap();
        let mut al = AugmentedLagrangian::new(&ocp, AlSettings::default());
        al.nu = vec![0.3, -0.7];
        let t = 100;
        let x = [0.4, 0.9, 0.1, -0.2];
        let mut lx = vec![0.0; 4];
        let mut lxx = DMatrix::zeros(4, 4);
        al.add_derivatives(&ocp, t, &x, &mut lx, &mut lxx);
        let h = 1e-5;
        for a in 0..4 {
            let mut xp = x;
            let mut xm = x;
            xp[a] += h;
            xm[a] -= h;
            let fd = (al.stage_penalty(&ocp, t, &xp) - al.stage_penalty(&ocp, t, &xm)) / (2.0 * h);
            assert!(
                (fd - lx[a]).abs() < 1e-6 * (1.0 + fd.abs()),
                "{a}: {fd} {}",
                lx[a]
            );
            let mut gp = vec![0.0; 4];
            let mut gm = vec![0.0; 4];
            let mut tmp = DMatrix::zeros(4, 4);
            al.add_derivatives(&ocp, t, &xp, &mut gp, &mut tmp);
            al.add_derivatives(&ocp, t, &xm, &mut gm, &mut tmp);
            for b in 0..4 {
                let fd = (gp[b] - gm[b]) / (2.0 * h);
                assert!((fd - lxx[(b, a)]).abs() < 1e-5 * (1.0 + fd.abs()));
            }
        }
    }
}
