//! Second-order forward mode: a number carrying its value, gradient and
//! Hessian with respect to `K` directions, f ≈ re + gᵀδ + ½ δᵀHδ.
//!
//! One evaluation in `Dual2` gives the whole K × K Hessian of every output,
//! where nested first-order duals (`Dual<Dual<f64, 1>, K>`) need K passes that
//! each recompute the value and gradient. The Hessian is symmetric, so only
//! its upper triangle is stored, packed row by row in `P = K(K+1)/2` entries
//! (stable Rust cannot compute P from K, so it is a second parameter, checked
//! in debug builds). The rules (e.g. Griewank & Walther, *Evaluating
//! Derivatives*, 2008, ch. 13, Taylor arithmetic in several directions):
//!
//! ```text
//!   (a b)'' = a H_b + b H_a + g_a g_bᵀ + g_b g_aᵀ
//!   φ(a)''  = φ'(a) H_a + φ''(a) g_a g_aᵀ
//!   q = a/b: q'' = (H_a − q H_b − g_q g_bᵀ − g_b g_qᵀ) / b,  g_q = (g_a − q g_b)/b
//! ```
//!
//! Everything is on the stack, so evaluation never allocates.

use super::real::Real;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual2<const K: usize, const P: usize> {
    pub re: f64,
    pub g: [f64; K],
    /// Upper triangle of the Hessian, row-major: (i, j ≥ i) at [`Dual2::index`].
    pub h: [f64; P],
}

impl<const K: usize, const P: usize> Dual2<K, P> {
    /// The variable `z_k = v` seeded in direction `k`.
    #[inline]
    pub fn var(v: f64, k: usize) -> Self {
        let mut d = Self::constant(v);
        d.g[k] = 1.0;
        d
    }
    #[inline]
    pub fn constant(v: f64) -> Self {
        debug_assert_eq!(P, K * (K + 1) / 2);
        Dual2 {
            re: v,
            g: [0.0; K],
            h: [0.0; P],
        }
    }
    /// Position of Hessian entry (i, j), i ≤ j, in the packed triangle.
    #[inline]
    pub fn index(i: usize, j: usize) -> usize {
        debug_assert!(i <= j && j < K);
        i * (2 * K + 1 - i) / 2 + (j - i)
    }
    /// Hessian entry (i, j) for any order of i and j.
    #[inline]
    pub fn hess(&self, i: usize, j: usize) -> f64 {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        self.h[Self::index(a, b)]
    }
    /// φ(self) for a scalar function with value f, φ' = d1 and φ'' = d2.
    #[inline]
    fn chain(&self, f: f64, d1: f64, d2: f64) -> Self {
        let mut r = Self::constant(f);
        let mut p = 0;
        for i in 0..K {
            r.g[i] = d1 * self.g[i];
            let gi = d2 * self.g[i];
            for j in i..K {
                r.h[p] = d1 * self.h[p] + gi * self.g[j];
                p += 1;
            }
        }
        r
    }
}

impl<const K: usize, const P: usize> Add for Dual2<K, P> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}
impl<const K: usize, const P: usize> AddAssign for Dual2<K, P> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        self.re += o.re;
        for (a, b) in self.g.iter_mut().zip(o.g.iter()) {
            *a += *b;
        }
        for (a, b) in self.h.iter_mut().zip(o.h.iter()) {
            *a += *b;
        }
    }
}
impl<const K: usize, const P: usize> Sub for Dual2<K, P> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self -= o;
        self
    }
}
impl<const K: usize, const P: usize> SubAssign for Dual2<K, P> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        self.re -= o.re;
        for (a, b) in self.g.iter_mut().zip(o.g.iter()) {
            *a -= *b;
        }
        for (a, b) in self.h.iter_mut().zip(o.h.iter()) {
            *a -= *b;
        }
    }
}
impl<const K: usize, const P: usize> Mul for Dual2<K, P> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut r = Self::constant(self.re * o.re);
        let mut p = 0;
        for i in 0..K {
            r.g[i] = self.re * o.g[i] + o.re * self.g[i];
            let (ai, bi) = (self.g[i], o.g[i]);
            for j in i..K {
                r.h[p] = self.re * o.h[p] + o.re * self.h[p] + ai * o.g[j] + bi * self.g[j];
                p += 1;
            }
        }
        r
    }
}
impl<const K: usize, const P: usize> MulAssign for Dual2<K, P> {
    #[inline]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl<const K: usize, const P: usize> Div for Dual2<K, P> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        let q = self.re * inv;
        let mut r = Self::constant(q);
        for i in 0..K {
            r.g[i] = (self.g[i] - q * o.g[i]) * inv;
        }
        let mut p = 0;
        for i in 0..K {
            let (qi, bi) = (r.g[i], o.g[i]);
            for j in i..K {
                r.h[p] = (self.h[p] - q * o.h[p] - qi * o.g[j] - bi * r.g[j]) * inv;
                p += 1;
            }
        }
        r
    }
}
impl<const K: usize, const P: usize> Neg for Dual2<K, P> {
    type Output = Self;
    #[inline]
    fn neg(mut self) -> Self {
        self.re = -self.re;
        for a in self.g.iter_mut() {
            *a = -*a;
        }
        for a in self.h.iter_mut() {
            *a = -*a;
        }
        self
    }
}
impl<const K: usize, const P: usize> Mul<f64> for Dual2<K, P> {
    type Output = Self;
    #[inline]
    fn mul(mut self, s: f64) -> Self {
        self.re *= s;
        for a in self.g.iter_mut() {
            *a *= s;
        }
        for a in self.h.iter_mut() {
            *a *= s;
        }
        self
    }
}
impl<const K: usize, const P: usize> Add<f64> for Dual2<K, P> {
    type Output = Self;
    #[inline]
    fn add(mut self, s: f64) -> Self {
        self.re += s;
        self
    }
}

impl<const K: usize, const P: usize> Real for Dual2<K, P> {
    #[inline]
    fn cst(v: f64) -> Self {
        Dual2::constant(v)
    }
    #[inline]
    fn re(&self) -> f64 {
        self.re
    }
    #[inline]
    fn sin(self) -> Self {
        let (s, c) = crate::trig::sin_cos(self.re);
        self.chain(s, c, -s)
    }
    #[inline]
    fn cos(self) -> Self {
        let (s, c) = crate::trig::sin_cos(self.re);
        self.chain(c, -s, -c)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = crate::trig::sin_cos(self.re);
        (self.chain(s, c, -s), self.chain(c, -s, -c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type D = Dual2<2, 3>;

    #[test]
    fn packed_index_walks_the_upper_triangle_in_order() {
        let mut p = 0;
        for i in 0..5 {
            for j in i..5 {
                assert_eq!(Dual2::<5, 15>::index(i, j), p);
                p += 1;
            }
        }
    }

    #[test]
    fn hessian_of_a_rational_trigonometric_function() {
        // f(x, y) = sin(x) y / (1 + x²) − cos(x y), Hessian by central differences.
        let f = |x: f64, y: f64| x.sin() * y / (1.0 + x * x) - (x * y).cos();
        let (x0, y0) = (0.7, -1.3);
        let (x, y) = (D::var(x0, 0), D::var(y0, 1));
        let v = x.sin() * y / (x * x + 1.0) - (x * y).cos();
        let h = 1e-4;
        let fd = |i: usize, j: usize| {
            let e = |k: usize| if k == 0 { (h, 0.0) } else { (0.0, h) };
            let (a, b) = (e(i), e(j));
            (f(x0 + a.0 + b.0, y0 + a.1 + b.1)
                - f(x0 + a.0 - b.0, y0 + a.1 - b.1)
                - f(x0 - a.0 + b.0, y0 - a.1 + b.1)
                + f(x0 - a.0 - b.0, y0 - a.1 - b.1))
                / (4.0 * h * h)
        };
        assert!((v.re - f(x0, y0)).abs() < 1e-15);
        for i in 0..2 {
            for j in 0..2 {
                assert!((v.hess(i, j) - fd(i, j)).abs() < 1e-6, "H{i}{j}");
            }
        }
    }
}
