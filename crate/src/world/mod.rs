//! The *world* of the online mode and of "play in the engine": the arm or
//! character simulated by an independent
//! physics engine, [Rapier](https://rapier.rs) (`rapier2d-f64`), rather than
//! by the optimiser's own equations of motion.
//!
//! Only built with `--features rapier`. The controller in [`crate::online`]
//! never looks inside: it reads x = [q; q̇] back from the engine and applies
//! joint torques, exactly as it would on a robot.
//!
//! * [`RapierChain`]: an arm, one dynamic body per link, revolute impulse
//!   joints, torques as equal and opposite body torques;
//! * [`RapierTree`]: a character, the same for a tree on a floating root,
//!   with ball colliders at its contact points on a ground with friction;
//! * [`play_plan`] ([`playback`]): a finished solve's torques played open
//!   loop and with feedback, with their terminal and landing errors and
//!   their clearance of the obstacles (the page's "play in the engine").

pub mod playback;
mod rapier_chain;
mod rapier_tree;

pub use playback::{play, play_plan, Gains, Motion, Playback};
pub use rapier_chain::{reference_rollout, RapierChain, WorldSettings};
pub use rapier_tree::{RapierTree, CONTACT_RADIUS};

/// What a plan's playback needs of an engine world.
pub trait Engine {
    /// The engine's time step, s.
    fn dt(&self) -> f64;
    /// x = [q; q̇] read back from the engine.
    fn state(&self) -> Vec<f64>;
    /// Steps for `seconds` (whole engine steps) under the torques `u`, held.
    fn advance(&mut self, u: &[f64], seconds: f64);
}
