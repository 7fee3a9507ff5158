//! First and second derivatives of the discrete step F(x, u).
//!
//! With z = (x, u) ∈ R^K, K = 3n:
//! * [`jacobian`] returns F_x = ∂F/∂x (2n × 2n) and F_u = ∂F/∂u (2n × n):
//!   for the Euler schemes in closed form ([`super::planar`]), for RK4 by
//!   seeding all K directions at once in a `Dual<f64, K>` through
//!   [`Discrete::step`]; [`jacobian_dual`] is the automatic-differentiation
//!   form for every scheme, the second formulation the tests hold the
//!   closed form to;
//! * [`weighted_hessian`] returns Σ_i w_i ∇²_zz F_i, the contraction of the
//!   second-derivative tensor with a weight vector (in DDP, w = V'_x).
//!
//! For the Euler schemes the SQP and the adjoint method linearise and roll
//! out one F, the closed form's ([`jacobian`], [`step_pair`]); DDP and iLQR
//! roll out [`Discrete::step`] (the recursive dynamics of `model`, equal to
//! it to rounding) and linearise it by [`jacobian`] too. Open-loop replays
//! and the guesses use [`Discrete::step`].
//!
//! For the two Euler schemes the step is F = (linear in x) + dt·(…)·q̈, so
//! Σ_i w_i ∇²F_i = Σ_i c_i ∇²q̈_i with c = dt·w_q̇ (explicit) or
//! c = dt·w_q̇ + dt²·w_q (semi-implicit), and that Hessian has a closed form
//! from the chain's Lagrangian in absolute angles, O(n²) per call
//! ([`super::planar`]; no automatic differentiation at all).
//!
//! RK4 is not affine in u and takes the general path
//! [`weighted_hessian_nested`]: K evaluations in `Dual<Dual<f64, 1>, K>`,
//! pass j seeding z_j in the inner dual, so that the outer-ε_k, inner-ε part
//! of F_i is ∂²F_i/∂z_k∂z_j.
//!
//! K is a compile-time constant so the duals live on the stack; [`dispatch`]
//! picks it from the run-time link count.

use super::dual::Dual;
use super::lanes::{Lane, Sink};
pub use super::planar::PairOut;
use super::planar::{weighted_hessian_euler, weighted_hessian_euler2};
use crate::model::discrete::Discrete;
use crate::model::dynamics::{forward_dynamics_factored, inverse_dynamics, ldl_substitute_rows};
use crate::model::{Integrator, MAX_LINKS};
use nalgebra::DMatrix;

/// Link count n → (K, N, X): K = 3N directions and array capacities N ≥ n,
/// X = 2N, so no `MAX_LINKS`-sized scratch is zeroed. Exact for n ≤ 5;
/// n = 6 and 7 use the n = 8 instance (unused directions stay zero), which
/// keeps two of the largest dual-number instances out of the page's wasm
/// at a cost of at most (24/18) in those rarer sizes.
/// [`link_count`] relies on the exact ones.
macro_rules! dispatch {
    ($n:expr, $f:ident ( $($arg:expr),* )) => {
        match $n {
            1 => $f::<3, 1, 2>($($arg),*),
            2 => $f::<6, 2, 4>($($arg),*),
            3 => $f::<9, 3, 6>($($arg),*),
            4 => $f::<12, 4, 8>($($arg),*),
            5 => $f::<15, 5, 10>($($arg),*),
            6..=8 => $f::<24, 8, 16>($($arg),*),
            n => unreachable!("link count {n} passed validation"),
        }
    };
}

/// Link count n → (N, K = 3N) for the closed-form (pair-term) functions of
/// [`super::planar`]: exact for n ≤ 5, the `MAX_LINKS` capacity above.
/// [`link_count`] relies on that.
macro_rules! pair_dispatch {
    ($n:expr, $f:ident ( $($arg:expr),* )) => {
        match $n {
            1 => $f::<1, 3>($($arg),*),
            2 => $f::<2, 6>($($arg),*),
            3 => $f::<3, 9>($($arg),*),
            4 => $f::<4, 12>($($arg),*),
            5 => $f::<5, 15>($($arg),*),
            _ => $f::<{ MAX_LINKS }, { 3 * MAX_LINKS }>($($arg),*),
        }
    };
}

/// The link count n, as the constant N where the dispatch made the
/// capacity exact (`dispatch`, `pair_dispatch` and [`step_pair`] pick
/// N = n below `MAX_LINKS`), so that every loop over the links has a
/// constant trip count: the loops unroll and the small arrays stay out of
/// memory (BENCHMARKS.md, seventeenth session). Only for functions that
/// those dispatches reach.
#[inline(always)]
pub(super) fn link_count<const N: usize>(d: &Discrete) -> usize {
    if N < MAX_LINKS {
        debug_assert_eq!(d.n(), N);
        N
    } else {
        d.n()
    }
}

/// F(x, u), F_x and F_u at (x, u). `fx` must be 2n × 2n and `fu` 2n × n.
///
/// For the two Euler schemes in closed form from the pair terms
/// (`planar::jacobian_euler`): F is [`step_pair`]'s, equal to
/// [`Discrete::step`]'s to rounding, and the Jacobians are those of
/// [`jacobian_and_weighted_hessian`] to the bit, so the SQP and the adjoint
/// method linearise one F. That form takes less time per call than
/// Newton–Euler in duals natively, and less again in wasm, where the
/// dual-number code runs relatively slower (BENCHMARKS.md, fourteenth
/// session). [`jacobian_dual`] is the automatic-differentiation form, the
/// second formulation the tests hold this one to.
pub fn jacobian(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    use super::planar::jacobian_euler;
    match d.integrator {
        Integrator::Euler | Integrator::SemiImplicit => {
            pair_dispatch!(d.n(), jacobian_euler(d, x, u, (next, fx, fu)))
        }
        Integrator::Rk4 => jacobian_rk4(d, x, u, next, fx, fu),
    }
}

/// RK4 is rare in a solve: three capacities (unused directions stay zero),
/// as for `weighted_hessian_nested`, to keep the wasm small.
fn jacobian_rk4(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    match d.n() {
        0..=2 => jacobian_k::<6, 2, 4>(d, x, u, next, fx, fu),
        3..=5 => jacobian_k::<15, 5, 10>(d, x, u, next, fx, fu),
        _ => jacobian_k::<24, { MAX_LINKS }, { 2 * MAX_LINKS }>(d, x, u, next, fx, fu),
    }
}

/// [`jacobian`] by automatic differentiation through [`Discrete::step`]:
/// F is the step's to the bit. For the Euler schemes only Newton–Euler
/// runs in duals (`jacobian_affine_k`), for RK4 the whole step (as in
/// [`jacobian`]). No solver uses it since the eighteenth session (iLQR did,
/// see `solver::ddp`); the tests hold the closed form to it and the
/// benchmarks time both.
pub fn jacobian_dual(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    match d.integrator {
        Integrator::Euler | Integrator::SemiImplicit => {
            dispatch!(d.n(), jacobian_affine_k(d, x, u, next, fx, fu))
        }
        Integrator::Rk4 => jacobian_rk4(d, x, u, next, fx, fu),
    }
}

/// q̈ at (x, u) by `forward_dynamics_factored` (the very operations of
/// [`Discrete::step`], so F built from it matches the step bit for bit),
/// and the LDLᵀ factors of M(q).
fn acceleration_factored<const N: usize>(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
) -> ([f64; N], [[f64; N]; N]) {
    let n = link_count::<N>(d);
    let (mut qdd, mut m) = ([0.0; N], [[0.0; N]; N]);
    forward_dynamics_factored::<f64, N>(&d.chain, &x[..n], &x[n..2 * n], u, &mut qdd[..n], &mut m);
    (qdd, m)
}

/// [A B] = ∂q̈/∂(x, u) by the inverse-dynamics identity (see
/// [`jacobian_affine_k`]): column k < 2n is −M⁻¹ ∂ID(q, q̇, q̈)/∂x_k at fixed
/// q̈, from one dual pass of Newton–Euler over the 2n state directions, and
/// column 2n + j is M⁻¹ e_j. Returns them by rows, `a[i][k]` = ∂q̈_i/∂z_k
/// (z = (x, u)), from one multi-column solve; `qdd` is the acceleration at
/// (x, u).
fn acceleration_jacobian<const K: usize, const N: usize, const X: usize>(
    d: &Discrete,
    x: &[f64],
    qdd: &[f64; N],
    m: &[[f64; N]; N],
) -> [[f64; K]; N] {
    let (n, chain) = (link_count::<N>(d), &d.chain);
    let nx = 2 * n;
    let mut zq = [Dual::<f64, X>::constant(0.0); N];
    let mut zqd = [Dual::<f64, X>::constant(0.0); N];
    let mut zqdd = [Dual::<f64, X>::constant(0.0); N];
    for i in 0..n {
        zq[i] = Dual::var(x[i], i);
        zqd[i] = Dual::var(x[n + i], n + i);
        zqdd[i] = Dual::constant(qdd[i]);
    }
    let mut tau = [Dual::<f64, X>::constant(0.0); N];
    inverse_dynamics::<_, N>(
        chain,
        &zq[..n],
        &zqd[..n],
        &zqdd[..n],
        chain.gravity,
        &mut tau[..n],
    );
    let mut a = [[0.0; K]; N];
    for (i, row) in a.iter_mut().enumerate().take(n) {
        for k in 0..nx {
            row[k] = -tau[i].eps[k];
        }
        row[nx + i] = 1.0;
    }
    ldl_substitute_rows(n, m, &mut a);
    a
}

/// The Euler / semi-implicit path, from the derivatives of q̈ = FD(q, q̇, u)
/// by the inverse-dynamics identity of Carpentier & Mansard (2018),
/// "Analytical Derivatives of Rigid Body Dynamics Algorithms", §IV:
/// differentiating M(q) q̈ + b(q, q̇) = u at the solution gives
///
/// ```text
///     ∂q̈/∂u = M⁻¹,    ∂q̈/∂(q, q̇) = −M⁻¹ ∂ID(q, q̇, q̈)/∂(q, q̇)   (q̈ held fixed)
/// ```
///
/// so only the O(n) Newton–Euler pass runs in duals, over the 2n state
/// directions, while M, its LDLᵀ factors and the 3n solves stay in f64.
/// Seeding all 3n directions through the whole forward dynamics instead
/// (mass matrix and LDLᵀ in duals, [`jacobian_k`], kept for RK4) was a
/// sixth of a DDP solve on seed (callgrind). F itself is computed with
/// the same operations as [`Discrete::step`], so `next` matches it.
/// (K = 3n, the direction count of [`jacobian_k`], is here the number of
/// columns of [A B]: the const parameters come from `dispatch!`.)
fn jacobian_affine_k<const K: usize, const N: usize, const X: usize>(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    debug_assert!(d.n() <= N && d.nx() <= X);
    let (qdd, m) = acceleration_factored::<N>(d, x, u);
    let ab = acceleration_jacobian::<K, N, X>(d, x, &qdd, &m);
    assemble_affine::<f64, [f64], K, N>(
        d,
        x,
        &qdd,
        &ab,
        next,
        fx.as_mut_slice(),
        fu.as_mut_slice(),
    );
}

/// F, F_x and F_u of an Euler scheme from q̈ and [A B] = ∂q̈/∂(x, u) by rows
/// (`ab[i][k]`, k over (x, u)) at (x, u), for one stage (`S` = `f64`) or
/// two (`diff::lanes`): `fx`, `fu` column-major with leading dimension 2n.
/// Natively inlined by force, as the kernels that call it (crate::cpu).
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
    advance(d, x, qdd, next);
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

/// [`jacobian`] for any integrator: all K = 3n directions seeded in one
/// `Dual<f64, K>` through the whole step.
fn jacobian_k<const K: usize, const N: usize, const X: usize>(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    let (nx, nu) = (d.nx(), d.nu());
    debug_assert!(nx + nu <= K && nu <= N && nx <= X);
    let mut zx = [Dual::<f64, K>::constant(0.0); X];
    let mut zu = [Dual::<f64, K>::constant(0.0); N];
    for i in 0..nx {
        zx[i] = Dual::var(x[i], i);
    }
    for j in 0..nu {
        zu[j] = Dual::var(u[j], nx + j);
    }
    let mut out = [Dual::<f64, K>::constant(0.0); X];
    d.step_in::<_, N, X>(&zx[..nx], &zu[..nu], &mut out[..nx]);
    for i in 0..nx {
        next[i] = out[i].re;
        for k in 0..nx {
            fx[(i, k)] = out[i].eps[k];
        }
        for k in 0..nu {
            fu[(i, k)] = out[i].eps[nx + k];
        }
    }
}

/// H = Σ_i w_i ∇²F_i(x, u), a (3n × 3n) matrix ordered (x, u), exactly
/// symmetric: its blocks are F_xx·w, F_xu·w and F_uu·w.
pub fn weighted_hessian(d: &Discrete, x: &[f64], u: &[f64], w: &[f64], h: &mut DMatrix<f64>) {
    match d.integrator {
        Integrator::Euler | Integrator::SemiImplicit => euler_pair(d, x, u, w, h, None),
        Integrator::Rk4 => weighted_hessian_nested(d, x, u, w, h),
    }
}

/// [`jacobian`] and [`weighted_hessian`] at one (x, u). For the two Euler
/// schemes both come from one evaluation of the pair terms
/// ([`super::planar`]): the Hessian needs ∂ID/∂(q, q̇) and M's factors
/// anyway, so F_x, F_u cost one more solve with M, not a pass of
/// Newton–Euler in duals and a second forward dynamics (callgrind, chain5
/// SQP: the Jacobians were a fifth of the solve). They agree with
/// [`jacobian`]'s to rounding, not to the bit (tested), and `next` is F
/// from the closed form's q̈, equally to rounding. RK4 calls the two.
#[allow(clippy::too_many_arguments)]
pub fn jacobian_and_weighted_hessian(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
    h: &mut DMatrix<f64>,
) {
    match d.integrator {
        Integrator::Euler | Integrator::SemiImplicit => {
            euler_pair(d, x, u, w, h, Some((next, fx, fu)));
        }
        Integrator::Rk4 => {
            jacobian(d, x, u, next, fx, fu);
            weighted_hessian_nested(d, x, u, w, h);
        }
    }
}

/// Whether [`jacobian_and_weighted_hessian2`] runs the two-lane kernel for
/// `d` (5 links, either Euler scheme); elsewhere it is two one-stage calls,
/// and a stage loop is better off calling those itself.
pub fn has_stage_pairs(d: &Discrete) -> bool {
    matches!(d.integrator, Integrator::Euler | Integrator::SemiImplicit) && d.n() == 5
}

/// [`jacobian_and_weighted_hessian`] at two stages at once (element l of
/// each argument is stage l), for the stage loops of a linearisation: where
/// [`has_stage_pairs`], the pair-term kernels run both stages in the two
/// lanes of one register (`diff::lanes`), each output the bits of the
/// one-stage call; otherwise it is two one-stage calls. Only for 5 links:
/// at 2 links the kernel took 0.72× the time of two calls but its wasm
/// (10 KB of the page's gzipped 400 KB budget) did not fit.
pub fn jacobian_and_weighted_hessian2(
    d: &Discrete,
    x: [&[f64]; 2],
    u: [&[f64]; 2],
    w: [&[f64]; 2],
    out: PairOut,
) {
    // The lane kernel writes column-major with the leading dimensions of
    // exactly sized outputs (`lanes::PairMatrix`); other shapes, which the
    // one-stage call indexes by (row, column), take that path.
    let (nx, nu) = (d.nx(), d.nu());
    let exact = out.next.iter().all(|v| v.len() >= nx)
        && out.fx.iter().all(|m| m.shape() == (nx, nx))
        && out.fu.iter().all(|m| m.shape() == (nx, nu))
        && out.h.iter().all(|m| m.shape() == (nx + nu, nx + nu));
    if has_stage_pairs(d) && exact {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::avx2() {
            // SAFETY: the CPU has AVX2, checked at run time by cpu::avx2.
            return unsafe { stage_pair_avx2(d, x, u, w, out) };
        }
        return weighted_hessian_euler2::<5, 15>(d, x, u, w, out);
    }
    let PairOut { next, fx, fu, h } = out;
    for (l, (((next, fx), fu), h)) in next.into_iter().zip(fx).zip(fu).zip(h).enumerate() {
        jacobian_and_weighted_hessian(d, x[l], u[l], w[l], next, fx, fu, h);
    }
}

/// The 5-link stage-pair kernel compiled with AVX2 (crate::cpu).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn stage_pair_avx2(d: &Discrete, x: [&[f64]; 2], u: [&[f64]; 2], w: [&[f64]; 2], out: PairOut) {
    weighted_hessian_euler2::<5, 15>(d, x, u, w, out)
}

/// F(x, u) with q̈ from the pair terms ([`super::planar`]) for the two Euler
/// schemes; RK4 takes [`Discrete::step`]. It is the F of
/// [`jacobian_and_weighted_hessian`] to the bit, and [`Discrete::step`]'s
/// to rounding (M and the bias by Lagrange's equations in absolute angles
/// instead of composite inertia and Newton–Euler; tested). An SQP that
/// linearises with the former evaluates its trial points with this, so
/// that both see one F, and at about half the cost of the step (callgrind,
/// chain5 SQP: see BENCHMARKS.md).
///
/// In its AVX2 instance where the CPU has it (crate::cpu; the same bits).
pub fn step_pair(d: &Discrete, x: &[f64], u: &[f64], next: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::avx2() {
        // SAFETY: the CPU has AVX2, checked at run time by cpu::avx2.
        return unsafe { step_pair_avx2(d, x, u, next) };
    }
    step_pair_portable(d, x, u, next)
}

/// [`step_pair`] compiled with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn step_pair_avx2(d: &Discrete, x: &[f64], u: &[f64], next: &mut [f64]) {
    step_pair_portable(d, x, u, next)
}

#[inline(always)]
fn step_pair_portable(d: &Discrete, x: &[f64], u: &[f64], next: &mut [f64]) {
    if d.integrator == Integrator::Rk4 {
        return d.step(x, u, next);
    }
    match d.n() {
        1 => advance(d, x, &super::planar::acceleration::<1>(d, x, u), next),
        2 => advance(d, x, &super::planar::acceleration::<2>(d, x, u), next),
        3 => advance(d, x, &super::planar::acceleration::<3>(d, x, u), next),
        4 => advance(d, x, &super::planar::acceleration::<4>(d, x, u), next),
        5 => advance(d, x, &super::planar::acceleration::<5>(d, x, u), next),
        _ => advance(
            d,
            x,
            &super::planar::acceleration::<{ MAX_LINKS }>(d, x, u),
            next,
        ),
    }
}

/// An Euler scheme's F from q̈: explicit x' = x + dt [q̇; q̈], semi-implicit
/// v = q̇ + dt q̈, q' = q + dt v (the F of [`assemble_affine`] and of
/// [`step_pair`]).
#[inline(always)]
fn advance<S: Lane, O: Sink<S> + ?Sized, const N: usize>(
    d: &Discrete,
    x: &[S],
    qdd: &[S; N],
    next: &mut O,
) {
    let (n, dt) = (link_count::<N>(d), S::splat(d.dt));
    match d.integrator {
        Integrator::SemiImplicit => {
            for i in 0..n {
                let v = x[n + i] + qdd[i] * dt;
                next.put(n + i, v);
                next.put(i, x[i] + v * dt);
            }
        }
        _ => {
            for i in 0..n {
                next.put(i, x[i] + x[n + i] * dt);
                next.put(n + i, x[n + i] + qdd[i] * dt);
            }
        }
    }
}

/// The pair-term Hessian (and, if asked, Jacobian) with the array
/// capacities binned as in `dispatch`; in its AVX2 instance where the CPU
/// has it (crate::cpu; the same bits).
fn euler_pair(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
    jac: Option<super::planar::JacobianOut>,
) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::avx2() {
        // SAFETY: the CPU has AVX2, checked at run time by cpu::avx2.
        return unsafe { euler_pair_avx2(d, x, u, w, h, jac) };
    }
    euler_pair_portable(d, x, u, w, h, jac)
}

/// [`euler_pair`] compiled with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn euler_pair_avx2(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
    jac: Option<super::planar::JacobianOut>,
) {
    euler_pair_portable(d, x, u, w, h, jac)
}

#[inline(always)]
fn euler_pair_portable(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
    jac: Option<super::planar::JacobianOut>,
) {
    pair_dispatch!(d.n(), weighted_hessian_euler(d, x, u, w, h, jac))
}

/// [`weighted_hessian`] by 3n nested-dual passes through the whole step, for
/// any integrator; the reference the closed form is tested against.
///
/// Only RK4 needs it in a solve, so it is compiled for three capacities
/// (n ≤ 2, ≤ 5, ≤ 8; unused directions stay zero) rather than for every n:
/// each instance inlines the whole integrator in `Dual<Dual<f64, 1>, K>`,
/// and the eight of them were about a fifth of the page's wasm code.
pub fn weighted_hessian_nested(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
) {
    match d.n() {
        0..=2 => weighted_hessian_k::<6, 2, 4>(d, x, u, w, h),
        3..=5 => weighted_hessian_k::<15, 5, 10>(d, x, u, w, h),
        _ => weighted_hessian_k::<24, { MAX_LINKS }, { 2 * MAX_LINKS }>(d, x, u, w, h),
    }
}

fn weighted_hessian_k<const K: usize, const N: usize, const X: usize>(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
) {
    type D1 = Dual<f64, 1>;
    let (nx, nu) = (d.nx(), d.nu());
    debug_assert!(nx + nu <= K && nu <= N && nx <= X);
    let z = |k: usize| if k < nx { x[k] } else { u[k - nx] };
    for j in 0..nx + nu {
        let seed = |k: usize| {
            if k == j {
                D1::var(z(k), 0)
            } else {
                D1::constant(z(k))
            }
        };
        let mut zx = [Dual::<D1, K>::constant(D1::constant(0.0)); X];
        let mut zu = [Dual::<D1, K>::constant(D1::constant(0.0)); N];
        for i in 0..nx {
            zx[i] = Dual::var(seed(i), i);
        }
        for i in 0..nu {
            zu[i] = Dual::var(seed(nx + i), nx + i);
        }
        let mut out = [Dual::<D1, K>::constant(D1::constant(0.0)); X];
        d.step_in::<_, N, X>(&zx[..nx], &zu[..nu], &mut out[..nx]);
        for k in 0..nx + nu {
            let mut s = 0.0;
            for i in 0..nx {
                s += w[i] * out[i].eps[k].eps[0];
            }
            h[(k, j)] = s;
        }
    }
    // Symmetric in exact arithmetic; exactly so in floating point, as the
    // closed form is by construction, so that callers need not symmetrise.
    for a in 0..nx + nu {
        for b in 0..a {
            let s = 0.5 * (h[(a, b)] + h[(b, a)]);
            h[(a, b)] = s;
            h[(b, a)] = s;
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::model::{Chain, Integrator, Link};
    use rand::{rngs::StdRng, Rng, SeedableRng};

    /// A chain of n links with random lengths, masses, centres of mass and
    /// inertias (also used by `diff::planar`'s tests).
    pub(in crate::diff) fn random_model(
        rng: &mut StdRng,
        n: usize,
        integrator: Integrator,
    ) -> Discrete {
        let links = (0..n)
            .map(|_| {
                let length = rng.gen_range(0.3..1.2);
                let mass = rng.gen_range(0.5..2.0);
                Link {
                    mass,
                    length,
                    com: rng.gen_range(0.2..0.8) * length,
                    inertia: rng.gen_range(0.5..1.5) * mass * length * length / 12.0,
                }
            })
            .collect();
        Discrete {
            chain: Chain {
                links,
                gravity: 9.81,
            },
            integrator,
            dt: 0.01,
        }
    }

    fn step_z(d: &Discrete, z: &[f64]) -> Vec<f64> {
        let nx = d.nx();
        let mut out = vec![0.0; nx];
        d.step(&z[..nx], &z[nx..], &mut out);
        out
    }

    /// Relative error with a floor, so entries that are exactly zero compare absolutely.
    fn rel(a: f64, b: f64, scale: f64) -> f64 {
        (a - b).abs() / (a.abs().max(b.abs()).max(scale))
    }

    /// Fourth-order central difference of a vector function along coordinate
    /// `c`: [−f(z+2h) + 8f(z+h) − 8f(z−h) + f(z−2h)] / 12h, with h = 1e−3
    /// (≈ ε^{1/5}, where truncation h⁴ and rounding ε/h balance).
    fn central(f: &dyn Fn(&[f64]) -> Vec<f64>, z: &[f64], c: usize) -> Vec<f64> {
        let h = 1e-3;
        let at = |s: f64| {
            let mut zz = z.to_vec();
            zz[c] += s * h;
            f(&zz)
        };
        let (p2, p1, m1, m2) = (at(2.0), at(1.0), at(-1.0), at(-2.0));
        (0..p1.len())
            .map(|i| (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h))
            .collect()
    }

    /// States, torques and costate weights of two independent stages of `d`.
    type StagePair = ([Vec<f64>; 2], [Vec<f64>; 2], [Vec<f64>; 2]);
    fn random_stage_pair(rng: &mut StdRng, d: &Discrete) -> StagePair {
        let (nx, nu) = (d.nx(), d.nu());
        let mut draw =
            |len: usize, r: f64| -> Vec<f64> { (0..len).map(|_| rng.gen_range(-r..r)).collect() };
        let x = [draw(nx, 12.0), draw(nx, 12.0)];
        let u = [draw(nu, 40.0), draw(nu, 40.0)];
        let w = [draw(nx, 1e3), draw(nx, 1e3)];
        (x, u, w)
    }

    /// The bit patterns of `v`, for comparisons that must be exact (and
    /// treat NaN as equal to itself).
    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|a| a.to_bits()).collect()
    }

    fn jacobian_z(d: &Discrete, z: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let (nx, nu) = (d.nx(), d.nu());
        let mut next = vec![0.0; nx];
        let mut fx = DMatrix::zeros(nx, nx);
        let mut fu = DMatrix::zeros(nx, nu);
        jacobian_dual(d, &z[..nx], &z[nx..], &mut next, &mut fx, &mut fu);
        (fx, fu)
    }

    /// Five random models for each link count 1 … 8 and each Euler scheme,
    /// each with a random point z = (x, u) in [−3, 3]^3n.
    fn each_affine_case(seed: u64, mut f: impl FnMut(&Discrete, &[f64], &mut StdRng)) {
        let mut rng = StdRng::seed_from_u64(seed);
        for integrator in [Integrator::Euler, Integrator::SemiImplicit] {
            for n in 1..=MAX_LINKS {
                for _ in 0..5 {
                    let d = random_model(&mut rng, n, integrator);
                    let z: Vec<f64> = (0..3 * n).map(|_| rng.gen_range(-3.0..3.0)).collect();
                    f(&d, &z, &mut rng);
                }
            }
        }
    }

    /// The pair-term Jacobian agrees with the inverse-dynamics one to
    /// rounding (1e-12 of the largest entry of its block), F with the step
    /// to rounding, and the Hessian that comes with it is [`weighted_hessian`]'s
    /// to the bit, for every link count and both Euler schemes.
    #[test]
    fn pair_term_jacobian_matches_the_dual_one() {
        each_affine_case(41, |d, z, rng| {
            let (nx, nu) = (d.nx(), d.nu());
            let (x, u) = (&z[..nx], &z[nx..]);
            let w: Vec<f64> = (0..nx).map(|_| rng.gen_range(-50.0..50.0)).collect();
            let (fx, fu) = jacobian_z(d, z);
            let mut h = DMatrix::zeros(nx + nu, nx + nu);
            weighted_hessian(d, x, u, &w, &mut h);
            let mut next = vec![0.0; nx];
            let (mut px, mut pu) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
            let mut ph = DMatrix::zeros(nx + nu, nx + nu);
            jacobian_and_weighted_hessian(d, x, u, &w, &mut next, &mut px, &mut pu, &mut ph);
            assert_eq!(ph, h, "Hessian, n = {}", d.n());
            // `jacobian` alone gives the same F and Jacobians to the bit.
            let mut alone = vec![f64::NAN; nx];
            let (mut ax, mut au) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
            jacobian(d, x, u, &mut alone, &mut ax, &mut au);
            assert_eq!(bits(&alone), bits(&next), "F, n = {}", d.n());
            assert_eq!(
                bits(ax.as_slice()),
                bits(px.as_slice()),
                "F_x, n = {}",
                d.n()
            );
            assert_eq!(
                bits(au.as_slice()),
                bits(pu.as_slice()),
                "F_u, n = {}",
                d.n()
            );
            let near = |a: &DMatrix<f64>, b: &DMatrix<f64>| {
                let scale = b.amax().max(1.0);
                (a - b).amax() <= 1e-12 * scale
            };
            assert!(near(&px, &fx), "F_x, n = {}: {}", d.n(), (&px - &fx).amax());
            assert!(near(&pu, &fu), "F_u, n = {}: {}", d.n(), (&pu - &fu).amax());
            let f = step_z(d, z);
            for (a, b) in next.iter().zip(&f) {
                assert!((a - b).abs() <= 1e-13 * (1.0 + b.abs()), "F, n = {}", d.n());
            }
        });
    }

    /// `step_pair` is the F of `jacobian_and_weighted_hessian` to the bit
    /// (the SQP relies on it: a feedback trial rolled out with it has
    /// exactly the defects its next linearisation computes) and
    /// `Discrete::step`'s to rounding, for every link count, both schemes;
    /// with RK4 it is `Discrete::step`.
    #[test]
    fn pair_step_is_the_pair_jacobians_f() {
        each_affine_case(43, |d, z, rng| {
            let (nx, nu) = (d.nx(), d.nu());
            let (x, u) = (&z[..nx], &z[nx..]);
            let w: Vec<f64> = (0..nx).map(|_| rng.gen_range(-50.0..50.0)).collect();
            let mut next = vec![0.0; nx];
            let (mut px, mut pu) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
            let mut ph = DMatrix::zeros(nx + nu, nx + nu);
            jacobian_and_weighted_hessian(d, x, u, &w, &mut next, &mut px, &mut pu, &mut ph);
            let mut pair = vec![f64::NAN; nx];
            step_pair(d, x, u, &mut pair);
            assert_eq!(bits(&pair), bits(&next), "n = {}", d.n());
            let f = step_z(d, z);
            for (a, b) in pair.iter().zip(&f) {
                assert!((a - b).abs() <= 1e-13 * (1.0 + b.abs()), "F, n = {}", d.n());
            }
            let mut rk4 = d.clone();
            rk4.integrator = Integrator::Rk4;
            let (mut a, mut b) = (vec![0.0; nx], vec![1.0; nx]);
            step_pair(&rk4, x, u, &mut a);
            rk4.step(x, u, &mut b);
            assert_eq!(bits(&a), bits(&b), "RK4, n = {}", d.n());
        });
    }

    /// The explicit-Euler Jacobian has the blocks A = [I dt·I; ∗],
    /// B = [0; ∗] exactly and the semi-implicit one A_q = [I 0] + dt·A_v,
    /// B_q = dt·B_v, for every link count, and neither has the other's: the
    /// SQP's QP relies on it (`riccati::Blocks`) to skip or fold them.
    #[test]
    fn euler_jacobians_have_the_exact_blocks_the_sqp_uses() {
        use crate::solver::linalg::{is_euler, is_semi_implicit};
        each_affine_case(12, |d, z, _| {
            let (fx, fu) = jacobian_z(d, z);
            let (a, b) = (fx.as_slice(), fu.as_slice());
            let euler = d.integrator == Integrator::Euler;
            assert_eq!(is_euler(d.dt, a, b, d.nx()), euler, "n={}", d.n());
            assert_eq!(is_semi_implicit(d.dt, a, b, d.nx()), !euler, "n={}", d.n());
        });
    }

    /// The closed-form Euler / semi-implicit Hessian equals the K-pass nested
    /// duals through the whole step (up to rounding), for every link count.
    ///
    /// Both solve with M(q), so each is accurate to about κ(M)·ε of the
    /// largest entry, and the bound is 16 κ(M) ε of it: over these 80 cases
    /// the largest difference was 3.7 κ(M) ε (κ up to 2.9e3 at n = 5 … 8;
    /// 2.4 κ(M) ε with glibc's sin and cos, before `trig::sin_cos` was used
    /// natively too). A fixed 1e-12 had passed with glibc's bits at 0.98e-12
    /// and failed with the others at 1.17e-12 (n = 7, κ = 1.8e3): it was a
    /// bound on one rounding pattern, not on the method.
    #[test]
    fn closed_form_hessian_equals_nested_duals() {
        use crate::model::dynamics::mass_matrix;
        each_affine_case(11, |d, z, rng| {
            let (n, nx, k) = (d.n(), d.nx(), z.len());
            let w: Vec<f64> = (0..nx).map(|_| rng.gen_range(-50.0..50.0)).collect();
            let mut fast = DMatrix::from_element(k, k, f64::NAN);
            let mut slow = DMatrix::zeros(k, k);
            weighted_hessian(d, &z[..nx], &z[nx..], &w, &mut fast);
            weighted_hessian_nested(d, &z[..nx], &z[nx..], &w, &mut slow);
            let mut m = [[0.0; MAX_LINKS]; MAX_LINKS];
            mass_matrix::<f64, MAX_LINKS>(&d.chain, &z[..n], &mut m);
            let sv = DMatrix::from_fn(n, n, |i, j| m[i][j]).singular_values();
            let kappa = sv.max() / sv.min();
            let tol = 16.0 * kappa * f64::EPSILON * slow.amax();
            for (a, b) in fast.iter().zip(slow.iter()) {
                let e = (a - b).abs();
                assert!(
                    e <= tol,
                    "{:?} n={n}: {a} vs {b} (κ = {kappa:.3e})",
                    d.integrator
                );
            }
        });
    }

    /// The inverse-dynamics Jacobian equals duals seeded in all 3n
    /// directions through the whole step (up to rounding), for every n.
    #[test]
    fn inverse_dynamics_jacobian_equals_full_duals() {
        each_affine_case(12, |d, z, _| {
            let (n, nx) = (d.n(), d.nx());
            let (x, u) = z.split_at(nx);
            let mut next = vec![0.0; nx];
            let mut fx = DMatrix::from_element(nx, nx, f64::NAN);
            let mut fu = DMatrix::from_element(nx, n, f64::NAN);
            jacobian_dual(d, x, u, &mut next, &mut fx, &mut fu);
            let mut next_full = vec![0.0; nx];
            let (mut fx_full, mut fu_full) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, n));
            dispatch!(
                n,
                jacobian_k(d, x, u, &mut next_full, &mut fx_full, &mut fu_full)
            );
            let scale = fx_full.amax().max(fu_full.amax());
            for (a, b) in fx.iter().chain(&fu).zip(fx_full.iter().chain(&fu_full)) {
                let e = (a - b).abs();
                assert!(e <= 1e-12 * scale, "{:?} n={n}: {a} vs {b}", d.integrator);
            }
            assert_eq!(next, step_z(d, z), "F itself is the plain step's");
        });
    }

    /// The two-stage kernel gives each stage exactly the bits of the
    /// one-stage call (F, F_x, F_u and the weighted Hessian; F is also
    /// `step_pair`'s, which the line search uses), for every link count and
    /// integrator: n = 5 under the Euler schemes runs the lane kernel,
    /// everything else the one-stage fallback. The two stages are drawn
    /// independently, so that their angles fall in different quadrants of
    /// the sine and cosine.
    #[test]
    fn stage_pairs_are_the_one_stage_bits() {
        let mut rng = StdRng::seed_from_u64(77);
        for integrator in [Integrator::Euler, Integrator::SemiImplicit, Integrator::Rk4] {
            for n in 1..=MAX_LINKS {
                for _ in 0..20 {
                    let d = random_model(&mut rng, n, integrator);
                    let (nx, nu) = (d.nx(), d.nu());
                    let (x, u, w) = random_stage_pair(&mut rng, &d);
                    let mut one = [vec![0.0; nx], vec![0.0; nx]];
                    let mut fx1 = [DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nx)];
                    let mut fu1 = [DMatrix::zeros(nx, nu), DMatrix::zeros(nx, nu)];
                    let mut h1 = [
                        DMatrix::zeros(nx + nu, nx + nu),
                        DMatrix::zeros(nx + nu, nx + nu),
                    ];
                    let mut step1 = [vec![0.0; nx], vec![0.0; nx]];
                    for l in 0..2 {
                        jacobian_and_weighted_hessian(
                            &d,
                            &x[l],
                            &u[l],
                            &w[l],
                            &mut one[l],
                            &mut fx1[l],
                            &mut fu1[l],
                            &mut h1[l],
                        );
                        step_pair(&d, &x[l], &u[l], &mut step1[l]);
                    }
                    // Outputs start as NaN, so that an entry left unwritten shows.
                    let nan = |r: usize, c: usize| DMatrix::from_element(r, c, f64::NAN);
                    let mut two = [vec![f64::NAN; nx], vec![f64::NAN; nx]];
                    let [mut fxa, mut fxb] = [nan(nx, nx), nan(nx, nx)];
                    let [mut fua, mut fub] = [nan(nx, nu), nan(nx, nu)];
                    let [mut ha, mut hb] = [nan(nx + nu, nx + nu), nan(nx + nu, nx + nu)];
                    let [ta, tb] = &mut two;
                    jacobian_and_weighted_hessian2(
                        &d,
                        [&x[0], &x[1]],
                        [&u[0], &u[1]],
                        [&w[0], &w[1]],
                        PairOut {
                            next: [ta, tb],
                            fx: [&mut fxa, &mut fxb],
                            fu: [&mut fua, &mut fub],
                            h: [&mut ha, &mut hb],
                        },
                    );
                    let case = format!("{integrator:?} n={n}");
                    for (l, (fx, fu, h)) in [(&fxa, &fua, &ha), (&fxb, &fub, &hb)]
                        .into_iter()
                        .enumerate()
                    {
                        assert_eq!(bits(&two[l]), bits(&one[l]), "{case} F, stage {l}");
                        assert_eq!(
                            bits(fx.as_slice()),
                            bits(fx1[l].as_slice()),
                            "{case} F_x, stage {l}"
                        );
                        assert_eq!(
                            bits(fu.as_slice()),
                            bits(fu1[l].as_slice()),
                            "{case} F_u, stage {l}"
                        );
                        assert_eq!(
                            bits(h.as_slice()),
                            bits(h1[l].as_slice()),
                            "{case} H, stage {l}"
                        );
                        // For RK4, F comes from the duals' real parts, the
                        // step's to rounding (tested below).
                        if integrator != Integrator::Rk4 {
                            assert_eq!(
                                bits(&two[l]),
                                bits(&step1[l]),
                                "{case} F is the step's, stage {l}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// Outputs of other shapes than the exact ones (here an H one row and
    /// column larger, as a caller's workspace might be) take the one-stage
    /// path, which indexes them by (row, column): the same entries as two
    /// one-stage calls, the extra ones untouched.
    #[test]
    fn stage_pairs_with_larger_outputs_are_the_one_stage_results() {
        let mut rng = StdRng::seed_from_u64(78);
        let d = random_model(&mut rng, 5, Integrator::Euler);
        let (nx, nu) = (d.nx(), d.nu());
        let k = nx + nu;
        let x: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..nx).map(|_| rng.gen_range(-3.0..3.0)).collect())
            .collect();
        let u: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..nu).map(|_| rng.gen_range(-9.0..9.0)).collect())
            .collect();
        let w: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..nx).map(|_| rng.gen_range(-9.0..9.0)).collect())
            .collect();
        let mut want = [
            DMatrix::from_element(k + 1, k + 1, 7.0),
            DMatrix::from_element(k + 1, k + 1, 7.0),
        ];
        let (mut next, mut fx, mut fu) = (
            vec![0.0; nx],
            DMatrix::zeros(nx, nx),
            DMatrix::zeros(nx, nu),
        );
        for l in 0..2 {
            jacobian_and_weighted_hessian(
                &d,
                &x[l],
                &u[l],
                &w[l],
                &mut next,
                &mut fx,
                &mut fu,
                &mut want[l],
            );
        }
        let [mut ha, mut hb] = [
            DMatrix::from_element(k + 1, k + 1, 7.0),
            DMatrix::from_element(k + 1, k + 1, 7.0),
        ];
        let (mut n0, mut n1) = (vec![0.0; nx], vec![0.0; nx]);
        let [mut fx0, mut fx1] = [DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nx)];
        let [mut fu0, mut fu1] = [DMatrix::zeros(nx, nu), DMatrix::zeros(nx, nu)];
        jacobian_and_weighted_hessian2(
            &d,
            [&x[0], &x[1]],
            [&u[0], &u[1]],
            [&w[0], &w[1]],
            PairOut {
                next: [&mut n0, &mut n1],
                fx: [&mut fx0, &mut fx1],
                fu: [&mut fu0, &mut fu1],
                h: [&mut ha, &mut hb],
            },
        );
        assert_eq!(bits(ha.as_slice()), bits(want[0].as_slice()));
        assert_eq!(bits(hb.as_slice()), bits(want[1].as_slice()));
        assert_eq!(ha[(k, k)], 7.0);
    }

    #[test]
    fn first_and_second_derivatives_match_central_differences() {
        let mut rng = StdRng::seed_from_u64(10);
        for integrator in [Integrator::Euler, Integrator::SemiImplicit, Integrator::Rk4] {
            for n in 1..=MAX_LINKS {
                for _ in 0..5 {
                    let d = random_model(&mut rng, n, integrator);
                    let (nx, nu) = (d.nx(), d.nu());
                    let k = nx + nu;
                    let z: Vec<f64> = (0..k)
                        .map(|i| {
                            if i < n {
                                rng.gen_range(-3.0..3.0)
                            } else if i < nx {
                                rng.gen_range(-2.0..2.0)
                            } else {
                                rng.gen_range(-10.0..10.0)
                            }
                        })
                        .collect();
                    let mut next = vec![0.0; nx];
                    let mut fx = DMatrix::zeros(nx, nx);
                    let mut fu = DMatrix::zeros(nx, nu);
                    jacobian(&d, &z[..nx], &z[nx..], &mut next, &mut fx, &mut fu);
                    // F is `step_pair`'s (the closed form's) to the bit for the
                    // Euler schemes, and the step's to a few roundings for RK4
                    // (the duals' real parts); the model's own step is what
                    // the differences below are taken of.
                    if integrator == Integrator::Rk4 {
                        for (a, b) in next.iter().zip(step_z(&d, &z)) {
                            assert!((a - b).abs() <= 1e-13 * (1.0 + b.abs()));
                        }
                    } else {
                        let mut pair = vec![f64::NAN; nx];
                        step_pair(&d, &z[..nx], &z[nx..], &mut pair);
                        assert_eq!(bits(&next), bits(&pair), "{integrator:?} n={n}");
                    }
                    // Entry-wise relative error, with a floor of 1e-3 of the largest
                    // entry of the whole derivative object: entries that are exactly
                    // zero are then held to 1e-9 of that scale, which is above the
                    // differences' own rounding, ≈ cond(M)·ε·|J|/h.
                    let jscale = fx.amax().max(fu.amax());
                    for c in 0..k {
                        let fd = central(&|zz| step_z(&d, zz), &z, c);
                        for i in 0..nx {
                            let ad = if c < nx { fx[(i, c)] } else { fu[(i, c - nx)] };
                            let e = rel(ad, fd[i], 1e-3 * jscale);
                            assert!(
                                e <= 1e-6,
                                "{integrator:?} n={n} dF{i}/dz{c}: ad {ad} fd {}",
                                fd[i]
                            );
                        }
                    }
                    // Second derivatives: the Hessian of each output F_i against
                    // central differences of row i of the AD Jacobian.
                    let hs: Vec<DMatrix<f64>> = (0..nx)
                        .map(|i| {
                            let mut w = vec![0.0; nx];
                            w[i] = 1.0;
                            let mut hz = DMatrix::zeros(k, k);
                            weighted_hessian(&d, &z[..nx], &z[nx..], &w, &mut hz);
                            hz
                        })
                        .collect();
                    let tscale = hs.iter().map(|h| h.amax()).fold(0.0, f64::max);
                    for (i, hz) in hs.iter().enumerate() {
                        let row = |zz: &[f64]| {
                            let (a, b) = jacobian_z(&d, zz);
                            (0..k)
                                .map(|r| if r < nx { a[(i, r)] } else { b[(i, r - nx)] })
                                .collect::<Vec<_>>()
                        };
                        for c in 0..k {
                            let fd = central(&row, &z, c);
                            for r in 0..k {
                                let e = rel(hz[(r, c)], fd[r], 1e-3 * tscale);
                                assert!(
                                    e <= 1e-6,
                                    "{integrator:?} n={n} d2F{i}/dz{r}dz{c}: ad {} fd {}",
                                    hz[(r, c)],
                                    fd[r]
                                );
                                assert_eq!(hz[(r, c)], hz[(c, r)], "H is exactly symmetric");
                            }
                        }
                    }
                }
            }
        }
    }

    /// The AVX2 instances (crate::cpu) compute the bits of the portable
    /// ones: the one-stage Jacobian and Hessian, the stage-pair kernel and
    /// the step, for every link count and both Euler schemes, at random
    /// states, torques and weights. Without AVX2 on the CPU there is no
    /// second instance to compare, which the test says.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_instances_give_the_portable_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("this CPU has no AVX2: only the portable instance runs here");
            return;
        }
        let mut rng = StdRng::seed_from_u64(21);
        for integrator in [Integrator::Euler, Integrator::SemiImplicit] {
            for n in 1..=MAX_LINKS {
                for _ in 0..10 {
                    let d = random_model(&mut rng, n, integrator);
                    let (nx, nu) = (d.nx(), d.nu());
                    let (x, u, w) = random_stage_pair(&mut rng, &d);
                    let case = format!("{integrator:?} n={n}");
                    // [portable, avx2] of each output.
                    let k = nx + nu;
                    let mut next = [vec![0.0; nx], vec![0.0; nx]];
                    let mut fx = [DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nx)];
                    let mut fu = [DMatrix::zeros(nx, nu), DMatrix::zeros(nx, nu)];
                    let mut h = [DMatrix::zeros(k, k), DMatrix::zeros(k, k)];
                    let ([n0, n1], [fx0, fx1], [fu0, fu1], [h0, h1]) =
                        (&mut next, &mut fx, &mut fu, &mut h);
                    euler_pair_portable(&d, &x[0], &u[0], &w[0], h0, Some((n0, fx0, fu0)));
                    // SAFETY: AVX2 is present (checked above).
                    unsafe { euler_pair_avx2(&d, &x[0], &u[0], &w[0], h1, Some((n1, fx1, fu1))) };
                    assert_eq!(bits(&next[0]), bits(&next[1]), "{case} F");
                    assert_eq!(bits(fx[0].as_slice()), bits(fx[1].as_slice()), "{case} F_x");
                    assert_eq!(bits(fu[0].as_slice()), bits(fu[1].as_slice()), "{case} F_u");
                    assert_eq!(bits(h[0].as_slice()), bits(h[1].as_slice()), "{case} H");
                    let mut step = [vec![0.0; nx], vec![0.0; nx]];
                    step_pair_portable(&d, &x[1], &u[1], &mut step[0]);
                    // SAFETY: AVX2 is present (checked above).
                    unsafe { step_pair_avx2(&d, &x[1], &u[1], &mut step[1]) };
                    assert_eq!(bits(&step[0]), bits(&step[1]), "{case} step");
                    if n != 5 {
                        continue;
                    }
                    // The stage-pair kernel: [portable, avx2] × two stages.
                    let mut next = [
                        [vec![0.0; nx], vec![0.0; nx]],
                        [vec![0.0; nx], vec![0.0; nx]],
                    ];
                    let z = |r, c| [DMatrix::zeros(r, c), DMatrix::zeros(r, c)];
                    let (mut fx, mut fu, mut h) = (
                        [z(nx, nx), z(nx, nx)],
                        [z(nx, nu), z(nx, nu)],
                        [z(k, k), z(k, k)],
                    );
                    let (xs, us, ws) = ([&x[0][..], &x[1]], [&u[0][..], &u[1]], [&w[0][..], &w[1]]);
                    let [[n0, n1], [n2, n3]] = &mut next;
                    let [[fx0, fx1], [fx2, fx3]] = &mut fx;
                    let [[fu0, fu1], [fu2, fu3]] = &mut fu;
                    let [[h0, h1], [h2, h3]] = &mut h;
                    let portable = PairOut {
                        next: [n0, n1],
                        fx: [fx0, fx1],
                        fu: [fu0, fu1],
                        h: [h0, h1],
                    };
                    weighted_hessian_euler2::<5, 15>(&d, xs, us, ws, portable);
                    let avx2 = PairOut {
                        next: [n2, n3],
                        fx: [fx2, fx3],
                        fu: [fu2, fu3],
                        h: [h2, h3],
                    };
                    // SAFETY: AVX2 is present (checked above).
                    unsafe { stage_pair_avx2(&d, xs, us, ws, avx2) };
                    for s in 0..2 {
                        assert_eq!(bits(&next[0][s]), bits(&next[1][s]), "{case} pair F {s}");
                        for (name, m) in [("F_x", &fx), ("F_u", &fu), ("H", &h)] {
                            assert_eq!(
                                bits(m[0][s].as_slice()),
                                bits(m[1][s].as_slice()),
                                "{case} pair {name} {s}"
                            );
                        }
                    }
                }
            }
        }
    }
}
