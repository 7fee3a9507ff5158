//! Two stages at once: the scalar type the closed-form dynamics
//! (`diff::planar`) are written against, and its two-lane form.
//!
//! Every stage of a linearisation is independent of the others, so the
//! pair-term kernel can run on two stages in lockstep: one [`F64x2`] holds the same quantity at stage t in
//! lane 0 and at stage t + 1 in lane 1. The lane-wise +, −, ×, ÷ and
//! negation are the IEEE-754 operations of `f64`, so each lane computes
//! exactly the bits that the one-stage (`f64`) instance computes for its
//! stage; what changes is that the two stages share every instruction
//! (`mulpd` for two `mulsd`; `f64x2.mul` in wasm) instead of the compiler
//! finding a little parallelism inside one stage.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// What the lane-generic kernels need of their scalar: the field operations,
/// constants, and sin/cos. Every [`crate::diff::Real`] (`f64`, the duals) is
/// one, with `splat` its constant.
pub trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// `v` in every lane.
    fn splat(v: f64) -> Self;
    /// `(sin x, cos x)` lane by lane, by [`super::trig::sin_cos`] for `f64`.
    fn lane_sin_cos(self) -> (Self, Self);
}

impl<T: super::real::Real> Lane for T {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        T::cst(v)
    }
    #[inline(always)]
    fn lane_sin_cos(self) -> (Self, Self) {
        self.sin_cos()
    }
}

/// One f64 per stage of a pair of stages (see the module doc): `wide`'s
/// f64x2, a 128-bit vector (SSE2 natively, simd128 in wasm), so that the
/// pair stays in one register and every operation is one packed
/// instruction; as a plain `[f64; 2]` LLVM's SLP vectoriser packed about
/// half of them and the two-stage kernel cost as much as two one-stage calls
/// (callgrind, chain5 SQP).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F64x2(wide::f64x2);

impl F64x2 {
    /// Lane 0 from `a`, lane 1 from `b`.
    #[inline(always)]
    pub fn new(a: f64, b: f64) -> Self {
        F64x2(wide::f64x2::new([a, b]))
    }
    #[inline(always)]
    pub fn lanes(self) -> [f64; 2] {
        self.0.to_array()
    }
}

macro_rules! lanewise {
    ($tr:ident, $f:ident, $tra:ident, $fa:ident) => {
        impl $tr for F64x2 {
            type Output = F64x2;
            #[inline(always)]
            fn $f(self, o: F64x2) -> F64x2 {
                F64x2(self.0.$f(o.0))
            }
        }
        impl $tra for F64x2 {
            #[inline(always)]
            fn $fa(&mut self, o: F64x2) {
                *self = F64x2(self.0.$f(o.0));
            }
        }
    };
}
lanewise!(Add, add, AddAssign, add_assign);
lanewise!(Sub, sub, SubAssign, sub_assign);
lanewise!(Mul, mul, MulAssign, mul_assign);

impl Div for F64x2 {
    type Output = F64x2;
    #[inline(always)]
    fn div(self, o: F64x2) -> F64x2 {
        F64x2(self.0 / o.0)
    }
}

/// The sign bit flipped (wide: xor with −0.0), as `-x` on an f64.
impl Neg for F64x2 {
    type Output = F64x2;
    #[inline(always)]
    fn neg(self) -> F64x2 {
        F64x2(-self.0)
    }
}

impl Lane for F64x2 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x2(wide::f64x2::splat(v))
    }
    /// Lane by lane through the scalar routine: its quadrant selection is a
    /// branch per value, and one call per lane keeps its bits.
    #[inline(always)]
    fn lane_sin_cos(self) -> (Self, Self) {
        let [a, b] = self.lanes();
        let ((s0, c0), (s1, c1)) = (super::trig::sin_cos(a), super::trig::sin_cos(b));
        (F64x2::new(s0, s1), F64x2::new(c0, c1))
    }
}

/// Where a lane-generic kernel writes its results: `put(i, v)` stores v at
/// index i of one (column-major) slice per lane.
pub trait Sink<S> {
    fn put(&mut self, i: usize, v: S);
    /// Every entry to +0.
    fn clear(&mut self);
}

impl Sink<f64> for [f64] {
    #[inline(always)]
    fn put(&mut self, i: usize, v: f64) {
        self[i] = v;
    }
    #[inline(always)]
    fn clear(&mut self) {
        self.fill(0.0);
    }
}

impl Sink<F64x2> for [&mut [f64]; 2] {
    #[inline(always)]
    fn put(&mut self, i: usize, v: F64x2) {
        let [a, b] = v.lanes();
        self[0][i] = a;
        self[1][i] = b;
    }
    #[inline(always)]
    fn clear(&mut self) {
        self[0].fill(0.0);
        self[1].fill(0.0);
    }
}

/// Where a lane-generic kernel writes a matrix: `set(r, c, v)` stores v at
/// (r, c) of one matrix per lane. By (row, column) rather than by flat index:
/// with constant link counts both are constants after unrolling, and the
/// bounds checks of `DMatrix`'s indexing fold into a few, where a flat
/// index c·ld + r against the slice's length is a check per entry
/// (callgrind: +12 % in the Hessian kernel).
pub trait MatrixSink<S> {
    fn set(&mut self, r: usize, c: usize, v: S);
}

impl MatrixSink<f64> for nalgebra::DMatrix<f64> {
    #[inline(always)]
    fn set(&mut self, r: usize, c: usize, v: f64) {
        self[(r, c)] = v;
    }
}

/// Two column-major matrices with leading dimension `ld`, as slices of
/// exactly `ld · cols` entries: built with a constant size where the link
/// count is one, so that every index is a constant and no bounds check is
/// left (through `[&mut DMatrix; 2]` each store reloaded both matrices'
/// dimensions, since either could alias the other).
pub struct PairMatrix<'a> {
    pub ld: usize,
    pub m: [&'a mut [f64]; 2],
}

impl MatrixSink<F64x2> for PairMatrix<'_> {
    #[inline(always)]
    fn set(&mut self, r: usize, c: usize, v: F64x2) {
        let [a, b] = v.lanes();
        let i = c * self.ld + r;
        self.m[0][i] = a;
        self.m[1][i] = b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same bits, or both NaN: a NaN's sign and payload are not
    /// specified by IEEE-754 (x86's packed and scalar units give −NaN for
    /// 0/0, LLVM's constant folding +NaN), and no solve goes on with one.
    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// Each lane of every operation is the f64 operation on that lane, to
    /// the bit, on values with all kinds of exponents, signs and specials.
    #[test]
    fn lanes_are_the_scalar_operations() {
        let vals = [
            0.0,
            -0.0,
            1.0,
            -2.5,
            1e-310,
            3.7e300,
            std::f64::consts::PI,
            -1e-3,
            f64::INFINITY,
            f64::NAN,
        ];
        for &a in &vals {
            for &b in &vals {
                for &c in &vals {
                    let (x, y) = (F64x2::new(a, c), F64x2::new(b, a));
                    let ops: [(F64x2, f64, f64); 5] = [
                        (x + y, a + b, c + a),
                        (x - y, a - b, c - a),
                        (x * y, a * b, c * a),
                        (x / y, a / b, c / a),
                        (-x, -a, -c),
                    ];
                    for (v, l0, l1) in ops {
                        let [v0, v1] = v.lanes();
                        assert!(same(v0, l0) && same(v1, l1), "{a} {b} {c}: {v:?} {l0} {l1}");
                    }
                }
                let (s, co) = F64x2::new(a, b).lane_sin_cos();
                let ((s0, c0), (s1, c1)) = (
                    crate::numeric::trig::sin_cos(a),
                    crate::numeric::trig::sin_cos(b),
                );
                let ([s_0, s_1], [c_0, c_1]) = (s.lanes(), co.lanes());
                for (x, y) in [(s_0, s0), (s_1, s1), (c_0, c0), (c_1, c1)] {
                    assert!(same(x, y), "sin_cos {a} {b}: {x} {y}");
                }
            }
        }
    }
}
