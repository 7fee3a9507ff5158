//! Σ_i w_i ∇²F_i for the two Euler schemes in closed form, from the planar
//! chain's Lagrangian in absolute angles: O(n²) scalar work with a handful
//! of n × n products, where second-order duals carry n(2n+1) Hessian
//! entries through every operation of Newton–Euler and of the mass matrix.
//!
//! The chain's pair terms (M, the bias, and the sines and cosines they are
//! built from) are `model::pair_terms`'s, the model's production dynamics.
//!
//! # The weighted Hessian
//!
//! For both Euler schemes Σ_i w_i ∇²F_i = ∇²(cᵀq̈) with c = dt·w_q̇
//! (explicit) or c = dt·w_q̇ + dt²·w_q (semi-implicit); see `diff::step`.
//! Differentiating ID(q, q̇, q̈(θ)) = u twice, with λ = M⁻¹c, θ = (q, q̇, u),
//! A = ∂q̈/∂θ and G = ∂(Mλ)/∂θ at fixed λ (non-zero in q only):
//!
//! ```text
//!     ∇²(cᵀq̈) = −∇²_θθ[λᵀ ID] − GᵀA − AᵀG          (λ, q̈ held fixed in ID)
//! ```
//!
//! With A_x = −M⁻¹ ∂ID/∂x, A_u = M⁻¹ and W = M⁻¹G_q that is
//!
//! ```text
//!     H_qq = −S_qq + Wᵀ ID_q + ID_qᵀ W     H_qq̇ = −S_qq̇ + Wᵀ ID_q̇     H_q̇q̇ = −S_q̇q̇
//!     H_uq = −W                            H_uq̇ = H_uu = 0
//! ```
//!
//! where S = λᵀID = μᵀQ, μ = Lλ, and the q-derivatives are Lᵀ(·)L of the
//! φ-derivatives. This is the identity of Carpentier & Mansard (2018,
//! "Analytical Derivatives of Rigid Body Dynamics Algorithms") taken to
//! second order; the test against the nested duals of `diff::step` holds it
//! to rounding for every link count and both schemes.
//!
//! # One stage or two
//!
//! The kernels are written once over a scalar `S`: `f64` for one stage, or
//! `F64x2` for two stages in the two lanes of a SIMD register
//! (`numeric::lanes`), which the SQP's linearisation uses natively
//! ([`weighted_hessian_euler2`]). Each lane then performs the one-stage
//! operations on its stage, so the two-stage outputs are the one-stage
//! bits (tested in `diff::step`).

use super::euler::link_count;
use crate::model::discrete::Discrete;
use crate::model::dynamics::{ldl_factor, ldl_substitute_rows, ldl_substitute_rows_reciprocal};
use crate::model::pair_terms::{congruence, factored_acceleration, pair_terms, PairTerms};
use crate::model::Integrator;
#[cfg(not(target_arch = "wasm32"))]
use crate::numeric::lanes::{F64x2, PairMatrix};
use crate::numeric::lanes::{Lane, MatrixSink, Sink};
use nalgebra::DMatrix;

/// Lane l of entry i is `v[l][i]`.
#[cfg(not(target_arch = "wasm32"))]
#[inline(always)]
fn interleave(v: [&[f64]; 2]) -> [F64x2; 2 * crate::model::MAX_LINKS] {
    let mut out = [F64x2::splat(0.0); 2 * crate::model::MAX_LINKS];
    for (o, (&a, &b)) in out.iter_mut().zip(v[0].iter().zip(v[1])) {
        *o = F64x2::new(a, b);
    }
    out
}

/// ∂ID/∂q and ∂ID/∂q̇ at fixed q̈ (row j: torque j), from the pair terms
/// and φ̈ = L q̈. With d = φ_j − φ_k in
///
/// ```text
///     Q_j = Σ_k A_jk [cos d · φ̈_k + sin d · φ̇_k²] + g B_j cos φ_j,
///     ∂Q_j/∂φ_j = −g B_j sin φ_j + Σ_{k≠j} A_jk (−sin d · φ̈_k + cos d · φ̇_k²),
///     ∂Q_j/∂φ_k = −A_jk (−sin d · φ̈_k + cos d · φ̇_k²)   (k ≠ j),
///     ∂Q_j/∂φ̇_k = 2 A_jk sin d · φ̇_k,
/// ```
///
/// and the q-derivatives are Lᵀ(·)L of these. Written into `id_p` and
/// `id_v`, which must come zeroed (the caller's arrays, not a returned
/// pair, for the reason of [`pair_terms`]).
#[inline(always)]
fn id_jacobian<S: Lane, const N: usize>(
    n: usize,
    g: f64,
    pair: &PairTerms<S, N>,
    acc: &[S; N],
    id_p: &mut [[S; N]; N],
    id_v: &mut [[S; N]; N],
) {
    let PairTerms {
        a,
        b,
        s,
        om,
        cc,
        ss,
        ..
    } = pair;
    for j in 0..n {
        id_p[j][j] = S::splat(-g) * b[j] * s[j];
    }
    for j in 0..n {
        for k in j + 1..n {
            let (ajk, cjk, sjk) = (a[j][k], cc[j][k], ss[j][k]);
            let (wj, wk) = (om[j] * om[j], om[k] * om[k]);
            // Q_j's term in d = φ_j − φ_k, and Q_k's in −d.
            let e_jk = ajk * (-sjk * acc[k] + cjk * wk);
            let e_kj = ajk * (sjk * acc[j] + cjk * wj);
            id_p[j][j] += e_jk;
            id_p[j][k] -= e_jk;
            id_p[k][k] += e_kj;
            id_p[k][j] -= e_kj;
            id_v[j][k] = S::splat(2.0) * ajk * sjk * om[k];
            id_v[k][j] = S::splat(-2.0) * ajk * sjk * om[j];
        }
    }
    congruence(n, id_p);
    congruence(n, id_v);
}

/// F, F_x and F_u from q̈, M's LDLᵀ factors `m` and ∂ID/∂(q, q̇): by the
/// identity of Carpentier & Mansard (2018), [A B] = ∂q̈/∂(x, u) =
/// M⁻¹[−ID_q  −ID_q̇  I], one solve of 3n columns.
#[inline(always)]
fn assemble_jacobian<S: Lane, O: Sink<S> + ?Sized, const N: usize, const K: usize>(
    d: &Discrete,
    x: &[S],
    m: &[[S; N]; N],
    qdd: &[S; N],
    id_p: &[[S; N]; N],
    id_v: &[[S; N]; N],
    (next, fx, fu): JacobianSinks<O>,
) {
    let n = link_count::<N>(d);
    let mut ab = [[S::splat(0.0); K]; N];
    for i in 0..n {
        for k in 0..n {
            ab[i][k] = -id_p[i][k];
            ab[i][n + k] = -id_v[i][k];
        }
        ab[i][2 * n + i] = S::splat(1.0);
    }
    ldl_substitute_rows_reciprocal(n, m, &mut ab);
    super::euler::assemble_affine(d, x, qdd, &ab, next, fx, fu);
}

/// F, F_x and F_u of the explicit and semi-implicit Euler steps in closed
/// form: the pair terms, q̈ by one LDLᵀ of M, ∂ID/∂(q, q̇) in O(n²)
/// ([`id_jacobian`]) and one multi-column solve. F is `Discrete::step`'s
/// to the bit, and the Jacobians are those of
/// [`weighted_hessian_euler`] to the bit (the same operations).
pub(super) fn jacobian_euler<const N: usize, const K: usize>(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    (next, fx, fu): JacobianOut,
) {
    let n = link_count::<N>(d);
    let mut pair = PairTerms::new();
    let qdd = factored_acceleration::<f64, N>(&d.chain, x, u, &mut pair);
    // φ̈ = L q̈.
    let mut acc = [0.0; N];
    let mut sa = 0.0;
    for j in 0..n {
        sa += qdd[j];
        acc[j] = sa;
    }
    let (mut id_p, mut id_v) = ([[0.0; N]; N], [[0.0; N]; N]);
    id_jacobian(n, d.chain.gravity, &pair, &acc, &mut id_p, &mut id_v);
    let sinks = (next, fx.as_mut_slice(), fu.as_mut_slice());
    assemble_jacobian::<f64, [f64], N, K>(d, x, &pair.m, &qdd, &id_p, &id_v, sinks);
}

/// Where [`weighted_hessian_euler`] also writes F(x, u), F_x and F_u.
pub(super) type JacobianOut<'a> = (&'a mut [f64], &'a mut DMatrix<f64>, &'a mut DMatrix<f64>);

/// [`JacobianOut`] as the lane-generic kernels write it: F, then F_x and
/// F_u column-major (leading dimension 2n), one sink per output.
type JacobianSinks<'a, O> = (&'a mut O, &'a mut O, &'a mut O);

/// H = Σ_i w_i ∇²F_i(x, u) for the explicit and semi-implicit Euler steps,
/// ordered (q, q̇, u), for chains of at most N links; with `jac`, also F,
/// F_x and F_u (K = 3N columns of ∂q̈/∂(x, u)): A_x = −M⁻¹ ∂ID/∂x and
/// A_u = M⁻¹ from the same ∂ID/∂x and factors of M. Natively inlined by
/// force into `diff::step::euler_pair`.
#[cfg_attr(not(target_arch = "wasm32"), inline(always))]
pub(super) fn weighted_hessian_euler<const N: usize, const K: usize>(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
    jac: Option<JacobianOut>,
) {
    let jac = jac.map(|(next, fx, fu)| (next, fx.as_mut_slice(), fu.as_mut_slice()));
    hessian_lanes::<f64, [f64], _, N, K>(d, x, u, w, h, jac);
}

/// The outputs of `diff::step::jacobian_and_weighted_hessian2`: stage t in
/// element 0 and stage t + 1 in element 1 of each.
pub struct PairOut<'a> {
    pub next: [&'a mut [f64]; 2],
    pub fx: [&'a mut DMatrix<f64>; 2],
    pub fu: [&'a mut DMatrix<f64>; 2],
    pub h: [&'a mut DMatrix<f64>; 2],
}

/// [`weighted_hessian_euler`] with its Jacobians at two stages at once
/// (element l of each argument is stage l): each output the bits of the
/// one-stage call. Natively inlined by force into
/// `diff::step::jacobian_and_weighted_hessian2`.
#[cfg(not(target_arch = "wasm32"))]
#[cfg_attr(not(target_arch = "wasm32"), inline(always))]
pub(super) fn weighted_hessian_euler2<'a, const N: usize, const K: usize>(
    d: &Discrete,
    x: [&[f64]; 2],
    u: [&[f64]; 2],
    w: [&[f64]; 2],
    out: PairOut<'a>,
) {
    let n = link_count::<N>(d);
    let (xs, us, ws) = (interleave(x), interleave(u), interleave(w));
    // Exact lengths from the constant n (see `PairMatrix`).
    let (nx, k) = (2 * n, 3 * n);
    let exact = |m: [&'a mut DMatrix<f64>; 2], len: usize| -> [&'a mut [f64]; 2] {
        m.map(|m| &mut m.as_mut_slice()[..len])
    };
    let mut h = PairMatrix {
        ld: k,
        m: exact(out.h, k * k),
    };
    let mut fx = exact(out.fx, nx * nx);
    let mut fu = exact(out.fu, nx * n);
    let mut next = out.next.map(|v| &mut v[..nx]);
    hessian_lanes::<F64x2, [&mut [f64]; 2], _, N, K>(
        d,
        &xs[..2 * n],
        &us[..n],
        &ws[..2 * n],
        &mut h,
        Some((&mut next, &mut fx, &mut fu)),
    );
}

/// [`weighted_hessian_euler`] for one stage (`S` = `f64`) or two
/// (`F64x2`).
#[inline(always)]
fn hessian_lanes<
    S: Lane,
    O: Sink<S> + ?Sized,
    H: MatrixSink<S> + ?Sized,
    const N: usize,
    const K: usize,
>(
    d: &Discrete,
    x: &[S],
    u: &[S],
    w: &[S],
    h: &mut H,
    jac: Option<JacobianSinks<O>>,
) {
    let n = link_count::<N>(d);
    let (dt, g) = (d.dt, d.chain.gravity);
    let zero = S::splat(0.0);
    let mut pair = PairTerms::new();
    pair_terms::<S, N>(&d.chain, x, &mut pair);
    // q̈ and λ by one LDLᵀ of M (in place, as in `factored_acceleration`),
    // as the two columns of one solve.
    ldl_factor(n, &mut pair.m);
    let (m, rhs) = (&pair.m, &pair.bias);
    let mut ql = [[zero; 2]; N];
    for i in 0..n {
        ql[i][0] = u[i] - rhs[i];
        ql[i][1] = match d.integrator {
            Integrator::SemiImplicit => S::splat(dt) * w[n + i] + S::splat(dt * dt) * w[i],
            _ => S::splat(dt) * w[n + i],
        };
    }
    ldl_substitute_rows(n, m, &mut ql);
    // φ̈ = L q̈, μ = L λ.
    let (mut acc, mut mu) = ([zero; N], [zero; N]);
    let (mut sa, mut sm) = (zero, zero);
    for j in 0..n {
        sa += ql[j][0];
        sm += ql[j][1];
        acc[j] = sa;
        mu[j] = sm;
    }
    // φ-derivatives: ∂Q/∂φ, ∂Q/∂φ̇ (ID's Jacobian at fixed φ̈), ∂(M_φ μ)/∂φ
    // (G), and the Hessian of S = μᵀQ, each pair (j, k) once.
    let (mut id_p, mut id_v) = ([[zero; N]; N], [[zero; N]; N]);
    id_jacobian(n, g, &pair, &acc, &mut id_p, &mut id_v);
    let PairTerms {
        a,
        b,
        c,
        om,
        cc,
        ss,
        ..
    } = &pair;
    let mut gq = [[zero; N]; N];
    let mut s_pp = [[zero; N]; N];
    let mut s_pv = [[zero; N]; N];
    let mut s_vv = [zero; N];
    for j in 0..n {
        s_pp[j][j] = S::splat(-g) * mu[j] * b[j] * c[j];
    }
    let two = S::splat(2.0);
    for j in 0..n {
        for k in j + 1..n {
            let (ajk, cjk, sjk) = (a[j][k], cc[j][k], ss[j][k]);
            let (wj, wk) = (om[j] * om[j], om[k] * om[k]);
            // G: ∂/∂φ of (M_φ μ)_j = Σ_k A_jk cos(φ_j − φ_k) μ_k, μ fixed.
            let y_jk = ajk * sjk * mu[k];
            let y_kj = -ajk * sjk * mu[j];
            gq[j][j] -= y_jk;
            gq[j][k] += y_jk;
            gq[k][k] -= y_kj;
            gq[k][j] += y_kj;
            // μ_j T_jk + μ_k T_kj: second derivative in d, in (d, φ̇) and in φ̇.
            let t_dd =
                ajk * (-cjk * (mu[j] * acc[k] + mu[k] * acc[j]) - sjk * (mu[j] * wk - mu[k] * wj));
            s_pp[j][j] += t_dd;
            s_pp[k][k] += t_dd;
            s_pp[j][k] -= t_dd;
            s_pp[k][j] -= t_dd;
            let t_jk = two * mu[j] * ajk * cjk * om[k];
            let t_kj = two * mu[k] * ajk * cjk * om[j];
            s_pv[j][k] += t_jk;
            s_pv[k][k] -= t_jk;
            s_pv[k][j] += t_kj;
            s_pv[j][j] -= t_kj;
            s_vv[k] += two * mu[j] * ajk * sjk;
            s_vv[j] -= two * mu[k] * ajk * sjk;
        }
    }
    if let Some(sinks) = jac {
        let mut qdd = [zero; N];
        for i in 0..n {
            qdd[i] = ql[i][0];
        }
        assemble_jacobian::<S, O, N, K>(d, x, m, &qdd, &id_p, &id_v, sinks);
    }
    congruence(n, &mut gq);
    congruence(n, &mut s_pp);
    congruence(n, &mut s_pv);
    // W = M⁻¹ G_q, in place (`gq` is stored by rows, as the solve wants).
    ldl_substitute_rows(n, m, &mut gq);
    let wm = &gq;
    let nx = 2 * n;
    let mut vv = zero;
    for a_ in (0..n).rev() {
        vv += s_vv[a_];
        // S_q̇q̇ = Lᵀ diag(s_vv) L: entry (a, b) is the suffix sum from max(a, b).
        for b_ in 0..=a_ {
            h.set(n + a_, n + b_, -vv);
            h.set(n + b_, n + a_, -vv);
        }
    }
    // Wᵀ ID_q (n × n) for H_qq; the other blocks directly.
    let mut wid = [[zero; N]; N];
    for p in 0..n {
        for q in 0..n {
            let (mut wq, mut wv) = (zero, zero);
            for i in 0..n {
                wq += wm[i][p] * id_p[i][q];
                wv += wm[i][p] * id_v[i][q];
            }
            wid[p][q] = wq;
            let v = -s_pv[p][q] + wv;
            h.set(p, n + q, v);
            h.set(n + q, p, v);
            h.set(nx + p, q, -wm[p][q]);
            h.set(q, nx + p, -wm[p][q]);
            h.set(nx + p, n + q, zero);
            h.set(n + q, nx + p, zero);
            h.set(nx + p, nx + q, zero);
        }
    }
    for p in 0..n {
        for q in p..n {
            let v = -s_pp[p][q] + wid[p][q] + wid[q][p];
            h.set(p, q, v);
            h.set(q, p, v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::{inverse_dynamics, mass_matrix};
    use crate::model::{Integrator, MAX_LINKS};
    use rand::{rngs::StdRng, Rng, SeedableRng};

    /// M and b from the pair terms equal the composite-rigid-body M and the
    /// Newton–Euler bias (inverse dynamics at q̈ = 0) of `model::dynamics`,
    /// for random chains of every length and random states.
    #[test]
    fn pair_terms_match_composite_inertia_and_newton_euler() {
        let mut rng = StdRng::seed_from_u64(21);
        for n in 1..=MAX_LINKS {
            for _ in 0..10 {
                let mut d = Discrete::random(&mut rng, n, Integrator::Euler);
                d.chain.gravity = rng.gen_range(0.0..20.0);
                let x: Vec<f64> = (0..2 * n).map(|_| rng.gen_range(-4.0..4.0)).collect();
                let (tm, tb) = crate::links!(n, |N, _NX, _K, _NX2| {
                    let mut t = PairTerms::<f64, N>::new();
                    pair_terms(&d.chain, &x, &mut t);
                    let mut m = [[0.0; MAX_LINKS]; MAX_LINKS];
                    let mut b = [0.0; MAX_LINKS];
                    for i in 0..N {
                        m[i][..N].copy_from_slice(&t.m[i]);
                        b[i] = t.bias[i];
                    }
                    (m, b)
                });
                let mut m = [[0.0; MAX_LINKS]; MAX_LINKS];
                mass_matrix(&d.chain, &x[..n], &mut m);
                let mut bias = vec![0.0; n];
                let zero = vec![0.0; n];
                inverse_dynamics::<f64, MAX_LINKS>(
                    &d.chain,
                    &x[..n],
                    &x[n..],
                    &zero,
                    d.chain.gravity,
                    &mut bias,
                );
                for i in 0..n {
                    for j in 0..n {
                        let e = (tm[i][j] - m[i][j]).abs();
                        assert!(e <= 1e-12 * (1.0 + m[i][j].abs()), "n={n} M[{i}][{j}]");
                    }
                    let e = (tb[i] - bias[i]).abs();
                    assert!(
                        e <= 1e-12 * (1.0 + bias[i].abs()),
                        "n={n} b[{i}]: {} vs {}",
                        tb[i],
                        bias[i]
                    );
                }
            }
        }
    }
}
