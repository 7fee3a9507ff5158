//! The *world* of the online mode: the chain simulated by an independent
//! physics engine, [Rapier](https://rapier.rs) (`rapier2d-f64`), rather than
//! by the optimiser's own equations of motion.
//!
//! Only built with `--features rapier`. The controller in [`crate::online`]
//! never looks inside: it reads x = [q; q̇] back from the engine and applies
//! joint torques, exactly as it would on a robot.
//!
//! * [`RapierChain`]: one dynamic body per link, revolute impulse joints,
//!   torques as equal and opposite body torques;
//! * [`play`]: the engine driven by a planned trajectory, open loop or with
//!   the planner's feedback gains;
//! * [`play_plan`] ([`playback`]): both of those for a finished solve, with
//!   their terminal errors (the page's "play in the engine").

pub mod playback;
mod rapier_chain;

pub use playback::{play_plan, Playback};
pub use rapier_chain::{play, reference_rollout, RapierChain, WorldSettings};
