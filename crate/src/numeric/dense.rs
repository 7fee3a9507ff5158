//! Small dense kernels on column-major blocks of preallocated buffers, for
//! the Riccati sweeps of DDP and of the SQP's QP, so that they never
//! allocate (nalgebra's `Cholesky` consumes and returns matrices, and its
//! `gemm` hands larger products to `matrixmultiply`, which allocates a
//! packing buffer on every call and, in wasm, has no SIMD kernel).
//!
//! Blocks are given as a slice plus a leading dimension `ld` (the distance
//! between columns), so that a block of a `DMatrix` (column-major) is its
//! `as_slice()` with `ld = nrows`. The loops run over contiguous columns:
//! with the dimensions of the backward pass (2–32) indexing a `DMatrix`
//! element by element costs more than the arithmetic.
//!
//! Each product has one entry for callers whose dimensions are known only at
//! run time ([`gemm_tn`], [`gemm_nn`]) and one for the fixed-size sweeps
//! ([`tn`], [`nn`]), which take the sweep's sizes (state NX, control NU,
//! augmented state NZ, from `crate::links!`) as constants: a dimension equal
//! to one of them selects the kernel of that constant size, whose loops have
//! constant trip counts and unroll. All of them give the bits of the plain
//! loops (tested), and the fixed-size ones are scalar loops that LLVM
//! unrolls and vectorises. The fixed-size sweeps run natively only: in
//! wasm every sweep is generic (eight fixed-size instances would not fit
//! the page's 400 KB, gzipped), so these kernels serve native builds and
//! the wasm tests that hold them to the generic loops.

use nalgebra::DMatrix;

/// C = β C + α Aᵀ B: A is k × p (`lda`), B is k × q (`ldb`), C is p × q
/// (`ldc`). Each entry is a dot product of two contiguous columns. For
/// dimensions known at run time only; see [`tn`].
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub fn gemm_tn(
    (k, p, q): (usize, usize, usize),
    alpha: f64,
    a: &[f64],
    lda: usize,
    b: &[f64],
    ldb: usize,
    beta: f64,
    c: &mut [f64],
    ldc: usize,
) {
    gemm_tn_k::<0>(k, p, q, (alpha, a, lda, b, ldb, beta, c, ldc))
}

/// [`gemm_tn`] in a fixed-size sweep with state dimension `NX`, control
/// dimension `NU` and augmented dimension `NZ` (all > 0; `NX` = 0 means a
/// generic sweep and calls [`gemm_tn`]). Inlined: k and p equal to those
/// constants select [`gemm_tn_kp`] (q > 1) or the dot products of length k
/// ([`gemm_tn_k`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn tn<const NX: usize, const NU: usize, const NZ: usize>(
    (k, p, q): (usize, usize, usize),
    alpha: f64,
    a: &[f64],
    lda: usize,
    b: &[f64],
    ldb: usize,
    beta: f64,
    c: &mut [f64],
    ldc: usize,
) {
    if NX == 0 {
        return gemm_tn((k, p, q), alpha, a, lda, b, ldb, beta, c, ldc);
    }
    let args = (alpha, a, lda, b, ldb, beta, c, ldc);
    macro_rules! kp {
        ($K:ident, $P:ident) => {
            if $K * $P > 0 && k == $K && p == $P {
                return gemm_tn_kp_sized::<$K, $P>(q, args);
            }
        };
    }
    if q > 1 {
        kp!(NX, NX);
        kp!(NX, NU);
        kp!(NU, NX);
        kp!(NU, NU);
        kp!(NZ, NZ);
        kp!(NZ, NU);
        kp!(NX, NZ);
        kp!(NZ, NX);
    }
    macro_rules! dot {
        ($K:ident) => {
            if $K > 0 && k == $K {
                return gemm_tn_k::<$K>(k, p, q, args);
            }
        };
    }
    dot!(NX);
    dot!(NU);
    dot!(NZ);
    gemm_tn_k::<0>(k, p, q, args)
}

type TnArgs<'a> = (
    f64,
    &'a [f64],
    usize,
    &'a [f64],
    usize,
    f64,
    &'a mut [f64],
    usize,
);

/// [`gemm_tn_kp`] inlined into the sweep for products of at most 16
/// multiply-adds per column of C, out of line above: the sweeps of DDP and
/// the SQP then share one instance per size of the larger products, whose
/// call is small against their work.
#[inline(always)]
fn gemm_tn_kp_sized<const K: usize, const P: usize>(q: usize, args: TnArgs) {
    if K * P <= 16 {
        gemm_tn_kp::<K, P>(q, args)
    } else {
        gemm_tn_kp_outlined::<K, P>(q, args)
    }
}

/// [`gemm_tn_kp`], not inlined.
#[inline(never)]
fn gemm_tn_kp_outlined<const K: usize, const P: usize>(q: usize, args: TnArgs) {
    gemm_tn_kp::<K, P>(q, args)
}

/// [`gemm_tn`] with k = `K` and p = `P` fixed, for q > 1: A is transposed once into
/// register-sized scratch so that every column of C is a sum of contiguous
/// axpys, accumulated in a local array the compiler keeps in (vector)
/// registers. Each entry is still Σ_k A[k, i] B[k, j] added in order
/// k = 0, 1, … from −0.0, exactly as the dot product of [`gemm_tn_k`]
/// (`Sum for f64` folds from −0.0), so the results are the same to the bit;
/// only the order in which entries are computed changes. The dot products
/// are sequential chains of dependent additions that do not vectorise.
#[inline(always)]
fn gemm_tn_kp<const K: usize, const P: usize>(
    q: usize,
    (alpha, a, lda, b, ldb, beta, c, ldc): TnArgs,
) {
    let mut at = [[0.0; P]; K];
    for i in 0..P {
        let col = &a[i * lda..i * lda + K];
        for (row, &v) in at.iter_mut().zip(col) {
            row[i] = v;
        }
    }
    for j in 0..q {
        let bj = &b[j * ldb..j * ldb + K];
        let mut acc = [-0.0; P];
        for (row, &bkj) in at.iter().zip(bj) {
            for (s, &aki) in acc.iter_mut().zip(row) {
                *s += aki * bkj;
            }
        }
        let cj = &mut c[j * ldc..j * ldc + P];
        if alpha == 1.0 && beta == 1.0 {
            // The sweeps' accumulations: 1·x is x exactly, so the same bits
            // without the two products per entry.
            for (cij, s) in cj.iter_mut().zip(acc) {
                *cij += s;
            }
            continue;
        }
        for (cij, s) in cj.iter_mut().zip(acc) {
            *cij = if beta == 0.0 {
                alpha * s
            } else {
                beta * *cij + alpha * s
            };
        }
    }
}

/// C = β C + Aᵀ X for the explicit-Euler Jacobian A = [I dt·I; A₂₁ A₂₂]
/// (`NX` = 2n rows and columns, column-major, `lda` = NX), X NX × q (`ldx`):
/// the q rows of AᵀX are X_q + A₂₁ᵀX_v and the q̇ rows dt X_q + A₂₂ᵀX_v.
/// Entry by entry that is the sum [`gemm_tn`] forms over all 2n terms, in
/// the same order: its terms before the identity (or dt) one are exact
/// zeros and the ones after it in the top block too, so starting from X_i
/// (or dt X_i) and adding the bottom block's terms gives the same bits
/// (tested). Half the multiply-adds of the full product.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn euler_tn<const NX: usize>(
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
    let at = bottom_rows_transposed::<NX, NX>(a);
    for j in 0..q {
        let xj = &x[j * ldx..j * ldx + NX];
        let mut acc = [0.0; NX];
        for i in 0..n {
            acc[i] = xj[i];
            acc[n + i] = dt * xj[i];
        }
        for (row, &xk) in at[..n].iter().zip(&xj[n..]) {
            for (s, &aki) in acc.iter_mut().zip(row) {
                *s += aki * xk;
            }
        }
        store_column(&mut c[j * ldc..j * ldc + NX], acc, beta);
    }
}

/// mt[k][i] = M[n + k, i] for k < n = `NX`/2: the bottom n rows of the
/// `NX` × `P` column-major M, transposed (rows k ≥ n stay zero, unused).
#[inline(always)]
fn bottom_rows_transposed<const NX: usize, const P: usize>(m: &[f64]) -> [[f64; P]; NX] {
    let n = NX / 2;
    let mut mt = [[0.0; P]; NX];
    for i in 0..P {
        let col = &m[i * NX + n..(i + 1) * NX];
        for (row, &v) in mt.iter_mut().zip(col) {
            row[i] = v;
        }
    }
    mt
}

/// c = β c + acc (β = 0 overwrites, so c may hold anything).
#[inline(always)]
fn store_column<const P: usize>(c: &mut [f64], acc: [f64; P], beta: f64) {
    for (cij, s) in c.iter_mut().zip(acc) {
        *cij = if beta == 0.0 { s } else { beta * *cij + s };
    }
}

/// C = β C + Mᵀ X for an `NX` × `P` matrix M = [M_q; M_v] (column-major,
/// leading dimension NX) of the semi-implicit Euler step, whose top rows are
/// M_q = E + dt·M_v: A = F_x has E = [I 0] (`identity`, P = NX) and B = F_u
/// has E = 0 (P = n_u). Then Mᵀ X = Eᵀ X_q + M_vᵀ (X_v + dt X_q): n terms
/// per entry instead of 2n. X is NX × q (`ldx`), C P × q (`ldc`). The sums
/// are not those of the full product (M_q entered it already rounded), so
/// the result agrees with it to rounding, not to the bit (tested).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn semi_tn<const NX: usize, const P: usize>(
    dt: f64,
    m: &[f64],
    identity: bool,
    x: &[f64],
    ldx: usize,
    q: usize,
    beta: f64,
    c: &mut [f64],
    ldc: usize,
) {
    let n = NX / 2;
    let mt = bottom_rows_transposed::<NX, P>(m);
    for j in 0..q {
        let xj = &x[j * ldx..j * ldx + NX];
        let mut acc = [0.0; P];
        if identity {
            acc[..n].copy_from_slice(&xj[..n]);
        }
        for (k, row) in mt[..n].iter().enumerate() {
            let yk = xj[n + k] + dt * xj[k];
            for (s, &mki) in acc.iter_mut().zip(row) {
                *s += mki * yk;
            }
        }
        store_column(&mut c[j * ldc..j * ldc + P], acc, beta);
    }
}

/// [`semi_tn`] with run-time sizes (nx, p) = (2n, P), for the generic
/// sweeps: the same operations in the same order, so the same bits as the
/// fixed-size instance.
#[allow(clippy::too_many_arguments)]
pub fn semi_tn_dyn(
    (nx, p): (usize, usize),
    dt: f64,
    m: &[f64],
    identity: bool,
    x: &[f64],
    ldx: usize,
    q: usize,
    beta: f64,
    c: &mut [f64],
    ldc: usize,
) {
    const CAP: usize = 2 * super::MAX_LINKS;
    let n = nx / 2;
    let mut mt = [[0.0; CAP]; CAP];
    for i in 0..p {
        let col = &m[i * nx + n..(i + 1) * nx];
        for (row, &v) in mt.iter_mut().zip(col) {
            row[i] = v;
        }
    }
    for j in 0..q {
        let xj = &x[j * ldx..j * ldx + nx];
        let mut acc = [0.0; CAP];
        if identity {
            acc[..n].copy_from_slice(&xj[..n]);
        }
        for (k, row) in mt[..n].iter().enumerate() {
            let yk = xj[n + k] + dt * xj[k];
            for (s, &mki) in acc[..p].iter_mut().zip(row) {
                *s += mki * yk;
            }
        }
        for (cij, &s) in c[j * ldc..j * ldc + p].iter_mut().zip(&acc[..p]) {
            *cij = if beta == 0.0 { s } else { beta * *cij + s };
        }
    }
}

/// Whether `a` (2n × 2n) and `b` (2n × n_u) have the top rows of a
/// semi-implicit Euler step exactly as diff::step computes them:
/// A_q = [I 0] + dt·A_v and B_q = dt·B_v entry by entry, in floating point.
pub fn is_semi_implicit(dt: f64, a: &[f64], b: &[f64], nx: usize) -> bool {
    let n = nx / 2;
    let rows = |m: &[f64], identity: bool| {
        m.chunks_exact(nx).enumerate().all(|(j, col)| {
            (0..n).all(|i| {
                let e = if identity && i == j { 1.0 } else { 0.0 };
                col[i] == dt * col[n + i] + e
            })
        })
    };
    rows(a, true) && rows(b, false)
}

/// Whether every entry of `v` is finite, branch-free: v·0 is +0 or −0 for a
/// finite v and NaN for ±∞ or NaN, so the sum stays zero exactly unless some
/// entry is not finite (and cannot overflow, unlike a sum of the values).
/// Four independent lanes let it vectorise; `iter().all(is_finite)` is a
/// compare and branch per entry (3 % of a chain5 SQP solve on the Hessians).
pub fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, &x) in acc.iter_mut().zip(c) {
            *a += x * 0.0;
        }
    }
    for &x in rest {
        acc[0] += x * 0.0;
    }
    (acc[0] + acc[1] + acc[2] + acc[3]) == 0.0
}

/// Whether the 2n × 2n `a` and 2n × n_u `b` (column-major) have the blocks
/// of an explicit-Euler step exactly: A = [I dt·I; ∗], B = [0; ∗].
pub fn is_euler(dt: f64, a: &[f64], b: &[f64], nx: usize) -> bool {
    let n = nx / 2;
    for (j, col) in a.chunks_exact(nx).enumerate() {
        for (i, &v) in col[..n].iter().enumerate() {
            let expect = if j == i {
                1.0
            } else if j == n + i {
                dt
            } else {
                0.0
            };
            if v != expect {
                return false;
            }
        }
    }
    b.chunks_exact(nx)
        .all(|col| col[..n].iter().all(|&v| v == 0.0))
}

/// [`gemm_tn`] with the dot length fixed to `K` (`K` = 0: k at run time).
#[inline(always)]
fn gemm_tn_k<const K: usize>(
    k: usize,
    p: usize,
    q: usize,
    (alpha, a, lda, b, ldb, beta, c, ldc): TnArgs,
) {
    let k = if K == 0 { k } else { K };
    for j in 0..q {
        let bj = &b[j * ldb..j * ldb + k];
        let cj = &mut c[j * ldc..j * ldc + p];
        for (i, cij) in cj.iter_mut().enumerate() {
            let ai = &a[i * lda..i * lda + k];
            let s: f64 = ai.iter().zip(bj).map(|(x, y)| x * y).sum();
            *cij = if beta == 0.0 {
                alpha * s
            } else {
                beta * *cij + alpha * s
            };
        }
    }
}

/// C = β C + A B: A is r × k (`lda`), B is k × q (`ldb`), C is r × q
/// (`ldc`). Column j of C is Σ_l B[l, j] A[:, l] (contiguous axpys). For
/// dimensions known at run time only; see [`nn`].
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub fn gemm_nn(
    (r, k, q): (usize, usize, usize),
    beta: f64,
    a: &[f64],
    lda: usize,
    b: &[f64],
    ldb: usize,
    c: &mut [f64],
    ldc: usize,
) {
    gemm_nn_r::<0>(r, k, q, (beta, a, lda, b, ldb, c, ldc))
}

/// [`gemm_nn`] in a fixed-size sweep (the constants as in [`tn`]): an axpy
/// length r equal to one of them selects [`gemm_nn_fixed`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn nn<const NX: usize, const NU: usize, const NZ: usize>(
    (r, k, q): (usize, usize, usize),
    beta: f64,
    a: &[f64],
    lda: usize,
    b: &[f64],
    ldb: usize,
    c: &mut [f64],
    ldc: usize,
) {
    if NX == 0 {
        return gemm_nn((r, k, q), beta, a, lda, b, ldb, c, ldc);
    }
    let args = (beta, a, lda, b, ldb, c, ldc);
    macro_rules! fixed {
        ($R:ident) => {
            if $R > 0 && r == $R {
                return gemm_nn_r::<$R>(r, k, q, args);
            }
        };
    }
    fixed!(NX);
    fixed!(NU);
    fixed!(NZ);
    gemm_nn_r::<0>(r, k, q, args)
}

type NnArgs<'a> = (
    f64,
    &'a [f64],
    usize,
    &'a [f64],
    usize,
    &'a mut [f64],
    usize,
);

/// [`gemm_nn`] with the axpy length fixed to `R` (`R` = 0: r at run time):
/// [`gemm_nn_fixed`].
#[inline(always)]
fn gemm_nn_r<const R: usize>(r: usize, k: usize, q: usize, (beta, a, lda, b, ldb, c, ldc): NnArgs) {
    if R > 0 {
        let args = (beta, a, lda, b, ldb, c, ldc);
        return gemm_nn_fixed::<R>(k, q, args);
    }
    for j in 0..q {
        let cj = &mut c[j * ldc..j * ldc + r];
        if beta == 0.0 {
            cj.fill(0.0);
        } else if beta != 1.0 {
            cj.iter_mut().for_each(|v| *v *= beta);
        }
        for l in 0..k {
            let blj = b[j * ldb + l];
            if blj == 0.0 {
                continue;
            }
            let al = &a[l * lda..l * lda + r];
            for (cij, ail) in cj.iter_mut().zip(al) {
                *cij += blj * ail;
            }
        }
    }
}

/// [`gemm_nn_r`] with r = `R` fixed: each column of C accumulates in a local
/// array that stays in registers instead of being loaded and stored once
/// per term. The generic loop skips the zero entries of B; here every term
/// is added, in the same order: for finite A a zero entry adds an exact
/// ±0, so the sums are the same (an exact zero's sign aside), and a branch
/// per term would cost more than the products it skips.
#[inline(always)]
fn gemm_nn_fixed<const R: usize>(k: usize, q: usize, (beta, a, lda, b, ldb, c, ldc): NnArgs) {
    for j in 0..q {
        let cj = &mut c[j * ldc..j * ldc + R];
        let mut acc = [0.0; R];
        if beta == 1.0 {
            acc.copy_from_slice(cj);
        } else if beta != 0.0 {
            for (s, &v) in acc.iter_mut().zip(cj.iter()) {
                *s = v * beta;
            }
        }
        for (l, &blj) in b[j * ldb..j * ldb + k].iter().enumerate() {
            let al = &a[l * lda..l * lda + R];
            for (s, &ail) in acc.iter_mut().zip(al) {
                *s += blj * ail;
            }
        }
        cj.copy_from_slice(&acc);
    }
}

/// Overwrites the leading d × d block of `a` (symmetric; only the lower
/// triangle is read) with its lower Cholesky factor L, A = L Lᵀ.
/// Returns false if A is not (numerically) positive definite.
pub fn cholesky(a: &mut DMatrix<f64>, d: usize) -> bool {
    let ld = a.nrows();
    cholesky_sized::<0>(a.as_mut_slice(), ld, d)
}

/// [`cholesky`] on a column-major slice with leading dimension `ld`. With
/// `D` > 0 (the SQP's fixed-size sweeps, where d = ld = `D`) the loops have
/// constant bounds and unroll: out of line and generic, a 5 × 5 factor cost
/// 519 instructions (callgrind, chain5 SQP). The operations and their order
/// are the same for every `D`, so are the bits.
#[inline(always)]
pub fn cholesky_sized<const D: usize>(a: &mut [f64], ld: usize, d: usize) -> bool {
    let (ld, d) = if D > 0 { (D, D) } else { (ld, d) };
    for j in 0..d {
        let mut s = a[j * ld + j];
        for k in 0..j {
            s -= a[k * ld + j] * a[k * ld + j];
        }
        // A pivot that is non-positive, or tiny against the diagonal it came
        // from, means A is indefinite or singular to working precision.
        let positive = s > 1e-14 * a[j * ld + j].abs().max(f64::MIN_POSITIVE);
        if !positive || !s.is_finite() {
            return false;
        }
        let l = s.sqrt();
        a[j * ld + j] = l;
        for i in j + 1..d {
            let mut s = a[j * ld + i];
            for k in 0..j {
                s -= a[k * ld + i] * a[k * ld + j];
            }
            a[j * ld + i] = s / l;
        }
    }
    true
}

/// Solves (L Lᵀ) y = b in place, L from [`cholesky`] (leading d × d).
pub fn cholesky_solve(l: &DMatrix<f64>, d: usize, b: &mut [f64]) {
    let ld = l.nrows();
    let l = l.as_slice();
    // L y = b by columns (axpy on the contiguous part of column i below
    // the diagonal), then Lᵀ x = y by dot products with the same columns.
    for i in 0..d {
        let yi = b[i] / l[i * ld + i];
        b[i] = yi;
        let col = &l[i * ld + i + 1..i * ld + d];
        for (bk, lki) in b[i + 1..d].iter_mut().zip(col) {
            *bk -= lki * yi;
        }
    }
    for i in (0..d).rev() {
        let col = &l[i * ld + i + 1..i * ld + d];
        let s: f64 = col.iter().zip(&b[i + 1..d]).map(|(x, y)| x * y).sum();
        b[i] = (b[i] - s) / l[i * ld + i];
    }
}

/// [`cholesky_solve`] for the `cols` contiguous columns of `x` (d × cols,
/// column-major), in one call: the SQP's gains K = −Q_uu⁻¹Q_ux and
/// k = −Q_uu⁻¹q_u are 2n + m + 1 such columns per step, and one call per
/// column cost more in overhead than in arithmetic (callgrind, chain5 SQP).
/// `L` is the leading d × d block of the column-major `l` (leading
/// dimension `ld`); `D` > 0 fixes d = ld = `D` as in [`cholesky_sized`].
/// The pivots are inverted once and multiplied: two divisions per pivot
/// and column (110 per step on chain5) are slow in time though few in
/// instructions (the SQP Jacobian's M⁻¹ solve,
/// `ldl_substitute_rows_reciprocal`, does the same). So it agrees with
/// [`cholesky_solve`] to rounding, not to the bit (tested).
#[inline(always)]
pub fn cholesky_solve_columns<const D: usize>(
    l: &[f64],
    ld: usize,
    d: usize,
    x: &mut [f64],
    cols: usize,
) {
    let (ld, d) = if D > 0 { (D, D) } else { (ld, d) };
    // One division per pivot instead of two per pivot and column.
    let mut inv = [0.0; super::MAX_LINKS];
    for (i, v) in inv[..d].iter_mut().enumerate() {
        *v = 1.0 / l[i * ld + i];
    }
    for b in x[..d * cols].chunks_exact_mut(d) {
        for i in 0..d {
            let yi = b[i] * inv[i];
            b[i] = yi;
            for k in i + 1..d {
                b[k] -= l[i * ld + k] * yi;
            }
        }
        for i in (0..d).rev() {
            let mut s = b[i];
            for k in i + 1..d {
                s -= l[i * ld + k] * b[k];
            }
            b[i] = s * inv[i];
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn all_finite_sees_every_non_finite_entry() {
        for len in [0usize, 1, 3, 4, 5, 9, 225] {
            let v: Vec<f64> = (0..len).map(|i| (i as f64 - 3.0) * 1e300).collect();
            assert!(all_finite(&v), "len {len}");
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for at in 0..len {
                    let mut w = v.clone();
                    w[at] = bad;
                    assert!(!all_finite(&w), "len {len}, {bad} at {at}");
                }
            }
        }
        assert!(all_finite(&[f64::MAX, f64::MAX, -0.0, f64::MIN_POSITIVE]));
    }

    use super::*;

    #[test]
    fn solves_spd_and_rejects_indefinite() {
        let a0 = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut l = a0.clone();
        assert!(cholesky(&mut l, 3));
        let mut b = [1.0, -2.0, 0.5];
        cholesky_solve(&l, 3, &mut b);
        let r = &a0 * nalgebra::DVector::from_row_slice(&b);
        for (ri, bi) in r.iter().zip([1.0, -2.0, 0.5]) {
            assert!((ri - bi).abs() < 1e-14);
        }
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!cholesky(&mut bad, 2));
    }

    /// The many-column solve, fixed-size and generic, solves A X = B: each
    /// column's residual is at rounding level, and it agrees with the
    /// one-column [`cholesky_solve`] to rounding (it multiplies by the
    /// pivots' reciprocals where that divides).
    #[test]
    fn many_column_solve_solves_and_matches_the_one_column_one() {
        use rand::{rngs::StdRng, Rng, SeedableRng};
        let mut rng = StdRng::seed_from_u64(5);
        for _ in 0..20 {
            let g = DMatrix::from_fn(5, 5, |_, _| rng.gen_range(-1.0..1.0));
            let a = &g * g.transpose() + DMatrix::identity(5, 5) * 0.1;
            let mut l = a.clone();
            assert!(cholesky(&mut l, 5));
            let b = DMatrix::from_fn(5, 11, |_, _| rng.gen_range(-3.0..3.0));
            for fixed in [true, false] {
                let mut x = b.clone();
                if fixed {
                    cholesky_solve_columns::<5>(l.as_slice(), 5, 5, x.as_mut_slice(), 11);
                } else {
                    cholesky_solve_columns::<0>(l.as_slice(), 5, 5, x.as_mut_slice(), 11);
                }
                let r = &a * &x - &b;
                let cond = a.norm() * a.clone().try_inverse().unwrap().norm();
                assert!(r.amax() <= 1e-13 * cond * b.amax(), "residual {}", r.amax());
                for c in 0..11 {
                    let mut y: Vec<f64> = b.column(c).iter().copied().collect();
                    cholesky_solve(&l, 5, &mut y);
                    let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    for (i, yi) in y.iter().enumerate() {
                        assert!((x[(i, c)] - yi).abs() <= 1e-14 * cond * scale);
                    }
                }
            }
        }
    }

    pub(super) fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// `len` entries in (−3, 3), a fifth of them exact zeros (as the
    /// Jacobians' structural ones).
    pub(super) fn fill(len: usize, rng: &mut rand::rngs::StdRng) -> Vec<f64> {
        use rand::Rng;
        (0..len)
            .map(|_| {
                if rng.gen_bool(0.2) {
                    0.0
                } else {
                    rng.gen_range(-3.0..3.0)
                }
            })
            .collect()
    }

    /// The fixed-size kernels (transposed Aᵀ B, register-accumulated A B,
    /// the explicit-Euler Aᵀ X) give the bits of the generic dot-product and
    /// axpy loops, for every link count's sizes, on blocks of larger
    /// buffers, with and without β and with exact zeros in B (which the axpy
    /// loop skips).
    #[test]
    fn fixed_size_kernels_are_bit_identical_to_the_generic_loops() {
        use rand::{rngs::StdRng, Rng, SeedableRng};
        let mut rng = StdRng::seed_from_u64(5);
        for n in 1..=super::super::MAX_LINKS {
            crate::links!(n, |N, NX, _K, NX2| {
                let sizes = [
                    (NX, NX),
                    (NX, N),
                    (N, NX),
                    (N, N),
                    (NX2, NX2),
                    (NX2, N),
                    (NX, NX2),
                    (NX2, NX),
                ];
                for (k, p) in sizes {
                    for q in [1, 2, 5, 11] {
                        for (alpha, beta) in [(1.0, 0.0), (1.0, 1.0), (-0.7, 0.5)] {
                            let (lda, ldb, ldc) = (k + 1, k + 2, p + 3);
                            let a = fill(lda * p, &mut rng);
                            let b = fill(ldb * q, &mut rng);
                            let c0 = fill(ldc * q, &mut rng);
                            let (mut fast, mut slow) = (c0.clone(), c0.clone());
                            tn::<NX, N, NX2>(
                                (k, p, q),
                                alpha,
                                &a,
                                lda,
                                &b,
                                ldb,
                                beta,
                                &mut fast,
                                ldc,
                            );
                            let args = (alpha, &a[..], lda, &b[..], ldb, beta, &mut slow[..], ldc);
                            gemm_tn_k::<0>(k, p, q, args);
                            assert!(same_bits(&fast, &slow), "tn k={k} p={p} q={q} beta={beta}");
                        }
                    }
                }
                for r in [NX, N, NX2] {
                    for (k, q) in [(2, 1), (5, 11), (10, 10)] {
                        for beta in [0.0, 1.0, 0.5] {
                            let (lda, ldb, ldc) = (r + 1, k + 2, r + 3);
                            let a = fill(lda * k, &mut rng);
                            let b = fill(ldb * q, &mut rng);
                            let c0 = fill(ldc * q, &mut rng);
                            let (mut fast, mut slow) = (c0.clone(), c0.clone());
                            nn::<NX, N, NX2>((r, k, q), beta, &a, lda, &b, ldb, &mut fast, ldc);
                            let args = (beta, &a[..], lda, &b[..], ldb, &mut slow[..], ldc);
                            gemm_nn_r::<0>(r, k, q, args);
                            assert!(same_bits(&fast, &slow), "nn r={r} k={k} q={q} beta={beta}");
                        }
                    }
                }
                // The semi-implicit product at run-time sizes against the
                // fixed-size one.
                for q in [1, 3] {
                    for beta in [0.0, 0.5] {
                        let dt = rng.gen_range(0.001..0.1);
                        let m = fill(NX * NX, &mut rng);
                        let (ldx, ldc) = (NX + 1, NX + 2);
                        let x = fill(ldx * q, &mut rng);
                        let c0 = fill(ldc * q, &mut rng);
                        for identity in [true, false] {
                            let (mut fast, mut slow) = (c0.clone(), c0.clone());
                            semi_tn::<NX, NX>(dt, &m, identity, &x, ldx, q, beta, &mut fast, ldc);
                            semi_tn_dyn(
                                (NX, NX),
                                dt,
                                &m,
                                identity,
                                &x,
                                ldx,
                                q,
                                beta,
                                &mut slow,
                                ldc,
                            );
                            assert!(same_bits(&fast, &slow), "semi n={n} q={q} beta={beta}");
                            let (mut fast, mut slow) = (c0.clone(), c0.clone());
                            semi_tn::<NX, N>(dt, &m, false, &x, ldx, q, beta, &mut fast, ldc);
                            semi_tn_dyn((NX, N), dt, &m, false, &x, ldx, q, beta, &mut slow, ldc);
                            assert!(same_bits(&fast, &slow), "semi B n={n} q={q} beta={beta}");
                        }
                    }
                }
                // The explicit-Euler product against the full one on an A
                // with the blocks [I dt·I; ∗].
                let dt = rng.gen_range(0.001..0.1);
                let mut a = fill(NX * NX, &mut rng);
                for j in 0..NX {
                    for i in 0..N {
                        a[j * NX + i] = if j == i {
                            1.0
                        } else if j == N + i {
                            dt
                        } else {
                            0.0
                        };
                    }
                }
                for q in [1, 3] {
                    for beta in [0.0, 0.5] {
                        let (ldx, ldc) = (NX + 1, NX + 2);
                        let x = fill(ldx * q, &mut rng);
                        let c0 = fill(ldc * q, &mut rng);
                        let (mut fast, mut slow) = (c0.clone(), c0.clone());
                        euler_tn::<NX>(dt, &a, &x, ldx, q, beta, &mut fast, ldc);
                        let args = (1.0, &a[..], NX, &x[..], ldx, beta, &mut slow[..], ldc);
                        gemm_tn_k::<0>(NX, NX, q, args);
                        assert!(same_bits(&fast, &slow), "euler n={n} q={q} beta={beta}");
                    }
                }
            })
        }
    }

    #[test]
    fn products_match_nalgebra_on_blocks() {
        // Blocks of larger buffers, as the backward pass uses them.
        let a = DMatrix::from_fn(7, 5, |i, j| (i as f64 + 1.0) * 0.3 - j as f64 * 0.7);
        let b = DMatrix::from_fn(6, 4, |i, j| (i * j) as f64 * 0.1 - 0.5 + i as f64);
        // Aᵀ B on the leading 3 rows: A[0..3, 0..5]ᵀ B[0..3, 0..4].
        let mut c = DMatrix::from_element(6, 4, 2.0);
        gemm_tn(
            (3, 5, 4),
            1.5,
            a.as_slice(),
            7,
            b.as_slice(),
            6,
            0.5,
            c.as_mut_slice(),
            6,
        );
        let want = a.view((0, 0), (3, 5)).transpose() * b.view((0, 0), (3, 4)) * 1.5;
        for i in 0..5 {
            for j in 0..4 {
                assert!((c[(i, j)] - (1.0 + want[(i, j)])).abs() < 1e-12);
            }
            assert_eq!(c[(5, 0)], 2.0, "rows outside the block are untouched");
        }
        // A[0..7, 0..4] B[0..4, 0..3].
        let mut d = DMatrix::from_element(8, 3, 9.0);
        gemm_nn(
            (7, 4, 3),
            0.0,
            a.as_slice(),
            7,
            b.as_slice(),
            6,
            d.as_mut_slice(),
            8,
        );
        let want = a.view((0, 0), (7, 4)) * b.view((0, 0), (4, 3));
        for i in 0..7 {
            for j in 0..3 {
                assert!((d[(i, j)] - want[(i, j)]).abs() < 1e-12);
            }
        }
        assert_eq!(d[(7, 2)], 9.0);
        // Accumulating: D[0..7, 0..3] = ½ D + A B.
        let before = d.clone();
        gemm_nn(
            (7, 4, 3),
            0.5,
            a.as_slice(),
            7,
            b.as_slice(),
            6,
            d.as_mut_slice(),
            8,
        );
        for i in 0..7 {
            for j in 0..3 {
                assert!((d[(i, j)] - (0.5 * before[(i, j)] + want[(i, j)])).abs() < 1e-12);
            }
        }
        assert_eq!(d[(7, 2)], 9.0);
    }
}
