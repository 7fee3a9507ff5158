//! The report's closed-form two-link M, C, G (Asada, *Introduction to
//! Robotics*, 2005; report Appendix A, part a), kept as an independent oracle
//! for the recursive algorithm. With h = m₂ l₁ l_c2:
//!
//! ```text
//! M11 = m₁ l_c1² + I₁ + m₂ (l₁² + l_c2² + 2 l₁ l_c2 cos θ₂) + I₂
//! M12 = M21 = m₂ (l_c2² + l₁ l_c2 cos θ₂) + I₂,   M22 = m₂ l_c2² + I₂
//! C1 = −h sin θ₂ (θ̇₂² + 2 θ̇₁ θ̇₂),   C2 = h sin θ₂ θ̇₁²
//! G1 = m₁ g l_c1 cos θ₁ + m₂ g (l_c2 cos(θ₁+θ₂) + l₁ cos θ₁),   G2 = m₂ g l_c2 cos(θ₁+θ₂)
//! ```

use super::chain::Chain;

/// (M, C, G) of a two-link chain at (q, q̇).
pub fn mcg(chain: &Chain, q: &[f64], qd: &[f64]) -> ([[f64; 2]; 2], [f64; 2], [f64; 2]) {
    assert_eq!(chain.n(), 2, "the closed form is for two links");
    let (a, b) = (chain.links[0], chain.links[1]);
    let (m1, l1, lc1, i1) = (a.mass, a.length, a.com, a.inertia);
    let (m2, lc2, i2) = (b.mass, b.com, b.inertia);
    let g = chain.gravity;
    let (s2, c2) = q[1].sin_cos();
    let h = m2 * l1 * lc2;
    let m11 = m1 * lc1 * lc1 + i1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i2;
    let m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
    let m22 = m2 * lc2 * lc2 + i2;
    let c = [
        -h * s2 * qd[1] * qd[1] - 2.0 * h * s2 * qd[0] * qd[1],
        h * s2 * qd[0] * qd[0],
    ];
    let c1 = q[0].cos();
    let c12 = (q[0] + q[1]).cos();
    let gv = [
        m1 * g * lc1 * c1 + m2 * g * (lc2 * c12 + l1 * c1),
        m2 * g * lc2 * c12,
    ];
    ([[m11, m12], [m12, m22]], c, gv)
}
