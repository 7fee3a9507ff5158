//! The tree's equations of motion M(q) q̈ + h(q, q̇) = S u.
//!
//! * **M by composite rigid bodies** (Featherstone, *Rigid Body Dynamics
//!   Algorithms*, 2008, §6.2). In the plane a rigid body's spatial inertia
//!   about the world origin, acting on a planar twist (ω, v_O) (v_O the
//!   velocity of the body point at the origin), is
//!
//!   ```text
//!       I_O = [ I + m|c|²   −m c_y   m c_x ]
//!             [ −m c_y        m        0   ]
//!             [  m c_x        0        m   ]
//!   ```
//!
//!   and the inertias of a subtree add (about one point, no transforms).
//!   Joint j's motion subspace is s_j = (1, o_j,y, −o_j,x), a unit rotation
//!   about o_j; a floating root's x and y are (0, 1, 0) and (0, 0, 1). Only
//!   the bodies beyond both joints move under both, so M_jk = s_jᵀ I^c_k s_k
//!   for j on the path from the root to k (I^c_k the composite inertia of
//!   k's subtree) and 0 when neither joint supports the other. That is
//!   M_jk = Σ_{b ∈ subtree(k)} [I_b + m_b (c_b − o_j)·(c_b − o_k)], the
//!   chain's formula with the subtree in place of the links beyond k.
//!   O(n d) for depth d, no square roots.
//! * **h by recursive Newton–Euler** (Featherstone 2008, ch. 5; Luh, Walker
//!   & Paul 1980), in world coordinates as in [`crate::model::dynamics`]:
//!   outward, the joints' accelerations a_o,i = a_o,p + α_p ẑ × d − ω_p² d
//!   (d = o_i − o_p), starting from an upward acceleration g of the base,
//!   which is gravity; inward, each body's force F_i = m_i a_c,i plus its
//!   children's F, and the moment about its joint
//!   τ_i = I_i α_i + (c_i − o_i) × m_i a_c,i + Σ_children [τ_k + (o_k − o_i) × F_k].
//!   τ_i is the generalised force of q_i (a rotation of the subtree about
//!   o_i), and a floating root's x and y take F_0. With q̈ = 0 it gives h.
//! * **Forward dynamics** q̈ = M⁻¹ (S u − h) by the LDLᵀ solve of
//!   [`crate::model::dynamics`] (no square roots, so any [`Real`] works).

use super::kinematics::{cross, perp, sub, Frames, Vec2};
use super::{Root, Tree};
use crate::model::dynamics::{ldl_factor, ldl_substitute};
use crate::numeric::real::Real;

/// M(q) into the leading dof × dof block of `m` (`L` ≥ dof).
pub fn mass_matrix<T: Real, const L: usize>(tree: &Tree, q: &[T], m: &mut [[T; L]; L]) {
    composite_inertia(tree, &Frames::<T, L>::new(tree, q), m);
}

/// [`mass_matrix`] from the frames.
pub(super) fn composite_inertia<T: Real, const L: usize>(
    tree: &Tree,
    f: &Frames<T, L>,
    m: &mut [[T; L]; L],
) {
    let n = tree.n();
    let nq = tree.dof();
    let base = tree.base();
    // Composite inertias about the origin: mass, first moment Σ m c and
    // second moment Σ (I + m |c|²) of each subtree.
    let mut mass = [0.0; L];
    let mut first = [[T::zero(); 2]; L];
    let mut second = [T::zero(); L];
    for i in 0..n {
        let b = &tree.bodies[i];
        let c = f.com[i];
        mass[i] = b.mass;
        first[i] = [c[0] * b.mass, c[1] * b.mass];
        second[i] = (c[0] * c[0] + c[1] * c[1]) * b.mass + b.inertia;
    }
    // Children have larger indices: by the time body i is added to its
    // parent, its own subtree is complete.
    for i in (1..n).rev() {
        let p = tree.bodies[i].parent.expect("only body 0 is the root");
        mass[p] += mass[i];
        first[p] = [first[p][0] + first[i][0], first[p][1] + first[i][1]];
        let s = second[i];
        second[p] += s;
    }
    for row in m.iter_mut().take(nq) {
        for v in row.iter_mut().take(nq) {
            *v = T::zero();
        }
    }
    for k in 0..n {
        let o = f.origin[k];
        let h = first[k];
        // I^c_k s_k: the moment about the origin and the momentum of
        // subtree k turning at unit rate about o_k.
        let fk = [
            second[k] - (h[0] * o[0] + h[1] * o[1]),
            o[1] * mass[k] - h[1],
            h[0] - o[0] * mass[k],
        ];
        let ck = base + k;
        let mut j = Some(k);
        while let Some(b) = j {
            let oj = f.origin[b];
            let v = fk[0] + fk[1] * oj[1] - fk[2] * oj[0];
            m[base + b][ck] = v;
            m[ck][base + b] = v;
            j = tree.bodies[b].parent;
        }
        if tree.root == Root::Floating {
            m[0][ck] = fk[1];
            m[ck][0] = fk[1];
            m[1][ck] = fk[2];
            m[ck][1] = fk[2];
        }
    }
    if tree.root == Root::Floating {
        m[0][0] = T::cst(mass[0]);
        m[1][1] = T::cst(mass[0]);
    }
}

/// Inverse dynamics τ = M(q) q̈ + C(q, q̇) + g·G₁(q), `gravity` scaling the
/// gravity term (pass `tree.gravity`, or 0 to leave it out). τ has dof
/// entries; equal to S u it holds the motion.
pub fn inverse_dynamics<T: Real, const L: usize>(
    tree: &Tree,
    q: &[T],
    qd: &[T],
    qdd: &[T],
    gravity: f64,
    tau: &mut [T],
) {
    let f = Frames::<T, L>::new(tree, q);
    newton_euler(tree, &f, qd, Some(qdd), gravity, tau);
}

/// The bias h(q, q̇) = C(q, q̇) + G(q): Coriolis, centrifugal and gravity
/// forces, the inverse dynamics at q̈ = 0.
pub fn bias<T: Real, const L: usize>(tree: &Tree, q: &[T], qd: &[T], h: &mut [T]) {
    let f = Frames::<T, L>::new(tree, q);
    newton_euler(tree, &f, qd, None, tree.gravity, h);
}

/// Newton–Euler from the frames; `qdd` = None is q̈ = 0, whose terms are
/// skipped rather than multiplied by zero (full products in duals).
pub(super) fn newton_euler<T: Real, const L: usize>(
    tree: &Tree,
    f: &Frames<T, L>,
    qd: &[T],
    qdd: Option<&[T]>,
    gravity: f64,
    tau: &mut [T],
) {
    let n = tree.n();
    let base = tree.base();
    let g = T::cst(gravity);
    let mut omega = [T::zero(); L];
    let mut alpha = [T::zero(); L];
    let mut ao: [Vec2<T>; L] = [[T::zero(); 2]; L];
    for i in 0..n {
        match tree.bodies[i].parent {
            None => {
                ao[i] = match (tree.root, qdd) {
                    (Root::Floating, Some(a)) => [a[0], a[1] + g],
                    _ => [T::zero(), g],
                };
                omega[i] = qd[base];
                if let Some(a) = qdd {
                    alpha[i] = a[base];
                }
            }
            Some(p) => {
                let d = sub(f.origin[i], f.origin[p]);
                let w2 = omega[p] * omega[p];
                let mut a = [ao[p][0] - w2 * d[0], ao[p][1] - w2 * d[1]];
                if let Some(acc) = qdd {
                    let t = perp(d);
                    a = [a[0] + alpha[p] * t[0], a[1] + alpha[p] * t[1]];
                    alpha[i] = alpha[p] + acc[base + i];
                }
                ao[i] = a;
                omega[i] = omega[p] + qd[base + i];
            }
        }
    }
    // Each body's own force and moment about its joint, then the inward sums.
    let mut force: [Vec2<T>; L] = [[T::zero(); 2]; L];
    let mut moment = [T::zero(); L];
    for i in 0..n {
        let b = &tree.bodies[i];
        let r = sub(f.com[i], f.origin[i]);
        let w2 = omega[i] * omega[i];
        let mut ac = [ao[i][0] - w2 * r[0], ao[i][1] - w2 * r[1]];
        if qdd.is_some() {
            let t = perp(r);
            ac = [ac[0] + alpha[i] * t[0], ac[1] + alpha[i] * t[1]];
        }
        force[i] = [ac[0] * b.mass, ac[1] * b.mass];
        moment[i] = cross(r, force[i]);
        if qdd.is_some() {
            moment[i] += alpha[i] * b.inertia;
        }
    }
    for i in (0..n).rev() {
        tau[base + i] = moment[i];
        if let Some(p) = tree.bodies[i].parent {
            let d = sub(f.origin[i], f.origin[p]);
            let fi = force[i];
            let mi = moment[i] + cross(d, fi);
            moment[p] += mi;
            force[p] = [force[p][0] + fi[0], force[p][1] + fi[1]];
        }
    }
    if tree.root == Root::Floating {
        tau[0] = force[0][0];
        tau[1] = force[0][1];
    }
}

/// S u: the controls on the last `nu` coordinates, zeros on a floating
/// root's three.
pub fn actuation<T: Real>(tree: &Tree, u: &[T], tau: &mut [T]) {
    let nq = tree.dof();
    let first = nq - tree.nu();
    for t in tau[..first].iter_mut() {
        *t = T::zero();
    }
    tau[first..nq].copy_from_slice(&u[..tree.nu()]);
}

/// Forward dynamics q̈ = M(q)⁻¹ (S u − h(q, q̇)).
pub fn forward_dynamics<T: Real, const L: usize>(
    tree: &Tree,
    q: &[T],
    qd: &[T],
    u: &[T],
    qdd: &mut [T],
) {
    let f = Frames::<T, L>::new(tree, q);
    let mut m = [[T::zero(); L]; L];
    free_acceleration(tree, &f, qd, u, &mut m, qdd);
}

/// [`forward_dynamics`] from the frames, leaving the LDLᵀ factors of M in
/// `m` for the constraint-space solves.
pub(super) fn free_acceleration<T: Real, const L: usize>(
    tree: &Tree,
    f: &Frames<T, L>,
    qd: &[T],
    u: &[T],
    m: &mut [[T; L]; L],
    qdd: &mut [T],
) {
    let nq = tree.dof();
    let mut h = [T::zero(); L];
    newton_euler(tree, f, qd, None, tree.gravity, &mut h[..nq]);
    actuation(tree, u, qdd);
    for k in 0..nq {
        qdd[k] -= h[k];
    }
    composite_inertia(tree, f, m);
    ldl_factor(nq, m);
    ldl_substitute(nq, m, &mut qdd[..nq]);
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{
        biped, biped_pose, lamp, random_chain, random_tree, random_vec, rel_err,
    };
    use super::super::{Tree, MAX_DOF};
    use super::*;
    use crate::model::dynamics as chain_dynamics;
    use crate::model::MAX_LINKS;
    use crate::numeric::dual::Dual;
    use rand::{rngs::StdRng, SeedableRng};

    fn flat<const L: usize>(m: &[[f64; L]; L], n: usize) -> Vec<f64> {
        (0..n).flat_map(|i| m[i][..n].to_vec()).collect()
    }

    /// The serial fixed tree of a chain has the chain's M, inverse and
    /// forward dynamics (`model::dynamics`, the second formulation) for
    /// n = 1 … 8.
    #[test]
    fn serial_fixed_tree_reproduces_the_chain() {
        let mut rng = StdRng::seed_from_u64(21);
        let mut worst = [0.0f64; 4];
        for n in 1..=MAX_LINKS {
            for _ in 0..40 {
                let chain = random_chain(&mut rng, n);
                let tree = Tree::from_chain(&chain);
                assert_eq!(tree.validate(), Ok(()));
                let q = random_vec(&mut rng, n, 4.0);
                let qd = random_vec(&mut rng, n, 5.0);
                let qdd = random_vec(&mut rng, n, 10.0);
                let u = random_vec(&mut rng, n, 20.0);
                let mut mc = [[0.0; MAX_LINKS]; MAX_LINKS];
                chain_dynamics::mass_matrix(&chain, &q, &mut mc);
                let mut mt = [[0.0; MAX_LINKS]; MAX_LINKS];
                mass_matrix(&tree, &q, &mut mt);
                worst[0] = worst[0].max(rel_err(&flat(&mt, n), &flat(&mc, n)));
                for g in [0.0, chain.gravity] {
                    let mut tc = vec![0.0; n];
                    chain_dynamics::inverse_dynamics::<f64, MAX_LINKS>(
                        &chain, &q, &qd, &qdd, g, &mut tc,
                    );
                    let mut tt = vec![0.0; n];
                    inverse_dynamics::<f64, MAX_LINKS>(&tree, &q, &qd, &qdd, g, &mut tt);
                    worst[1] = worst[1].max(rel_err(&tt, &tc));
                }
                let mut ac = vec![0.0; n];
                chain_dynamics::forward_dynamics::<f64, MAX_LINKS>(&chain, &q, &qd, &u, &mut ac);
                let mut at = vec![0.0; n];
                forward_dynamics::<f64, MAX_LINKS>(&tree, &q, &qd, &u, &mut at);
                worst[2] = worst[2].max(rel_err(&at, &ac));
                let mut h = vec![0.0; n];
                bias::<f64, MAX_LINKS>(&tree, &q, &qd, &mut h);
                let mut hc = vec![0.0; n];
                chain_dynamics::inverse_dynamics::<f64, MAX_LINKS>(
                    &chain,
                    &q,
                    &qd,
                    &vec![0.0; n],
                    chain.gravity,
                    &mut hc,
                );
                worst[3] = worst[3].max(rel_err(&h, &hc));
            }
        }
        println!(
            "tree vs chain, relative: M {:.1e}, inverse {:.1e}, forward {:.1e}, bias {:.1e}",
            worst[0], worst[1], worst[2], worst[3]
        );
        assert!(worst.iter().all(|&e| e < 1e-12), "{worst:?}");
    }

    fn trees() -> Vec<Tree> {
        let mut rng = StdRng::seed_from_u64(22);
        let mut t = vec![lamp(), biped()];
        for n in [1, 2, 4, 7, 12] {
            for _ in 0..4 {
                t.push(random_tree(&mut rng, n, Root::Fixed));
                t.push(random_tree(&mut rng, n, Root::Floating));
            }
        }
        t
    }

    /// M is symmetric positive definite and equals its columns by
    /// Newton–Euler: ID(q, 0, e_j) − ID(q, 0, 0), gravity on.
    #[test]
    fn mass_matrix_is_spd_and_equals_newton_euler_columns() {
        let mut rng = StdRng::seed_from_u64(23);
        let mut worst: f64 = 0.0;
        for tree in trees() {
            assert_eq!(tree.validate(), Ok(()));
            let nq = tree.dof();
            for _ in 0..10 {
                let q = random_vec(&mut rng, nq, 4.0);
                let mut m = [[0.0; MAX_DOF]; MAX_DOF];
                mass_matrix(&tree, &q, &mut m);
                let zero = vec![0.0; nq];
                let mut h = vec![0.0; nq];
                inverse_dynamics::<f64, MAX_DOF>(&tree, &q, &zero, &zero, tree.gravity, &mut h);
                for j in 0..nq {
                    let mut e = zero.clone();
                    e[j] = 1.0;
                    let mut col = vec![0.0; nq];
                    inverse_dynamics::<f64, MAX_DOF>(&tree, &q, &zero, &e, tree.gravity, &mut col);
                    let col: Vec<f64> = (0..nq).map(|i| col[i] - h[i]).collect();
                    let mj: Vec<f64> = (0..nq).map(|i| m[i][j]).collect();
                    // relative to the column's diagonal-dominated scale
                    let scale = mj
                        .iter()
                        .fold(0.0f64, |a, v| a.max(v.abs()))
                        .max(h.iter().fold(0.0f64, |a, v| a.max(v.abs())));
                    let e = col
                        .iter()
                        .zip(&mj)
                        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()))
                        / scale;
                    worst = worst.max(e);
                    for i in 0..nq {
                        assert_eq!(m[i][j], m[j][i]);
                    }
                }
                let mut f = m;
                ldl_factor(nq, &mut f);
                for i in 0..nq {
                    assert!(
                        f[i][i] > 0.0,
                        "{} bodies: pivot {i} = {:e}",
                        tree.n(),
                        f[i][i]
                    );
                }
            }
        }
        println!("M vs Newton–Euler columns, relative: {worst:.1e}");
        assert!(worst < 1e-12, "{worst:e}");
    }

    /// Inverse of forward dynamics gives S u back: the actuated entries
    /// are u and a floating root's three are zero.
    #[test]
    fn inverse_of_forward_dynamics_is_the_actuation() {
        let mut rng = StdRng::seed_from_u64(24);
        let mut worst: f64 = 0.0;
        for tree in trees() {
            let nq = tree.dof();
            let q = random_vec(&mut rng, nq, 4.0);
            let qd = random_vec(&mut rng, nq, 3.0);
            let u = random_vec(&mut rng, tree.nu(), 10.0);
            let mut qdd = vec![0.0; nq];
            forward_dynamics::<f64, MAX_DOF>(&tree, &q, &qd, &u, &mut qdd);
            let mut tau = vec![0.0; nq];
            inverse_dynamics::<f64, MAX_DOF>(&tree, &q, &qd, &qdd, tree.gravity, &mut tau);
            let mut su = vec![0.0; nq];
            actuation(&tree, &u, &mut su);
            let scale = tau.iter().fold(10.0f64, |a, v| a.max(v.abs()));
            for k in 0..nq {
                worst = worst.max((tau[k] - su[k]).abs() / scale);
            }
        }
        println!("ID(FD(u)) − S u, relative: {worst:.1e}");
        assert!(worst < 1e-10, "{worst:e}");
    }

    /// d q̈ / d(q, q̇, u) by duals matches central differences of the f64
    /// forward dynamics.
    #[test]
    fn forward_dynamics_derivatives_match_finite_differences() {
        fn check<const K: usize>(tree: &Tree, q: &[f64], qd: &[f64], u: &[f64]) -> f64 {
            let nq = tree.dof();
            let eval = |z: &[f64]| {
                let mut a = vec![0.0; nq];
                forward_dynamics::<f64, MAX_DOF>(
                    tree,
                    &z[..nq],
                    &z[nq..2 * nq],
                    &z[2 * nq..],
                    &mut a,
                );
                a
            };
            let z: Vec<f64> = [q, qd, u].concat();
            assert_eq!(z.len(), K);
            let zd: Vec<Dual<f64, K>> = z
                .iter()
                .enumerate()
                .map(|(k, &v)| Dual::var(v, k))
                .collect();
            let mut a = [Dual::<f64, K>::constant(0.0); MAX_DOF];
            forward_dynamics::<_, MAX_DOF>(
                tree,
                &zd[..nq],
                &zd[nq..2 * nq],
                &zd[2 * nq..],
                &mut a[..nq],
            );
            let ad: Vec<Vec<f64>> = (0..nq).map(|i| a[i].eps.to_vec()).collect();
            super::super::fixtures::derivative_error(&eval, &z, &ad)
        }
        let mut rng = StdRng::seed_from_u64(25);
        let b = biped();
        let q = biped_pose();
        let qd = random_vec(&mut rng, 7, 2.0);
        let u = random_vec(&mut rng, 4, 10.0);
        let e_biped = check::<18>(&b, &q, &qd, &u);
        let l = lamp();
        let e_lamp = check::<12>(
            &l,
            &[0.1, 0.2, 0.3, 1.2, -0.8],
            &[0.5, -1.0, 2.0, 1.0, -3.0],
            &[3.0, -2.0],
        );
        let chain = random_chain(&mut rng, 3);
        let e_fixed = check::<9>(
            &Tree::from_chain(&chain),
            &[0.3, -0.4, 1.1],
            &[1.0, 2.0, -1.0],
            &[1.0, 0.0, -2.0],
        );
        println!("forward dynamics AD vs FD, relative: biped {e_biped:.1e}, lamp {e_lamp:.1e}, fixed chain {e_fixed:.1e}");
        for e in [e_biped, e_lamp, e_fixed] {
            assert!(e < 1e-6, "{e:e}");
        }
    }
}
