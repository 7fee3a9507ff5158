//! The planar chain as Rapier rigid bodies.
//!
//! Construction, for links i = 1 … n with the notation of
//! [`crate::model::dynamics`] (absolute angle φ_i = q_1 + … + q_i, unit
//! vector e_i, proximal joint o_i, centre of mass c_i = o_i + l_c,i e_i):
//!
//! * body i is a *dynamic* rigid body whose frame sits at c_i, rotated by
//!   φ_i, with mass m_i and rotational inertia I_i about c_i set explicitly
//!   (no colliders at all, so links never collide with each other or
//!   anything else and no density is involved);
//! * joint i is a revolute *impulse* joint between body i − 1 and body i,
//!   anchored at (l_{i−1} − l_c,i−1, 0) in body i − 1 and at (−l_c,i, 0) in
//!   body i; joint 1 attaches body 1 to a fixed body at the origin;
//! * gravity (0, −g);
//! * the joint torque u_i acts as +u_i on body i and −u_i on body i − 1
//!   (for joint 1 the reaction goes into the fixed base), so body i feels
//!   τ_i = u_i − u_{i+1}.
//!
//! Joint angles are read back as differences of the bodies' absolute angles,
//! q_i = φ_i − φ_{i−1}, unwrapped across steps so that they stay continuous
//! over full turns, and q̇_i = ω_i − ω_{i−1}.
//!
//! What Rapier does differently from [`crate::model`], and why its motion
//! does not match ours to round-off: it integrates each body in maximal
//! coordinates (3 DOF per body) with symplectic Euler over
//! `solver_iterations` substeps of each step ("TGS soft", Rapier ≥ 0.18), and
//! keeps the links together by joint *constraints* solved by projected
//! Gauss–Seidel with a stiff but finite softness (spring of 10⁶ Hz,
//! critically damped) and position stabilisation. Our model integrates the
//! reduced coordinates q exactly on the constraint manifold. The joints in
//! Rapier therefore drift by a tiny amount and the motion differs at first
//! order in the (sub)step; see `tests/online_world.rs` for the measured
//! agreement.

use crate::model::{Chain, Integrator};
use rapier2d_f64::prelude::*;
use std::f64::consts::PI;

/// Settings of the engine world, with defaults.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(default)]
pub struct WorldSettings {
    /// Engine time step, s. Default 1/1000 s (ten engine steps per default
    /// control step of 10 ms).
    pub dt: f64,
    /// Rapier's solver iterations per step; each is one substep of the TGS
    /// soft solver. Default 4 (Rapier's own default); an online session
    /// takes 1..=100 (`online::session::MAX_WORLD_SOLVER_ITERATIONS`).
    pub solver_iterations: usize,
}

impl Default for WorldSettings {
    fn default() -> Self {
        WorldSettings {
            dt: 1e-3,
            solver_iterations: 4,
        }
    }
}

/// The chain simulated by Rapier.
pub struct RapierChain {
    world: PhysicsWorld,
    bodies: Vec<RigidBodyHandle>,
    /// The world's own chain (may differ from the controller's model).
    chain: Chain,
    /// Unwrapped absolute link angles φ_i.
    phi: Vec<f64>,
    /// Joint torques u held until changed.
    torque: Vec<f64>,
    /// External forces at each link's centre of mass, held until cleared.
    force: Vec<[f64; 2]>,
    time: f64,
}

/// The angle a read from the engine, in (−π, π], moved by whole turns to
/// the one nearest `previous`: an unwrapped angle stays continuous across
/// steps.
pub(super) fn unwrap_onto(previous: f64, a: f64) -> f64 {
    previous + wrap(a - wrap(previous))
}

/// Wraps an angle into (−π, π].
fn wrap(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(2.0 * PI) - PI;
    if r == -PI {
        PI
    } else {
        r
    }
}

/// The inertia Rapier is given: Rapier reads an inertia of exactly 0 as
/// "rotation locked" (its inverse is stored as 0), so a point-mass link
/// (I = 0, allowed by [`Chain::validate`]) gets a negligible positive one.
fn engine_inertia(mass: f64, length: f64, inertia: f64) -> f64 {
    inertia.max(1e-9 * mass * length * length)
}

/// A body's mass and inertia about its frame's origin, its centre of mass.
fn mass_properties(mass: f64, length: f64, inertia: f64) -> MassProperties {
    MassProperties::new(Vector::ZERO, mass, engine_inertia(mass, length, inertia))
}

/// An empty world with gravity g along −y and the engine's step and
/// solver iterations.
pub(super) fn new_world(gravity: f64, settings: WorldSettings) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -gravity);
    world.integration_parameters.dt = settings.dt;
    world.integration_parameters.num_solver_iterations = settings.solver_iterations.max(1);
    world
}

/// A dynamic body of a link's or a tree body's inertia, never asleep.
pub(super) fn insert_link_body(
    world: &mut PhysicsWorld,
    mass: f64,
    length: f64,
    inertia: f64,
) -> RigidBodyHandle {
    world.insert_body(
        RigidBodyBuilder::dynamic()
            .additional_mass_properties(mass_properties(mass, length, inertia))
            .can_sleep(false),
    )
}

impl RapierChain {
    /// The chain in the engine, at state `x0` = [q; q̇].
    pub fn new(chain: &Chain, x0: &[f64], settings: WorldSettings) -> Self {
        let n = chain.n();
        assert_eq!(x0.len(), 2 * n, "x0 has length {} for n = {n}", x0.len());
        let mut world = new_world(chain.gravity, settings);
        let base = world.insert_body(RigidBodyBuilder::fixed());
        let mut bodies = Vec::with_capacity(n);
        let mut parent = base;
        for (i, l) in chain.links.iter().enumerate() {
            let body = insert_link_body(&mut world, l.mass, l.length, l.inertia);
            let anchor1 = if i == 0 {
                Vector::ZERO
            } else {
                let p = &chain.links[i - 1];
                Vector::new(p.length - p.com, 0.0)
            };
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(anchor1)
                .local_anchor2(Vector::new(-l.com, 0.0))
                .contacts_enabled(false);
            world.insert_impulse_joint(parent, body, joint);
            bodies.push(body);
            parent = body;
        }
        let mut w = RapierChain {
            world,
            bodies,
            chain: chain.clone(),
            phi: vec![0.0; n],
            torque: vec![0.0; n],
            force: vec![[0.0; 2]; n],
            time: 0.0,
        };
        w.set_state(x0);
        w
    }

    pub fn n(&self) -> usize {
        self.chain.n()
    }

    /// The world's chain (its masses may have been changed by
    /// [`set_link_mass`](Self::set_link_mass)).
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Engine time step, s.
    pub fn dt(&self) -> f64 {
        self.world.integration_parameters.dt
    }

    /// World time, s: the number of steps taken times dt.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Places every body consistently with x = [q; q̇]: c_i and φ_i from
    /// forward kinematics, ω_i = Σ_{k≤i} q̇_k, and the centre-of-mass
    /// velocity v_c,i = v_o,i + ω_i l_c,i e⊥_i with v_o,i+1 = v_o,i + ω_i l_i e⊥_i.
    pub fn set_state(&mut self, x: &[f64]) {
        let n = self.n();
        let (mut phi, mut w) = (0.0, 0.0);
        let (mut o, mut vo) = ([0.0f64; 2], [0.0f64; 2]);
        for i in 0..n {
            let l = self.chain.links[i];
            phi += x[i];
            w += x[n + i];
            let (s, c) = phi.sin_cos();
            let com = [o[0] + l.com * c, o[1] + l.com * s];
            let vc = [vo[0] - w * l.com * s, vo[1] + w * l.com * c];
            let rb = &mut self.world.bodies[self.bodies[i]];
            rb.set_position(Pose::new(Vector::new(com[0], com[1]), phi), true);
            rb.set_linvel(Vector::new(vc[0], vc[1]), true);
            rb.set_angvel(w, true);
            self.phi[i] = phi;
            o = [o[0] + l.length * c, o[1] + l.length * s];
            vo = [vo[0] - w * l.length * s, vo[1] + w * l.length * c];
        }
    }

    /// x = [q; q̇] read back from the engine.
    pub fn state(&self) -> Vec<f64> {
        let n = self.n();
        let mut x = vec![0.0; 2 * n];
        let (mut prev_phi, mut prev_w) = (0.0, 0.0);
        for i in 0..n {
            let w = self.world.bodies[self.bodies[i]].angvel();
            x[i] = self.phi[i] - prev_phi;
            x[n + i] = w - prev_w;
            prev_phi = self.phi[i];
            prev_w = w;
        }
        x
    }

    /// Joint torques u (length n), held over the following steps.
    pub fn set_torques(&mut self, u: &[f64]) {
        self.torque.copy_from_slice(u);
    }

    /// An external force (fx, fy), N, at the centre of mass of `link`
    /// (0-based), held over the following steps until
    /// [`clear_forces`](Self::clear_forces).
    pub fn set_force(&mut self, link: usize, force: [f64; 2]) {
        self.force[link] = force;
    }

    pub fn clear_forces(&mut self) {
        for f in &mut self.force {
            *f = [0.0; 2];
        }
    }

    /// An instantaneous impulse (px, py), N·s, at the centre of mass of `link`.
    pub fn apply_impulse(&mut self, link: usize, impulse: [f64; 2]) {
        let rb = &mut self.world.bodies[self.bodies[link]];
        rb.apply_impulse(Vector::new(impulse[0], impulse[1]), true);
    }

    /// Changes a link's mass in the world only, scaling its inertia with it
    /// (same shape, different density): the controller's model is untouched.
    pub fn set_link_mass(&mut self, link: usize, mass: f64) {
        let l = &mut self.chain.links[link];
        l.inertia *= mass / l.mass;
        l.mass = mass;
        let props = mass_properties(l.mass, l.length, l.inertia);
        self.world.bodies[self.bodies[link]].set_additional_mass_properties(props, true);
    }

    /// One engine step of [`dt`](Self::dt) under the held torques and forces.
    pub fn step(&mut self) {
        let n = self.n();
        for i in 0..n {
            let tau = self.torque[i] - if i + 1 < n { self.torque[i + 1] } else { 0.0 };
            let rb = &mut self.world.bodies[self.bodies[i]];
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_torque(tau, true);
            let f = self.force[i];
            rb.add_force(Vector::new(f[0], f[1]), true);
        }
        self.world.step();
        self.time += self.dt();
        for i in 0..n {
            let a = self.world.bodies[self.bodies[i]].rotation().angle();
            self.phi[i] = unwrap_onto(self.phi[i], a);
        }
    }

    /// Steps for `seconds` (rounded to whole steps) under torques `u`.
    pub fn advance(&mut self, u: &[f64], seconds: f64) {
        self.set_torques(u);
        let k = (seconds / self.dt()).round().max(0.0) as usize;
        for _ in 0..k {
            self.step();
        }
    }

    /// Joint positions o_1 … o_n and the end effector o_{n+1} from the
    /// bodies' own poses (o_i = c_i − l_c,i e_i, tip = c_n + (l_n − l_c,n) e_n),
    /// flat [x, y, x, y, …] of length 2(n + 1). Because the engine's joints
    /// are constraints, o_i computed from body i and from body i − 1 may
    /// differ slightly: see [`joint_drift`](Self::joint_drift).
    pub fn joint_positions(&self) -> Vec<f64> {
        let n = self.n();
        let mut out = Vec::with_capacity(2 * (n + 1));
        out.extend_from_slice(&[0.0, 0.0]);
        for i in 0..n {
            let l = self.chain.links[i];
            let rb = &self.world.bodies[self.bodies[i]];
            let c = rb.translation();
            let (s, co) = rb.rotation().angle().sin_cos();
            let (x, y) = if i + 1 < n {
                // the next joint, seen from the next body
                let nl = self.chain.links[i + 1];
                let nb = &self.world.bodies[self.bodies[i + 1]];
                let nc = nb.translation();
                let (ns, nco) = nb.rotation().angle().sin_cos();
                (nc.x - nl.com * nco, nc.y - nl.com * ns)
            } else {
                (c.x + (l.length - l.com) * co, c.y + (l.length - l.com) * s)
            };
            out.push(x);
            out.push(y);
        }
        out
    }

    /// Largest separation, m, between the two bodies' copies of any joint
    /// (including joint 1 against the origin): how far the engine's joint
    /// constraints are from exact.
    pub fn joint_drift(&self) -> f64 {
        let mut worst: f64 = 0.0;
        let mut prev_end = [0.0, 0.0];
        for i in 0..self.n() {
            let l = self.chain.links[i];
            let rb = &self.world.bodies[self.bodies[i]];
            let c = rb.translation();
            let (s, co) = rb.rotation().angle().sin_cos();
            let start = [c.x - l.com * co, c.y - l.com * s];
            worst = worst.max((start[0] - prev_end[0]).hypot(start[1] - prev_end[1]));
            prev_end = [c.x + (l.length - l.com) * co, c.y + (l.length - l.com) * s];
        }
        worst
    }
}

impl super::Engine for RapierChain {
    fn dt(&self) -> f64 {
        RapierChain::dt(self)
    }
    fn state(&self) -> Vec<f64> {
        RapierChain::state(self)
    }
    fn advance(&mut self, u: &[f64], seconds: f64) {
        RapierChain::advance(self, u, seconds)
    }
}

/// Our own model stepped at `dt` with `integrator` under the same held
/// torques: the reference the engine is compared against.
pub fn reference_rollout(
    chain: &Chain,
    integrator: Integrator,
    dt: f64,
    x0: &[f64],
    u: &[f64],
    seconds: f64,
) -> Vec<f64> {
    let mut x = x0.to_vec();
    let mut next = x.clone();
    let k = (seconds / dt).round() as usize;
    for _ in 0..k {
        integrator.step(chain, dt, &x, u, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_round_trips_through_the_engine() {
        let chain = Chain::uniform(3, 1.0, 0.7);
        let x = [0.4, -1.2, 2.9, 0.5, -0.3, 1.1];
        let w = RapierChain::new(&chain, &x, WorldSettings::default());
        let back = w.state();
        for i in 0..6 {
            assert!((back[i] - x[i]).abs() < 1e-12, "{back:?}");
        }
        assert!(w.joint_drift() < 1e-12);
        // joint positions agree with our kinematics
        let mut pts = [[0.0; 2]; 4];
        crate::model::dynamics::joint_positions(&chain, &x[..3], &mut pts);
        let p = w.joint_positions();
        for k in 0..4 {
            assert!((p[2 * k] - pts[k][0]).abs() < 1e-12);
            assert!((p[2 * k + 1] - pts[k][1]).abs() < 1e-12);
        }
    }

    #[test]
    fn angles_unwrap_over_full_turns() {
        // A single free link spinning fast with gravity off keeps a
        // continuous angle beyond ±π.
        let mut chain = Chain::uniform(1, 1.0, 1.0);
        chain.gravity = 0.0;
        let mut w = RapierChain::new(&chain, &[0.0, 10.0], WorldSettings::default());
        w.advance(&[0.0], 1.0);
        let x = w.state();
        // Continuous past ±π (wrapped it would lie in (−π, π]). The engine is
        // slightly dissipative here: the pinned rod, which should keep
        // 10 rad/s exactly, measured 9.91 rad/s after 1 s (the joint's
        // velocity projection removes a little of the centripetal motion
        // each substep), so the angle is 9.95 rather than 10.
        assert!((x[0] - 10.0).abs() < 0.1, "{x:?}");
        assert!((x[1] - 10.0).abs() < 0.2, "{x:?}");
    }
}
