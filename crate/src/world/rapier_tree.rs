//! A character (a planar tree on a floating or fixed root) as Rapier rigid
//! bodies, standing on a ground with friction.
//!
//! Construction, in the notation of [`crate::model::tree`]:
//!
//! * body i is a dynamic rigid body whose frame sits at its centre of mass
//!   c_i = o_i + l_c,i e_i, rotated by φ_i, with mass m_i and inertia I_i
//!   set explicitly, as an arm's link ([`super::RapierChain`]);
//! * a revolute impulse joint joins body i to its parent p at the parent's
//!   attachment point (a, b), anchored at (a − l_c,p, b) in p and at
//!   (−l_c,i, 0) in i; a fixed root hangs from a fixed body at the origin, a
//!   floating one is free;
//! * each contact point carries a ball collider of radius [`CONTACT_RADIUS`]
//!   and density 0 (no mass), which collides with the ground alone: the
//!   ground y = 0 and its blocks as fixed boxes lowered by that radius, so
//!   that a resting point sits at the model's contact height. Friction is
//!   the problem's μ on both sides (their average, μ), restitution 0: a
//!   touchdown is as plastic as the engine's contact solver makes it;
//! * the joint torque u_j of body i acts as +u_j on i and −u_j on p.
//!
//! No other part of a body collides: the plan keeps bodies off obstacles
//! and the ground by its own constraints, and the engine's motion is
//! measured against them ([`super::playback`]), not bounced off them.
//!
//! Rapier's contacts are not the model's: the model holds a stance point
//! fixed exactly and stops it by an impulse at touchdown; Rapier holds it
//! by soft, iteratively solved contact constraints with Coulomb friction,
//! which let it sink by up to its allowed linear error and slide where the
//! force nears the cone's edge.

use super::rapier_chain::{insert_link_body, new_world, unwrap_onto, WorldSettings};
use crate::model::ground::Block;
use crate::model::tree::kinematics::Frames;
use crate::model::tree::{Root, Tree, MAX_DOF};
use rapier2d_f64::prelude::*;

/// Radius of the ball at a contact point, m.
pub const CONTACT_RADIUS: f64 = 0.005;

/// Half-width of the ground's box, m: wider than any motion the page shows.
const GROUND_HALF_WIDTH: f64 = 1.0e3;

/// A character simulated by Rapier.
pub struct RapierTree {
    world: PhysicsWorld,
    bodies: Vec<RigidBodyHandle>,
    tree: Tree,
    /// Unwrapped absolute body angles φ_i.
    phi: Vec<f64>,
    torque: Vec<f64>,
}

impl RapierTree {
    /// The tree in the engine at state `x0` = [q; q̇], on the ground's
    /// `blocks` with friction coefficient `friction`.
    pub fn new(
        tree: &Tree,
        blocks: &[Block],
        friction: f64,
        x0: &[f64],
        settings: WorldSettings,
    ) -> Self {
        let n = tree.n();
        assert_eq!(x0.len(), 2 * tree.dof(), "x0 has length {}", x0.len());
        let mut world = new_world(tree.gravity, settings);
        let (points, ground) = (Group::GROUP_1, Group::GROUP_2);
        let ground_groups = InteractionGroups::new(ground, points, InteractionTestMode::And);
        let point_groups = InteractionGroups::new(points, ground, InteractionTestMode::And);
        let r = CONTACT_RADIUS;
        let floor = ColliderBuilder::cuboid(GROUND_HALF_WIDTH, 1.0)
            .translation(Vector::new(0.0, -1.0 - r))
            .friction(friction)
            .collision_groups(ground_groups);
        world.insert_collider(floor, None);
        for b in blocks {
            let ([left, right], h) = (b.x, b.height);
            let block = ColliderBuilder::cuboid(0.5 * (right - left), 0.5 * h)
                .translation(Vector::new(0.5 * (left + right), 0.5 * h - r))
                .friction(friction)
                .collision_groups(ground_groups);
            world.insert_collider(block, None);
        }
        let base = world.insert_body(RigidBodyBuilder::fixed());
        let mut bodies: Vec<RigidBodyHandle> = Vec::with_capacity(n);
        for (i, b) in tree.bodies.iter().enumerate() {
            let body = insert_link_body(&mut world, b.mass, b.length, b.inertia);
            let joint = |anchor: Vector| {
                RevoluteJointBuilder::new()
                    .local_anchor1(anchor)
                    .local_anchor2(Vector::new(-b.com, 0.0))
                    .contacts_enabled(false)
            };
            match (b.parent, tree.root) {
                (Some(p), _) => {
                    let [a, across] = tree.attachment(i);
                    let anchor = Vector::new(a - tree.bodies[p].com, across);
                    world.insert_impulse_joint(bodies[p], body, joint(anchor));
                }
                (None, Root::Fixed) => {
                    world.insert_impulse_joint(base, body, joint(Vector::ZERO));
                }
                (None, Root::Floating) => {}
            }
            bodies.push(body);
        }
        for c in &tree.contacts {
            let com = tree.bodies[c.body].com;
            let ball = ColliderBuilder::ball(r)
                .translation(Vector::new(c.along - com, c.across))
                .density(0.0)
                .friction(friction)
                .collision_groups(point_groups);
            world.insert_collider(ball, Some(bodies[c.body]));
        }
        let mut w = RapierTree {
            world,
            bodies,
            tree: tree.clone(),
            phi: vec![0.0; n],
            torque: vec![0.0; tree.nu()],
        };
        w.set_state(x0);
        w
    }

    /// Engine time step, s.
    pub fn dt(&self) -> f64 {
        self.world.integration_parameters.dt
    }

    /// Places every body consistently with x = [q; q̇]: c_i and φ_i from the
    /// tree's kinematics, v_c,i = J_c,i q̇ and ω_i the sum of the rates from
    /// the root to body i.
    pub fn set_state(&mut self, x: &[f64]) {
        let (tree, nq) = (&self.tree, self.tree.dof());
        let (q, qd) = (&x[..nq], &x[nq..2 * nq]);
        let frames = Frames::<f64, MAX_DOF>::new(tree, q);
        let mut cols = [[0.0; 2]; MAX_DOF];
        let mut omega = vec![0.0; tree.n()];
        for i in 0..tree.n() {
            let (b, k) = (&tree.bodies[i], tree.angle_index(i));
            // the model's angles, unwrapped, as the engine's are kept
            let phi = q[k] + b.parent.map_or(0.0, |p| self.phi[p]);
            let w = qd[k] + b.parent.map_or(0.0, |p| omega[p]);
            self.phi[i] = phi;
            omega[i] = w;
            let c = frames.com[i];
            frames.jacobian(tree, i, c, &mut cols);
            let mut v = [0.0; 2];
            for (col, rate) in cols[..nq].iter().zip(qd) {
                v[0] += col[0] * rate;
                v[1] += col[1] * rate;
            }
            let rb = &mut self.world.bodies[self.bodies[i]];
            rb.set_position(Pose::new(Vector::new(c[0], c[1]), phi), true);
            rb.set_linvel(Vector::new(v[0], v[1]), true);
            rb.set_angvel(w, true);
        }
    }

    /// x = [q; q̇] read back: a floating root's (x, y) is its joint end
    /// o_0 = c_0 − l_c,0 e_0 with velocity v_c,0 − ω_0 l_c,0 e⊥_0, and each
    /// angle and rate is the body's less its parent's.
    pub fn state(&self) -> Vec<f64> {
        let (tree, nq) = (&self.tree, self.tree.dof());
        let mut x = vec![0.0; 2 * nq];
        let omega: Vec<f64> = self
            .bodies
            .iter()
            .map(|&h| self.world.bodies[h].angvel())
            .collect();
        for (i, b) in tree.bodies.iter().enumerate() {
            let k = tree.angle_index(i);
            let (phi_p, w_p) = b.parent.map_or((0.0, 0.0), |p| (self.phi[p], omega[p]));
            x[k] = self.phi[i] - phi_p;
            x[nq + k] = omega[i] - w_p;
        }
        if tree.root == Root::Floating {
            let (rb, l) = (&self.world.bodies[self.bodies[0]], tree.bodies[0].com);
            let (c, v) = (rb.translation(), rb.linvel());
            let (s, co) = self.phi[0].sin_cos();
            x[0] = c.x - l * co;
            x[1] = c.y - l * s;
            x[nq] = v.x + omega[0] * l * s;
            x[nq + 1] = v.y - omega[0] * l * co;
        }
        x
    }

    /// One engine step under the held torques.
    pub fn step(&mut self) {
        let tree = &self.tree;
        let mut tau = vec![0.0; tree.n()];
        let first = tree.n() - tree.nu();
        for (j, &u) in self.torque.iter().enumerate() {
            let i = first + j;
            tau[i] += u;
            if let Some(p) = tree.bodies[i].parent {
                tau[p] -= u;
            }
        }
        for (i, &h) in self.bodies.iter().enumerate() {
            let rb = &mut self.world.bodies[h];
            rb.reset_torques(false);
            rb.add_torque(tau[i], true);
        }
        self.world.step();
        for (i, &h) in self.bodies.iter().enumerate() {
            let a = self.world.bodies[h].rotation().angle();
            self.phi[i] = unwrap_onto(self.phi[i], a);
        }
    }
}

impl super::Engine for RapierTree {
    fn dt(&self) -> f64 {
        RapierTree::dt(self)
    }
    fn state(&self) -> Vec<f64> {
        RapierTree::state(self)
    }
    fn advance(&mut self, u: &[f64], seconds: f64) {
        self.torque.clear();
        self.torque.extend_from_slice(u);
        let k = (seconds / self.dt()).round().max(0.0) as usize;
        for _ in 0..k {
            self.step();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tree::character::Character;
    use crate::model::tree::kinematics::contact_position;
    use crate::model::tree::phases::{Phase, Schedule};
    use crate::model::Integrator;
    use crate::presets::lamp;
    use crate::world::Engine;

    const CROUCH: [f64; 6] = [0.1, 0.0, 0.0, 1.9, -2.0, 1.2];

    #[test]
    fn state_round_trips_through_the_engine() {
        let tree = lamp();
        let x: Vec<f64> = CROUCH
            .iter()
            .copied()
            .chain([0.3, -0.2, 0.7, -1.1, 0.4, 2.0])
            .collect();
        let w = RapierTree::new(&tree, &[], 0.8, &x, WorldSettings::default());
        let back = w.state();
        for i in 0..x.len() {
            assert!((back[i] - x[i]).abs() < 1e-12, "{i}: {back:?}");
        }
    }

    /// Standing on heel and toe under torques off the holding ones, the
    /// engine's lamp moves as the model's rigid-contact dynamics say: its
    /// feet stay put, and its joints follow the model stepped at the
    /// engine's 1 ms, within a tenth of how far they move.
    #[test]
    fn a_standing_lamp_moves_as_the_models_stance() {
        let tree = lamp();
        let mut u = [0.0; 3];
        crate::solver::keyframe::holding_torques(&tree, &CROUCH, &[0, 1], &mut u);
        for (v, push) in u.iter_mut().zip([0.2, -0.1, 0.05]) {
            *v += push;
        }
        let x0: Vec<f64> = CROUCH.iter().copied().chain([0.0; 6]).collect();
        let steps = 250;
        let stance = Phase {
            name: "stance".into(),
            steps,
            contacts: vec!["heel".into(), "toe".into()],
        };
        let model = Character {
            schedule: Schedule::new(&tree, &[stance], steps).unwrap(),
            tree: tree.clone(),
            ground: vec![],
            integrator: Integrator::SemiImplicit,
            dt: 1e-3,
        };
        let (mut x, mut next) = (x0.clone(), x0.clone());
        for t in 0..steps {
            model.step(t, &x, &u, &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        let mut w = RapierTree::new(&tree, &[], 0.8, &x0, WorldSettings::default());
        w.advance(&u, 0.25);
        let y = w.state();
        for c in 0..2 {
            let (p0, p1) = (
                contact_position(&tree, &x0[..6], c),
                contact_position(&tree, &y[..6], c),
            );
            let moved = (p1[0] - p0[0]).hypot(p1[1] - p0[1]);
            assert!(moved < 2e-3, "contact {c} moved {moved} m");
        }
        let drift = (3..6).map(|k| (x[k] - x0[k]).abs()).fold(0.0, f64::max);
        let apart = (3..6).map(|k| (y[k] - x[k]).abs()).fold(0.0, f64::max);
        println!("after 0.25 s: the model's joints move {drift:.3e} rad, the engine's are {apart:.3e} rad from them");
        assert!(drift > 0.1 && apart < 0.1 * drift, "{apart} vs {drift}");
    }

    /// With no torque and nothing below it, the root's joint falls freely
    /// with the whole body's centre of mass: after 0.3 s it has dropped
    /// g t²/2 (the engine's symplectic Euler at 1 ms errs by g t dt / 2).
    #[test]
    fn a_free_lamp_falls_with_gravity() {
        let tree = lamp();
        let mut x: Vec<f64> = CROUCH.iter().copied().chain([0.0; 6]).collect();
        x[1] = 10.0;
        let mut w = RapierTree::new(&tree, &[], 0.8, &x, WorldSettings::default());
        w.advance(&[0.0; 3], 0.3);
        let y = w.state();
        let drop = x[1] - y[1];
        let exact = 0.5 * 9.81 * 0.3 * 0.3;
        assert!((drop - exact).abs() < 0.01 * exact, "{drop} vs {exact}");
        assert!((y[7] + 9.81 * 0.3).abs() < 0.01 * 9.81 * 0.3, "{}", y[7]);
    }
}
