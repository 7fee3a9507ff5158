//! The chain's dynamics in absolute angles, from its Lagrangian: the
//! production forward dynamics of the Euler schemes (`Discrete::step`),
//! whose derivatives `diff::planar` takes in closed form. The recursive
//! formulation of [`super::dynamics`] (composite inertia and Newton–Euler)
//! is the second one, which the tests hold this one to and which the
//! dual-number derivatives and RK4 run through.
//!
//! # The chain in absolute angles
//!
//! With φ = Lq (φ_j = q_1 + … + q_j, L lower-triangular ones), link j's
//! mass m_j, length l_j, centre of mass at c_j along it, inertia I_j about
//! it, and S_j = Σ_{k>j} m_k, the kinetic and potential energies are
//!
//! ```text
//!     T = ½ Σ_jk A_jk cos(φ_j − φ_k) φ̇_j φ̇_k,    V = g Σ_j B_j sin φ_j,
//!     A_jj = m_j c_j² + I_j + l_j² S_j,   A_jk = l_j (m_k c_k + l_k S_k) (j < k),
//!     B_j = m_j c_j + l_j S_j,
//! ```
//!
//! so Lagrange's equations give the generalised forces on the φ_j
//!
//! ```text
//!     Q_j(φ, φ̇, φ̈) = Σ_k A_jk [cos(φ_j − φ_k) φ̈_k + sin(φ_j − φ_k) φ̇_k²] + g B_j cos φ_j
//! ```
//!
//! and the joint torques ID(q, q̇, q̈) = LᵀQ(Lq, Lq̇, Lq̈) (virtual work:
//! τᵀδq = Qᵀδφ). Every term couples two links only, which is what makes its
//! derivatives cheap (the same form as the report's 2-link M, C, G).

use super::chain::Chain;
use super::dynamics::{ldl_factor, ldl_substitute_rows};
use crate::numeric::lanes::Lane;

/// (Lᵀ X L)_ab = Σ_{j ≥ a} Σ_{k ≥ b} X_jk, in place, by suffix sums.
#[inline]
pub(crate) fn congruence<S: Lane, const N: usize>(n: usize, x: &mut [[S; N]; N]) {
    for row in x.iter_mut().take(n) {
        for k in (0..n.saturating_sub(1)).rev() {
            let next = row[k + 1];
            row[k] += next;
        }
    }
    for j in (0..n.saturating_sub(1)).rev() {
        for b in 0..n {
            let next = x[j + 1][b];
            x[j][b] += next;
        }
    }
}

/// The chain's pair terms at x: the coefficients A, B of T and V, the sines
/// and cosines of the absolute angles and of their differences, the
/// absolute rates φ̇, and M(q) and the bias b(q, q̇) = C + G assembled from
/// them. M and b are a second formulation of [`super::dynamics`] (tested
/// in `diff::planar` against its composite-rigid-body M and Newton–Euler
/// bias). `S` is `f64` for one stage or `F64x2` for two
/// (`numeric::lanes`); A and B, the same for both, are in both lanes.
pub(crate) struct PairTerms<S, const N: usize> {
    pub(crate) a: [[S; N]; N],
    pub(crate) b: [S; N],
    pub(crate) s: [S; N],
    pub(crate) c: [S; N],
    pub(crate) om: [S; N],
    pub(crate) cc: [[S; N]; N],
    pub(crate) ss: [[S; N]; N],
    /// M(q), full (both triangles).
    pub(crate) m: [[S; N]; N],
    pub(crate) bias: [S; N],
}

impl<S: Lane, const N: usize> PairTerms<S, N> {
    /// The initial values [`pair_terms`] builds on (zero, and cos 0 = 1
    /// on the diagonal of `cc`).
    #[inline(always)]
    pub(crate) fn new() -> Self {
        let (zero, one) = (S::splat(0.0), S::splat(1.0));
        PairTerms {
            a: [[zero; N]; N],
            b: [zero; N],
            s: [zero; N],
            c: [zero; N],
            om: [zero; N],
            cc: [[one; N]; N],
            ss: [[zero; N]; N],
            m: [[zero; N]; N],
            bias: [zero; N],
        }
    }
}

/// The pair terms at x, written into `p` (fresh from [`PairTerms::new`]).
/// Into the caller's struct, not returned by value: a returned struct, or
/// arrays built apart and moved into it, become copies (natively calls of
/// memcpy; in wasm `memory.copy`, which V8 runs as a call out of the
/// compiled code).
#[inline(always)]
pub(crate) fn pair_terms<S: Lane, const N: usize>(chain: &Chain, x: &[S], p: &mut PairTerms<S, N>) {
    let n = crate::numeric::trip::<N>(chain.n());
    let links = &chain.links;
    let PairTerms {
        a,
        b,
        s,
        c,
        om,
        cc,
        ss,
        m,
        bias: rhs,
    } = p;
    // Coefficients of T and V.
    let mut beyond = 0.0;
    for j in (0..n).rev() {
        let l = &links[j];
        a[j][j] = S::splat(l.mass * l.com * l.com + l.inertia + l.length * l.length * beyond);
        b[j] = S::splat(l.mass * l.com + l.length * beyond);
        beyond += l.mass;
    }
    for j in 0..n {
        for k in j + 1..n {
            a[j][k] = S::splat(links[j].length) * b[k];
            a[k][j] = a[j][k];
        }
    }
    // Absolute angles, rates, and the pair terms cos, sin(φ_j − φ_k).
    let (mut phi, mut rate) = (S::splat(0.0), S::splat(0.0));
    for j in 0..n {
        phi += x[j];
        rate += x[n + j];
        (s[j], c[j]) = phi.lane_sin_cos();
        om[j] = rate;
    }
    for j in 0..n {
        for k in j + 1..n {
            cc[j][k] = c[j] * c[k] + s[j] * s[k];
            cc[k][j] = cc[j][k];
            ss[j][k] = s[j] * c[k] - c[j] * s[k];
            ss[k][j] = -ss[j][k];
        }
    }
    // M = Lᵀ M_φ L and the bias b = Lᵀ b_φ.
    let g = S::splat(chain.gravity);
    for j in 0..n {
        let mut bias = g * b[j] * c[j];
        for k in 0..n {
            m[j][k] = a[j][k] * cc[j][k];
            bias += a[j][k] * ss[j][k] * om[k] * om[k];
        }
        rhs[j] = bias;
    }
    for j in (0..n.saturating_sub(1)).rev() {
        let next = rhs[j + 1];
        rhs[j] += next;
    }
    congruence(n, m);
}

/// q̈ = M⁻¹(u − b) at (x, u) from the pair terms and one LDLᵀ of M: the
/// q̈ that `diff::planar::weighted_hessian_euler` forms for its F and F_x, F_u, by the
/// same operations (a one-column solve does per column what the two-column
/// one does), so the same bits.
///
/// Out of line in wasm, so that each link count is a function of its own:
/// V8 compiles one large function holding every instance (as inlined into
/// `Discrete::step`'s dispatch) into slower code than each on its own.
/// Natively it is inlined by force into each link count's step.
#[cfg_attr(target_arch = "wasm32", inline(never))]
#[cfg_attr(not(target_arch = "wasm32"), inline(always))]
pub(crate) fn acceleration<const N: usize>(chain: &Chain, x: &[f64], u: &[f64]) -> [f64; N] {
    factored_acceleration::<f64, N>(chain, x, u, &mut PairTerms::new())
}

/// [`acceleration`], leaving the pair terms it used in `pair` (fresh from
/// [`PairTerms::new`]) with M factored in place: `pair.m` then holds its
/// LDLᵀ factors (in place for the reason of [`pair_terms`]).
#[inline(always)]
pub(crate) fn factored_acceleration<S: Lane, const N: usize>(
    chain: &Chain,
    x: &[S],
    u: &[S],
    pair: &mut PairTerms<S, N>,
) -> [S; N] {
    let n = crate::numeric::trip::<N>(chain.n());
    pair_terms::<S, N>(chain, x, pair);
    ldl_factor(n, &mut pair.m);
    let mut rhs = [[S::splat(0.0); 1]; N];
    for i in 0..n {
        rhs[i][0] = u[i] - pair.bias[i];
    }
    ldl_substitute_rows(n, &pair.m, &mut rhs);
    let mut qdd = [S::splat(0.0); N];
    for i in 0..n {
        qdd[i] = rhs[i][0];
    }
    qdd
}
