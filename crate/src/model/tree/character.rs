//! A character as a discrete model: a tree, its contact schedule, the
//! ground's blocks, an integrator and a time step, so that x_{t+1} = F_t(x_t, u_t)
//! ([`super::phases::step`]) is the step every solver rolls out and
//! linearises for a jumping lamp, as [`crate::model::Discrete`] is for an arm.
//!
//! Solvers keep their per-step scratch on the stack at the chain's sizes
//! (`MAX_STATE` = 2 · `MAX_LINKS`), so a character in a problem has at most
//! [`MAX_CHARACTER_DOF`] coordinates: a floating root and six bodies.

use super::contact::contact_dynamics;
use super::impact::impact;
use super::phases::{step, Schedule};
use super::{Tree, MAX_ROWS};
use crate::model::ground::Block;
use crate::model::{Integrator, MAX_LINKS, MAX_STATE};
use crate::numeric::real::Real;

/// Most generalised coordinates of a character in a problem.
pub const MAX_CHARACTER_DOF: usize = MAX_LINKS;

#[derive(Clone, Debug, PartialEq)]
pub struct Character {
    pub tree: Tree,
    pub schedule: Schedule,
    /// The blocks on the floor y = 0 that its contact points stand on.
    pub ground: Vec<Block>,
    pub integrator: Integrator,
    pub dt: f64,
}

impl Character {
    /// Generalised coordinates: the tree's dof.
    pub fn nq(&self) -> usize {
        self.tree.dof()
    }
    /// State dimension 2 · dof: x = [q; q̇].
    pub fn nx(&self) -> usize {
        2 * self.tree.dof()
    }
    /// Control dimension: the actuated joints.
    pub fn nu(&self) -> usize {
        self.tree.nu()
    }
    /// x_{t+1} = F_t(x, u): step t's phase, with its impact at a touchdown.
    #[inline]
    pub fn step(&self, t: usize, x: &[f64], u: &[f64], out: &mut [f64]) {
        self.step_in::<f64>(t, x, u, out)
    }
    /// [`Self::step`] generic over the scalar (the dual-number derivatives).
    #[inline]
    pub fn step_in<T: Real>(&self, t: usize, x: &[T], u: &[T], out: &mut [T]) {
        debug_assert!(self.nq() <= MAX_CHARACTER_DOF);
        step::<T, MAX_LINKS, MAX_STATE>(
            &self.tree,
            &self.schedule,
            t,
            self.integrator,
            self.dt,
            x,
            u,
            out,
        )
    }
}

impl Character {
    /// The ground forces (f_x, f_y) of the points held during step t, in
    /// the order of `schedule.active(t)`, at the step's start: after the
    /// impact at a touchdown, under u_t. Their sum with gravity moves the
    /// centre of mass; the forces of RK4's later stages are not these.
    pub fn contact_forces<T: Real>(&self, t: usize, x: &[T], u: &[T], force: &mut [T]) {
        let (nq, active) = (self.nq(), self.schedule.active(t));
        let mut qd = [T::zero(); MAX_LINKS];
        qd[..nq].copy_from_slice(&x[nq..2 * nq]);
        if self.schedule.touchdown(t) {
            let mut impulse = [T::zero(); MAX_ROWS];
            impact::<T, MAX_LINKS, MAX_ROWS>(
                &self.tree,
                &x[..nq],
                &x[nq..2 * nq],
                active,
                &mut qd[..nq],
                &mut impulse[..2 * active.len()],
            );
        }
        let mut qdd = [T::zero(); MAX_LINKS];
        contact_dynamics::<T, MAX_LINKS, MAX_ROWS>(
            &self.tree,
            &x[..nq],
            &qd[..nq],
            u,
            active,
            &mut qdd[..nq],
            &mut force[..2 * active.len()],
        );
    }

    /// Each body's absolute angle φ_i at q: φ_0 the root's, φ_i = φ_p(i) + q_i.
    pub fn body_angles(&self, q: &[f64]) -> Vec<f64> {
        let mut phi: Vec<f64> = Vec::with_capacity(self.tree.n());
        for (i, b) in self.tree.bodies.iter().enumerate() {
            let q_i = q[self.tree.angle_index(i)];
            phi.push(b.parent.map_or(q_i, |p| phi[p] + q_i));
        }
        phi
    }
}
