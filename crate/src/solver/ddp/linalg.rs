//! Small dense Cholesky factorisation in place on preallocated buffers, so
//! that the backward pass never allocates (nalgebra's `Cholesky` consumes
//! and returns matrices).

use nalgebra::DMatrix;

/// Overwrites the leading d × d block of `a` (symmetric; only the lower
/// triangle is read) with its lower Cholesky factor L, A = L Lᵀ.
/// Returns false if A is not (numerically) positive definite.
pub fn cholesky(a: &mut DMatrix<f64>, d: usize) -> bool {
    for j in 0..d {
        let mut s = a[(j, j)];
        for k in 0..j {
            s -= a[(j, k)] * a[(j, k)];
        }
        // A pivot that is non-positive, or tiny against the diagonal it came
        // from, means A is indefinite or singular to working precision.
        let positive = s > 1e-14 * a[(j, j)].abs().max(f64::MIN_POSITIVE);
        if !positive || !s.is_finite() {
            return false;
        }
        let l = s.sqrt();
        a[(j, j)] = l;
        for i in j + 1..d {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / l;
        }
    }
    true
}

/// Solves (L Lᵀ) y = b in place, L from [`cholesky`] (leading d × d).
pub fn cholesky_solve(l: &DMatrix<f64>, d: usize, b: &mut [f64]) {
    for i in 0..d {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..d).rev() {
        let mut s = b[i];
        for k in i + 1..d {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// out = a · b for views of small matrices, by plain loops: nalgebra's `gemm`
/// hands products above a size threshold to `matrixmultiply`, which
/// allocates a packing buffer on every call.
pub fn mul_into<SA, SB>(
    out: &mut DMatrix<f64>,
    a: &nalgebra::Matrix<f64, nalgebra::Dyn, nalgebra::Dyn, SA>,
    b: &nalgebra::Matrix<f64, nalgebra::Dyn, nalgebra::Dyn, SB>,
) where
    SA: nalgebra::RawStorage<f64, nalgebra::Dyn, nalgebra::Dyn>,
    SB: nalgebra::RawStorage<f64, nalgebra::Dyn, nalgebra::Dyn>,
{
    let (r, inner, c) = (a.nrows(), a.ncols(), b.ncols());
    for j in 0..c {
        for i in 0..r {
            let mut s = 0.0;
            for k in 0..inner {
                s += a[(i, k)] * b[(k, j)];
            }
            out[(i, j)] = s;
        }
    }
}

#[cfg(test)]
mod tests {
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
}
