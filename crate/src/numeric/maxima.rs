//! Maxima for measures that propagate NaN.
//!
//! `f64::max` returns the other operand when one is NaN, so a max-abs
//! measure folded with it reports ≈ 0 for a trajectory full of NaN, and a
//! stopping test on that measure passes. Every measure of the crate folds
//! with [`max_nan`] instead: it is NaN as soon as one term is.

/// max(a, b), NaN if either is NaN.
#[inline]
pub fn max_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || a > b {
        a
    } else {
        b
    }
}

/// max_i |v_i| (0 for an empty slice), NaN if any entry is NaN.
#[inline]
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| max_nan(m, x.abs()))
}

/// max(x, 0), NaN for NaN: the excess of a quantity over its bound.
#[inline]
pub fn positive_part(x: f64) -> f64 {
    max_nan(x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_wins_from_either_side_and_finite_values_are_ordered() {
        assert!(max_nan(f64::NAN, 1.0).is_nan());
        assert!(max_nan(1.0, f64::NAN).is_nan());
        assert_eq!(max_nan(1.0, 2.0), 2.0);
        assert_eq!(max_nan(2.0, -1.0), 2.0);
        assert_eq!(max_nan(f64::INFINITY, 1.0), f64::INFINITY);
        assert!(max_abs(&[0.0, f64::NAN, 3.0]).is_nan());
        assert_eq!(max_abs(&[0.5, -3.0, 1.0]), 3.0);
        assert_eq!(max_abs(&[]), 0.0);
        assert!(positive_part(f64::NAN).is_nan());
        assert_eq!(positive_part(-1.0), 0.0);
        // The fold f64::max would make: NaN dropped.
        assert_eq!(
            [0.0, f64::NAN, 3.0].iter().fold(0.0f64, |m, x| m.max(*x)),
            3.0
        );
    }
}
