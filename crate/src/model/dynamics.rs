//! Rigid-body dynamics of the planar chain, written once and generic over the
//! scalar type so that automatic differentiation runs through it.
//!
//! Notation: link i has absolute angle φ_i = q_1 + … + q_i, unit vector
//! e_i = (cos φ_i, sin φ_i) and normal e⊥_i = (−sin φ_i, cos φ_i); its
//! proximal joint is at o_i (o_1 = 0) and its centre of mass at
//! c_i = o_i + l_c,i e_i. The equations of motion are
//!
//! ```text
//!     M(q) q̈ + C(q, q̇) + G(q) = u
//! ```
//!
//! * inverse dynamics by the recursive Newton–Euler algorithm (Luh, Walker &
//!   Paul 1980; Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 5),
//!   O(n), with gravity entered as an upward acceleration of the base;
//! * M by the composite-rigid-body idea, M_ij = Σ_{k ≥ max(i,j)} [I_k +
//!   m_k (c_k − o_i)·(c_k − o_j)], O(n²) with subtree sums;
//! * forward dynamics q̈ = M⁻¹ (u − C − G) by an LDLᵀ solve (no square
//!   roots, so any [`Real`] works).

use super::chain::{Chain, MAX_LINKS};
use crate::numeric::lanes::Lane;
use crate::numeric::real::Real;

type Vec2<T> = [T; 2];

#[inline]
fn cross<T: Real>(a: Vec2<T>, b: Vec2<T>) -> T {
    a[0] * b[1] - a[1] * b[0]
}

/// sin and cos of the absolute link angles φ_i.
#[inline]
fn absolute_angles<T: Real, const L: usize>(q: &[T]) -> ([T; L], [T; L]) {
    let mut s = [T::zero(); L];
    let mut c = [T::zero(); L];
    let mut phi = T::zero();
    for i in 0..q.len() {
        phi += q[i];
        let (si, ci) = phi.sin_cos();
        s[i] = si;
        c[i] = ci;
    }
    (s, c)
}

/// Inverse dynamics u = M(q) q̈ + C(q, q̇) + g·G₁(q), where `gravity` scales
/// the gravity term (pass `chain.gravity`, or 0 to leave it out).
///
/// Newton–Euler: forward pass for the accelerations of each joint and centre
/// of mass, a_c,i = a_o,i + α_i l_c e⊥_i − ω_i² l_c e_i; backward pass for
/// the joint force F_i = m_i a_c,i + F_{i+1} and torque
/// u_i = I_i α_i + u_{i+1} + l_c e_i × F_i + (l_i − l_c) e_i × F_{i+1}.
pub fn inverse_dynamics<T: Real, const L: usize>(
    chain: &Chain,
    q: &[T],
    qd: &[T],
    qdd: &[T],
    gravity: f64,
    u: &mut [T],
) {
    let (s, c) = absolute_angles::<T, L>(q);
    newton_euler::<T, L>(chain, &s, &c, qd, Some(qdd), gravity, u);
}

/// [`inverse_dynamics`] from the sines and cosines of the absolute angles,
/// which [`forward_dynamics`] shares with [`mass_matrix`]: computing them
/// once halves the `sin_cos` calls of a dynamics step. `qdd` = None means
/// q̈ = 0, the bias forces b(q, q̇) = C + G: the acceleration terms are then
/// skipped rather than multiplied by zero (in the dual numbers of RK4's
/// derivatives, full products).
fn newton_euler<T: Real, const L: usize>(
    chain: &Chain,
    s: &[T; L],
    c: &[T; L],
    qd: &[T],
    qdd: Option<&[T]>,
    gravity: f64,
    u: &mut [T],
) {
    let n = chain.n();
    let mut ac: [Vec2<T>; L] = [[T::zero(); 2]; L];
    let mut alpha = [T::zero(); L];
    // Base accelerating upward at g is equivalent to gravity acting downward.
    let mut ao: Vec2<T> = [T::zero(), T::cst(gravity)];
    let mut w = T::zero();
    let mut a = T::zero();
    for i in 0..n {
        let link = &chain.links[i];
        w += qd[i];
        let w2 = w * w;
        // α e⊥ − ω² e, per unit length along the link
        let (tx, ty) = match qdd {
            Some(qdd) => {
                a += qdd[i];
                alpha[i] = a;
                (-(a * s[i]) - w2 * c[i], a * c[i] - w2 * s[i])
            }
            None => (-(w2 * c[i]), -(w2 * s[i])),
        };
        ac[i] = [ao[0] + tx * link.com, ao[1] + ty * link.com];
        ao = [ao[0] + tx * link.length, ao[1] + ty * link.length];
    }
    let mut f_next: Vec2<T> = [T::zero(); 2];
    let mut u_next = T::zero();
    for i in (0..n).rev() {
        let link = &chain.links[i];
        let e = [c[i], s[i]];
        let f = [
            ac[i][0] * link.mass + f_next[0],
            ac[i][1] * link.mass + f_next[1],
        ];
        let spin = match qdd {
            Some(_) => alpha[i] * link.inertia + u_next,
            None => u_next,
        };
        let ui = spin + cross(e, f) * link.com + cross(e, f_next) * (link.length - link.com);
        u[i] = ui;
        u_next = ui;
        f_next = f;
    }
}

/// Joint positions o_1 … o_n and the end effector o_{n+1} (n + 1 points).
pub fn joint_positions<T: Real>(chain: &Chain, q: &[T], out: &mut [[T; 2]]) {
    let (s, c) = absolute_angles::<T, MAX_LINKS>(q);
    let mut p = [T::zero(); 2];
    out[0] = p;
    for i in 0..chain.n() {
        let l = chain.links[i].length;
        p = [p[0] + c[i] * l, p[1] + s[i] * l];
        out[i + 1] = p;
    }
}

/// End-effector position, the tip of the last link.
pub fn end_effector<T: Real>(chain: &Chain, q: &[T]) -> [T; 2] {
    let mut pts = [[T::zero(); 2]; MAX_LINKS + 1];
    joint_positions(chain, q, &mut pts);
    pts[chain.n()]
}

/// Joint-space mass matrix M(q), symmetric; only the leading n×n block of
/// `m` is written.
pub fn mass_matrix<T: Real, const L: usize>(chain: &Chain, q: &[T], m: &mut [[T; L]; L]) {
    let (s, c) = absolute_angles::<T, L>(q);
    composite_inertia::<T, L>(chain, &s, &c, m);
}

/// [`mass_matrix`] from the sines and cosines of the absolute angles.
fn composite_inertia<T: Real, const L: usize>(
    chain: &Chain,
    s: &[T; L],
    c: &[T; L],
    m: &mut [[T; L]; L],
) {
    let n = chain.n();
    let mut o: [Vec2<T>; L] = [[T::zero(); 2]; L];
    let mut com: [Vec2<T>; L] = [[T::zero(); 2]; L];
    let mut p = [T::zero(); 2];
    for i in 0..n {
        let l = &chain.links[i];
        o[i] = p;
        com[i] = [p[0] + c[i] * l.com, p[1] + s[i] * l.com];
        p = [p[0] + c[i] * l.length, p[1] + s[i] * l.length];
    }
    // Subtree sums over k ≥ j: S0 = Σ m_k, S1 = Σ m_k c_k, S2 = Σ (I_k + m_k |c_k|²).
    let mut s0 = 0.0;
    let mut s1 = [T::zero(); 2];
    let mut s2 = T::zero();
    for j in (0..n).rev() {
        let l = &chain.links[j];
        s0 += l.mass;
        s1 = [s1[0] + com[j][0] * l.mass, s1[1] + com[j][1] * l.mass];
        s2 += (com[j][0] * com[j][0] + com[j][1] * com[j][1]) * l.mass + l.inertia;
        for i in 0..=j {
            // Σ_k m_k (c_k − o_i)·(c_k − o_j) + I_k
            let oi = o[i];
            let oj = o[j];
            let v = s2 - (s1[0] * (oi[0] + oj[0]) + s1[1] * (oi[1] + oj[1]))
                + (oi[0] * oj[0] + oi[1] * oj[1]) * s0;
            m[i][j] = v;
            m[j][i] = v;
        }
    }
}

/// Overwrites the leading n × n block of symmetric positive definite `m`
/// (lower triangle read) by its LDLᵀ factors: L strictly below the
/// diagonal, D on it.
pub fn ldl_factor<T: Lane, const L: usize>(n: usize, m: &mut [[T; L]; L]) {
    for j in 0..n {
        let mut d = m[j][j];
        for k in 0..j {
            d -= m[j][k] * m[j][k] * m[k][k];
        }
        m[j][j] = d;
        let inv = T::splat(1.0) / d;
        for i in j + 1..n {
            let mut v = m[i][j];
            for k in 0..j {
                v -= m[i][k] * m[j][k] * m[k][k];
            }
            m[i][j] = v * inv;
        }
    }
}

/// Solves (L D Lᵀ) x = b in place with the factors from [`ldl_factor`].
pub fn ldl_substitute<T: Real, const L: usize>(n: usize, m: &[[T; L]; L], b: &mut [T]) {
    for i in 0..n {
        for k in 0..i {
            let t = m[i][k] * b[k];
            b[i] -= t;
        }
    }
    for i in 0..n {
        b[i] = b[i] / m[i][i];
    }
    for i in (0..n).rev() {
        for k in i + 1..n {
            let t = m[k][i] * b[k];
            b[i] -= t;
        }
    }
}

/// [`ldl_substitute`] for `C` right-hand sides at once, stored by rows
/// (`b[i][c]` is entry i of column c), so that every operation runs across
/// the columns and vectorises. Column by column these are the operations of
/// [`ldl_substitute`] in the same order, so the results are the same bits;
/// the derivatives need 3n solves with one M per step, one call each had
/// cost a twelfth of a chain5 SQP solve (callgrind).
pub fn ldl_substitute_rows<S: Lane, const L: usize, const C: usize>(
    n: usize,
    m: &[[S; L]; L],
    b: &mut [[S; C]; L],
) {
    substitute_rows::<S, L, C, false>(n, m, b);
}

/// [`ldl_substitute_rows`] with the diagonal applied as one reciprocal per
/// row, a multiply per entry instead of a division: the same results to
/// rounding, not to the bit (tested). For the SQP's 3n-column Jacobian
/// solve (15 divisions per row on chain5); the solves whose bits other
/// results rest on keep dividing: q̈ (the SQP's trial steps must give the
/// linearisation's F to the bit) and the DDP's, iLQR's and adjoint's
/// Jacobians and Hessians, whose chain5 paths a rounding-level change
/// re-rolls (with this variant everywhere chain5's iLQR stopped at its
/// 10,000-iteration limit).
pub fn ldl_substitute_rows_reciprocal<S: Lane, const L: usize, const C: usize>(
    n: usize,
    m: &[[S; L]; L],
    b: &mut [[S; C]; L],
) {
    substitute_rows::<S, L, C, true>(n, m, b);
}

#[inline(always)]
fn substitute_rows<S: Lane, const L: usize, const C: usize, const RECIPROCAL: bool>(
    n: usize,
    m: &[[S; L]; L],
    b: &mut [[S; C]; L],
) {
    for i in 0..n {
        let (done, rest) = b.split_at_mut(i);
        let bi = &mut rest[0];
        for (k, bk) in done.iter().enumerate() {
            let mik = m[i][k];
            for (x, &y) in bi.iter_mut().zip(bk) {
                let t = mik * y;
                *x -= t;
            }
        }
    }
    for i in 0..n {
        let d = m[i][i];
        if RECIPROCAL {
            let inv = S::splat(1.0) / d;
            for x in b[i].iter_mut() {
                *x *= inv;
            }
        } else {
            for x in b[i].iter_mut() {
                *x = *x / d;
            }
        }
    }
    for i in (0..n).rev() {
        let (head, tail) = b.split_at_mut(i + 1);
        let bi = &mut head[i];
        for (j, bk) in tail[..n - i - 1].iter().enumerate() {
            let mki = m[i + 1 + j][i];
            for (x, &y) in bi.iter_mut().zip(bk) {
                let t = mki * y;
                *x -= t;
            }
        }
    }
}

/// Forward dynamics q̈ = M(q)⁻¹ (u − C(q, q̇) − G(q)).
pub fn forward_dynamics<T: Real, const L: usize>(
    chain: &Chain,
    q: &[T],
    qd: &[T],
    u: &[T],
    qdd: &mut [T],
) {
    let mut m = [[T::zero(); L]; L];
    forward_dynamics_factored::<T, L>(chain, q, qd, u, qdd, &mut m);
}

/// [`forward_dynamics`], leaving the LDLᵀ factors of M(q) (see
/// [`ldl_factor`]) in `m` for further solves with M, as the derivatives
/// need.
#[inline(always)]
pub fn forward_dynamics_factored<T: Real, const L: usize>(
    chain: &Chain,
    q: &[T],
    qd: &[T],
    u: &[T],
    qdd: &mut [T],
    m: &mut [[T; L]; L],
) {
    let n = chain.n();
    let (s, c) = absolute_angles::<T, L>(q);
    let mut bias = [T::zero(); L];
    newton_euler::<T, L>(chain, &s, &c, qd, None, chain.gravity, &mut bias[..n]);
    for i in 0..n {
        qdd[i] = u[i] - bias[i];
    }
    composite_inertia(chain, &s, &c, m);
    ldl_factor(n, m);
    ldl_substitute(n, m, &mut qdd[..n]);
}

/// Kinetic energy ½ q̇ᵀ M q̇ plus potential energy Σ m_k g y_c,k.
pub fn energy(chain: &Chain, q: &[f64], qd: &[f64]) -> f64 {
    let n = chain.n();
    let mut m = [[0.0; MAX_LINKS]; MAX_LINKS];
    mass_matrix(chain, q, &mut m);
    let mut ke = 0.0;
    for i in 0..n {
        for j in 0..n {
            ke += 0.5 * qd[i] * m[i][j] * qd[j];
        }
    }
    let (s, _) = absolute_angles::<f64, MAX_LINKS>(q);
    let mut y = 0.0;
    let mut pe = 0.0;
    for i in 0..n {
        let l = &chain.links[i];
        pe += l.mass * chain.gravity * (y + s[i] * l.com);
        y += s[i] * l.length;
    }
    ke + pe
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::two_link;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    /// The multi-column solve gives, column by column, the bits of
    /// [`ldl_substitute`] (the derivatives rely on it to leave every result
    /// of a solve unchanged), and its reciprocal variant the same to
    /// rounding, for mass matrices of random chains.
    #[test]
    fn row_stored_substitute_is_bit_identical_to_the_single_column_one() {
        let mut rng = StdRng::seed_from_u64(17);
        for n in 1..=MAX_LINKS {
            let chain = random_chain(&mut rng, n);
            let q: Vec<f64> = (0..n).map(|_| rng.gen_range(-3.0..3.0)).collect();
            let mut m = [[0.0; MAX_LINKS]; MAX_LINKS];
            mass_matrix(&chain, &q, &mut m);
            ldl_factor(n, &mut m);
            let mut rows = [[0.0; 7]; MAX_LINKS];
            for row in rows.iter_mut().take(n) {
                for v in row.iter_mut() {
                    *v = rng.gen_range(-5.0..5.0);
                }
            }
            let before = rows;
            ldl_substitute_rows(n, &m, &mut rows);
            let mut recip = before;
            ldl_substitute_rows_reciprocal(n, &m, &mut recip);
            for c in 0..7 {
                let mut col: Vec<f64> = (0..n).map(|i| before[i][c]).collect();
                ldl_substitute(n, &m, &mut col);
                let scale = col.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                for i in 0..n {
                    assert_eq!(
                        rows[i][c].to_bits(),
                        col[i].to_bits(),
                        "n={n} column {c} row {i}"
                    );
                    let e = (recip[i][c] - col[i]).abs();
                    assert!(
                        e <= 1e-13 * scale,
                        "n={n} column {c} row {i}: {e:e} of {scale:e}"
                    );
                }
            }
        }
    }

    fn random_chain(rng: &mut StdRng, n: usize) -> Chain {
        let links = (0..n)
            .map(|_| {
                let length = rng.gen_range(0.3..1.5);
                let mass = rng.gen_range(0.2..3.0);
                super::super::chain::Link {
                    mass,
                    length,
                    com: rng.gen_range(0.1..0.9) * length,
                    inertia: rng.gen_range(0.2..2.0) * mass * length * length / 12.0,
                }
            })
            .collect();
        Chain {
            links,
            gravity: 9.81,
        }
    }

    fn random_vec(rng: &mut StdRng, n: usize, r: f64) -> Vec<f64> {
        (0..n).map(|_| rng.gen_range(-r..r)).collect()
    }

    #[test]
    fn recursive_matches_closed_form_two_link() {
        let mut rng = StdRng::seed_from_u64(1);
        for _ in 0..500 {
            let chain = random_chain(&mut rng, 2);
            let q = random_vec(&mut rng, 2, 4.0);
            let qd = random_vec(&mut rng, 2, 5.0);
            let (m_ref, c_ref, g_ref) = two_link::mcg(&chain, &q, &qd);
            let mut m = [[0.0; MAX_LINKS]; MAX_LINKS];
            mass_matrix(&chain, &q, &mut m);
            let mut c = [0.0; 2];
            inverse_dynamics::<f64, MAX_LINKS>(&chain, &q, &qd, &[0.0, 0.0], 0.0, &mut c);
            let mut g = [0.0; 2];
            inverse_dynamics::<f64, MAX_LINKS>(
                &chain,
                &q,
                &[0.0, 0.0],
                &[0.0, 0.0],
                chain.gravity,
                &mut g,
            );
            for i in 0..2 {
                assert!((c[i] - c_ref[i]).abs() < 1e-12, "C {c:?} {c_ref:?}");
                assert!((g[i] - g_ref[i]).abs() < 1e-12, "G {g:?} {g_ref:?}");
                for j in 0..2 {
                    assert!((m[i][j] - m_ref[i][j]).abs() < 1e-12);
                }
            }
            // M q̈ from the recursion (gravity and velocity off) equals the closed form.
            let qdd = random_vec(&mut rng, 2, 10.0);
            let mut mq = [0.0; 2];
            inverse_dynamics::<f64, MAX_LINKS>(&chain, &q, &[0.0, 0.0], &qdd, 0.0, &mut mq);
            for i in 0..2 {
                let r = m_ref[i][0] * qdd[0] + m_ref[i][1] * qdd[1];
                assert!((mq[i] - r).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn mass_matrix_symmetric_positive_definite_and_matches_newton_euler() {
        let mut rng = StdRng::seed_from_u64(2);
        for n in 1..=MAX_LINKS {
            for _ in 0..50 {
                let chain = random_chain(&mut rng, n);
                let q = random_vec(&mut rng, n, 6.0);
                let mut m = [[0.0; MAX_LINKS]; MAX_LINKS];
                mass_matrix(&chain, &q, &mut m);
                // Columns from Newton–Euler with unit accelerations: a second formulation.
                for j in 0..n {
                    let mut e = vec![0.0; n];
                    e[j] = 1.0;
                    let mut col = vec![0.0; n];
                    inverse_dynamics::<f64, MAX_LINKS>(
                        &chain,
                        &q,
                        &vec![0.0; n],
                        &e,
                        0.0,
                        &mut col,
                    );
                    for i in 0..n {
                        assert!((col[i] - m[i][j]).abs() < 1e-12 * (1.0 + m[i][j].abs()));
                        assert_eq!(m[i][j], m[j][i]);
                    }
                }
                // Positive definite: LDLᵀ pivots all positive.
                let mut f = m;
                ldl_factor(n, &mut f);
                for i in 0..n {
                    assert!(f[i][i] > 0.0, "pivot {i} = {}", f[i][i]);
                }
            }
        }
    }

    #[test]
    fn inverse_of_forward_dynamics_returns_u() {
        let mut rng = StdRng::seed_from_u64(3);
        for n in 1..=MAX_LINKS {
            for _ in 0..50 {
                let chain = random_chain(&mut rng, n);
                let q = random_vec(&mut rng, n, 6.0);
                let qd = random_vec(&mut rng, n, 4.0);
                let u = random_vec(&mut rng, n, 20.0);
                let mut qdd = vec![0.0; n];
                forward_dynamics::<f64, MAX_LINKS>(&chain, &q, &qd, &u, &mut qdd);
                let mut back = vec![0.0; n];
                inverse_dynamics::<f64, MAX_LINKS>(&chain, &q, &qd, &qdd, chain.gravity, &mut back);
                for i in 0..n {
                    assert!((back[i] - u[i]).abs() < 1e-9 * (1.0 + u[i].abs()));
                }
            }
        }
    }

    #[test]
    fn gravity_torque_holds_any_pose_still() {
        let mut rng = StdRng::seed_from_u64(4);
        for n in 1..=MAX_LINKS {
            let chain = random_chain(&mut rng, n);
            let q = random_vec(&mut rng, n, 6.0);
            let zero = vec![0.0; n];
            let mut g = vec![0.0; n];
            inverse_dynamics::<f64, MAX_LINKS>(&chain, &q, &zero, &zero, chain.gravity, &mut g);
            let mut qdd = vec![1.0; n];
            forward_dynamics::<f64, MAX_LINKS>(&chain, &q, &zero, &g, &mut qdd);
            assert!(qdd.iter().all(|a| a.abs() < 1e-10), "{qdd:?}");
            // and without that torque it falls
            forward_dynamics::<f64, MAX_LINKS>(&chain, &q, &zero, &zero, &mut qdd);
            assert!(qdd.iter().any(|a| a.abs() > 1e-3));
        }
    }

    #[test]
    fn energy_equals_work_of_gravity_for_single_pendulum() {
        // Independent check of `energy`: a rod at angle θ has PE m g l_c sin θ.
        let chain = Chain::uniform(1, 2.0, 1.5);
        let e = energy(&chain, &[0.3], &[2.0]);
        let l = chain.links[0];
        let expect =
            0.5 * (l.inertia + l.mass * l.com * l.com) * 4.0 + l.mass * 9.81 * l.com * 0.3f64.sin();
        assert!((e - expect).abs() < 1e-12);
    }
}
