//! The online mode: model-predictive control at frame rate (Tassa, Erez &
//! Todorov 2012), steering a world simulated by an independent engine.
//!
//! * [`Mpc`] ([`mpc`]): the receding-horizon controller on top of any
//!   [`crate::solver::Method`] (DDP by default), with its [`MpcSettings`];
//! * [`OnlineSession`] (`--features rapier`): the controller and the Rapier
//!   world ([`crate::world::RapierChain`]) ticked together in world time,
//!   with pushes, goal changes and world-only mass changes; the flat API the
//!   page drives through wasm.

pub mod mpc;
#[cfg(feature = "rapier")]
pub mod session;
pub mod settings;

pub use mpc::{Mpc, TickStats};
#[cfg(feature = "rapier")]
pub use session::{OnlineSession, OnlineSettings};
pub use settings::MpcSettings;
