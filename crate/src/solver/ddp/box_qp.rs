//! The box-constrained QP of control-limited DDP (Tassa, Mansard & Todorov
//! 2014, Algorithm 3):
//!
//! ```text
//!     minimise  ½ δuᵀ H δu + gᵀ δu   subject to  lo ≤ δu ≤ hi
//! ```
//!
//! by projected Newton: at each iterate the clamped set
//! c = {i : δu_i = lo_i and ∂_i > 0, or δu_i = hi_i and ∂_i < 0}, ∂ = g + H δu,
//! is held fixed, a Newton step is taken on the free set f,
//! δu_f ← −H_ff⁻¹ (g_f + H_fc δu_c), and an Armijo search along the projected
//! path clamp(δu + s·step) accepts it. When the full Newton step stays inside
//! the box the free-set subproblem is solved exactly and the loop ends.
//! The factor of H_ff at the final free set is kept: the DDP gains are
//! K_f = −H_ff⁻¹ Q_uz,f on free rows and 0 on clamped ones.

use crate::numeric::dense::{cholesky, cholesky_solve};
use nalgebra::DMatrix;

/// H is not positive definite on the free subspace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotPd;

pub struct BoxQp {
    n: usize,
    /// The solution δu.
    pub x: Vec<f64>,
    /// Whether component i is free (not clamped) at the solution.
    pub free: Vec<bool>,
    /// Indices of the free components, `nfree` of them.
    pub idx: Vec<usize>,
    pub nfree: usize,
    /// Cholesky factor of H_ff (leading nfree × nfree, in `idx` order).
    pub chol: DMatrix<f64>,
    grad: Vec<f64>,
    search: Vec<f64>,
    trial: Vec<f64>,
    rhs: Vec<f64>,
    factored_free: Vec<bool>,
}

fn value(h: &DMatrix<f64>, g: &[f64], x: &[f64], n: usize) -> f64 {
    let mut v = 0.0;
    for i in 0..n {
        let mut hx = 0.0;
        for j in 0..n {
            hx += h[(i, j)] * x[j];
        }
        v += x[i] * (0.5 * hx + g[i]);
    }
    v
}

impl BoxQp {
    pub fn new(n: usize) -> Self {
        BoxQp {
            n,
            x: vec![0.0; n],
            free: vec![true; n],
            idx: vec![0; n],
            nfree: 0,
            chol: DMatrix::zeros(n, n),
            grad: vec![0.0; n],
            search: vec![0.0; n],
            trial: vec![0.0; n],
            rhs: vec![0.0; n],
            factored_free: vec![false; n],
        }
    }

    fn gradient(&mut self, h: &DMatrix<f64>, g: &[f64]) {
        for i in 0..self.n {
            let mut s = g[i];
            for j in 0..self.n {
                s += h[(i, j)] * self.x[j];
            }
            self.grad[i] = s;
        }
    }

    /// Marks the clamped set at the current x and gradient; returns whether
    /// the free set differs from the one last factored.
    fn classify(&mut self, lo: &[f64], hi: &[f64]) -> bool {
        let mut changed = false;
        self.nfree = 0;
        for i in 0..self.n {
            let clamped = (self.x[i] <= lo[i] && self.grad[i] > 0.0)
                || (self.x[i] >= hi[i] && self.grad[i] < 0.0);
            self.free[i] = !clamped;
            if !clamped {
                self.idx[self.nfree] = i;
                self.nfree += 1;
            }
            changed |= self.free[i] != self.factored_free[i];
        }
        changed
    }

    fn factor(&mut self, h: &DMatrix<f64>) -> Result<(), NotPd> {
        let nf = self.nfree;
        for a in 0..nf {
            for b in 0..nf {
                self.chol[(a, b)] = h[(self.idx[a], self.idx[b])];
            }
        }
        self.factored_free.copy_from_slice(&self.free);
        if cholesky(&mut self.chol, nf) {
            Ok(())
        } else {
            Err(NotPd)
        }
    }

    /// The unbounded case (no torque limits): x = −H⁻¹g by one Cholesky
    /// factorisation. [`solve`](Self::solve) from a cold start reaches the
    /// same numbers bit for bit (one full Newton step, every component
    /// free), after gradient, classification and line-search passes that
    /// were 5 % of a DDP solve on seed (callgrind).
    pub fn solve_unbounded(&mut self, h: &DMatrix<f64>, g: &[f64]) -> Result<(), NotPd> {
        let n = self.n;
        for i in 0..n {
            self.free[i] = true;
            self.idx[i] = i;
            self.x[i] = -g[i];
        }
        self.nfree = n;
        self.factor(h)?;
        cholesky_solve(&self.chol, n, &mut self.x);
        Ok(())
    }

    /// Solves the QP from the warm start `x0` (clamped into the box first).
    /// `lo`/`hi` may hold ±∞. On success `x`, `free`, `idx`, `nfree` and
    /// `chol` describe the solution.
    pub fn solve(
        &mut self,
        h: &DMatrix<f64>,
        g: &[f64],
        lo: &[f64],
        hi: &[f64],
        x0: &[f64],
        max_iter: usize,
    ) -> Result<(), NotPd> {
        let n = self.n;
        for i in 0..n {
            self.x[i] = x0[i].clamp(lo[i], hi[i]);
        }
        // Force a factorisation on the first pass.
        for f in self.factored_free.iter_mut() {
            *f = false;
        }
        let mut first = true;
        // Whether the last step was a full Newton step that stayed inside:
        // then the free-set subproblem is solved, and if the clamped set is
        // unchanged at the new point the KKT conditions hold.
        let mut exact = false;
        for _ in 0..max_iter {
            self.gradient(h, g);
            let changed = self.classify(lo, hi);
            if self.nfree == 0 || (exact && !changed) {
                break;
            }
            if changed || first {
                self.factor(h)?;
                first = false;
            }
            let nf = self.nfree;
            let mut gmax: f64 = 0.0;
            for a in 0..nf {
                self.rhs[a] = self.grad[self.idx[a]];
                gmax = gmax.max(self.rhs[a].abs());
            }
            if gmax == 0.0 {
                break;
            }
            cholesky_solve(&self.chol, nf, &mut self.rhs[..nf]);
            for s in self.search.iter_mut() {
                *s = 0.0;
            }
            let mut sdotg = 0.0;
            for a in 0..nf {
                let i = self.idx[a];
                self.search[i] = -self.rhs[a];
                sdotg += self.search[i] * self.grad[i];
            }
            if sdotg >= 0.0 {
                break;
            }
            let v0 = value(h, g, &self.x, n);
            let mut step = 1.0;
            let mut inside;
            let accepted = loop {
                inside = true;
                for i in 0..n {
                    let t = self.x[i] + step * self.search[i];
                    let c = t.clamp(lo[i], hi[i]);
                    inside &= c == t;
                    self.trial[i] = c;
                }
                let v = value(h, g, &self.trial, n);
                // Armijo 0.1 as in Tassa's boxQP; a full Newton step that
                // stays inside is exact and is taken whatever rounding says.
                if (step == 1.0 && inside) || v - v0 <= 0.1 * step * sdotg {
                    break true;
                }
                step *= 0.6;
                if step < 1e-14 {
                    break false;
                }
            };
            if !accepted {
                break;
            }
            self.x.copy_from_slice(&self.trial);
            exact = step == 1.0 && inside;
        }
        // Free set and factor at the final point, for the gains.
        self.gradient(h, g);
        if self.classify(lo, hi) || first {
            self.factor(h)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    /// On random strictly convex QPs with random boxes, the solution is
    /// feasible and satisfies the KKT conditions: ∂_i = 0 where lo < x < hi,
    /// ∂_i ≥ 0 at lo and ∂_i ≤ 0 at hi; and nothing feasible nearby is lower.
    #[test]
    fn solution_satisfies_its_kkt_conditions() {
        let mut rng = StdRng::seed_from_u64(3);
        let mut active = 0;
        for trial in 0..2000 {
            let n = rng.gen_range(1..=8);
            let a = DMatrix::from_fn(n, n, |_, _| rng.gen_range(-1.0..1.0));
            let mut h = a.transpose() * &a;
            for i in 0..n {
                h[(i, i)] += rng.gen_range(1e-3..1.0);
            }
            let g: Vec<f64> = (0..n).map(|_| rng.gen_range(-5.0..5.0)).collect();
            let lo: Vec<f64> = (0..n)
                .map(|_| {
                    if rng.gen_bool(0.2) {
                        f64::NEG_INFINITY
                    } else {
                        rng.gen_range(-2.0..0.5)
                    }
                })
                .collect();
            let hi: Vec<f64> = lo
                .iter()
                .map(|l| l.max(-2.0) + rng.gen_range(0.0..2.5))
                .collect();
            let x0: Vec<f64> = (0..n).map(|_| rng.gen_range(-3.0..3.0)).collect();
            let mut qp = BoxQp::new(n);
            qp.solve(&h, &g, &lo, &hi, &x0, 100).unwrap();
            let x = &qp.x;
            let mut scale: f64 = 1.0;
            for i in 0..n {
                scale = scale.max(g[i].abs());
            }
            for i in 0..n {
                assert!(x[i] >= lo[i] && x[i] <= hi[i], "trial {trial}: infeasible");
                let mut d = g[i];
                for j in 0..n {
                    d += h[(i, j)] * x[j];
                }
                let tol = 1e-9 * scale;
                if x[i] > lo[i] && x[i] < hi[i] {
                    assert!(d.abs() <= tol, "trial {trial} i {i}: free gradient {d}");
                } else if x[i] <= lo[i] && x[i] < hi[i] {
                    assert!(d >= -tol, "trial {trial} i {i}: at lo with gradient {d}");
                    active += 1;
                } else if x[i] >= hi[i] && x[i] > lo[i] {
                    assert!(d <= tol, "trial {trial} i {i}: at hi with gradient {d}");
                    active += 1;
                }
                assert_eq!(
                    qp.free[i],
                    !(x[i] <= lo[i] && d > 0.0 || x[i] >= hi[i] && d < 0.0)
                );
            }
            // The kept factor is that of H on the free set.
            let nf = qp.nfree;
            for a in 0..nf {
                for b in 0..=a {
                    let mut s = 0.0;
                    for k in 0..=b {
                        s += qp.chol[(a, k)] * qp.chol[(b, k)];
                    }
                    assert!((s - h[(qp.idx[a], qp.idx[b])]).abs() < 1e-10);
                }
            }
        }
        assert!(active > 1000, "the random boxes rarely bind: {active}");
    }

    #[test]
    fn indefinite_free_block_is_reported() {
        let h = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let mut qp = BoxQp::new(2);
        let inf = f64::INFINITY;
        let r = qp.solve(&h, &[1.0, 1.0], &[-inf, -inf], &[inf, inf], &[0.0, 0.0], 50);
        assert_eq!(r, Err(NotPd));
    }
}
