//! Limited-memory BFGS (Nocedal 1980; Liu & Nocedal 1989): the two-loop
//! recursion for d = −H g, with the m most recent pairs s_k = u_{k+1} − u_k,
//! y_k = g_{k+1} − g_k and the initial matrix H₀ = γI, γ = sᵀy / yᵀy of the
//! newest pair (Nocedal & Wright 2006, eq. 7.20): that scaling is what makes
//! the unit step a good first trial even though the problem's curvature
//! (2R plus ρ CᵀC) spans many orders of magnitude.

/// Pair storage, a ring buffer of flat vectors allocated once.
pub struct Lbfgs {
    len: usize,
    m: usize,
    s: Vec<f64>,
    y: Vec<f64>,
    rho: Vec<f64>,
    alpha: Vec<f64>,
    /// Index of the oldest pair and number of pairs stored.
    head: usize,
    count: usize,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Lbfgs {
    pub fn new(len: usize, memory: usize) -> Self {
        let m = memory.max(1);
        Lbfgs {
            len,
            m,
            s: vec![0.0; m * len],
            y: vec![0.0; m * len],
            rho: vec![0.0; m],
            alpha: vec![0.0; m],
            head: 0,
            count: 0,
        }
    }

    pub fn clear(&mut self) {
        self.head = 0;
        self.count = 0;
    }

    pub fn pairs(&self) -> usize {
        self.count
    }

    /// Stores (s, y) = (u_new − u_old, g_new − g_old) if the curvature is
    /// safely positive, sᵀy > 1e-10 ‖s‖‖y‖ (the update keeps H positive
    /// definite only then; skipping is the usual safeguard when the Wolfe
    /// condition could not be met, e.g. along a path bent by the bounds).
    /// Returns whether the pair was kept.
    pub fn push(&mut self, u_new: &[f64], u_old: &[f64], g_new: &[f64], g_old: &[f64]) -> bool {
        let slot = (self.head + self.count) % self.m;
        let (n, off) = (self.len, slot * self.len);
        let mut sy = 0.0;
        let mut ss = 0.0;
        let mut yy = 0.0;
        for i in 0..n {
            let s = u_new[i] - u_old[i];
            let y = g_new[i] - g_old[i];
            sy += s * y;
            ss += s * s;
            yy += y * y;
        }
        let safe = sy > 1e-10 * (ss * yy).sqrt();
        if !safe {
            return false;
        }
        for i in 0..n {
            self.s[off + i] = u_new[i] - u_old[i];
            self.y[off + i] = g_new[i] - g_old[i];
        }
        self.rho[slot] = 1.0 / sy;
        if self.count < self.m {
            self.count += 1;
        } else {
            self.head = (self.head + 1) % self.m;
        }
        true
    }

    /// d = −H g by the two-loop recursion, with H₀ = γI. Without pairs, γ = 1
    /// (the caller scales the first step).
    pub fn direction(&mut self, g: &[f64], d: &mut [f64]) {
        let n = self.len;
        d[..n].copy_from_slice(&g[..n]);
        for k in (0..self.count).rev() {
            let slot = (self.head + k) % self.m;
            let s = &self.s[slot * n..(slot + 1) * n];
            let y = &self.y[slot * n..(slot + 1) * n];
            let a = self.rho[slot] * dot(s, d);
            self.alpha[slot] = a;
            for i in 0..n {
                d[i] -= a * y[i];
            }
        }
        if self.count > 0 {
            let slot = (self.head + self.count - 1) % self.m;
            let y = &self.y[slot * n..(slot + 1) * n];
            let gamma = 1.0 / (self.rho[slot] * dot(y, y));
            for v in d.iter_mut() {
                *v *= gamma;
            }
        }
        for k in 0..self.count {
            let slot = (self.head + k) % self.m;
            let s = &self.s[slot * n..(slot + 1) * n];
            let y = &self.y[slot * n..(slot + 1) * n];
            let b = self.rho[slot] * dot(y, d);
            let a = self.alpha[slot];
            for i in 0..n {
                d[i] += (a - b) * s[i];
            }
        }
        for v in d.iter_mut() {
            *v = -*v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a quadratic ½uᵀAu, L-BFGS with exact line searches generates
    /// conjugate directions (scaled H₀ = γI only changes their lengths), so
    /// it terminates in n steps; and H satisfies the newest secant equation.
    #[test]
    fn terminates_on_a_quadratic_and_satisfies_the_secant_equation() {
        let a = [[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]];
        let mul = |v: &[f64]| -> Vec<f64> {
            (0..3)
                .map(|i| (0..3).map(|j| a[i][j] * v[j]).sum())
                .collect()
        };
        let mut l = Lbfgs::new(3, 5);
        let mut u = vec![1.0, -2.0, 0.5];
        let mut g = mul(&u);
        let mut d = vec![0.0; 3];
        for _ in 0..3 {
            l.direction(&g, &mut d);
            assert!(dot(&g, &d) < 0.0);
            let ad = mul(&d);
            let alpha = -dot(&g, &d) / dot(&d, &ad);
            let un: Vec<f64> = (0..3).map(|i| u[i] + alpha * d[i]).collect();
            let gn = mul(&un);
            assert!(l.push(&un, &u, &gn, &g));
            let (s, y): (Vec<f64>, Vec<f64>) = (0..3).map(|i| (un[i] - u[i], gn[i] - g[i])).unzip();
            let mut hy = vec![0.0; 3];
            l.direction(&y, &mut hy);
            for i in 0..3 {
                assert!((hy[i] + s[i]).abs() < 1e-12 * (1.0 + s[i].abs()));
            }
            u = un;
            g = gn;
        }
        assert!(g.iter().all(|v| v.abs() < 1e-12), "{g:?}");
    }
}
