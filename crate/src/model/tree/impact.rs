//! The plastic impact map: points touching down stop at once.
//!
//! Over an impact of vanishing duration the impulsive contact forces Λ
//! change the velocity and nothing else (q, the bounded forces S u − h and
//! gravity do no impulse), and the new contact points do not rebound
//! (restitution 0) or slide:
//!
//! ```text
//!     M (q̇⁺ − q̇⁻) = Jᵀ Λ,      J q̇⁺ = 0,
//! ```
//!
//! the KKT system of `schur` with b = M q̇⁻ and c = 0, whence
//!
//! ```text
//!     Λ = −(J M⁻¹ Jᵀ)⁺ J q̇⁻,      q̇⁺ = q̇⁻ − M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁺ J q̇⁻
//! ```
//!
//! (Hurmuzlu & Marghitu 1994; Westervelt, Grizzle et al., *Feedback Control
//! of Dynamic Bipedal Robot Locomotion*, 2007, §3.2; Crocoddyl's impulse
//! models solve the same system). The right-hand side J q̇⁻ lies in
//! range(J), so even redundant rows (heel and toe landing together) are
//! consistent and met exactly by the pseudo-inverse.
//!
//! q̇⁺ is the M-orthogonal projection of q̇⁻ onto the velocities that keep
//! the points still, null(J), the closest one in kinetic-energy distance.
//! So the kinetic energy splits as T(q̇⁻) = T(q̇⁺) + T(q̇⁻ − q̇⁺) (Carnot's
//! theorem): an impact never adds energy, loses exactly the energy of the
//! velocity it removes, and leaves velocities that already keep the points
//! still unchanged.
//!
//! Which points touch down is the caller's decision; a point already moving
//! away from the ground would be pulled back by a negative impulse.

use super::contact::jacobian_rows;
use super::dynamics::composite_inertia;
use super::kinematics::Frames;
use super::{schur, Tree};
use crate::model::dynamics::ldl_factor;
use crate::numeric::real::Real;

/// q̇⁺ (dof entries) and the impulses Λ (x and y of each point in
/// `active`, N·s) of a plastic impact at q from q̇⁻, with `L` ≥ dof and
/// `R` ≥ 2 · active.len(). Returns the rank of the active rows.
pub fn impact<T: Real, const L: usize, const R: usize>(
    tree: &Tree,
    q: &[T],
    qd_minus: &[T],
    active: &[usize],
    qd_plus: &mut [T],
    impulse: &mut [T],
) -> usize {
    let nq = tree.dof();
    let k = 2 * active.len();
    qd_plus[..nq].copy_from_slice(&qd_minus[..nq]);
    if k == 0 {
        return 0;
    }
    let f = Frames::<T, L>::new(tree, q);
    let mut m = [[T::zero(); L]; L];
    composite_inertia(tree, &f, &mut m);
    ldl_factor(nq, &mut m);
    let mut j = [[T::zero(); L]; R];
    jacobian_rows(tree, &f, active, &mut j);
    let mut r = [T::zero(); R];
    for a in 0..k {
        let mut s = T::zero();
        for i in 0..nq {
            s += j[a][i] * qd_minus[i];
        }
        r[a] = -s;
    }
    let mut dq = [T::zero(); L];
    let rank = schur::solve(nq, k, &m, &j, &r[..k], impulse, &mut dq);
    for i in 0..nq {
        qd_plus[i] += dq[i];
    }
    rank
}

#[cfg(test)]
mod tests {
    use super::super::energy::kinetic_energy;
    use super::super::fixtures::{biped, biped_pose, lamp, random_tree, random_vec};
    use super::super::kinematics::tests::point_velocity;
    use super::super::{Root, MAX_DOF, MAX_ROWS};
    use super::*;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    fn land(tree: &Tree, q: &[f64], qd: &[f64], active: &[usize]) -> (Vec<f64>, Vec<f64>, usize) {
        let mut plus = vec![0.0; tree.dof()];
        let mut impulse = vec![0.0; 2 * active.len()];
        let rank = impact::<f64, MAX_DOF, MAX_ROWS>(tree, q, qd, active, &mut plus, &mut impulse);
        (plus, impulse, rank)
    }

    /// Largest speed of the active points, by a dual number through the
    /// positions alone.
    fn point_speed(tree: &Tree, q: &[f64], qd: &[f64], active: &[usize]) -> f64 {
        active
            .iter()
            .flat_map(|&c| point_velocity(tree, q, qd, c))
            .fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// After the impact the new contact points are still; the kinetic
    /// energy falls by exactly that of the velocity removed (Carnot), so
    /// strictly when anything was stopped.
    #[test]
    fn impacts_stop_the_points_and_lose_the_energy_of_the_change() {
        let mut rng = StdRng::seed_from_u64(41);
        let cases: Vec<(Tree, Vec<usize>, usize)> = vec![
            (lamp(), vec![0, 1], 3),
            (lamp(), vec![1], 2),
            (biped(), vec![0], 2),
            (biped(), vec![0, 1], 4),
        ];
        let mut worst = [0.0f64; 2];
        let mut least_loss = f64::INFINITY;
        for (tree, active, rank) in cases {
            for _ in 0..20 {
                let q = if tree.n() == 5 {
                    biped_pose()
                } else {
                    vec![
                        0.3,
                        0.0,
                        rng.gen_range(-0.5..0.5),
                        rng.gen_range(0.5..2.5),
                        rng.gen_range(-2.0..0.0),
                    ]
                };
                let mut qd = random_vec(&mut rng, tree.dof(), 2.0);
                qd[1] -= 2.0; // falling
                let (plus, _, r) = land(&tree, &q, &qd, &active);
                assert_eq!(r, rank);
                let t_minus = kinetic_energy(&tree, &q, &qd);
                let speed = point_speed(&tree, &q, &qd, &active);
                worst[0] = worst[0].max(point_speed(&tree, &q, &plus, &active) / speed);
                let t_plus = kinetic_energy(&tree, &q, &plus);
                let change: Vec<f64> = (0..tree.dof()).map(|i| qd[i] - plus[i]).collect();
                let lost = kinetic_energy(&tree, &q, &change);
                worst[1] = worst[1].max((t_minus - t_plus - lost).abs() / t_minus);
                assert!(t_plus < t_minus, "{t_plus} ≥ {t_minus}");
                least_loss = least_loss.min((t_minus - t_plus) / t_minus);
            }
        }
        println!(
            "impact: point speed after/before impact ≤ {:.1e}, Carnot |T⁻ − T⁺ − T(Δ)|/T⁻ ≤ {:.1e}, least relative loss {least_loss:.2e}",
            worst[0], worst[1]
        );
        assert!(worst[0] < 1e-13, "{worst:?}");
        assert!(worst[1] < 1e-13, "{worst:?}");
        assert!(least_loss > 1e-3);
    }

    /// Velocities that already keep the points still pass unchanged, and
    /// a second impact changes nothing of the first's result.
    #[test]
    fn impacts_leave_velocities_that_keep_the_points_still() {
        let mut rng = StdRng::seed_from_u64(42);
        // The lamp's foot at rest, its leg and arm moving: heel and toe still.
        let l = lamp();
        let q = [0.3, 0.0, 0.1, 1.2, -0.7];
        let qd = [0.0, 0.0, 0.0, 1.5, -2.5];
        let (plus, impulse, _) = land(&l, &q, &qd, &[0, 1]);
        assert_eq!(plus, qd.to_vec());
        assert!(impulse.iter().all(|&v| v.abs() < 1e-14), "{impulse:?}");
        let mut worst: f64 = 0.0;
        for n in [2, 4, 7, 12] {
            let t = random_tree(&mut rng, n, Root::Floating);
            let active: Vec<usize> = (0..t.contacts.len()).collect();
            let q = random_vec(&mut rng, t.dof(), 3.0);
            let qd = random_vec(&mut rng, t.dof(), 2.0);
            let (once, _, _) = land(&t, &q, &qd, &active);
            let (twice, _, _) = land(&t, &q, &once, &active);
            let scale = once.iter().fold(1.0f64, |a, v| a.max(v.abs()));
            for i in 0..t.dof() {
                worst = worst.max((once[i] - twice[i]).abs() / scale);
            }
        }
        println!("impact idempotence: {worst:.1e}");
        assert!(worst < 1e-13, "{worst:e}");
    }
}
