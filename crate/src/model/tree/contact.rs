//! Forward dynamics with rigid point contacts.
//!
//! An active contact point p_c is held in place, both x and y: with its
//! Jacobian J_c and drift γ_c = J̇_c q̇ ([`super::kinematics`]) the
//! acceleration constraint is J_c q̈ + γ_c = 0, and the ground pushes with
//! λ_c = (f_x, f_y) through J_cᵀ. Stacking the active points,
//!
//! ```text
//!     M q̈ + h = S u + Jᵀ λ,      J q̈ + γ = 0,
//! ```
//!
//! that is the KKT system of Crocoddyl's contact forward dynamics
//! (Mastalli et al., "Crocoddyl: an efficient and versatile framework for
//! multi-contact optimal control", ICRA 2020):
//!
//! ```text
//!     [ M  Jᵀ ] [  q̈ ]   [ S u − h ]
//!     [ J  0  ] [ −λ ] = [   −γ    ].
//! ```
//!
//! It is solved by its Schur complement: q̈ = q̈_free + M⁻¹ Jᵀ λ with
//! q̈_free = M⁻¹ (S u − h), and J M⁻¹ Jᵀ λ = −(J q̈_free + γ), by the
//! pseudo-inverse of `schur` so that redundant rows (heel and toe on one
//! foot: 4 rows of rank 3) need no damping. Those rows are consistent, and
//! met exactly, whenever the foot does not spin, as it does not while both
//! points stay on the ground; otherwise q̈ meets them in the least-squares
//! sense.
//!
//! No friction cone or unilateral condition is imposed: which points are
//! active, and whether their forces push, is the caller's (the optimiser's)
//! decision, as in Witkin & Kass's spacetime constraints.

use super::dynamics::free_acceleration;
use super::kinematics::{Frames, Rates, Vec2};
use super::{schur, Tree};
use crate::numeric::real::Real;

/// The rows of J for the `active` contact points, x then y per point, into
/// `j` (2 · active.len() rows of dof entries).
pub(super) fn jacobian_rows<T: Real, const L: usize, const R: usize>(
    tree: &Tree,
    f: &Frames<T, L>,
    active: &[usize],
    j: &mut [[T; L]; R],
) {
    assert!(
        2 * active.len() <= R,
        "{} active points need {} rows, more than the capacity {R}",
        active.len(),
        2 * active.len()
    );
    let nq = tree.dof();
    let mut cols: [Vec2<T>; L] = [[T::zero(); 2]; L];
    for (a, &c) in active.iter().enumerate() {
        let point = &tree.contacts[c];
        let p = f.point(point.body, point.along, point.across);
        f.jacobian(tree, point.body, p, &mut cols);
        for k in 0..nq {
            j[2 * a][k] = cols[k][0];
            j[2 * a + 1][k] = cols[k][1];
        }
    }
}

/// Contact forward dynamics: q̈ (dof entries) and the contact forces λ
/// (f_x, f_y of each active point, in the order of `active`, indices into
/// `tree.contacts`), with `L` ≥ dof and `R` ≥ 2 · active.len(). Returns
/// the rank of the active rows.
pub fn contact_dynamics<T: Real, const L: usize, const R: usize>(
    tree: &Tree,
    q: &[T],
    qd: &[T],
    u: &[T],
    active: &[usize],
    qdd: &mut [T],
    force: &mut [T],
) -> usize {
    let nq = tree.dof();
    let k = 2 * active.len();
    let f = Frames::<T, L>::new(tree, q);
    let mut m = [[T::zero(); L]; L];
    free_acceleration(tree, &f, qd, u, &mut m, qdd);
    if k == 0 {
        return 0;
    }
    let mut j = [[T::zero(); L]; R];
    jacobian_rows(tree, &f, active, &mut j);
    let rates = Rates::new(tree, &f, qd);
    let mut r = [T::zero(); R];
    for (a, &c) in active.iter().enumerate() {
        let point = &tree.contacts[c];
        let p = f.point(point.body, point.along, point.across);
        let gamma = rates.point_drift(&f, point.body, p);
        for (row, g) in [(2 * a, gamma[0]), (2 * a + 1, gamma[1])] {
            let mut s = g;
            for i in 0..nq {
                s += j[row][i] * qdd[i];
            }
            r[row] = -s;
        }
    }
    let mut dq = [T::zero(); L];
    let rank = schur::solve(nq, k, &m, &j, &r[..k], force, &mut dq);
    for i in 0..nq {
        qdd[i] += dq[i];
    }
    rank
}

#[cfg(test)]
mod tests {
    use super::super::dynamics::{actuation, forward_dynamics, inverse_dynamics, mass_matrix};
    use super::super::fixtures::{
        biped, biped_pose, derivative_error, lamp, random_tree, random_vec,
    };
    use super::super::kinematics::contact_jacobian;
    use super::super::kinematics::tests::point_acceleration;
    use super::super::{Body, Root, MAX_DOF, MAX_ROWS};
    use super::*;
    use crate::model::dynamics::ldl_factor;
    use crate::numeric::dual::Dual;
    use rand::{rngs::StdRng, Rng, SeedableRng};

    struct Solution {
        qdd: Vec<f64>,
        force: Vec<f64>,
        rank: usize,
    }

    fn solve(tree: &Tree, q: &[f64], qd: &[f64], u: &[f64], active: &[usize]) -> Solution {
        let mut qdd = vec![0.0; tree.dof()];
        let mut force = vec![0.0; 2 * active.len()];
        let rank = contact_dynamics::<f64, MAX_DOF, MAX_ROWS>(
            tree, q, qd, u, active, &mut qdd, &mut force,
        );
        Solution { qdd, force, rank }
    }

    /// J q̈ + J̇ q̇ of each active point, by nested duals through the
    /// positions alone.
    fn constraint_residual(
        tree: &Tree,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        active: &[usize],
    ) -> Vec<f64> {
        active
            .iter()
            .flat_map(|&c| point_acceleration(tree, q, qd, qdd, c))
            .collect()
    }

    fn max_abs(v: &[f64]) -> f64 {
        v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
    }

    /// Jᵀ v for the active rows.
    fn jt(tree: &Tree, q: &[f64], active: &[usize], v: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; tree.dof()];
        for (a, &c) in active.iter().enumerate() {
            let mut cols = [[0.0; 2]; MAX_DOF];
            contact_jacobian(tree, q, c, &mut cols);
            for k in 0..tree.dof() {
                out[k] += cols[k][0] * v[2 * a] + cols[k][1] * v[2 * a + 1];
            }
        }
        out
    }

    /// ID(q, q̇, q̈) − S u − Jᵀ λ, Newton–Euler's residual of the equations
    /// of motion, relative to the largest term.
    fn dynamics_residual(
        tree: &Tree,
        q: &[f64],
        qd: &[f64],
        u: &[f64],
        active: &[usize],
        s: &Solution,
    ) -> f64 {
        let nq = tree.dof();
        let mut id = vec![0.0; nq];
        inverse_dynamics::<f64, MAX_DOF>(tree, q, qd, &s.qdd, tree.gravity, &mut id);
        let mut su = vec![0.0; nq];
        actuation(tree, u, &mut su);
        let jl = jt(tree, q, active, &s.force);
        let scale = max_abs(&id).max(max_abs(&su)).max(max_abs(&jl));
        (0..nq).fold(0.0f64, |a, k| a.max((id[k] - su[k] - jl[k]).abs())) / scale
    }

    /// Both point feet of the biped, and each alone: full rank, the
    /// constraint met and the equations of motion hold.
    #[test]
    fn biped_feet_are_held_and_the_equations_of_motion_hold() {
        let mut rng = StdRng::seed_from_u64(31);
        let b = biped();
        let mut worst = [0.0f64; 2];
        for active in [vec![0, 1], vec![0], vec![1]] {
            for _ in 0..20 {
                let mut q = biped_pose();
                for v in q.iter_mut() {
                    *v += rng.gen_range(-0.3..0.3);
                }
                let qd = random_vec(&mut rng, 7, 3.0);
                let u = random_vec(&mut rng, 4, 30.0);
                let s = solve(&b, &q, &qd, &u, &active);
                assert_eq!(s.rank, 2 * active.len());
                worst[0] =
                    worst[0].max(max_abs(&constraint_residual(&b, &q, &qd, &s.qdd, &active)));
                worst[1] = worst[1].max(dynamics_residual(&b, &q, &qd, &u, &active, &s));
            }
        }
        println!(
            "biped: |J q̈ + J̇ q̇| ≤ {:.1e} m/s², equations of motion {:.1e}",
            worst[0], worst[1]
        );
        assert!(worst[0] < 1e-10, "{worst:?}");
        assert!(worst[1] < 1e-12, "{worst:?}");
    }

    /// Heel and toe on the lamp's foot: 4 rows of rank 3. While the foot
    /// does not spin the rows are consistent and met exactly, with no
    /// squeeze along the foot in λ; while it spins they are not, and q̈
    /// meets them in the least-squares sense (Jᵀ e = 0).
    #[test]
    fn heel_and_toe_are_redundant_rows_met_exactly_or_in_least_squares() {
        let mut rng = StdRng::seed_from_u64(32);
        let l = lamp();
        let active = [0, 1];
        let mut worst = [0.0f64; 4];
        for _ in 0..20 {
            let q = [
                0.3,
                0.0,
                rng.gen_range(-0.5..0.5),
                rng.gen_range(0.5..2.5),
                rng.gen_range(-2.0..0.0),
            ];
            let mut qd = random_vec(&mut rng, 5, 3.0);
            qd[2] = 0.0;
            let u = random_vec(&mut rng, 2, 10.0);
            let s = solve(&l, &q, &qd, &u, &active);
            assert_eq!(s.rank, 3);
            worst[0] = worst[0].max(max_abs(&constraint_residual(&l, &q, &qd, &s.qdd, &active)));
            worst[1] = worst[1].max(dynamics_residual(&l, &q, &qd, &u, &active, &s));
            // d · (λ_toe − λ_heel) along the foot: the undeterminable squeeze.
            let d = [q[2].cos(), q[2].sin()];
            let squeeze = d[0] * (s.force[2] - s.force[0]) + d[1] * (s.force[3] - s.force[1]);
            worst[2] = worst[2].max(squeeze.abs() / max_abs(&s.force));
            // Spinning: the rows are inconsistent by ω² |d|; least squares.
            qd[2] = 2.0;
            let s = solve(&l, &q, &qd, &u, &active);
            let e = constraint_residual(&l, &q, &qd, &s.qdd, &active);
            assert!(max_abs(&e) > 0.1, "{e:?}");
            worst[3] = worst[3].max(max_abs(&jt(&l, &q, &active, &e)) / max_abs(&e));
            assert!(dynamics_residual(&l, &q, &qd, &u, &active, &s) < 1e-12);
        }
        println!(
            "heel+toe: |J q̈ + J̇ q̇| ≤ {:.1e}, equations {:.1e}, squeeze {:.1e}; spinning: |Jᵀ e|/|e| ≤ {:.1e}",
            worst[0], worst[1], worst[2], worst[3]
        );
        assert!(worst[0] < 1e-10, "{worst:?}");
        assert!(worst[1] < 1e-12, "{worst:?}");
        assert!(worst[2] < 1e-12, "{worst:?}");
        assert!(worst[3] < 1e-12, "{worst:?}");
    }

    /// A uniform rod lying still on heel and toe: it stays still, and each
    /// end carries half its weight with no horizontal force, the statics
    /// the least-norm λ must give.
    #[test]
    fn a_rod_resting_on_heel_and_toe_carries_half_its_weight_on_each() {
        let mut t = lamp();
        t.bodies = vec![Body::rod(None, 2.0, 0.8)];
        t.contacts[1].along = 0.8;
        let s = solve(&t, &[0.5, 0.0, 0.0], &[0.0; 3], &[], &[0, 1]);
        let half = 0.5 * 2.0 * 9.81;
        assert_eq!(s.rank, 3);
        assert!(max_abs(&s.qdd) < 1e-13, "{:?}", s.qdd);
        let want = [0.0, half, 0.0, half];
        for i in 0..4 {
            assert!((s.force[i] - want[i]).abs() < 1e-12, "{:?}", s.force);
        }
    }

    /// A point listed twice adds rows of rank 0 and changes nothing of
    /// q̈; its force splits evenly. With no active point the dynamics are
    /// the free ones.
    #[test]
    fn a_point_listed_twice_and_no_point_at_all() {
        let b = biped();
        let q = biped_pose();
        let qd = [0.2, -0.1, 0.5, 1.0, -2.0, 0.3, 1.5];
        let u = [5.0, -3.0, 2.0, 1.0];
        let once = solve(&b, &q, &qd, &u, &[1]);
        let twice = solve(&b, &q, &qd, &u, &[1, 1]);
        assert_eq!((once.rank, twice.rank), (2, 2));
        for i in 0..7 {
            assert!((once.qdd[i] - twice.qdd[i]).abs() < 1e-12 * (1.0 + once.qdd[i].abs()));
        }
        for i in 0..2 {
            assert!((twice.force[i] - 0.5 * once.force[i]).abs() < 1e-12 * max_abs(&once.force));
            assert!((twice.force[i] - twice.force[i + 2]).abs() < 1e-12 * max_abs(&once.force));
        }
        let none = solve(&b, &q, &qd, &u, &[]);
        let mut free = vec![0.0; 7];
        forward_dynamics::<f64, MAX_DOF>(&b, &q, &qd, &u, &mut free);
        assert_eq!((none.qdd, none.rank), (free, 0));
    }

    /// Random floating trees with every contact point active: the
    /// equations of motion hold, and the constraint is met where the rows
    /// are independent and in least squares where they are not.
    #[test]
    fn random_trees_with_all_their_points_held() {
        let mut rng = StdRng::seed_from_u64(33);
        let mut worst = [0.0f64; 3];
        let mut deficient = 0;
        for n in [1, 2, 3, 5, 8, 12] {
            for _ in 0..10 {
                let t = random_tree(&mut rng, n, Root::Floating);
                let active: Vec<usize> = (0..t.contacts.len()).collect();
                let q = random_vec(&mut rng, t.dof(), 3.0);
                let qd = random_vec(&mut rng, t.dof(), 2.0);
                let u = random_vec(&mut rng, t.nu(), 10.0);
                let s = solve(&t, &q, &qd, &u, &active);
                let e = constraint_residual(&t, &q, &qd, &s.qdd, &active);
                if s.rank == 2 * active.len() {
                    worst[0] = worst[0].max(max_abs(&e));
                } else {
                    deficient += 1;
                    // The normal equations Jᵀ e = 0 of least squares, relative
                    // to the size of J (J q̈ − J q̈_free) + J q̈_free + γ's terms.
                    let mut free = vec![0.0; t.dof()];
                    forward_dynamics::<f64, MAX_DOF>(&t, &q, &qd, &u, &mut free);
                    let dq: Vec<f64> = (0..t.dof()).map(|i| s.qdd[i] - free[i]).collect();
                    let jmax = (0..active.len()).fold(0.0f64, |a, c| {
                        let mut cols = [[0.0; 2]; MAX_DOF];
                        contact_jacobian(&t, &q, c, &mut cols);
                        cols.iter()
                            .fold(a, |a, v| a.max(v[0].abs()).max(v[1].abs()))
                    });
                    let scale = jmax * (jmax * max_abs(&dq) + max_abs(&e));
                    worst[1] = worst[1].max(max_abs(&jt(&t, &q, &active, &e)) / scale);
                }
                worst[2] = worst[2].max(dynamics_residual(&t, &q, &qd, &u, &active, &s));
            }
        }
        println!(
            "random trees: |J q̈ + J̇ q̇| ≤ {:.1e} (full rank), |Jᵀ e| relative ≤ {:.1e} ({deficient} of 60 deficient), equations {:.1e}",
            worst[0], worst[1], worst[2]
        );
        // Both kinds occur: three points on bodies whose paths share few
        // joints can ask more than the joints can give.
        assert!(
            deficient > 5 && deficient < 50,
            "{deficient} rank-deficient cases"
        );
        assert!(worst[0] < 1e-9, "{worst:?}");
        assert!(worst[1] < 1e-12, "{worst:?}");
        assert!(worst[2] < 1e-11, "{worst:?}");
    }

    /// The residual check rejects a wrong answer: q̈ from the same Schur
    /// solve with the drift J̇ q̇ left out, or with its sign flipped, misses
    /// the constraint by the drift's size, while the right one meets it.
    #[test]
    fn the_constraint_check_rejects_a_wrong_drift() {
        let b = biped();
        let q = biped_pose();
        let qd = [0.5, -0.3, 1.0, 2.0, -3.0, 1.5, 2.5];
        let u = [5.0, -3.0, 2.0, 1.0];
        let active = [0, 1];
        let nq = b.dof();
        let mut free = [0.0; MAX_DOF];
        forward_dynamics::<f64, MAX_DOF>(&b, &q, &qd, &u, &mut free[..nq]);
        let mut m = [[0.0; MAX_DOF]; MAX_DOF];
        mass_matrix(&b, &q, &mut m);
        ldl_factor(nq, &mut m);
        let f = Frames::<f64, MAX_DOF>::new(&b, &q);
        let mut j = [[0.0; MAX_DOF]; MAX_ROWS];
        jacobian_rows(&b, &f, &active, &mut j);
        let drift: Vec<f64> = active
            .iter()
            .flat_map(|&c| super::super::kinematics::contact_drift(&b, &q, &qd, c))
            .collect();
        let with = |sign: f64| {
            let r: Vec<f64> = (0..4)
                .map(|a| -((0..nq).map(|i| j[a][i] * free[i]).sum::<f64>() + sign * drift[a]))
                .collect();
            let (mut lambda, mut dq) = ([0.0; 4], [0.0; MAX_DOF]);
            schur::solve(nq, 4, &m, &j, &r, &mut lambda, &mut dq);
            let qdd: Vec<f64> = (0..nq).map(|i| free[i] + dq[i]).collect();
            max_abs(&constraint_residual(&b, &q, &qd, &qdd, &active))
        };
        let (right, none, flipped) = (with(1.0), with(0.0), with(-1.0));
        println!("residual: right drift {right:.1e}, none {none:.2}, flipped {flipped:.2} m/s²; drift {:.2}", max_abs(&drift));
        assert!(right < 1e-10, "{right:e}");
        assert!(
            (none - max_abs(&drift)).abs() < 1e-9 && none > 1.0,
            "{none}"
        );
        assert!((flipped - 2.0 * max_abs(&drift)).abs() < 1e-9, "{flipped}");
        let s = solve(&b, &q, &qd, &u, &active);
        assert!(max_abs(&constraint_residual(&b, &q, &qd, &s.qdd, &active)) < 1e-10);
    }

    /// d(q̈, λ)/d(q, q̇, u) by duals matches central differences, with
    /// independent rows (the biped's feet) and redundant ones (heel and
    /// toe, where q̇ perturbs the rows out of consistency).
    #[test]
    fn contact_dynamics_derivatives_match_finite_differences() {
        fn check<const K: usize>(
            tree: &Tree,
            active: &[usize],
            q: &[f64],
            qd: &[f64],
            u: &[f64],
        ) -> f64 {
            let nq = tree.dof();
            let k = 2 * active.len();
            let eval = |z: &[f64]| {
                let mut out = vec![0.0; nq + k];
                let (a, f) = out.split_at_mut(nq);
                contact_dynamics::<f64, MAX_DOF, MAX_ROWS>(
                    tree,
                    &z[..nq],
                    &z[nq..2 * nq],
                    &z[2 * nq..],
                    active,
                    a,
                    f,
                );
                out
            };
            let z: Vec<f64> = [q, qd, u].concat();
            assert_eq!(z.len(), K);
            let zd: Vec<Dual<f64, K>> = z
                .iter()
                .enumerate()
                .map(|(i, &v)| Dual::var(v, i))
                .collect();
            let mut a = [Dual::<f64, K>::constant(0.0); MAX_DOF];
            let mut f = [Dual::<f64, K>::constant(0.0); MAX_ROWS];
            contact_dynamics::<_, MAX_DOF, MAX_ROWS>(
                tree,
                &zd[..nq],
                &zd[nq..2 * nq],
                &zd[2 * nq..],
                active,
                &mut a[..nq],
                &mut f[..k],
            );
            let ad: Vec<Vec<f64>> = a[..nq]
                .iter()
                .chain(&f[..k])
                .map(|d| d.eps.to_vec())
                .collect();
            derivative_error(&eval, &z, &ad)
        }
        let b = biped();
        let e_feet = check::<18>(
            &b,
            &[0, 1],
            &biped_pose(),
            &[0.5, -0.3, 1.0, 2.0, -3.0, 1.5, 2.5],
            &[5.0, -3.0, 2.0, 1.0],
        );
        let e_foot = check::<18>(
            &b,
            &[1],
            &biped_pose(),
            &[0.5, -0.3, 1.0, 2.0, -3.0, 1.5, 2.5],
            &[5.0, -3.0, 2.0, 1.0],
        );
        let l = lamp();
        let e_lamp = check::<12>(
            &l,
            &[0, 1],
            &[0.3, 0.0, 0.2, 1.4, -1.1],
            &[0.4, -0.2, 0.0, 1.5, -2.0],
            &[3.0, -2.0],
        );
        println!("contact dynamics AD vs FD, relative: biped feet {e_feet:.1e}, one foot {e_foot:.1e}, heel+toe {e_lamp:.1e}");
        for e in [e_feet, e_foot, e_lamp] {
            assert!(e < 1e-6, "{e:e}");
        }
    }
}
