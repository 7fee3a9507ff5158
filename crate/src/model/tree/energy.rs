//! Energy and momentum of the tree, from the body velocities rather than
//! from M, so that they check the composite-rigid-body M
//! (T = ½ q̇ᵀ M q̇) and the Newton–Euler bias (conservation under the
//! equations of motion) instead of restating them:
//!
//! ```text
//!     T = Σ_i ½ m_i |v_c,i|² + ½ I_i ω_i²,      V = Σ_i m_i g c_i,y,
//!     p = Σ_i m_i v_c,i,      L_O = Σ_i I_i ω_i + m_i c_i × v_c,i,
//! ```
//!
//! L_O the angular momentum about the world origin. Without actuation or
//! contact T + V is conserved; on a floating root without gravity p and
//! L_O are too.

use super::kinematics::{cross, Frames, Rates};
use super::{Tree, MAX_BODIES};
use crate::numeric::real::Real;

/// The velocity of every body's centre of mass, and the frames.
fn com_velocities<T: Real>(
    tree: &Tree,
    q: &[T],
    qd: &[T],
) -> (
    Frames<T, MAX_BODIES>,
    Rates<T, MAX_BODIES>,
    [[T; 2]; MAX_BODIES],
) {
    let f = Frames::<T, MAX_BODIES>::new(tree, q);
    let r = Rates::new(tree, &f, qd);
    let mut v = [[T::zero(); 2]; MAX_BODIES];
    for i in 0..tree.n() {
        v[i] = r.point_velocity(&f, i, f.com[i]);
    }
    (f, r, v)
}

/// Kinetic energy T(q, q̇).
pub fn kinetic_energy<T: Real>(tree: &Tree, q: &[T], qd: &[T]) -> T {
    let (_, r, v) = com_velocities(tree, q, qd);
    let mut t = T::zero();
    for (i, b) in tree.bodies.iter().enumerate() {
        let w = r.omega[i];
        t += (v[i][0] * v[i][0] + v[i][1] * v[i][1]) * (0.5 * b.mass) + w * w * (0.5 * b.inertia);
    }
    t
}

/// Potential energy V(q) of gravity, zero at y = 0.
pub fn potential_energy<T: Real>(tree: &Tree, q: &[T]) -> T {
    let f = Frames::<T, MAX_BODIES>::new(tree, q);
    let mut v = T::zero();
    for (i, b) in tree.bodies.iter().enumerate() {
        v += f.com[i][1] * (b.mass * tree.gravity);
    }
    v
}

/// Total energy T + V.
pub fn energy<T: Real>(tree: &Tree, q: &[T], qd: &[T]) -> T {
    kinetic_energy(tree, q, qd) + potential_energy(tree, q)
}

/// The centre of mass of the whole tree.
pub fn centre_of_mass<T: Real>(tree: &Tree, q: &[T]) -> [T; 2] {
    let f = Frames::<T, MAX_BODIES>::new(tree, q);
    let total: f64 = tree.bodies.iter().map(|b| b.mass).sum();
    let mut c = [T::zero(); 2];
    for (i, b) in tree.bodies.iter().enumerate() {
        let w = b.mass / total;
        c = [c[0] + f.com[i][0] * w, c[1] + f.com[i][1] * w];
    }
    c
}

/// Linear momentum p and angular momentum L_O about the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Momentum<T> {
    pub linear: [T; 2],
    pub angular: T,
}

pub fn momentum<T: Real>(tree: &Tree, q: &[T], qd: &[T]) -> Momentum<T> {
    let (f, r, v) = com_velocities(tree, q, qd);
    let mut p = [T::zero(); 2];
    let mut l = T::zero();
    for (i, b) in tree.bodies.iter().enumerate() {
        let pi = [v[i][0] * b.mass, v[i][1] * b.mass];
        p = [p[0] + pi[0], p[1] + pi[1]];
        l += r.omega[i] * b.inertia + cross(f.com[i], pi);
    }
    Momentum {
        linear: p,
        angular: l,
    }
}

#[cfg(test)]
mod tests {
    use super::super::dynamics::{forward_dynamics, mass_matrix};
    use super::super::fixtures::{biped, biped_pose, lamp, random_chain, random_tree, random_vec};
    use super::super::{Root, MAX_DOF};
    use super::*;
    use crate::model::dynamics as chain_dynamics;
    use rand::{rngs::StdRng, SeedableRng};

    /// T from the body velocities is ½ q̇ᵀ M q̇ with the composite-body M,
    /// and on a floating root M's first rows are the momentum: (M q̇)_x,y
    /// = p and (M q̇)_φ0 = L about the root's joint, L_O − o_0 × p.
    #[test]
    fn kinetic_energy_and_momentum_are_the_mass_matrix_forms() {
        let mut rng = StdRng::seed_from_u64(51);
        let mut worst = [0.0f64; 2];
        for n in [1, 2, 5, 9, 12] {
            for root in [Root::Fixed, Root::Floating] {
                let t = random_tree(&mut rng, n, root);
                let nq = t.dof();
                let q = random_vec(&mut rng, nq, 3.0);
                let qd = random_vec(&mut rng, nq, 3.0);
                let mut m = [[0.0; MAX_DOF]; MAX_DOF];
                mass_matrix(&t, &q, &mut m);
                let mqd: Vec<f64> = (0..nq)
                    .map(|i| (0..nq).map(|j| m[i][j] * qd[j]).sum())
                    .collect();
                let quad = 0.5 * (0..nq).map(|i| qd[i] * mqd[i]).sum::<f64>();
                let ke = kinetic_energy(&t, &q, &qd);
                worst[0] = worst[0].max((quad - ke).abs() / ke);
                if root == Root::Floating {
                    let mo = momentum(&t, &q, &qd);
                    let about_root = mo.angular - (q[0] * mo.linear[1] - q[1] * mo.linear[0]);
                    let scale = mo.linear[0]
                        .abs()
                        .max(mo.linear[1].abs())
                        .max(about_root.abs());
                    let e = (mqd[0] - mo.linear[0])
                        .abs()
                        .max((mqd[1] - mo.linear[1]).abs())
                        .max((mqd[2] - about_root).abs());
                    worst[1] = worst[1].max(e / scale);
                }
            }
        }
        println!(
            "½ q̇ᵀ M q̇ vs T {:.1e}, M q̇ vs momentum {:.1e}",
            worst[0], worst[1]
        );
        assert!(worst[0] < 1e-13 && worst[1] < 1e-13, "{worst:?}");
        // A serial fixed tree's energy is the chain's.
        let chain = random_chain(&mut rng, 4);
        let t = super::super::Tree::from_chain(&chain);
        let (q, qd) = ([0.3, -0.2, 1.0, 0.5], [1.0, -2.0, 0.5, 0.3]);
        let (a, b) = (energy(&t, &q, &qd), chain_dynamics::energy(&chain, &q, &qd));
        assert!((a - b).abs() < 1e-12 * b.abs(), "{a} {b}");
    }

    /// One classical RK4 step of ẋ = [q̇; q̈(q, q̇, 0)].
    fn rk4(tree: &Tree, x: &[f64], dt: f64) -> Vec<f64> {
        let nq = tree.dof();
        let u = vec![0.0; tree.nu()];
        let f = |x: &[f64]| {
            let mut d = x[nq..].to_vec();
            let mut a = vec![0.0; nq];
            forward_dynamics::<f64, MAX_DOF>(tree, &x[..nq], &x[nq..], &u, &mut a);
            d.extend(a);
            d
        };
        let add = |x: &[f64], k: &[f64], h: f64| -> Vec<f64> {
            x.iter().zip(k).map(|(a, b)| a + h * b).collect()
        };
        let k1 = f(x);
        let k2 = f(&add(x, &k1, 0.5 * dt));
        let k3 = f(&add(x, &k2, 0.5 * dt));
        let k4 = f(&add(x, &k3, dt));
        (0..2 * nq)
            .map(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]))
            .collect()
    }

    /// Largest deviation over [0, t] of T + V, p and L_O from their initial
    /// values: the energy relative to the initial kinetic energy, the
    /// momenta to the sums of the bodies' magnitudes.
    fn drift(tree: &Tree, x0: &[f64], dt: f64, t: f64) -> [f64; 3] {
        let nq = tree.dof();
        let e0 = energy(tree, &x0[..nq], &x0[nq..]);
        let t0 = kinetic_energy(tree, &x0[..nq], &x0[nq..]);
        let m0 = momentum(tree, &x0[..nq], &x0[nq..]);
        // Scales that no cancellation between bodies can shrink: Σ m_i |v_c,i|
        // and Σ |I_i ω_i| + m_i |c_i × v_c,i|.
        let (f, r, v) = com_velocities(tree, &x0[..nq], &x0[nq..]);
        let (mut p_scale, mut l_scale) = (0.0, 0.0);
        for (i, b) in tree.bodies.iter().enumerate() {
            p_scale += b.mass * v[i][0].hypot(v[i][1]);
            l_scale += (b.inertia * r.omega[i]).abs() + b.mass * cross(f.com[i], v[i]).abs();
        }
        let mut x = x0.to_vec();
        let mut worst = [0.0f64; 3];
        for _ in 0..(t / dt).round() as usize {
            x = rk4(tree, &x, dt);
            let m = momentum(tree, &x[..nq], &x[nq..]);
            worst[0] = worst[0].max((energy(tree, &x[..nq], &x[nq..]) - e0).abs() / t0);
            worst[1] = worst[1]
                .max((m.linear[0] - m0.linear[0]).hypot(m.linear[1] - m0.linear[1]) / p_scale);
            worst[2] = worst[2].max((m.angular - m0.angular).abs() / l_scale);
        }
        worst
    }

    /// Unactuated floating trees, the lamp and the branching biped, thrown
    /// tumbling for 1 s: RK4 keeps T + V to its own truncation error. That
    /// error is O(dt⁴), so the drift must fall 16-fold when dt halves
    /// (checked within 12–20), which a wrong term of M or h would not do:
    /// it would leave an O(1) drift of its own. At dt = 1e-3 s the drift is
    /// about 1e-10 of the kinetic energy; the bounds, 1e-9 for the energy
    /// and 5e-9 for the momenta without gravity, sit ten times above it.
    #[test]
    fn free_flight_conserves_energy_and_momentum() {
        let cases = [
            (
                lamp(),
                vec![0.3, 1.0, 0.2, 1.2, -0.7, 1.0, 3.0, 4.0, -5.0, 6.0],
            ),
            (
                biped(),
                [biped_pose(), vec![1.0, 3.0, 3.0, -4.0, 6.0, 5.0, -7.0]].concat(),
            ),
        ];
        for (tree, x0) in cases {
            let coarse = drift(&tree, &x0, 2e-3, 1.0);
            let fine = drift(&tree, &x0, 1e-3, 1.0);
            let mut weightless = tree.clone();
            weightless.gravity = 0.0;
            let free = drift(&weightless, &x0, 1e-3, 1.0);
            println!(
                "{} bodies, 1 s: energy drift {:.1e} (dt = 2e-3), {:.1e} (dt = 1e-3, ratio {:.1}); without gravity energy {:.1e}, |p| {:.1e}, L_O {:.1e}",
                tree.n(),
                coarse[0],
                fine[0],
                coarse[0] / fine[0],
                free[0],
                free[1],
                free[2]
            );
            assert!(fine[0] < 1e-9, "{fine:?}");
            assert!(
                (12.0..20.0).contains(&(coarse[0] / fine[0])),
                "{coarse:?} {fine:?}"
            );
            assert!(free.iter().all(|&e| e < 5e-9), "{free:?}");
        }
    }
}
