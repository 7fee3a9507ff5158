//! The fixed-size products of the sweeps (`gemm_nn_fixed`, `gemm_tn_kp`,
//! `euler_tn`) with every column taken as ⌊P/2⌋ explicit two-lane vectors
//! (`numeric::lanes::F64x2`) and, for odd P, one scalar entry. The
//! lane-wise + and × are the IEEE operations of `f64` and every entry gets
//! the same terms in the same order, so the results are those of the scalar
//! loops, bit for bit (tested below against them; in the browser,
//! tests/page/parity.test.mjs).
//!
//! Only the wasm build calls them: there LLVM vectorises a column of 10 as
//! four pairs and two scalar chains, where five pairs take 5/6 of the
//! operations. Natively the scalar loops stay, which LLVM vectorises with
//! the native vector width.
#![cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]

use super::{NnArgs, TnArgs};
use crate::numeric::lanes::{F64x2, Lane};

#[inline(always)]
fn pair(v: &[f64], i: usize) -> F64x2 {
    F64x2::new(v[i], v[i + 1])
}

#[inline(always)]
fn store(v: &mut [f64], i: usize, p: F64x2) {
    let [x, y] = p.lanes();
    v[i] = x;
    v[i + 1] = y;
}

/// [`super::gemm_nn_fixed`]: R = 2h (+ 1).
#[inline(always)]
pub(super) fn gemm_nn<const R: usize>(k: usize, q: usize, (beta, a, lda, b, ldb, c, ldc): NnArgs) {
    let (h2, odd) = (R / 2, R % 2 == 1);
    for j in 0..q {
        let cj = &mut c[j * ldc..j * ldc + R];
        let mut acc = [F64x2::splat(0.0); R];
        let mut last = 0.0;
        if beta == 1.0 {
            for (h, s) in acc[..h2].iter_mut().enumerate() {
                *s = pair(cj, 2 * h);
            }
            if odd {
                last = cj[R - 1];
            }
        } else if beta != 0.0 {
            for (h, s) in acc[..h2].iter_mut().enumerate() {
                *s = pair(cj, 2 * h) * F64x2::splat(beta);
            }
            if odd {
                last = cj[R - 1] * beta;
            }
        }
        for (l, &blj) in b[j * ldb..j * ldb + k].iter().enumerate() {
            let al = &a[l * lda..l * lda + R];
            let bl = F64x2::splat(blj);
            for (h, s) in acc[..h2].iter_mut().enumerate() {
                *s += bl * pair(al, 2 * h);
            }
            if odd {
                last += blj * al[R - 1];
            }
        }
        for (h, s) in acc[..h2].iter().enumerate() {
            store(cj, 2 * h, *s);
        }
        if odd {
            cj[R - 1] = last;
        }
    }
}

/// [`super::gemm_tn_kp`]: P = 2h (+ 1).
#[inline(always)]
pub(super) fn gemm_tn_kp<const K: usize, const P: usize>(
    q: usize,
    (alpha, a, lda, b, ldb, beta, c, ldc): TnArgs,
) {
    let (h2, odd) = (P / 2, P % 2 == 1);
    let mut at = [[F64x2::splat(0.0); P]; K];
    let mut at_last = [0.0; K];
    for (k, row) in at.iter_mut().enumerate() {
        for (h, v) in row[..h2].iter_mut().enumerate() {
            *v = F64x2::new(a[2 * h * lda + k], a[(2 * h + 1) * lda + k]);
        }
        if odd {
            at_last[k] = a[(P - 1) * lda + k];
        }
    }
    for j in 0..q {
        let bj = &b[j * ldb..j * ldb + K];
        let mut acc = [F64x2::splat(-0.0); P];
        let mut last = -0.0;
        for ((row, &al), &bkj) in at.iter().zip(&at_last).zip(bj) {
            let bk = F64x2::splat(bkj);
            for (s, &aki) in acc[..h2].iter_mut().zip(row) {
                *s += aki * bk;
            }
            if odd {
                last += al * bkj;
            }
        }
        let cj = &mut c[j * ldc..j * ldc + P];
        if alpha == 1.0 && beta == 1.0 {
            for (h, s) in acc[..h2].iter().enumerate() {
                store(cj, 2 * h, pair(cj, 2 * h) + *s);
            }
            if odd {
                cj[P - 1] += last;
            }
            continue;
        }
        for (h, s) in acc[..h2].iter().enumerate() {
            let v = if beta == 0.0 {
                F64x2::splat(alpha) * *s
            } else {
                F64x2::splat(beta) * pair(cj, 2 * h) + F64x2::splat(alpha) * *s
            };
            store(cj, 2 * h, v);
        }
        if odd {
            cj[P - 1] = if beta == 0.0 {
                alpha * last
            } else {
                beta * cj[P - 1] + alpha * last
            };
        }
    }
}

/// [`super::euler_tn`] (NX = 2n is even).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn euler_tn<const NX: usize>(
    dt: f64,
    a: &[f64],
    x: &[f64],
    ldx: usize,
    q: usize,
    beta: f64,
    c: &mut [f64],
    ldc: usize,
) {
    let (n, h2) = (NX / 2, NX / 2);
    // at[k][h]: entries 2h and 2h + 1 of row n + k of A, k < n.
    let mut at = [[F64x2::splat(0.0); NX]; NX];
    for (k, row) in at[..n].iter_mut().enumerate() {
        for (h, v) in row[..h2].iter_mut().enumerate() {
            *v = F64x2::new(a[2 * h * NX + n + k], a[(2 * h + 1) * NX + n + k]);
        }
    }
    for j in 0..q {
        let xj = &x[j * ldx..j * ldx + NX];
        let mut init = [0.0; NX];
        for i in 0..n {
            init[i] = xj[i];
            init[n + i] = dt * xj[i];
        }
        let mut acc = [F64x2::splat(0.0); NX];
        for (h, s) in acc[..h2].iter_mut().enumerate() {
            *s = pair(&init, 2 * h);
        }
        for (row, &xk) in at[..n].iter().zip(&xj[n..]) {
            let xv = F64x2::splat(xk);
            for (s, &aki) in acc[..h2].iter_mut().zip(row) {
                *s += aki * xv;
            }
        }
        let mut out = [0.0; NX];
        for (h, s) in acc[..h2].iter().enumerate() {
            store(&mut out, 2 * h, *s);
        }
        super::store_column(&mut c[j * ldc..j * ldc + NX], out, beta);
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{fill, same_bits};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// Runs `pair` and `scalar` on copies of the same random C and asserts
    /// the same bits.
    fn same(rng: &mut StdRng, len: usize, pair: impl Fn(&mut [f64]), scalar: impl Fn(&mut [f64])) {
        let c0 = fill(len, rng);
        let (mut c1, mut c2) = (c0.clone(), c0);
        pair(&mut c1);
        scalar(&mut c2);
        assert!(same_bits(&c1, &c2));
    }

    /// For the sizes of every link count: n, 2n and 4n.
    #[test]
    fn pair_kernels_give_the_bits_of_the_scalar_ones() {
        let mut rng = StdRng::seed_from_u64(22);
        for n in 1..=crate::numeric::MAX_LINKS {
            crate::links!(n, |N, NX, _K, NX2| {
                for beta in [0.0, 1.0, -0.7] {
                    for (k, q) in [(5, 10), (10, 1), (2, 3)] {
                        macro_rules! nn {
                            ($r:ident) => {{
                                let (lda, ldb, ldc) = ($r + 1, k + 2, $r + 3);
                                let (a, b) = (fill(lda * k, &mut rng), fill(ldb * q, &mut rng));
                                same(
                                    &mut rng,
                                    ldc * q,
                                    |c| {
                                        super::gemm_nn::<$r>(k, q, (beta, &a, lda, &b, ldb, c, ldc))
                                    },
                                    |c| {
                                        super::super::gemm_nn_fixed::<$r>(
                                            k,
                                            q,
                                            (beta, &a, lda, &b, ldb, c, ldc),
                                        )
                                    },
                                );
                            }};
                        }
                        nn!(N);
                        nn!(NX);
                        nn!(NX2);
                    }
                    for alpha in [1.0, -1.3] {
                        for q in [2, 3, 10] {
                            macro_rules! tn {
                                ($k:ident, $p:ident) => {{
                                    let (lda, ldb, ldc) = ($k + 1, $k + 2, $p + 1);
                                    let a = fill(lda * $p, &mut rng);
                                    let b = fill(ldb * q, &mut rng);
                                    same(
                                        &mut rng,
                                        ldc * q,
                                        |c| {
                                            super::gemm_tn_kp::<$k, $p>(
                                                q,
                                                (alpha, &a, lda, &b, ldb, beta, c, ldc),
                                            )
                                        },
                                        |c| {
                                            super::super::gemm_tn_kp_scalar::<$k, $p>(
                                                q,
                                                (alpha, &a, lda, &b, ldb, beta, c, ldc),
                                            )
                                        },
                                    );
                                }};
                            }
                            tn!(NX, NX);
                            tn!(NX, N);
                            tn!(N, NX);
                            tn!(N, N);
                            tn!(NX2, NX2);
                            tn!(NX2, N);
                        }
                    }
                    for q in [1, 10] {
                        let dt = rng.gen_range(0.001..0.1);
                        let (ldx, ldc) = (NX + 1, NX + 2);
                        let (a, x) = (fill(NX * NX, &mut rng), fill(ldx * q, &mut rng));
                        same(
                            &mut rng,
                            ldc * q,
                            |c| super::euler_tn::<NX>(dt, &a, &x, ldx, q, beta, c, ldc),
                            |c| {
                                super::super::euler_tn_scalar::<NX>(
                                    dt, &a, &x, ldx, q, beta, c, ldc,
                                )
                            },
                        );
                    }
                }
            })
        }
    }
}
