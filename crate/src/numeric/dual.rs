//! Forward-mode dual numbers with `K` directions, generic over the inner
//! scalar so that they nest: `Dual<Dual<f64, 1>, K>` carries, for one seed
//! direction j, the mixed second derivatives ∂²f/∂z_k∂z_j for all k.
//!
//! A value is `re + Σ_k eps[k] ε_k` with ε_k ε_l = 0. The rules are the usual
//! ones: (a, da)(b, db) = (ab, a db + b da), sin(a, da) = (sin a, cos a · da).
//! Everything lives on the stack (`[T; K]`), so a derivative evaluation never
//! allocates; that is why we carry our own type rather than a crate whose
//! derivative storage is heap-backed or optional.

use super::real::Real;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<T, const K: usize> {
    pub re: T,
    pub eps: [T; K],
}

impl<T: Real, const K: usize> Dual<T, K> {
    /// The variable `z_k = v` seeded in direction `k`.
    #[inline]
    pub fn var(v: T, k: usize) -> Self {
        let mut eps = [T::zero(); K];
        eps[k] = T::one();
        Dual { re: v, eps }
    }
    #[inline]
    pub fn constant(v: T) -> Self {
        Dual {
            re: v,
            eps: [T::zero(); K],
        }
    }
    /// Chain rule for a scalar function with value `f` and derivative `df`.
    #[inline]
    fn chain(&self, f: T, df: T) -> Self {
        let mut eps = self.eps;
        for e in eps.iter_mut() {
            *e *= df;
        }
        Dual { re: f, eps }
    }
}

impl<const K: usize> Dual<Dual<f64, 1>, K> {
    /// The variables x seeded for column j of a Hessian: outer direction i
    /// on x_i for every i, the inner one on x_j alone, so that a function's
    /// `eps[i].eps[0]` is ∂²f/∂x_i∂x_j. Entries of `out` beyond x are left.
    pub fn hessian_column(x: &[f64], j: usize, out: &mut [Self]) {
        for (i, (o, &v)) in out.iter_mut().zip(x).enumerate() {
            let inner = if i == j {
                Dual::var(v, 0)
            } else {
                Dual::constant(v)
            };
            *o = Dual::var(inner, i);
        }
    }
}

impl<T: Real, const K: usize> Add for Dual<T, K> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}
impl<T: Real, const K: usize> AddAssign for Dual<T, K> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        self.re += o.re;
        for (a, b) in self.eps.iter_mut().zip(o.eps.iter()) {
            *a += *b;
        }
    }
}
impl<T: Real, const K: usize> Sub for Dual<T, K> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self -= o;
        self
    }
}
impl<T: Real, const K: usize> SubAssign for Dual<T, K> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        self.re -= o.re;
        for (a, b) in self.eps.iter_mut().zip(o.eps.iter()) {
            *a -= *b;
        }
    }
}
impl<T: Real, const K: usize> Mul for Dual<T, K> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut eps = [T::zero(); K];
        for ((e, a), b) in eps.iter_mut().zip(self.eps.iter()).zip(o.eps.iter()) {
            *e = self.re * *b + o.re * *a;
        }
        Dual {
            re: self.re * o.re,
            eps,
        }
    }
}
impl<T: Real, const K: usize> MulAssign for Dual<T, K> {
    #[inline]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl<T: Real, const K: usize> Div for Dual<T, K> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        // (a/b)' = (a' b - a b') / b² = (a' - (a/b) b') / b
        let inv = T::one() / o.re;
        let q = self.re * inv;
        let mut eps = [T::zero(); K];
        for ((e, a), b) in eps.iter_mut().zip(self.eps.iter()).zip(o.eps.iter()) {
            *e = (*a - q * *b) * inv;
        }
        Dual { re: q, eps }
    }
}
impl<T: Real, const K: usize> Neg for Dual<T, K> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        let mut eps = self.eps;
        for e in eps.iter_mut() {
            *e = -*e;
        }
        Dual { re: -self.re, eps }
    }
}
impl<T: Real, const K: usize> Mul<f64> for Dual<T, K> {
    type Output = Self;
    #[inline]
    fn mul(self, s: f64) -> Self {
        let mut eps = self.eps;
        for e in eps.iter_mut() {
            *e = *e * s;
        }
        Dual {
            re: self.re * s,
            eps,
        }
    }
}
impl<T: Real, const K: usize> Add<f64> for Dual<T, K> {
    type Output = Self;
    #[inline]
    fn add(mut self, s: f64) -> Self {
        self.re = self.re + s;
        self
    }
}

impl<T: Real, const K: usize> Real for Dual<T, K> {
    #[inline]
    fn cst(v: f64) -> Self {
        Dual::constant(T::cst(v))
    }
    #[inline]
    fn re(&self) -> f64 {
        self.re.re()
    }
    #[inline]
    fn sin(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c)
    }
    #[inline]
    fn sqrt(self) -> Self {
        let r = self.re.sqrt();
        self.chain(r, T::cst(0.5) / r)
    }
    #[inline]
    fn cos(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_quotient_and_trig_rules() {
        // f(x, y) = sin(x) * y / (1 + x²) at (0.7, -1.3)
        let (x0, y0) = (0.7, -1.3);
        let x = Dual::<f64, 2>::var(x0, 0);
        let y = Dual::<f64, 2>::var(y0, 1);
        let f = x.sin() * y / (x * x + 1.0);
        let fx = |x: f64, y: f64| x.sin() * y / (1.0 + x * x);
        let h = 1e-6;
        let dfx = (fx(x0 + h, y0) - fx(x0 - h, y0)) / (2.0 * h);
        let dfy = (fx(x0, y0 + h) - fx(x0, y0 - h)) / (2.0 * h);
        assert!((f.re - fx(x0, y0)).abs() < 1e-15);
        assert!((f.eps[0] - dfx).abs() < 1e-8);
        assert!((f.eps[1] - dfy).abs() < 1e-8);
    }

    #[test]
    fn nested_duals_give_second_derivatives() {
        // g(x, y) = cos(x y); ∂²g/∂x∂y = -sin(xy) - xy cos(xy)
        let (x0, y0) = (0.4, 1.1);
        type D1 = Dual<f64, 1>;
        // outer directions (x, y); inner seeds direction y.
        let x = Dual::<D1, 2>::var(D1::constant(x0), 0);
        let y = Dual::<D1, 2>::var(D1::var(y0, 0), 1);
        let g = (x * y).cos();
        let xy = x0 * y0;
        let gxy = -xy.sin() - xy * xy.cos();
        let gyy = -x0 * x0 * xy.cos();
        assert!((g.eps[0].eps[0] - gxy).abs() < 1e-14);
        assert!((g.eps[1].eps[0] - gyy).abs() < 1e-14);
    }
}
