//! The plant: what a problem's step moves, an arm (a fixed-base chain,
//! [`Discrete`]) or a character (a tree on contact phases, [`Character`]).
//!
//! Solvers see only x_{t+1} = F_t(x_t, u_t) and its dimensions through
//! this type; the step index t selects a character's phase and means
//! nothing to an arm, whose step is the same at every t.

use super::discrete::Discrete;
use super::dynamics::end_effector;
use super::integrator::Integrator;
use super::tree::character::Character;
use super::tree::kinematics::Frames;
use super::MAX_LINKS;
use crate::numeric::real::Real;

#[derive(Clone, Debug, PartialEq)]
pub enum Plant {
    Chain(Discrete),
    Character(Character),
}

impl Plant {
    /// State dimension: 2n for an arm of n links, 2 · dof for a character.
    pub fn nx(&self) -> usize {
        match self {
            Plant::Chain(d) => d.nx(),
            Plant::Character(c) => c.nx(),
        }
    }
    /// Control dimension: the actuated joints.
    pub fn nu(&self) -> usize {
        match self {
            Plant::Chain(d) => d.nu(),
            Plant::Character(c) => c.nu(),
        }
    }
    /// Generalised coordinates: the first nx / 2 entries of x.
    pub fn nq(&self) -> usize {
        self.nx() / 2
    }
    pub fn dt(&self) -> f64 {
        match self {
            Plant::Chain(d) => d.dt,
            Plant::Character(c) => c.dt,
        }
    }
    pub fn integrator(&self) -> Integrator {
        match self {
            Plant::Chain(d) => d.integrator,
            Plant::Character(c) => c.integrator,
        }
    }
    /// The arm's model, or `None` for a character.
    pub fn chain(&self) -> Option<&Discrete> {
        match self {
            Plant::Chain(d) => Some(d),
            Plant::Character(_) => None,
        }
    }
    /// The end effector at q: an arm's last link tip, a character's last
    /// body's far end.
    pub fn end_effector<T: Real>(&self, q: &[T]) -> [T; 2] {
        match self {
            Plant::Chain(d) => end_effector(&d.chain, &q[..d.n()]),
            Plant::Character(c) => {
                let last = c.tree.n() - 1;
                let f = Frames::<T, MAX_LINKS>::new(&c.tree, &q[..c.nq()]);
                f.point(last, c.tree.bodies[last].length, 0.0)
            }
        }
    }
    /// x_{t+1} = F_t(x_t, u_t), the one production step.
    #[inline]
    pub fn step(&self, t: usize, x: &[f64], u: &[f64], out: &mut [f64]) {
        match self {
            Plant::Chain(d) => d.step(x, u, out),
            Plant::Character(c) => c.step(t, x, u, out),
        }
    }
    /// x_0, x_1, …, x_N under controls u_0 … u_{N−1} (flat, row per step).
    pub fn rollout(&self, x0: &[f64], us: &[f64], xs: &mut [f64]) {
        let (nx, nu) = (self.nx(), self.nu());
        xs[..nx].copy_from_slice(x0);
        for (t, u) in us.chunks_exact(nu).enumerate() {
            let (done, rest) = xs.split_at_mut((t + 1) * nx);
            self.step(t, &done[t * nx..], u, &mut rest[..nx]);
        }
    }
}
