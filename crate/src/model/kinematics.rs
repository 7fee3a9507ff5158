//! Inverse kinematics of the end effector, for dragging the goal pose.
//!
//! Damped least squares (Wampler 1986; Buss 2004): Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e
//! with e the 2-D position error and J = ∂p_ee/∂q (2 × n, by a dual-number
//! evaluation of the forward kinematics). Damping keeps the step bounded near
//! singular poses (arm straight), and starting from the current pose keeps the
//! answer close to it, so a drag moves the arm continuously.

use super::chain::{Chain, MAX_LINKS};
use super::dynamics::end_effector;
use crate::error::{FieldError, Short};
use crate::numeric::dual::Dual;

/// [`inverse_kinematics`] after checking its input (one finite angle per
/// link in `q0`, and a finite target) and its output: joint angles that
/// are not all finite are refused rather than returned.
pub fn inverse_kinematics_checked(
    chain: &Chain,
    q0: &[f64],
    target: [f64; 2],
) -> Result<Vec<f64>, FieldError> {
    if q0.len() != chain.n() || !q0.iter().all(|v| v.is_finite()) {
        return Err(FieldError::new(
            "q0",
            format!("q0 must hold {} finite angles, one per link", chain.n()),
        ));
    }
    if !(target[0].is_finite() && target[1].is_finite()) {
        return Err(FieldError::new(
            "target",
            format!(
                "the target ({}, {}) must be finite",
                Short(target[0]),
                Short(target[1])
            ),
        ));
    }
    let q = inverse_kinematics(chain, q0, target);
    if !q.iter().all(|v| v.is_finite()) {
        return Err(FieldError::new(
            "target",
            format!(
                "no finite joint angles put the end effector at ({}, {}) from q0",
                Short(target[0]),
                Short(target[1])
            ),
        ));
    }
    Ok(q)
}

/// Joint angles whose end effector is as close as possible to `target`,
/// starting from `q0`. Targets beyond reach give the arm stretched toward them.
pub fn inverse_kinematics(chain: &Chain, q0: &[f64], target: [f64; 2]) -> Vec<f64> {
    let n = chain.n();
    let mut q = q0.to_vec();
    let lambda2 = 1e-4 * chain.reach() * chain.reach();
    // Beyond reach, aim at the nearest reachable point: the stretched arm is a
    // singular pose where damped steps would otherwise crawl.
    let r = target[0].hypot(target[1]);
    let max_r = 0.9999 * chain.reach();
    let target = if r <= max_r {
        target
    } else if r.is_finite() && (target[0] * max_r).is_finite() && (target[1] * max_r).is_finite() {
        [target[0] * max_r / r, target[1] * max_r / r]
    } else {
        // Near f64's range the radius or the products overflow; scaled
        // down by a power of two first (exactly), they do not.
        let (x, y) = (target[0] * 2f64.powi(-600), target[1] * 2f64.powi(-600));
        let r = x.hypot(y);
        [x / r * max_r, y / r * max_r]
    };
    for _ in 0..200 {
        let mut qd = [Dual::<f64, MAX_LINKS>::constant(0.0); MAX_LINKS];
        for i in 0..n {
            qd[i] = Dual::var(q[i], i);
        }
        let p = end_effector(chain, &qd[..n]);
        let e = [target[0] - p[0].re, target[1] - p[1].re];
        if e[0].hypot(e[1]) < 1e-12 * chain.reach() {
            break;
        }
        // A = J Jᵀ + λ² I (2 × 2), solve A y = e, Δq = Jᵀ y.
        let (mut a, mut b, mut d) = (lambda2, 0.0, lambda2);
        for i in 0..n {
            let (jx, jy) = (p[0].eps[i], p[1].eps[i]);
            a += jx * jx;
            b += jx * jy;
            d += jy * jy;
        }
        let det = a * d - b * b;
        let y = [(d * e[0] - b * e[1]) / det, (a * e[1] - b * e[0]) / det];
        let mut dq = [0.0; MAX_LINKS];
        let mut step: f64 = 0.0;
        for i in 0..n {
            dq[i] = p[0].eps[i] * y[0] + p[1].eps[i] * y[1];
            step = step.max(dq[i].abs());
        }
        // At most 0.5 rad per joint and iteration, for a continuous path.
        let scale = (0.5 / step).min(1.0);
        for i in 0..n {
            q[i] += scale * dq[i];
        }
        if step < 1e-14 {
            break;
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaches_reachable_targets_and_stretches_toward_far_ones() {
        let chain = Chain::uniform(3, 1.0, 0.5);
        let q0 = [0.3, 0.4, 0.5];
        let q = inverse_kinematics(&chain, &q0, [0.6, 0.8]);
        let p = end_effector(&chain, &q);
        assert!(
            (p[0] - 0.6).abs() < 1e-9 && (p[1] - 0.8).abs() < 1e-9,
            "{p:?}"
        );
        let q = inverse_kinematics(&chain, &q0, [0.0, 10.0]);
        let p = end_effector(&chain, &q);
        assert!((p[1] - 1.5).abs() < 1e-3 && p[0].abs() < 1e-2, "{p:?}");
    }

    /// Targets near f64's range stretch the arm toward them like any far
    /// target; non-finite input is refused naming it.
    #[test]
    fn huge_targets_stretch_the_arm_and_bad_input_is_refused() {
        let chain = Chain::uniform(3, 1.0, 0.5);
        let q0 = [0.3, 0.4, 0.5];
        for (target, toward) in [
            ([0.0, 1e308], [0.0, 1.0]),
            ([f64::MAX, f64::MAX], [0.5f64.sqrt(), 0.5f64.sqrt()]),
            ([-1e308, 0.0], [-1.0, 0.0]),
        ] {
            let q = inverse_kinematics_checked(&chain, &q0, target).unwrap();
            let p = end_effector(&chain, &q);
            let r = p[0].hypot(p[1]);
            assert!(
                (r - 1.5).abs() < 1e-3
                    && (p[0] / r - toward[0]).abs() < 1e-2
                    && (p[1] / r - toward[1]).abs() < 1e-2,
                "{target:?}: {p:?}"
            );
        }
        let e = inverse_kinematics_checked(&chain, &[f64::NAN, 0.0, 0.0], [1.0, 0.0]).unwrap_err();
        assert_eq!(e.field, "q0");
        let e = inverse_kinematics_checked(&chain, &q0, [f64::INFINITY, 0.0]).unwrap_err();
        assert_eq!(e.field, "target");
        assert_eq!(e.message, "the target (inf, 0) must be finite");
    }
}
