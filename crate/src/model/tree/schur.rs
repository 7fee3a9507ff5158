//! The constraint-space solve shared by contact dynamics and impacts:
//! λ = A⁺ r for the operational-space inertia inverse A = J M⁻¹ Jᵀ, and the
//! correction M⁻¹ Jᵀ λ it makes to the unconstrained motion.
//!
//! # Why a pseudo-inverse
//!
//! Both callers solve a KKT system
//!
//! ```text
//!     [ M  Jᵀ ] [  x ]   [ b ]
//!     [ J  0  ] [ −λ ] = [ c ]
//! ```
//!
//! by its Schur complement: x = M⁻¹ (b + Jᵀ λ), so J x = c becomes
//! A λ = c − J M⁻¹ b =: r. With k rows of rank k, A is positive definite
//! and λ = A⁻¹ r. Crocoddyl's contact models (Mastalli et al. 2020,
//! `DifferentialActionModelContactFwdDynamics`) hand this to Pinocchio's
//! `forwardDynamics`, which factors A + ε I by Cholesky; with a
//! rank-deficient J it needs the damping ε > 0 (`JMinvJt_damping`), and the
//! constraints then hold only to O(ε). Rank deficiency is the normal case
//! here: a heel and a toe on one rigid foot are 4 rows that constrain the
//! foot's 3 degrees of freedom (the two points' distance is fixed, so one
//! combination of the rows, d·(v_toe − v_heel) with d = p_toe − p_heel, is
//! identically zero), and a pair of feet flat on the ground is 8 rows of
//! rank 6.
//!
//! So λ = A⁺ r, the Moore–Penrose pseudo-inverse, the limit of the damped
//! solution as ε → 0:
//!
//! * x is unique (λ is determined up to null(A) = null(Jᵀ), which Jᵀ
//!   maps to zero) and minimises ‖x − M⁻¹ b‖_M subject to J x = P r + J M⁻¹ b,
//!   P = A A⁺ the projector onto range(A) = range(J): Gauss's principle of
//!   least constraint, with the constraint met in the least-squares sense;
//! * consistent rows (r ∈ range(J), as the drift of two points on one
//!   body is whenever the body is not spinning, and as every impact's is)
//!   are met exactly, to rounding, not to O(ε);
//! * inconsistent ones leave the residual J x − c = −(I − P) r, orthogonal
//!   to range(J): the least-squares solution;
//! * λ is the least-norm multiplier: on a foot it carries no internal
//!   squeeze along d, which no rigid model can determine.
//!
//! # How, without square roots
//!
//! A is factored by LDLᵀ with diagonal pivoting (the largest remaining
//! pivot first, the positive semidefinite form of Cholesky with complete
//! pivoting; Higham, *Accuracy and Stability of Numerical Algorithms*,
//! 2002, §10.3), stopping when the largest remaining pivot falls to
//! [`RANK_TOLERANCE`] times A's largest diagonal entry: P A Pᵀ = B D Bᵀ with
//! B (k × ρ) unit lower trapezoidal, D (ρ × ρ) diagonal and positive, ρ the
//! numerical rank. With G = Bᵀ B (ρ × ρ, positive definite),
//!
//! ```text
//!     A⁺ = Pᵀ B G⁻¹ D⁻¹ G⁻¹ Bᵀ P,
//! ```
//!
//! which satisfies the four Penrose conditions (A A⁺ = A⁺ A = Pᵀ B G⁻¹ Bᵀ P,
//! the orthogonal projector onto range(A)) and needs only LDLᵀ solves with
//! G, so it runs in any [`Real`]. At full rank (B square) it is the plain
//! solve with B D Bᵀ, which is taken directly.
//!
//! The pivot order and the rank are decided on the values (`re`). Where
//! the rank is locally constant, as it is for every structural redundancy
//! (two points on one body, a point listed twice), A⁺ is smooth and dual
//! numbers through this code give its derivatives.

use crate::model::dynamics::{ldl_factor, ldl_substitute};
use crate::numeric::real::Real;

/// Pivots at or below this fraction of A's largest diagonal entry count as
/// zero. The pivot a structural redundancy leaves is rounding, about 1e-16
/// of the diagonal; independent rows with pivots this small would need
/// forces 1e10 times their scale.
pub const RANK_TOLERANCE: f64 = 1e-10;

/// λ = A⁺ r with A = J M⁻¹ Jᵀ (`k` rows of `j`, each of `nq` entries; M
/// given by its LDLᵀ factors in `m`), and `dq` = M⁻¹ Jᵀ λ. Returns the
/// numerical rank of A.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve<T: Real, const L: usize, const R: usize>(
    nq: usize,
    k: usize,
    m: &[[T; L]; L],
    j: &[[T; L]; R],
    r: &[T],
    lambda: &mut [T],
    dq: &mut [T],
) -> usize {
    assert!(k <= R, "{k} constraint rows exceed the capacity {R}");
    // Y = M⁻¹ Jᵀ, row a = M⁻¹ j_a.
    let mut y = [[T::zero(); L]; R];
    for a in 0..k {
        y[a] = j[a];
        ldl_substitute(nq, m, &mut y[a][..nq]);
    }
    let mut w = [[T::zero(); R]; R];
    for a in 0..k {
        for b in a..k {
            let mut s = T::zero();
            for i in 0..nq {
                s += j[a][i] * y[b][i];
            }
            w[a][b] = s;
            w[b][a] = s;
        }
    }
    let mut perm = [0usize; R];
    for (a, p) in perm.iter_mut().enumerate().take(k) {
        *p = a;
    }
    let largest = (0..k).fold(0.0f64, |acc, a| acc.max(w[a][a].re()));
    let floor = RANK_TOLERANCE * largest;
    // Step s: w's trailing block (s.., s..) is the Schur complement, kept
    // symmetric; columns < s below the diagonal hold B.
    let mut rank = 0;
    for s in 0..k {
        let (p, d) = (s..k).fold((s, f64::NEG_INFINITY), |best, a| {
            let v = w[a][a].re();
            if v > best.1 {
                (a, v)
            } else {
                best
            }
        });
        if d.is_nan() || d <= floor {
            break;
        }
        w.swap(s, p);
        for row in w.iter_mut().take(k) {
            row.swap(s, p);
        }
        perm.swap(s, p);
        let pivot = w[s][s];
        for i in s + 1..k {
            w[i][s] = w[i][s] / pivot;
        }
        for i in s + 1..k {
            for c in s + 1..=i {
                let v = w[i][c] - w[i][s] * w[c][s] * pivot;
                w[i][c] = v;
                w[c][i] = v;
            }
        }
        rank = s + 1;
    }
    // The permuted right-hand side, then λ̃ = B G⁻¹ D⁻¹ G⁻¹ Bᵀ r̃.
    let mut x = [T::zero(); R];
    for a in 0..k {
        x[a] = r[perm[a]];
    }
    let b = |i: usize, c: usize| if i == c { T::one() } else { w[i][c] };
    if rank == k {
        for i in 0..k {
            for c in 0..i {
                let t = w[i][c] * x[c];
                x[i] -= t;
            }
        }
        for i in 0..k {
            x[i] = x[i] / w[i][i];
        }
        for i in (0..k).rev() {
            for c in i + 1..k {
                let t = w[c][i] * x[c];
                x[i] -= t;
            }
        }
    } else {
        let mut z = [T::zero(); R];
        for c in 0..rank {
            let mut s = T::zero();
            for i in c..k {
                s += b(i, c) * x[i];
            }
            z[c] = s;
        }
        let mut g = [[T::zero(); R]; R];
        for c in 0..rank {
            for e in 0..=c {
                let mut s = T::zero();
                for i in c..k {
                    s += b(i, c) * b(i, e);
                }
                g[c][e] = s;
                g[e][c] = s;
            }
        }
        ldl_factor(rank, &mut g);
        ldl_substitute(rank, &g, &mut z[..rank]);
        for c in 0..rank {
            z[c] = z[c] / w[c][c];
        }
        ldl_substitute(rank, &g, &mut z[..rank]);
        for i in 0..k {
            let mut s = T::zero();
            for c in 0..rank.min(i + 1) {
                s += b(i, c) * z[c];
            }
            x[i] = s;
        }
    }
    for a in 0..k {
        lambda[perm[a]] = x[a];
    }
    for v in dq[..nq].iter_mut() {
        *v = T::zero();
    }
    for a in 0..k {
        for i in 0..nq {
            dq[i] += lambda[a] * y[a][i];
        }
    }
    rank
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With M = I the solve is λ = (J Jᵀ)⁺ r: at full rank A⁻¹ r, and for
    /// a row listed twice the least-norm λ, which splits the force evenly;
    /// an inconsistent right-hand side gets the least-squares answer.
    #[test]
    fn pseudo_inverse_of_small_systems() {
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            m[i][i] = 1.0;
        }
        ldl_factor(3, &mut m);
        // Full rank: two rows.
        let j = [[1.0, 2.0, 0.0], [0.0, 1.0, 1.0], [0.0; 3]];
        let (mut lambda, mut dq) = ([0.0; 3], [0.0; 3]);
        let rank = solve::<f64, 3, 3>(3, 2, &m, &j, &[1.0, 2.0], &mut lambda, &mut dq);
        assert_eq!(rank, 2);
        // A = [[5, 2], [2, 2]], A⁻¹ [1, 2] = [−1/3, 4/3]
        assert!((lambda[0] + 1.0 / 3.0).abs() < 1e-15 && (lambda[1] - 4.0 / 3.0).abs() < 1e-15);
        // The same row twice: rank 1, λ split evenly, J dq = r.
        let j = [[1.0, 2.0, 0.0], [1.0, 2.0, 0.0], [0.0; 3]];
        let rank = solve::<f64, 3, 3>(3, 2, &m, &j, &[3.0, 3.0], &mut lambda, &mut dq);
        assert_eq!(rank, 1);
        assert!(
            (lambda[0] - 0.3).abs() < 1e-15 && (lambda[1] - 0.3).abs() < 1e-15,
            "{lambda:?}"
        );
        let jdq = dq[0] + 2.0 * dq[1];
        assert!((jdq - 3.0).abs() < 1e-14);
        // Inconsistent: r = [1, 3] for the same row twice; the best is J dq = 2.
        solve::<f64, 3, 3>(3, 2, &m, &j, &[1.0, 3.0], &mut lambda, &mut dq);
        let jdq = dq[0] + 2.0 * dq[1];
        assert!((jdq - 2.0).abs() < 1e-14, "{jdq}");
        assert!((lambda[0] - lambda[1]).abs() < 1e-15);
        // No constraint force where nothing can be constrained.
        let j = [[0.0; 3]; 3];
        let rank = solve::<f64, 3, 3>(3, 3, &m, &j, &[1.0, 2.0, 3.0], &mut lambda, &mut dq);
        assert_eq!((rank, lambda, dq), (0, [0.0; 3], [0.0; 3]));
    }
}
