//! Body frames, points, their velocities, Jacobians and drift.
//!
//! Every joint axis is ẑ, so the kinematics stay in world coordinates: body
//! i's absolute angle is φ_i = φ_p + q_i, its origin o_i = o_p + a e_p + b n_p
//! (the attachment (a, b) on the parent p). A point p on body i moves with
//!
//! ```text
//!     v_p = v_o,i + ω_i ẑ × (p − o_i),      ω_i = ω_p + q̇_i,
//!     a_p = a_o,i + α_i ẑ × (p − o_i) − ω_i² (p − o_i),
//! ```
//!
//! (ẑ × r = (−r_y, r_x)), so its Jacobian J_p = ∂p/∂q has the column
//! ẑ × (p − o_j) for the angle of every body j on the path from the root to
//! i, (1, 0) and (0, 1) for a floating root's x and y, and zeros elsewhere:
//! turning joint j swings everything beyond it about o_j. The drift
//! J̇_p q̇ is a_p at q̈ = 0, where every α vanishes and only the centripetal
//! terms −ω² r remain, summed along the path; no derivative of J is formed.

use super::{Root, Tree, MAX_BODIES};
use crate::numeric::real::Real;

pub type Vec2<T> = [T; 2];

/// ẑ × r, r turned by +90°.
#[inline]
pub(super) fn perp<T: Real>(r: Vec2<T>) -> Vec2<T> {
    [-r[1], r[0]]
}

/// The planar cross product a × b (its z component).
#[inline]
pub(super) fn cross<T: Real>(a: Vec2<T>, b: Vec2<T>) -> T {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
pub(super) fn sub<T: Real>(a: Vec2<T>, b: Vec2<T>) -> Vec2<T> {
    [a[0] - b[0], a[1] - b[1]]
}

/// The pose of every body: the sines and cosines of the absolute angles,
/// joint positions and centres of mass. `L` ≥ the number of bodies sizes
/// the arrays.
#[derive(Clone, Copy, Debug)]
pub struct Frames<T, const L: usize> {
    pub sin: [T; L],
    pub cos: [T; L],
    /// o_i, the joint at the body's proximal end.
    pub origin: [Vec2<T>; L],
    /// c_i = o_i + l_c,i e_i.
    pub com: [Vec2<T>; L],
}

impl<T: Real, const L: usize> Frames<T, L> {
    /// The frames at configuration q (length [`Tree::dof`]).
    pub fn new(tree: &Tree, q: &[T]) -> Self {
        let n = tree.n();
        assert!(n <= L, "{n} bodies exceed the capacity {L}");
        let base = tree.base();
        let mut f = Frames {
            sin: [T::zero(); L],
            cos: [T::zero(); L],
            origin: [[T::zero(); 2]; L],
            com: [[T::zero(); 2]; L],
        };
        let mut phi = [T::zero(); L];
        for i in 0..n {
            let (o, angle) = match tree.bodies[i].parent {
                None => {
                    let o = match tree.root {
                        Root::Fixed => [T::zero(); 2],
                        Root::Floating => [q[0], q[1]],
                    };
                    (o, q[base])
                }
                Some(p) => {
                    let [a, b] = tree.attachment(i);
                    (f.point(p, a, b), phi[p] + q[base + i])
                }
            };
            phi[i] = angle;
            let (s, c) = angle.sin_cos();
            f.sin[i] = s;
            f.cos[i] = c;
            f.origin[i] = o;
            f.com[i] = f.point(i, tree.bodies[i].com, 0.0);
        }
        f
    }

    /// The point (along, across) of body i: o_i + a e_i + b n_i.
    #[inline]
    pub fn point(&self, body: usize, along: f64, across: f64) -> Vec2<T> {
        let (s, c, o) = (self.sin[body], self.cos[body], self.origin[body]);
        if across == 0.0 {
            [o[0] + c * along, o[1] + s * along]
        } else {
            [o[0] + c * along - s * across, o[1] + s * along + c * across]
        }
    }

    /// ∂p/∂q for a point p fixed on body i: `out[k]` is the column of
    /// coordinate k (`out` holds at least [`Tree::dof`] columns).
    pub fn jacobian(&self, tree: &Tree, body: usize, p: Vec2<T>, out: &mut [Vec2<T>]) {
        for col in out[..tree.dof()].iter_mut() {
            *col = [T::zero(); 2];
        }
        if tree.root == Root::Floating {
            out[0] = [T::one(), T::zero()];
            out[1] = [T::zero(), T::one()];
        }
        let mut j = Some(body);
        while let Some(b) = j {
            out[tree.angle_index(b)] = perp(sub(p, self.origin[b]));
            j = tree.bodies[b].parent;
        }
    }
}

/// The velocities of every body and the accelerations of their joints at
/// q̈ = 0, from the frames and q̇.
#[derive(Clone, Copy, Debug)]
pub struct Rates<T, const L: usize> {
    /// ω_i, the absolute angular velocity.
    pub omega: [T; L],
    /// The velocity of o_i.
    pub velocity: [Vec2<T>; L],
    /// The acceleration of o_i when q̈ = 0: the drift of the joint.
    pub drift: [Vec2<T>; L],
}

impl<T: Real, const L: usize> Rates<T, L> {
    pub fn new(tree: &Tree, frames: &Frames<T, L>, qd: &[T]) -> Self {
        let base = tree.base();
        let mut r = Rates {
            omega: [T::zero(); L],
            velocity: [[T::zero(); 2]; L],
            drift: [[T::zero(); 2]; L],
        };
        for i in 0..tree.n() {
            match tree.bodies[i].parent {
                None => {
                    if tree.root == Root::Floating {
                        r.velocity[i] = [qd[0], qd[1]];
                    }
                    r.omega[i] = qd[base];
                }
                Some(p) => {
                    let d = sub(frames.origin[i], frames.origin[p]);
                    let w = r.omega[p];
                    let t = perp(d);
                    r.velocity[i] = [r.velocity[p][0] + w * t[0], r.velocity[p][1] + w * t[1]];
                    let w2 = w * w;
                    r.drift[i] = [r.drift[p][0] - w2 * d[0], r.drift[p][1] - w2 * d[1]];
                    r.omega[i] = w + qd[base + i];
                }
            }
        }
        r
    }

    /// v_p = v_o + ω ẑ × (p − o) of a point p on body i.
    #[inline]
    pub fn point_velocity(&self, frames: &Frames<T, L>, body: usize, p: Vec2<T>) -> Vec2<T> {
        let t = perp(sub(p, frames.origin[body]));
        let (v, w) = (self.velocity[body], self.omega[body]);
        [v[0] + w * t[0], v[1] + w * t[1]]
    }

    /// J̇_p q̇ = a_o − ω² (p − o) at q̈ = 0, for a point p on body i.
    #[inline]
    pub fn point_drift(&self, frames: &Frames<T, L>, body: usize, p: Vec2<T>) -> Vec2<T> {
        let d = sub(p, frames.origin[body]);
        let w2 = self.omega[body] * self.omega[body];
        let a = self.drift[body];
        [a[0] - w2 * d[0], a[1] - w2 * d[1]]
    }
}

/// The position of contact point `contact` at q.
pub fn contact_position<T: Real>(tree: &Tree, q: &[T], contact: usize) -> Vec2<T> {
    let c = &tree.contacts[contact];
    Frames::<T, MAX_BODIES>::new(tree, q).point(c.body, c.along, c.across)
}

/// Its velocity J_c q̇.
pub fn contact_velocity<T: Real>(tree: &Tree, q: &[T], qd: &[T], contact: usize) -> Vec2<T> {
    let c = &tree.contacts[contact];
    let f = Frames::<T, MAX_BODIES>::new(tree, q);
    let p = f.point(c.body, c.along, c.across);
    Rates::new(tree, &f, qd).point_velocity(&f, c.body, p)
}

/// Its Jacobian J_c = ∂p/∂q, column by column into `out` (≥ dof columns).
pub fn contact_jacobian<T: Real>(tree: &Tree, q: &[T], contact: usize, out: &mut [Vec2<T>]) {
    let c = &tree.contacts[contact];
    let f = Frames::<T, MAX_BODIES>::new(tree, q);
    let p = f.point(c.body, c.along, c.across);
    f.jacobian(tree, c.body, p, out);
}

/// Its drift J̇_c q̇, the acceleration at q̈ = 0.
pub fn contact_drift<T: Real>(tree: &Tree, q: &[T], qd: &[T], contact: usize) -> Vec2<T> {
    let c = &tree.contacts[contact];
    let f = Frames::<T, MAX_BODIES>::new(tree, q);
    let p = f.point(c.body, c.along, c.across);
    Rates::new(tree, &f, qd).point_drift(&f, c.body, p)
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::fixtures::{biped, biped_pose, lamp, random_chain, random_tree, random_vec};
    use super::super::Contact;
    use super::*;
    use crate::model::dynamics::joint_positions;
    use crate::model::MAX_LINKS;
    use crate::numeric::dual::Dual;
    use rand::{rngs::StdRng, SeedableRng};

    type D2 = Dual<Dual<f64, 1>, 1>;

    /// The acceleration of contact point `c` along q(t) = q + t q̇ + ½ t² q̈,
    /// d²p/dt² at t = 0 = J q̈ + J̇ q̇, by nested duals through the point's
    /// position alone: the truth for the drift and for every constraint
    /// residual, independent of [`Rates`] and of the Jacobian.
    pub fn point_acceleration(
        tree: &Tree,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        c: usize,
    ) -> [f64; 2] {
        let x: Vec<D2> = (0..tree.dof())
            .map(|k| Dual {
                re: Dual {
                    re: q[k],
                    eps: [qd[k]],
                },
                eps: [Dual {
                    re: qd[k],
                    eps: [qdd[k]],
                }],
            })
            .collect();
        let p = contact_position(tree, &x, c);
        [p[0].eps[0].eps[0], p[1].eps[0].eps[0]]
    }

    /// The velocity dp/dt along q + t q̇, by a dual number through the
    /// position alone.
    pub fn point_velocity(tree: &Tree, q: &[f64], qd: &[f64], c: usize) -> [f64; 2] {
        let x: Vec<Dual<f64, 1>> = (0..tree.dof())
            .map(|k| Dual {
                re: q[k],
                eps: [qd[k]],
            })
            .collect();
        let p = contact_position(tree, &x, c);
        [p[0].eps[0], p[1].eps[0]]
    }

    fn trees() -> Vec<Tree> {
        let mut rng = StdRng::seed_from_u64(11);
        let mut t = vec![lamp(), biped()];
        for n in [1, 3, 6, 12] {
            t.push(random_tree(&mut rng, n, Root::Fixed));
            t.push(random_tree(&mut rng, n, Root::Floating));
        }
        t
    }

    /// A serial fixed tree puts its joints where the chain does.
    #[test]
    fn serial_tree_joints_are_the_chains() {
        let mut rng = StdRng::seed_from_u64(5);
        for n in 1..=MAX_LINKS {
            let chain = random_chain(&mut rng, n);
            let mut tree = super::super::Tree::from_chain(&chain);
            tree.contacts
                .push(Contact::new("tip", n - 1, chain.links[n - 1].length, 0.0));
            let q = random_vec(&mut rng, n, 3.0);
            let mut pts = [[0.0; 2]; MAX_LINKS + 1];
            joint_positions(&chain, &q, &mut pts);
            let f = Frames::<f64, MAX_BODIES>::new(&tree, &q);
            for i in 0..n {
                assert_eq!(f.origin[i], pts[i], "n = {n}, joint {i}");
            }
            assert_eq!(contact_position(&tree, &q, 0), pts[n]);
        }
    }

    /// The biped's legs hang from the torso's joint end, the hip at (x, y),
    /// and the lamp's leg from the middle of its foot.
    #[test]
    fn attachments_place_the_joints() {
        let b = biped();
        let q = biped_pose();
        let f = Frames::<f64, MAX_BODIES>::new(&b, &q);
        assert_eq!(f.origin[0], [q[0], q[1]]);
        assert_eq!(f.origin[1], f.origin[0]);
        assert_eq!(f.origin[3], f.origin[0]);
        let l = lamp();
        let q = [0.3, 0.1, 0.2, 1.0, -0.5];
        let f = Frames::<f64, MAX_BODIES>::new(&l, &q);
        let mid = [0.3 + 0.2 * 0.2f64.cos(), 0.1 + 0.2 * 0.2f64.sin()];
        assert!((f.origin[1][0] - mid[0]).abs() < 1e-15 && (f.origin[1][1] - mid[1]).abs() < 1e-15);
        // the arm's angle is the sum of foot, leg and arm angles
        assert!((f.sin[2] - (0.2f64 + 1.0 - 0.5).sin()).abs() < 1e-15);
    }

    /// J from the path rule equals ∂p/∂q by duals; J q̇ is the velocity;
    /// the drift equals the nested-dual acceleration at q̈ = 0.
    #[test]
    fn jacobian_velocity_and_drift_match_derivatives_of_the_position() {
        let mut rng = StdRng::seed_from_u64(6);
        let mut worst = [0.0f64; 3];
        for tree in trees() {
            assert_eq!(tree.validate(), Ok(()));
            let nq = tree.dof();
            for _ in 0..5 {
                let q = random_vec(&mut rng, nq, 3.0);
                let qd = random_vec(&mut rng, nq, 4.0);
                for c in 0..tree.contacts.len() {
                    let mut jac = [[0.0; 2]; super::super::MAX_DOF];
                    contact_jacobian(&tree, &q, c, &mut jac);
                    let x: Vec<Dual<f64, { super::super::MAX_DOF }>> =
                        (0..nq).map(|k| Dual::var(q[k], k)).collect();
                    let p = contact_position(&tree, &x, c);
                    let v = contact_velocity(&tree, &q, &qd, c);
                    let mut jqd = [0.0; 2];
                    for k in 0..nq {
                        for r in 0..2 {
                            worst[0] = worst[0].max((jac[k][r] - p[r].eps[k]).abs());
                            jqd[r] += jac[k][r] * qd[k];
                        }
                    }
                    let v_dual = point_velocity(&tree, &q, &qd, c);
                    let a = point_acceleration(&tree, &q, &qd, &vec![0.0; nq], c);
                    let d = contact_drift(&tree, &q, &qd, c);
                    for r in 0..2 {
                        worst[1] =
                            worst[1].max((v[r] - jqd[r]).abs().max((v[r] - v_dual[r]).abs()));
                        worst[2] = worst[2].max((d[r] - a[r]).abs() / (1.0 + a[r].abs()));
                    }
                }
            }
        }
        println!(
            "J vs duals {:.1e}, velocity {:.1e}, drift {:.1e}",
            worst[0], worst[1], worst[2]
        );
        assert!(worst[0] < 1e-13, "Jacobian {:e}", worst[0]);
        assert!(worst[1] < 1e-12, "velocity {:e}", worst[1]);
        assert!(worst[2] < 1e-12, "drift {:e}", worst[2]);
    }
}
