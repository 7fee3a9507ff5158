//! First and second derivatives of the discrete step F(x, u).
//!
//! With z = (x, u) ∈ R^K, K = 3n:
//! * [`jacobian`] returns F_x = ∂F/∂x (2n × 2n) and F_u = ∂F/∂u (2n × n):
//!   for the Euler schemes in closed form ([`super::planar`]), for RK4 by
//!   one-direction duals through [`Discrete::step_in`] (the engine of
//!   [`super::tree`]); [`jacobian_dual`] is the automatic-differentiation
//!   form for every scheme, the second formulation the tests hold the
//!   closed form to;
//! * [`weighted_hessian`] returns Σ_i w_i ∇²_zz F_i, the contraction of the
//!   second-derivative tensor with a weight vector (in DDP, w = V'_x).
//!
//! Every solver rolls out [`Discrete::step`], the model's production step
//! (for the Euler schemes q̈ from the chain's pair terms, `model::pair_terms`),
//! and linearises it by [`jacobian`], whose F is that step's to the bit.
//! The recursive dynamics (`Discrete::step_in`) are the second formulation
//! the tests hold both to.
//!
//! For the two Euler schemes the step is F = (linear in x) + dt·(…)·q̈, so
//! Σ_i w_i ∇²F_i = Σ_i c_i ∇²q̈_i with c = dt·w_q̇ (explicit) or
//! c = dt·w_q̇ + dt²·w_q (semi-implicit), and that Hessian has a closed form
//! from the chain's Lagrangian in absolute angles, O(n²) per call
//! ([`super::planar`]; no automatic differentiation at all).
//!
//! RK4 is not affine in u and takes the general path
//! [`weighted_hessian_nested`]: one hyper-dual pass per pair j ≤ k, z_j
//! seeded in the inner dual and z_k in the outer, whose mixed part is
//! ∂²F_i/∂z_j∂z_k ([`super::tree::second_order`]).
//!
//! The closed form's sizes are compile-time constants so that its arrays
//! live on the stack; `crate::links!` picks them from the link count.

use super::euler::{assemble_affine, link_count};
use super::planar::weighted_hessian_euler;
#[cfg(not(target_arch = "wasm32"))]
use super::planar::weighted_hessian_euler2;
pub use super::planar::PairOut;
use super::tree::{second_order, split_jacobian, StageFunction};
use crate::model::discrete::Discrete;
use crate::model::dynamics::{forward_dynamics_factored, inverse_dynamics, ldl_substitute_rows};
use crate::model::{Integrator, MAX_LINKS};
use crate::numeric::dual::Dual;
use crate::numeric::real::Real;
use nalgebra::DMatrix;

/// F(x, u), F_x and F_u at (x, u). `fx` must be 2n × 2n and `fu` 2n × n.
///
/// For the two Euler schemes in closed form from the pair terms
/// (`planar::jacobian_euler`): F is [`Discrete::step`]'s to the bit, and
/// the Jacobians are those of [`jacobian_and_weighted_hessian`] to the bit,
/// so every solver linearises the F it steps. That form takes less time per
/// call than Newton–Euler in duals natively, and less again in wasm, where
/// the dual-number code runs relatively slower. [`jacobian_dual`] is the
/// automatic-differentiation form, the second formulation the tests hold
/// this one to.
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
            crate::links!(d.n(), |N, _NX, K, _NX2| {
                jacobian_euler::<N, K>(d, x, u, (next, fx, fu))
            })
        }
        Integrator::Rk4 => jacobian_rk4(d, x, u, next, fx, fu),
    }
}

/// An arm's recursive step ([`Discrete::step_in`]) as a function of
/// (x, u) for the one-direction duals of [`super::tree`], which RK4 takes
/// its derivatives by: RK4 is rare in a solve, and those duals are the
/// instances a character's step uses already.
struct ChainStep<'a>(&'a Discrete);

impl StageFunction for ChainStep<'_> {
    fn dims(&self) -> (usize, usize, usize) {
        (self.0.nx(), self.0.nu(), self.0.nx())
    }
    fn eval<T: Real>(&self, x: &[T], u: &[T], out: &mut [T]) {
        self.0.step_in::<T, MAX_LINKS, { 2 * MAX_LINKS }>(x, u, out)
    }
}

/// RK4's Jacobian by one-direction duals through the whole step; `next` is
/// their real parts.
fn jacobian_rk4(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    split_jacobian(&ChainStep(d), x, u, next, fx, fu)
}

/// [`jacobian`] by automatic differentiation through [`Discrete::step`]:
/// F is the step's to the bit. For the Euler schemes only Newton–Euler
/// runs in duals (`jacobian_affine_k`), for RK4 the whole step (as in
/// [`jacobian`]). No solver uses it: the tests hold the closed form to it and
/// the benchmarks time both.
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
            crate::links!(d.n(), |N, NX, K, _NX2| {
                jacobian_affine_k::<K, N, NX>(d, x, u, next, fx, fu)
            })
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
/// (mass matrix and LDLᵀ in duals, [`jacobian_k`], kept for RK4) costs
/// several times this pass. F itself is computed with the same operations
/// as the recursive step [`Discrete::step_in`], so `next` matches it.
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

/// [`jacobian`] for any integrator: all K = 3n directions seeded in one
/// `Dual<f64, K>` through the whole step (the tests' third formulation).
#[cfg(test)]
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
/// Newton–Euler in duals and a second forward dynamics. They agree with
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
/// `d`: natively, for either Euler scheme and every link count; elsewhere
/// it is two one-stage calls, and a stage loop is better off calling those
/// itself. The wasm build has no two-lane kernel: one instance per link
/// count would not fit the page's 400 KB (gzipped) budget.
pub fn has_stage_pairs(d: &Discrete) -> bool {
    cfg!(not(target_arch = "wasm32"))
        && matches!(d.integrator, Integrator::Euler | Integrator::SemiImplicit)
}

/// [`jacobian_and_weighted_hessian`] at two stages at once (element l of
/// each argument is stage l), for the stage loops of a linearisation: where
/// [`has_stage_pairs`], the pair-term kernels run both stages in the two
/// lanes of one register (`numeric::lanes`), each output the bits of the
/// one-stage call; otherwise it is two one-stage calls.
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
    #[cfg(not(target_arch = "wasm32"))]
    if has_stage_pairs(d) && exact {
        return stage_pair(d, x, u, w, out);
    }
    let _ = exact;
    let PairOut { next, fx, fu, h } = out;
    for (l, (((next, fx), fu), h)) in next.into_iter().zip(fx).zip(fu).zip(h).enumerate() {
        jacobian_and_weighted_hessian(d, x[l], u[l], w[l], next, fx, fu, h);
    }
}

/// The two-lane kernel at the link count's fixed sizes.
#[cfg(not(target_arch = "wasm32"))]
#[inline]
fn stage_pair(d: &Discrete, x: [&[f64]; 2], u: [&[f64]; 2], w: [&[f64]; 2], out: PairOut) {
    crate::links!(d.n(), |N, _NX, K, _NX2| {
        weighted_hessian_euler2::<N, K>(d, x, u, w, out)
    })
}

/// The pair-term Hessian (and, if asked, Jacobian) at the link count's
/// fixed sizes.
fn euler_pair(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
    jac: Option<super::planar::JacobianOut>,
) {
    crate::links!(d.n(), |N, _NX, K, _NX2| {
        weighted_hessian_euler::<N, K>(d, x, u, w, h, jac)
    })
}

/// [`weighted_hessian`] by one hyper-dual pass per pair of directions
/// through the whole step ([`super::tree::second_order`]), for any
/// integrator; the reference the closed form is tested against, and RK4's
/// Hessian in a solve.
pub fn weighted_hessian_nested(
    d: &Discrete,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
) {
    second_order(&ChainStep(d), x, u, w, h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Integrator;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    /// F by the recursive dynamics (`Discrete::step_in`), the second
    /// formulation the closed form is held to.
    fn step_z(d: &Discrete, z: &[f64]) -> Vec<f64> {
        let nx = d.nx();
        let mut out = vec![0.0; nx];
        d.step_in::<f64, MAX_LINKS, { 2 * MAX_LINKS }>(&z[..nx], &z[nx..], &mut out);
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
                    let d = Discrete::random(&mut rng, n, integrator);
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

    /// `Discrete::step` is the F of `jacobian_and_weighted_hessian` to the
    /// bit (the solvers rely on it: a trial rolled out with it has exactly
    /// the defects its next linearisation computes) and the recursive
    /// step's (`Discrete::step_in`) to rounding, for every link count, both
    /// schemes; with RK4 it is the recursive step.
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
            d.step(x, u, &mut pair);
            assert_eq!(bits(&pair), bits(&next), "n = {}", d.n());
            let f = step_z(d, z);
            for (a, b) in pair.iter().zip(&f) {
                assert!((a - b).abs() <= 1e-13 * (1.0 + b.abs()), "F, n = {}", d.n());
            }
            let mut rk4 = d.clone();
            rk4.integrator = Integrator::Rk4;
            let (mut a, mut b) = (vec![0.0; nx], vec![1.0; nx]);
            rk4.step(x, u, &mut a);
            rk4.step_in::<f64, MAX_LINKS, { 2 * MAX_LINKS }>(x, u, &mut b);
            assert_eq!(bits(&a), bits(&b), "RK4, n = {}", d.n());
        });
    }

    /// The explicit-Euler Jacobian has the blocks A = [I dt·I; ∗],
    /// B = [0; ∗] exactly and the semi-implicit one A_q = [I 0] + dt·A_v,
    /// B_q = dt·B_v, for every link count, and neither has the other's: the
    /// SQP's QP relies on it (`riccati::Blocks`) to skip or fold them.
    #[test]
    fn euler_jacobians_have_the_exact_blocks_the_sqp_uses() {
        use crate::numeric::dense::{is_euler, is_semi_implicit};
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
    /// the largest difference is 3.7 κ(M) ε (κ up to 2.9e3 at n = 5 … 8). A
    /// fixed bound such as 1e-12 would be a bound on one rounding pattern
    /// (n = 7, κ = 1.8e3 reaches 1.17e-12), not on the method.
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
            crate::links!(n, |N, NX, K, _NX2| {
                jacobian_k::<K, N, NX>(d, x, u, &mut next_full, &mut fx_full, &mut fu_full)
            });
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
    /// `Discrete::step`'s, which the line search uses), for every link count and
    /// integrator: natively the Euler schemes run the lane kernel, RK4
    /// (and every scheme in wasm) the one-stage fallback. The two stages are drawn
    /// independently, so that their angles fall in different quadrants of
    /// the sine and cosine.
    #[test]
    fn stage_pairs_are_the_one_stage_bits() {
        let mut rng = StdRng::seed_from_u64(77);
        for integrator in [Integrator::Euler, Integrator::SemiImplicit, Integrator::Rk4] {
            for n in 1..=MAX_LINKS {
                for _ in 0..20 {
                    let d = Discrete::random(&mut rng, n, integrator);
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
                        d.step(&x[l], &u[l], &mut step1[l]);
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
        let d = Discrete::random(&mut rng, 5, Integrator::Euler);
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
                    let d = Discrete::random(&mut rng, n, integrator);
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
                    // F is `Discrete::step`'s (the closed form's) to the bit
                    // for the Euler schemes, and the recursive step's to a few
                    // roundings for RK4 (the duals' real parts); the recursive
                    // step is what the differences below are taken of.
                    if integrator == Integrator::Rk4 {
                        for (a, b) in next.iter().zip(step_z(&d, &z)) {
                            assert!((a - b).abs() <= 1e-13 * (1.0 + b.abs()));
                        }
                    } else {
                        let mut pair = vec![f64::NAN; nx];
                        d.step(&z[..nx], &z[nx..], &mut pair);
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
}
