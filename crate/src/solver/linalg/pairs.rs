//! The fixed-size products of the Riccati sweeps (`gemm_nn_fixed`,
//! `gemm_tn_kp`, `euler_tn`) for columns of even length 2H, taken as H
//! explicit two-lane vectors (`diff::lanes::F64x2`). The lane-wise + and ×
//! are the IEEE operations of `f64` and every entry gets the same terms in
//! the same order, so the results are those of the scalar loops, bit for bit
//! (tested below against them; in the browser, tests/page/parity.test.mjs).
//!
//! Only the wasm build calls them. There LLVM vectorised a column of 10 as
//! four pairs and two scalar chains (V8's code for chain5's SQP sweep, perf
//! with `--perf-prof`), where five pairs take 5/6 of the operations: chain5
//! SQP 0.974–0.976× the time in headless Chromium and its DDP 0.933×
//! (BENCHMARKS.md, twenty-second session). Natively the scalar loops stay:
//! there LLVM also has AVX2's four lanes (crate::cpu).
#![cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]

use super::{NnArgs, TnArgs};
use crate::diff::lanes::{F64x2, Lane};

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

/// [`super::gemm_nn_fixed`] with R = 2H.
#[inline(always)]
pub(super) fn gemm_nn<const H: usize>(k: usize, q: usize, (beta, a, lda, b, ldb, c, ldc): NnArgs) {
    let r = 2 * H;
    for j in 0..q {
        let cj = &mut c[j * ldc..j * ldc + r];
        let mut acc = [F64x2::splat(0.0); H];
        if beta == 1.0 {
            for (h, s) in acc.iter_mut().enumerate() {
                *s = pair(cj, 2 * h);
            }
        } else if beta != 0.0 {
            for (h, s) in acc.iter_mut().enumerate() {
                *s = pair(cj, 2 * h) * F64x2::splat(beta);
            }
        }
        for (l, &blj) in b[j * ldb..j * ldb + k].iter().enumerate() {
            let al = &a[l * lda..l * lda + r];
            let bl = F64x2::splat(blj);
            for (h, s) in acc.iter_mut().enumerate() {
                *s += bl * pair(al, 2 * h);
            }
        }
        for (h, s) in acc.iter().enumerate() {
            store(cj, 2 * h, *s);
        }
    }
}

/// [`super::gemm_tn_kp`] with P = 2H.
#[inline(always)]
pub(super) fn gemm_tn_kp<const K: usize, const H: usize>(
    q: usize,
    (alpha, a, lda, b, ldb, beta, c, ldc): TnArgs,
) {
    let mut at = [[F64x2::splat(0.0); H]; K];
    for (k, row) in at.iter_mut().enumerate() {
        for (h, v) in row.iter_mut().enumerate() {
            *v = F64x2::new(a[2 * h * lda + k], a[(2 * h + 1) * lda + k]);
        }
    }
    for j in 0..q {
        let bj = &b[j * ldb..j * ldb + K];
        let mut acc = [F64x2::splat(-0.0); H];
        for (row, &bkj) in at.iter().zip(bj) {
            let bk = F64x2::splat(bkj);
            for (s, &aki) in acc.iter_mut().zip(row) {
                *s += aki * bk;
            }
        }
        let cj = &mut c[j * ldc..j * ldc + 2 * H];
        if alpha == 1.0 && beta == 1.0 {
            for (h, s) in acc.iter().enumerate() {
                store(cj, 2 * h, pair(cj, 2 * h) + *s);
            }
            continue;
        }
        for (h, s) in acc.iter().enumerate() {
            let v = if beta == 0.0 {
                F64x2::splat(alpha) * *s
            } else {
                F64x2::splat(beta) * pair(cj, 2 * h) + F64x2::splat(alpha) * *s
            };
            store(cj, 2 * h, v);
        }
    }
}

/// [`super::euler_tn`] with NX = 2H.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn euler_tn<const NX: usize, const H: usize>(
    dt: f64,
    a: &[f64],
    x: &[f64],
    ldx: usize,
    q: usize,
    beta: f64,
    c: &mut [f64],
    ldc: usize,
) {
    let n = NX / 2;
    // at[k][h]: entries 2h and 2h + 1 of row n + k of A, k < n.
    let mut at = [[F64x2::splat(0.0); H]; NX];
    for (k, row) in at[..n].iter_mut().enumerate() {
        for (h, v) in row.iter_mut().enumerate() {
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
        let mut acc = [F64x2::splat(0.0); H];
        for (h, s) in acc.iter_mut().enumerate() {
            *s = pair(&init, 2 * h);
        }
        for (row, &xk) in at[..n].iter().zip(&xj[n..]) {
            let xv = F64x2::splat(xk);
            for (s, &aki) in acc.iter_mut().zip(row) {
                *s += aki * xv;
            }
        }
        let mut out = [0.0; NX];
        for (h, s) in acc.iter().enumerate() {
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

    #[test]
    fn pair_kernels_give_the_bits_of_the_scalar_ones() {
        let mut rng = StdRng::seed_from_u64(22);
        for _ in 0..20 {
            for beta in [0.0, 1.0, -0.7] {
                for (k, q) in [(5, 10), (10, 1), (2, 3)] {
                    macro_rules! nn {
                        ($h:literal) => {{
                            let (lda, ldb, ldc) = (2 * $h + 1, k + 2, 2 * $h + 3);
                            let (a, b) = (fill(lda * k, &mut rng), fill(ldb * q, &mut rng));
                            same(
                                &mut rng,
                                ldc * q,
                                |c| super::gemm_nn::<$h>(k, q, (beta, &a, lda, &b, ldb, c, ldc)),
                                |c| {
                                    super::super::gemm_nn_fixed::<{ 2 * $h }>(
                                        k,
                                        q,
                                        (beta, &a, lda, &b, ldb, c, ldc),
                                    )
                                },
                            );
                        }};
                    }
                    nn!(1);
                    nn!(2);
                    nn!(4);
                    nn!(5);
                    nn!(10);
                }
                for alpha in [1.0, -1.3] {
                    for q in [2, 3, 10] {
                        macro_rules! tn {
                            ($k:literal, $h:literal) => {{
                                let (lda, ldb, ldc) = ($k + 1, $k + 2, 2 * $h + 1);
                                let a = fill(lda * 2 * $h, &mut rng);
                                let b = fill(ldb * q, &mut rng);
                                same(
                                    &mut rng,
                                    ldc * q,
                                    |c| {
                                        super::gemm_tn_kp::<$k, $h>(
                                            q,
                                            (alpha, &a, lda, &b, ldb, beta, c, ldc),
                                        )
                                    },
                                    |c| {
                                        super::super::gemm_tn_kp_scalar::<$k, { 2 * $h }>(
                                            q,
                                            (alpha, &a, lda, &b, ldb, beta, c, ldc),
                                        )
                                    },
                                );
                            }};
                        }
                        tn!(10, 5);
                        tn!(5, 5);
                        tn!(4, 2);
                        tn!(2, 2);
                        tn!(4, 1);
                        tn!(2, 1);
                    }
                }
                for q in [1, 10] {
                    let dt = rng.gen_range(0.001..0.1);
                    macro_rules! euler {
                        ($nx:literal, $h:literal) => {{
                            let (ldx, ldc) = ($nx + 1, $nx + 2);
                            let (a, x) = (fill($nx * $nx, &mut rng), fill(ldx * q, &mut rng));
                            same(
                                &mut rng,
                                ldc * q,
                                |c| super::euler_tn::<$nx, $h>(dt, &a, &x, ldx, q, beta, c, ldc),
                                |c| super::super::euler_tn::<$nx>(dt, &a, &x, ldx, q, beta, c, ldc),
                            );
                        }};
                    }
                    euler!(10, 5);
                    euler!(4, 2);
                }
            }
        }
    }
}
