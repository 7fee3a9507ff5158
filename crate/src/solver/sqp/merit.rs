//! Merit functions for the line search, with c = (defects c_t, via-point
//! and terminal residuals h_j, path residuals s − g) and y = (λ, ν, μ) their
//! multipliers. A path row g ≥ 0 enters with a slack s ≥ 0 as g − s = 0
//! (Gill, Murray, Saunders & Wright 1986; SNOPT's merit): s is reset at
//! each iteration to the merit's minimiser max(0, g − μ/ρ) (max(0, g)
//! while ρ = 0) and moves to the QP's max(0, g + Gδx) along the step, so
//! that ∇(s − g) p = −(s − g) as for the equalities and every formula
//! below holds for the residual s − g with multiplier μ.
//!
//! * [`MeritKind::AugmentedLagrangian`] (the default; Schittkowski 1981,
//!   1983, the line search of NLPQL; Gill, Murray, Saunders & Wright 1986 in
//!   NPSOL):
//!   φ(z, y) = J(z) + yᵀc(z) + ½ ρ ‖c(z)‖², searched jointly in
//!   (z, y) along (p, y⁺ − y), y⁺ the QP multipliers. With ∇c p = −c
//!   its slope is Dφ = ∇Jᵀp + (y⁺ − 2y)ᵀc − ρ‖c‖². Being smooth and built on
//!   the Lagrangian that the QP models to second order, it accepts full
//!   Newton steps near a solution (no Maratos effect).
//! * [`MeritKind::L1`] (Han 1977, Powell 1978; Nocedal & Wright 2006, §18.3):
//!   φ(z) = J(z) + μ ‖c(z)‖₁ with Dφ = ∇Jᵀp − μ ‖c‖₁ exactly.
//!
//! Here the costates scale like 1/dt (λ ~ 10⁴ on the presets), so μ must be
//! ~10⁴ and the ℓ1 merit rejects most full steps because of the defects'
//! second-order terms, even with the second-order correction: it is kept as
//! an option and for comparison.
//!
//! Both penalties are non-decreasing and raised, when needed, so that p is a
//! descent direction (N&W eq. 18.36 and its analogue):
//!
//! ```text
//!   ℓ1:  μ ≥ 1.1 ‖y⁺‖_∞  and  μ ≥ (∇Jᵀp + ½ max(pᵀHp, 0)) / (½ ‖c‖₁)
//!        ⇒ Dφ ≤ −½ μ ‖c‖₁ − ½ max(pᵀHp, 0)
//!   AL:  ρ ≥ 2 (∇Jᵀp + (y⁺ − 2y)ᵀc + ½ max(pᵀHp, 0)) / ‖c‖²
//!        ⇒ Dφ ≤ −|∇Jᵀp + (y⁺ − 2y)ᵀc| − max(pᵀHp, 0) when that bracket is positive
//! ```

use super::riccati::LqProblem;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(rename_all = "kebab-case")]
pub enum MeritKind {
    AugmentedLagrangian,
    L1,
}

/// The merit function and its penalty parameter (μ or ρ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Merit {
    pub kind: MeritKind,
    pub penalty: f64,
}

/// The multipliers along the search: y + α (y⁺ − y).
pub struct Multipliers<'a> {
    pub lam: &'a [f64],
    pub nu: &'a [f64],
    pub mu: &'a [f64],
    pub lam_qp: &'a [f64],
    pub nu_qp: &'a [f64],
    pub mu_qp: &'a [f64],
}

impl Multipliers<'_> {
    fn max_qp(&self) -> f64 {
        self.lam_qp
            .iter()
            .chain(self.nu_qp)
            .chain(self.mu_qp)
            .fold(0.0f64, |a, b| a.max(b.abs()))
    }
    /// Σ (a y + b y⁺)ᵀ c over defects d, constraint values c and path
    /// residuals e.
    fn dot(&self, a: f64, b: f64, d: &[f64], c: &[f64], e: &[f64]) -> f64 {
        let mut s = 0.0;
        for i in 0..d.len() {
            s += (a * self.lam[i] + b * self.lam_qp[i]) * d[i];
        }
        for i in 0..c.len() {
            s += (a * self.nu[i] + b * self.nu_qp[i]) * c[i];
        }
        for i in 0..e.len() {
            s += (a * self.mu[i] + b * self.mu_qp[i]) * e[i];
        }
        s
    }
}

fn norms(d: &[f64], c: &[f64], e: &[f64]) -> (f64, f64) {
    let l1 = d.iter().chain(c).chain(e).map(|v| v.abs()).sum();
    let l2sq = d.iter().chain(c).chain(e).map(|v| v * v).sum();
    (l1, l2sq)
}

impl Merit {
    pub fn new(kind: MeritKind) -> Self {
        Merit { kind, penalty: 0.0 }
    }

    /// φ at a point of cost `j`, defects `d`, constraint values `c` and path
    /// residuals `e`, with the multipliers at step length `alpha`.
    pub fn value(&self, j: f64, r: [&[f64]; 3], y: &Multipliers, alpha: f64) -> f64 {
        let [d, c, e] = r;
        let (l1, l2sq) = norms(d, c, e);
        match self.kind {
            MeritKind::L1 => j + self.penalty * l1,
            MeritKind::AugmentedLagrangian => {
                j + y.dot(1.0 - alpha, alpha, d, c, e) + 0.5 * self.penalty * l2sq
            }
        }
    }

    /// Raises the penalty as needed and returns the slope Dφ along the QP step
    /// p = (dx, du) at the linearisation `lq` (its c = (d, c_val, path_res)), with the
    /// QP's Hessian including the regularisation `delta`.
    pub fn slope(
        &mut self,
        lq: &LqProblem,
        dx: &[f64],
        du: &[f64],
        y: &Multipliers,
        delta: f64,
    ) -> f64 {
        let (grad, curv) = model_terms(lq, dx, du, delta);
        let (l1, l2sq) = norms(&lq.d, &lq.c_val, &lq.path_res);
        match self.kind {
            MeritKind::L1 => {
                let mut mu = self.penalty.max(1.1 * y.max_qp());
                if l1 > 0.0 {
                    let need = (grad + 0.5 * curv.max(0.0)) / (0.5 * l1);
                    if need > mu {
                        mu = 1.1 * need;
                    }
                }
                self.penalty = mu;
                grad - mu * l1
            }
            MeritKind::AugmentedLagrangian => {
                let x = grad + y.dot(-2.0, 1.0, &lq.d, &lq.c_val, &lq.path_res);
                if l2sq > 0.0 {
                    let need = 2.0 * (x + 0.5 * curv.max(0.0)) / l2sq;
                    if need > self.penalty {
                        self.penalty = need;
                    }
                }
                x - self.penalty * l2sq
            }
        }
    }
}

/// (∇Jᵀp, pᵀ(H + δI)p) of the QP model.
fn model_terms(lq: &LqProblem, dx: &[f64], du: &[f64], delta: f64) -> (f64, f64) {
    let (n, nx) = (lq.steps, lq.nx);
    // An arm's stage sums with k = n_x + n_u = 3 · links fixed for every
    // link count (`crate::links!`), so that their dot products unroll (the
    // same sums in the same order); a character's sizes at run time.
    let (mut grad, mut curv) = if crate::numeric::arm_sizes(nx, lq.nu) {
        crate::links!(lq.nu, |_N, _NX, K, _NX2| stage_terms::<K>(
            lq, dx, du, delta
        ))
    } else {
        stage_terms::<0>(lq, dx, du, delta)
    };
    let xn = &dx[n * nx..];
    let h_n = lq.h_n.as_slice();
    for a in 0..nx {
        grad += lq.g_n[a] * xn[a];
        let mut s = delta * xn[a];
        for b in 0..nx {
            s += h_n[a + b * nx] * xn[b];
        }
        curv += xn[a] * s;
    }
    (grad, curv)
}

/// The stages' part of [`model_terms`], k = `K` (0: n_x + n_u at run time).
#[inline(always)]
fn stage_terms<const K: usize>(lq: &LqProblem, dx: &[f64], du: &[f64], delta: f64) -> (f64, f64) {
    let (n, nx, nu) = (lq.steps, lq.nx, lq.nu);
    let k = if K == 0 {
        nx + nu
    } else {
        crate::numeric::trip::<K>(nx + nu)
    };
    let mut grad = 0.0;
    let mut curv = 0.0;
    let mut z = [0.0; 3 * crate::model::MAX_LINKS];
    for t in 0..n {
        z[..nx].copy_from_slice(&dx[t * nx..(t + 1) * nx]);
        z[nx..k].copy_from_slice(&du[t * nu..(t + 1) * nu]);
        // Row a of H_t read as its column a (contiguous; H_t is symmetric,
        // and Σ_ab z_a H_ab z_b is the same sum either way): nalgebra's
        // checked, strided (a, b) indexing cost more than the arithmetic.
        let h = lq.h[t].as_slice();
        for a in 0..k {
            grad += lq.g[t * k + a] * z[a];
            let mut s = delta * z[a];
            for (hab, zb) in h[a * k..(a + 1) * k].iter().zip(&z[..k]) {
                s += hab * zb;
            }
            curv += z[a] * s;
        }
    }
    (grad, curv)
}
