//! sin and cos of one angle with one argument reduction, the same bits on
//! every target.
//!
//! Every forward-dynamics call needs (sin φ_i, cos φ_i) of each absolute
//! link angle, and the platforms' routines differ: in wasm `f64::sin_cos` is
//! two calls into the Rust port of musl's libm, each with its own reduction
//! by π/2 (15 % of an adjoint solve of seed and 8 % of an iLQR solve in V8's
//! profile), natively it is glibc's `sin` and `cos` (or `sincos`, where LLVM
//! pairs them). Their last bits differ, and on the ill-conditioned chain5
//! that sent a solve in the page and the same solve in the command-line tool
//! to different local optima. So every target
//! takes [`sin_cos`] below, and the page's wasm and the native build compute
//! the same bits (tests/page/parity.test.mjs checks every preset and
//! solver). Natively it takes no more instructions than glibc's on the
//! 2-link solves.
//!
//! Method (Cody & Waite 1980, "Software Manual for the Elementary
//! Functions"): k = round(x · 2/π), r = x − k·π/2 with π/2 split into three
//! parts P₁ + P₂ + P₃, where P₁ and P₂ carry 33 significant bits so that
//! k·P₁ and k·P₂ are exact for |k| < 2²⁰; then |r| ≤ π/4 and
//!
//! ```text
//!     sin r = r + r·z·Σ_{j=1..8} (−1)^j z^{j−1} / (2j+1)!      z = r²
//!     cos r = 1 − z/2 + z²·Σ_{j=2..9} (−1)^j z^{j−2} / (2j)!
//! ```
//!
//! (Taylor polynomials: on |r| ≤ π/4 the first omitted terms are below
//! 1e-19 and 4e-21), and the quadrant k mod 4 maps (sin r, cos r) to
//! (sin x, cos x). Beyond |x| = 2¹⁹·π/2 (about 8e5 rad) the reduction would
//! lose bits, and such angles are never physical here: the library routine
//! takes over, as it does for non-finite x.

/// π/2 = P1 + P2 + P3 (P1, P2: 33 significant bits; P3: the rest rounded).
const P1: f64 = 1.570_796_326_734_125_6;
const P2: f64 = 6.077_100_506_303_966e-11;
const P3: f64 = 2.022_266_248_795_950_6e-21;
/// 1.5·2⁵²: adding it rounds any |y| < 2⁵¹ to an integer.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// Largest |x| reduced here: |k| < 2¹⁹ keeps k·P1 and k·P2 exact.
const REDUCE_MAX: f64 = 524_288.0 * std::f64::consts::FRAC_PI_2;

/// Taylor coefficients (−1)^j / (2j+1)!, j = 1 … 8.
const SIN: [f64; 8] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];
/// Taylor coefficients (−1)^j / (2j)!, j = 2 … 9.
const COS: [f64; 8] = [
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
    -1.0 / 6_402_373_705_728_000.0,
];

/// Σ_{j<8} c_j z^j by Estrin's scheme, given z² and z⁴: three dependent
/// multiply–adds instead of Horner's seven, which bound the latency.
#[inline(always)]
fn poly(c: &[f64; 8], z: f64, z2: f64, z4: f64) -> f64 {
    let p01 = c[0] + c[1] * z;
    let p23 = c[2] + c[3] * z;
    let p45 = c[4] + c[5] * z;
    let p67 = c[6] + c[7] * z;
    (p01 + z2 * p23) + z4 * (p45 + z2 * p67)
}

/// (sin x, cos x), within 2 ulp of the correctly rounded values (or 2e-16
/// absolute where they are small) for |x| ≤ 8e5; see the module doc.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > REDUCE_MAX {
        return x.sin_cos();
    }
    // k = round-to-nearest(x · 2/π) by the 1.5·2⁵² shift (`f64::round` is
    // a libm call on baseline x86-64, which has no rounding instruction):
    // the sum's last mantissa bits hold k in two's complement.
    let shifted = x * std::f64::consts::FRAC_2_PI + SHIFT;
    let quadrant = shifted.to_bits() & 3;
    let k = shifted - SHIFT;
    let r = ((x - k * P1) - k * P2) - k * P3;
    let z = r * r;
    let (z2, z4) = (z * z, (z * z) * (z * z));
    let s = r + r * z * poly(&SIN, z, z2, z4);
    let c = 1.0 - 0.5 * z + z2 * poly(&COS, z, z2, z4);
    match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units of the last place of the reference, with a floor
    /// for values near zero (where the reduction's absolute error counts).
    fn err_ulp(got: f64, want: f64) -> f64 {
        let ulp = (want.abs().max(2f64.powi(-4)) * f64::EPSILON).max(f64::MIN_POSITIVE);
        (got - want).abs() / ulp
    }

    #[test]
    fn split_of_half_pi_is_exact_where_it_must_be() {
        // P1, P2: at most 33 significant bits (low 20 mantissa bits zero).
        for p in [P1, P2] {
            assert_eq!(p.to_bits() & ((1 << 20) - 1), 0, "{p:e}");
        }
        // P1 + P2 + P3 rounds to π/2, and P3 is below P2's last bit.
        assert_eq!(P1 + (P2 + P3), std::f64::consts::FRAC_PI_2);
        assert!(P3 < P2 * 2f64.powi(-32));
    }

    #[test]
    fn matches_the_library_over_the_physical_range_and_beyond() {
        // A deterministic sweep with irrational spacing, plus the quadrant
        // boundaries, where the reduction cancels most.
        let mut worst = (0.0f64, 0.0f64);
        let mut xs: Vec<f64> = (0..200_000)
            .map(|i| -300.0 + i as f64 * 0.003_000_7)
            .collect();
        xs.extend((-2000..2000).map(|k| k as f64 * std::f64::consts::FRAC_PI_2));
        xs.extend((-2000..2000).map(|k| k as f64 * std::f64::consts::FRAC_PI_4));
        xs.extend([0.0, -0.0, 1e-300, -1e-10, 1e5 + 0.1, -7.5e5, 8.2e5]);
        for &x in &xs {
            let (s, c) = sin_cos(x);
            let (ws, wc) = x.sin_cos();
            let e = err_ulp(s, ws).max(err_ulp(c, wc));
            if e > worst.0 {
                worst = (e, x);
            }
        }
        assert!(worst.0 <= 2.0, "worst {} ulp at x = {:e}", worst.0, worst.1);
    }

    #[test]
    fn identities_and_special_values() {
        for i in 0..10_000 {
            let x = (i as f64 - 5000.0) * 0.0137;
            let (s, c) = sin_cos(x);
            assert!((s * s + c * c - 1.0).abs() <= 4.0 * f64::EPSILON, "x = {x}");
            let (sm, cm) = sin_cos(-x);
            assert_eq!((sm, cm), (-s, c), "odd sin, even cos at x = {x}");
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        // Beyond the reduced range the library routine answers.
        assert_eq!(sin_cos(1e12), 1e12f64.sin_cos());
    }
}
