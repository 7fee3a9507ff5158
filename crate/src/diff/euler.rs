//! The Euler schemes' F, F_x and F_u from q̈ and its derivatives
//! [A B] = ∂q̈/∂(x, u): the last stage of both Jacobians (the closed form of
//! `planar`, the inverse-dynamics duals of `step`), written once over the
//! lane type so that one stage and two share it.

use crate::model::discrete::Discrete;
use crate::model::Integrator;
use crate::numeric::lanes::{Lane, Sink};

/// The loop bound over the links of a kernel that `crate::links!`
/// instantiated with capacity `N` ([`crate::numeric::trip`]): natively
/// N = n, so every loop has a constant trip count, unrolls and keeps the
/// small arrays in registers.
#[inline(always)]
pub(super) fn link_count<const N: usize>(d: &Discrete) -> usize {
    crate::numeric::trip::<N>(d.n())
}

/// F, F_x and F_u of an Euler scheme from q̈ and [A B] = ∂q̈/∂(x, u) by rows
/// (`ab[i][k]`, k over (x, u)) at (x, u), for one stage (`S` = `f64`) or
/// two (`numeric::lanes`): `fx`, `fu` column-major with leading dimension 2n.
/// Natively inlined by force, as the kernels that call it.
#[cfg_attr(not(target_arch = "wasm32"), inline(always))]
pub(super) fn assemble_affine<S: Lane, O: Sink<S> + ?Sized, const K: usize, const N: usize>(
    d: &Discrete,
    x: &[S],
    qdd: &[S; N],
    ab: &[[S; K]; N],
    next: &mut O,
    fx: &mut O,
    fu: &mut O,
) {
    let (n, dt) = (link_count::<N>(d), S::splat(d.dt));
    let nx = 2 * n;
    // Column-major slices: element indexing of a `DMatrix` (and its
    // `fill`) cost more than the assembly's arithmetic here.
    fx.clear();
    fu.clear();
    d.advance(x, qdd, next);
    let (zero, one) = (S::splat(0.0), S::splat(1.0));
    match d.integrator {
        Integrator::SemiImplicit => {
            // v = q̇ + dt q̈, q' = q + dt v: ∂v = [0 I] + dt [A B],
            // ∂q' = [I 0] + dt ∂v.
            for i in 0..n {
                for (k, &aik) in ab[i][..nx].iter().enumerate() {
                    let dv = dt * aik + if k == n + i { one } else { zero };
                    fx.put(k * nx + n + i, dv);
                    fx.put(k * nx + i, dt * dv + if k == i { one } else { zero });
                }
                for (j, &bij) in ab[i][nx..nx + n].iter().enumerate() {
                    let dv = dt * bij;
                    fu.put(j * nx + n + i, dv);
                    fu.put(j * nx + i, dt * dv);
                }
            }
        }
        _ => {
            // x' = x + dt [q̇; q̈].
            for i in 0..n {
                fx.put(i * nx + i, one);
                fx.put((n + i) * nx + i, dt);
                for (k, &aik) in ab[i][..nx].iter().enumerate() {
                    // The diagonal of the q̇ block is 1 + dt·a, added last.
                    let v = dt * aik;
                    fx.put(k * nx + n + i, if k == n + i { v + one } else { v });
                }
                for (j, &bij) in ab[i][nx..nx + n].iter().enumerate() {
                    fu.put(j * nx + n + i, dt * bij);
                }
            }
        }
    }
}
