//! The scalar interface the dynamics are written against.
//!
//! The rigid-body code is generic over [`Real`] so that one implementation
//! serves plain evaluation (`f64`) and forward-mode automatic differentiation
//! ([`crate::diff::Dual`], possibly nested for second derivatives).

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number, or a number carrying derivatives alongside its value.
pub trait Real:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + Add<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// A constant: all derivative parts are zero.
    fn cst(v: f64) -> Self;
    /// The plain value, derivatives dropped.
    fn re(&self) -> f64;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// √x for x > 0 (at 0 its derivative is infinite).
    fn sqrt(self) -> Self;
    /// `(sin x, cos x)`; one call so duals share the work.
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    #[inline]
    fn zero() -> Self {
        Self::cst(0.0)
    }
    #[inline]
    fn one() -> Self {
        Self::cst(1.0)
    }
}

impl Real for f64 {
    #[inline]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline]
    fn re(&self) -> f64 {
        *self
    }
    #[inline]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        super::trig::sin_cos(self)
    }
}
