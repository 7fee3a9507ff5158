//! The derivatives a solver takes of a plant's step F_t, chosen in one
//! place: an arm's by [`super::step`] (the closed form of the Euler schemes,
//! duals for RK4), a character's by duals through its whole step
//! ([`super::tree`]). Same names and meaning as [`super::step`], with the
//! step index t that selects a character's phase.

use super::step;
pub use super::step::PairOut;
use super::tree;
use crate::model::Plant;
use nalgebra::DMatrix;

/// F_t(x, u), F_x and F_u at (x, u); `fx` is nx × nx and `fu` nx × nu.
pub fn jacobian(
    p: &Plant,
    t: usize,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    match p {
        Plant::Chain(d) => step::jacobian(d, x, u, next, fx, fu),
        Plant::Character(c) => tree::jacobian(c, t, x, u, next, fx, fu),
    }
}

/// Σ_i w_i ∇²_zz F_t,i at z = (x, u), exactly symmetric.
pub fn weighted_hessian(
    p: &Plant,
    t: usize,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
) {
    match p {
        Plant::Chain(d) => step::weighted_hessian(d, x, u, w, h),
        Plant::Character(c) => tree::weighted_hessian(c, t, x, u, w, h),
    }
}

/// [`jacobian`] and [`weighted_hessian`] at one (x, u).
#[allow(clippy::too_many_arguments)]
pub fn jacobian_and_weighted_hessian(
    p: &Plant,
    t: usize,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
    h: &mut DMatrix<f64>,
) {
    match p {
        Plant::Chain(d) => step::jacobian_and_weighted_hessian(d, x, u, w, next, fx, fu, h),
        Plant::Character(c) => tree::jacobian_and_weighted_hessian(c, t, x, u, w, next, fx, fu, h),
    }
}

/// Whether [`jacobian_and_weighted_hessian2`] runs a two-lane kernel
/// ([`step::has_stage_pairs`]): an arm's Euler schemes natively.
pub fn has_stage_pairs(p: &Plant) -> bool {
    p.chain().is_some_and(step::has_stage_pairs)
}

/// [`jacobian_and_weighted_hessian`] at the stages t and t + 1 at once
/// ([`step::jacobian_and_weighted_hessian2`]).
pub fn jacobian_and_weighted_hessian2(
    p: &Plant,
    t: usize,
    x: [&[f64]; 2],
    u: [&[f64]; 2],
    w: [&[f64]; 2],
    out: PairOut,
) {
    match p {
        Plant::Chain(d) => step::jacobian_and_weighted_hessian2(d, x, u, w, out),
        Plant::Character(_) => {
            let PairOut { next, fx, fu, h } = out;
            for (l, (((next, fx), fu), h)) in next.into_iter().zip(fx).zip(fu).zip(h).enumerate() {
                jacobian_and_weighted_hessian(p, t + l, x[l], u[l], w[l], next, fx, fu, h);
            }
        }
    }
}
